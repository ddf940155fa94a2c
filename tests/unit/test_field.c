// Tests of the applied-field providers (src/field): each against an independent value.
//   - wire and sphere: docs/magnetics.md "Field of a magnetised wire", "Field of a magnetisable sphere": polar closed forms for H and H^2 (rotated configurations),
//     grad H against central differences of H, curl H = 0 and div H = 0 outside, the interface
//     conditions (tangential H, normal B), grad(H^2) = 2 G^T H against the closed-form derivative;
//   - field maps: exact reproduction of cubic fields, observed convergence orders of H and grad H
//     on three grids (CSV and COMSOL files), 2D extruded maps, outside policies, malformed files.
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "magsep/internal/fileio.h"
#include "field/field.h"

#ifdef MS_HAVE_OPENMP
#include <omp.h>
#endif

#define PI 3.14159265358979323846

#define CHECK_NEAR(a, b, tol)                                                                    \
    do {                                                                                         \
        double a_ = (a), b_ = (b), t_ = (tol);                                                   \
        if (!(fabs(a_ - b_) <= t_))                                                              \
            fail_msg("%s:%d: |%s - %s| = |%.17g - %.17g| = %.3g > %.3g", __FILE__, __LINE__, #a, \
                     #b, a_, b_, fabs(a_ - b_), t_);                                             \
    } while (0)

// ---- helpers -----------------------------------------------------------------------------------

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;

static double urand(void)  // splitmix64 -> [0, 1)
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double)(z >> 11) * 0x1.0p-53;
}

static double urange(double lo, double hi) { return lo + (hi - lo) * urand(); }

// Every test starts from the same seed: results do not depend on which tests run before.
// (The convergence thresholds below hold with margin over many seeds: observed orders of the
// last pair of grids were 3.7..4.2 for H and 2.8..3.4 for grad H.)
static int reseed(void** state)
{
    (void)state;
    rng_state = 0x9E3779B97F4A7C15ull;
    return 0;
}

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static double norm3(const double a[3]) { return sqrt(dot3(a, a)); }

// A random rotation matrix (from a random unit quaternion).
static void random_rotation(double R[9])
{
    double q[4], n;
    do {
        for (int i = 0; i < 4; i++) q[i] = urange(-1, 1);
        n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    } while (n < 0.1 || n > 1);
    double w = q[0] / n, x = q[1] / n, y = q[2] / n, z = q[3] / n;
    double M[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
                   2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                   2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
    memcpy(R, M, sizeof M);
}

static void matvec(const double R[9], const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++) out[i] = R[3 * i] * v[0] + R[3 * i + 1] * v[1] + R[3 * i + 2] * v[2];
}

static void eval1(const ms_field* f, const double x[3], double H[3], double G[9])
{
    assert_int_equal(ms_field_eval(f, 1, x, H, G, NULL), MS_OK);
}

// Central differences of H: Gfd[3a + b] = dH_a/dx_b.
static void fd_gradient(const ms_field* f, const double x[3], double step, double Gfd[9])
{
    for (int b = 0; b < 3; b++) {
        double xp[3] = {x[0], x[1], x[2]}, xm[3] = {x[0], x[1], x[2]}, Hp[3], Hm[3];
        xp[b] += step;
        xm[b] -= step;
        eval1(f, xp, Hp, NULL);
        eval1(f, xm, Hm, NULL);
        for (int a = 0; a < 3; a++) Gfd[3 * a + b] = (Hp[a] - Hm[a]) / (2 * step);
    }
}

static double max_abs9(const double G[9])
{
    double m = 0;
    for (int i = 0; i < 9; i++) m = fmax(m, fabs(G[i]));
    return m;
}

// Checks shared by the analytic bodies at an outside point: G against central differences of H,
// curl H = 0, div H = 0.
static void check_gradient_outside(const ms_field* f, const double x[3], double len, double Gscale)
{
    double H[3], G[9], Gfd[9];
    eval1(f, x, H, G);
    fd_gradient(f, x, 1e-5 * len, Gfd);
    for (int i = 0; i < 9; i++) CHECK_NEAR(G[i], Gfd[i], 1e-7 * Gscale);
    CHECK_NEAR(G[1], G[3], 1e-12 * Gscale);  // curl H = 0
    CHECK_NEAR(G[2], G[6], 1e-12 * Gscale);
    CHECK_NEAR(G[5], G[7], 1e-12 * Gscale);
    CHECK_NEAR(G[0] + G[4] + G[8], 0.0, 1e-12 * Gscale);  // div H = 0 (uniform mu_f)
}

static const char* tmp_dir(void)
{
    static char dir[4096];
    if (!dir[0]) {
        const char* b = getenv("MS_BINARY_DIR");
        snprintf(dir, sizeof dir, "%s/test_field_tmp", b && *b ? b : ".");
        assert_int_equal(core_mkdir_p(dir), MS_OK);
    }
    return dir;
}

static const char* data_path(const char* name)
{
    static char p[4096];
    const char* s = getenv("MS_SOURCE_DIR");
    snprintf(p, sizeof p, "%s/tests/data/field/%s", s && *s ? s : ".", name);
    return p;
}

// ---- uniform and constant gradient -----------------------------------------------------------

static void test_uniform_gradient(void** state)
{
    (void)state;
    const double H0[3] = {1e4, -2e3, 5e2};
    ms_field* u = ms_field_uniform(H0);
    assert_non_null(u);
    assert_string_equal(ms_field_kind(u), "uniform");
    double x[6] = {0.1, 0.2, 0.3, -5, 4, 3}, H[6], G[18];
    uint8_t out[2] = {7, 7};
    assert_int_equal(ms_field_eval(u, 2, x, H, G, out), MS_OK);
    for (int i = 0; i < 2; i++) {
        for (int c = 0; c < 3; c++) assert_true(H[3 * i + c] == H0[c]);
        for (int c = 0; c < 9; c++) assert_true(G[9 * i + c] == 0.0);
        assert_int_equal(out[i], 0);
    }
    ms_field_destroy(&u);
    assert_null(u);
    ms_field_destroy(&u);  // no-op

    const double Gs[9] = {2e5, 1e5, -3e4, 1e5, -5e5, 7e4, -3e4, 7e4, 3e5};
    ms_field* g = ms_field_gradient(H0, Gs);
    assert_non_null(g);
    double xp[3] = {1e-3, -2e-3, 4e-3}, Hg[3], Gg[9];
    eval1(g, xp, Hg, Gg);
    for (int a = 0; a < 3; a++) {
        double ref = H0[a] + Gs[3 * a] * xp[0] + Gs[3 * a + 1] * xp[1] + Gs[3 * a + 2] * xp[2];
        CHECK_NEAR(Hg[a], ref, 1e-12 * 1e4);
    }
    for (int c = 0; c < 9; c++) assert_true(Gg[c] == Gs[c]);
    ms_field_destroy(&g);

    double Gn[9];
    memcpy(Gn, Gs, sizeof Gn);
    Gn[1] += 1.0;  // curl != 0
    assert_null(ms_field_gradient(H0, Gn));
    assert_non_null(strstr(ms_last_error(), "not symmetric"));
    memcpy(Gn, Gs, sizeof Gn);
    Gn[8] += 1.0;  // div != 0
    assert_null(ms_field_gradient(H0, Gn));
    assert_non_null(strstr(ms_last_error(), "trace"));
    const double bad[3] = {NAN, 0, 0};
    assert_null(ms_field_uniform(bad));
    assert_int_equal(ms_field_eval(NULL, 1, x, H, NULL, NULL), MS_ERR_INPUT);
}

// ---- wire ------------------------------------------------------------------------------------

typedef struct wire_case {
    const char* name;
    double a, mu_r, Ms, H0t, H0a;
} wire_case;

static const wire_case wire_cases[] = {
    {"linear", 25e-6, 50.0, INFINITY, 1.5e5, 0.0},
    {"linear+axial", 1e-3, 5.0, 0.0, 8e4, 3e4},
    {"saturated (ideal soft)", 50e-6, 1e6, 1.2e5, 1e5, 2e4},  // 2 H0t > Ms: Kc = Ms/(2 H0t) = 0.6
    {"saturated (mu_r 5)", 1e-4, 5.0, 5e4, 1e5, 0.0},         // 2 H0t (4/6) = 1.33e5 > Ms
    {"diamagnetic", 1e-4, 0.5, INFINITY, 1e5, -1e4},
};

// Kc and the wire magnetisation computed here from docs/magnetics.md "Field of a magnetised wire", independently of the library.
static double wire_kc(const wire_case* w, int* saturated)
{
    double lin = (w->mu_r - 1) / (w->mu_r + 1);
    *saturated = isfinite(w->Ms) && w->Ms > 0 && 2 * w->H0t * fabs(lin) > w->Ms;
    return *saturated ? copysign(w->Ms / (2 * w->H0t), lin) : lin;
}

// A wire of case w, rotated by R and shifted to c: axis R e_z, transverse field along R e_x.
static ms_field* make_wire(const wire_case* w, const double R[9], const double c[3], int perturbation)
{
    ms_wire_def d;
    memset(&d, 0, sizeof d);
    const double ez[3] = {0, 0, 2.5}, H0l[3] = {w->H0t, 0, w->H0a};
    memcpy(d.center, c, sizeof d.center);
    matvec(R, ez, d.axis);
    matvec(R, H0l, d.H0);
    d.radius = w->a;
    d.mu_r = w->mu_r;
    d.Ms = w->Ms;
    return perturbation ? ms_field_wire_perturbation(&d) : ms_field_wire(&d);
}

static void test_wire_closed_form(void** state)
{
    (void)state;
    for (size_t wc = 0; wc < sizeof wire_cases / sizeof *wire_cases; wc++) {
        const wire_case* w = &wire_cases[wc];
        int sat;
        double Kc = wire_kc(w, &sat);
        double Hs = hypot(w->H0t, w->H0a), a = w->a;
        for (int rep = 0; rep < 4; rep++) {
            double R[9], c[3] = {urange(-1, 1) * a, urange(-1, 1) * a, urange(-1, 1) * a};
            random_rotation(R);
            ms_field* f = make_wire(w, R, c, 0);
            assert_non_null(f);
            assert_string_equal(ms_field_kind(f), "wire");
            for (int k = 0; k < 200; k++) {
                double r = a * (k < 150 ? urange(1.0001, 6.0) : urange(0.0, 0.9999));
                double t = urange(0, 2 * PI), zeta = urange(-10, 10) * a;
                double ct = cos(t), st = sin(t);
                double pl[3] = {r * ct, r * st, zeta}, x[3], Hl[3], Href[3], H[3], G[9];
                matvec(R, pl, x);
                for (int i = 0; i < 3; i++) x[i] += c[i];
                double H2ref;
                if (r >= a) {
                    // docs/magnetics.md "Field of a magnetised wire": H_r = H0 (1 + Kc a^2/r^2) cos t, H_t = -H0 (1 - Kc a^2/r^2) sin t.
                    double q = Kc * a * a / (r * r);
                    double Hr = w->H0t * (1 + q) * ct, Ht = -w->H0t * (1 - q) * st;
                    Hl[0] = Hr * ct - Ht * st;
                    Hl[1] = Hr * st + Ht * ct;
                    Hl[2] = w->H0a;
                    // H^2 = H0^2 [1 + 2 Kc cos(2t) a^2/r^2 + Kc^2 a^4/r^4], with q = Kc a^2/r^2.
                    H2ref = w->H0t * w->H0t * (1 + 2 * cos(2 * t) * q + q * q) + w->H0a * w->H0a;
                } else {
                    // Inside: uniform H_in = H0t - M_w/2 with M_w = 2 Kc H0t, axial part unchanged.
                    Hl[0] = w->H0t * (1 - Kc);
                    Hl[1] = 0;
                    Hl[2] = w->H0a;
                    H2ref = dot3(Hl, Hl);
                }
                matvec(R, Hl, Href);
                eval1(f, x, H, G);
                for (int i = 0; i < 3; i++) CHECK_NEAR(H[i], Href[i], 1e-11 * Hs);
                CHECK_NEAR(dot3(H, H), H2ref, 1e-11 * Hs * Hs);
                if (r < a) assert_true(max_abs9(G) == 0.0);
            }
            ms_field_destroy(&f);
        }
        (void)sat;
    }
}

static void test_wire_gradient(void** state)
{
    (void)state;
    for (size_t wc = 0; wc < sizeof wire_cases / sizeof *wire_cases; wc++) {
        const wire_case* w = &wire_cases[wc];
        int sat;
        double Kc = wire_kc(w, &sat);
        double a = w->a, Hs = hypot(w->H0t, w->H0a);
        double R[9], c[3] = {0.3 * a, -0.2 * a, 0.7 * a};
        random_rotation(R);
        ms_field* f = make_wire(w, R, c, 0);
        assert_non_null(f);
        for (int k = 0; k < 100; k++) {
            double r = a * urange(1.01, 5.0), t = urange(0, 2 * PI), zeta = urange(-3, 3) * a;
            double ct = cos(t), st = sin(t);
            double pl[3] = {r * ct, r * st, zeta}, x[3], H[3], G[9];
            matvec(R, pl, x);
            for (int i = 0; i < 3; i++) x[i] += c[i];
            eval1(f, x, H, G);
            double Gscale = fabs(Kc) * w->H0t / a + 1e-30 * Hs;
            check_gradient_outside(f, x, a, fmax(Gscale, max_abs9(G)));
            // grad(H^2) = 2 G^T H against the derivative of the closed form
            // H^2 = H0^2 [1 + 2 Kc cos(2t) a^2/r^2 + Kc^2 a^4/r^4] (+ axial^2).
            double H02 = w->H0t * w->H0t, a2 = a * a;
            double dr = H02 * (-4 * Kc * cos(2 * t) * a2 / (r * r * r) - 4 * Kc * Kc * a2 * a2 / pow(r, 5));
            double dt = H02 * (-4 * Kc * sin(2 * t) * a2 / (r * r * r));  // (1/r) d/dt
            double gl[3] = {dr * ct - dt * st, dr * st + dt * ct, 0}, gref[3];
            matvec(R, gl, gref);
            for (int b = 0; b < 3; b++) {
                double g2 = 2 * (G[b] * H[0] + G[3 + b] * H[1] + G[6 + b] * H[2]);
                CHECK_NEAR(g2, gref[b], 1e-10 * Hs * Gscale);
            }
        }
        ms_field_destroy(&f);
    }
}

// Interface conditions at r = a: tangential H continuous, normal B continuous, with B = mu_f H
// outside and B = mu_f (H + M) inside, M = (mu_r - 1) H_in (linear) or Ms along H0t (saturated).
static void test_wire_interface(void** state)
{
    (void)state;
    for (size_t wc = 0; wc < sizeof wire_cases / sizeof *wire_cases; wc++) {
        const wire_case* w = &wire_cases[wc];
        int sat;
        (void)wire_kc(w, &sat);
        double a = w->a, Hs = hypot(w->H0t, w->H0a);
        double R[9], c[3] = {-a, 2 * a, 0.5 * a};
        random_rotation(R);
        ms_field* f = make_wire(w, R, c, 0);
        assert_non_null(f);
        const double ex[3] = {1, 0, 0}, ez[3] = {0, 0, 1};
        double u[3], e[3];
        matvec(R, ex, u);  // transverse applied-field direction
        matvec(R, ez, e);
        for (int k = 0; k < 100; k++) {
            double t = urange(0, 2 * PI), zeta = urange(-5, 5) * a;
            double nl[3] = {cos(t), sin(t), 0}, n[3];
            matvec(R, nl, n);
            double xo[3], xi[3], Ho[3], Hi[3];
            double pl[3] = {0, 0, zeta}, p0[3];
            matvec(R, pl, p0);
            for (int i = 0; i < 3; i++) {
                xo[i] = c[i] + p0[i] + a * (1 + 1e-10) * n[i];
                xi[i] = c[i] + p0[i] + a * (1 - 1e-10) * n[i];
            }
            eval1(f, xo, Ho, NULL);
            eval1(f, xi, Hi, NULL);
            double Hon = dot3(Ho, n), Hin = dot3(Hi, n);
            for (int i = 0; i < 3; i++) CHECK_NEAR(Ho[i] - Hon * n[i], Hi[i] - Hin * n[i], 1e-8 * Hs);
            double Bin_n;
            if (sat)
                Bin_n = Hin + copysign(w->Ms, w->mu_r - 1) * dot3(u, n);
            else
                Bin_n = w->mu_r * Hin;  // axial H is tangential: only transverse parts enter
            CHECK_NEAR(Bin_n, Hon, 1e-8 * Hs);
            // The saturated wire's magnetisation has magnitude Ms: check it from the fields too.
            if (sat) {
                double Ht = dot3(Hi, u);
                CHECK_NEAR(2 * (w->H0t - Ht), copysign(w->Ms, w->mu_r - 1), 1e-9 * Hs);
            }
        }
        ms_field_destroy(&f);
    }
}

// ---- sphere ------------------------------------------------------------------------------------

static void test_sphere(void** state)
{
    (void)state;
    const double mus[3] = {20.0, 1.5, 0.4};
    for (int mc = 0; mc < 3; mc++) {
        double mu = mus[mc], K = (mu - 1) / (mu + 2), a = 1e-4, H0m = 7e4;
        double R[9], c[3] = {1e-4, -3e-4, 2e-4};
        random_rotation(R);
        const double ezl[3] = {0, 0, 1};
        double eh[3], H0[3];
        matvec(R, ezl, eh);
        for (int i = 0; i < 3; i++) H0[i] = H0m * eh[i];
        ms_field* f = ms_field_sphere(c, a, H0, mu);
        assert_non_null(f);
        assert_string_equal(ms_field_kind(f), "sphere");
        for (int k = 0; k < 300; k++) {
            double r = a * (k < 250 ? urange(1.001, 6) : urange(0, 0.999));
            double th = urange(0.01, PI - 0.01), ph = urange(0, 2 * PI);
            double ct = cos(th), st = sin(th);
            double erl[3] = {st * cos(ph), st * sin(ph), ct}, etl[3] = {ct * cos(ph), ct * sin(ph), -st};
            double er[3], et[3], x[3], H[3], G[9], Href[3];
            matvec(R, erl, er);
            matvec(R, etl, et);
            for (int i = 0; i < 3; i++) x[i] = c[i] + r * er[i];
            eval1(f, x, H, G);
            if (r >= a) {
                // docs/magnetics.md "Field of a magnetisable sphere": H_r = H0 (1 + 2K a^3/r^3) cos t, H_t = -H0 (1 - K a^3/r^3) sin t.
                double u = K * pow(a / r, 3);
                double Hr = H0m * (1 + 2 * u) * ct, Ht = -H0m * (1 - u) * st;
                for (int i = 0; i < 3; i++) Href[i] = Hr * er[i] + Ht * et[i];
                double H2 = H0m * H0m * ((1 + 2 * u) * (1 + 2 * u) * ct * ct + (1 - u) * (1 - u) * st * st);
                for (int i = 0; i < 3; i++) CHECK_NEAR(H[i], Href[i], 1e-11 * H0m);
                CHECK_NEAR(dot3(H, H), H2, 1e-11 * H0m * H0m);
                double Gscale = fabs(K) * H0m / a;
                check_gradient_outside(f, x, a, fmax(Gscale, max_abs9(G)));
                // grad(H^2) = 2 G^T H vs the closed-form derivative.
                double dr = H0m * H0m * (-6 * u / r) * (2 * (1 + 2 * u) * ct * ct - (1 - u) * st * st);
                double dth = 2 * H0m * H0m * st * ct * ((1 - u) * (1 - u) - (1 + 2 * u) * (1 + 2 * u)) / r;
                for (int b = 0; b < 3; b++) {
                    double g2 = 2 * (G[b] * H[0] + G[3 + b] * H[1] + G[6 + b] * H[2]);
                    CHECK_NEAR(g2, dr * er[b] + dth * et[b], 1e-10 * H0m * Gscale);
                }
            } else {
                for (int i = 0; i < 3; i++) CHECK_NEAR(H[i], 3.0 / (mu + 2) * H0[i], 1e-12 * H0m);
                assert_true(max_abs9(G) == 0.0);
            }
            // Interface at the same direction: tangential H and normal B (B = mu_r H inside).
            double xo[3], xi[3], Ho[3], Hi[3];
            for (int i = 0; i < 3; i++) {
                xo[i] = c[i] + a * (1 + 1e-10) * er[i];
                xi[i] = c[i] + a * (1 - 1e-10) * er[i];
            }
            eval1(f, xo, Ho, NULL);
            eval1(f, xi, Hi, NULL);
            double Hon = dot3(Ho, er), Hin = dot3(Hi, er);
            for (int i = 0; i < 3; i++) CHECK_NEAR(Ho[i] - Hon * er[i], Hi[i] - Hin * er[i], 1e-8 * H0m);
            CHECK_NEAR(mu * Hin, Hon, 1e-8 * H0m);
        }
        ms_field_destroy(&f);
    }
    const double c0[3] = {0, 0, 0}, H0[3] = {1, 0, 0};
    assert_null(ms_field_sphere(c0, -1, H0, 2));
    assert_null(ms_field_sphere(c0, 1, H0, 0));
}

// ---- superposition -----------------------------------------------------------------------------

static void test_sum(void** state)
{
    (void)state;
    const wire_case* w = &wire_cases[1];
    double R[9], c[3] = {1e-3, 0, 0};
    random_rotation(R);
    const double ex[3] = {w->H0t, 0, w->H0a};
    double H0[3];
    matvec(R, ex, H0);
    // uniform + perturbation == total (no double counting of H0)
    ms_field* total = make_wire(w, R, c, 0);
    ms_field* parts[3] = {ms_field_uniform(H0), make_wire(w, R, c, 1), NULL};
    ms_field* s = ms_field_sum(parts, 2);
    assert_non_null(s);
    assert_null(parts[0]);
    assert_null(parts[1]);
    assert_string_equal(ms_field_kind(s), "sum");
    for (int k = 0; k < 200; k++) {
        double x[3] = {urange(-5, 5) * w->a, urange(-5, 5) * w->a, urange(-5, 5) * w->a};
        double Ht[3], Gt[9], Hsum[3], Gsum[9];
        eval1(total, x, Ht, Gt);
        eval1(s, x, Hsum, Gsum);
        for (int i = 0; i < 3; i++) CHECK_NEAR(Hsum[i], Ht[i], 1e-12 * norm3(H0));
        for (int i = 0; i < 9; i++) CHECK_NEAR(Gsum[i], Gt[i], 1e-12 * norm3(H0) / w->a);
    }
    ms_field_destroy(&s);
    ms_field_destroy(&total);

    // Two well-separated spheres as perturbations over one background: near sphere 1 the sum
    // differs from sphere 1 alone by sphere 2's field only, which the sum adds exactly.
    const double c1[3] = {0, 0, 0}, c2[3] = {0.01, 0, 0}, Hb[3] = {0, 0, 1e5};
    ms_field* p[3] = {ms_field_uniform(Hb), ms_field_sphere_perturbation(c1, 1e-4, Hb, 10),
                      ms_field_sphere_perturbation(c2, 1e-4, Hb, 10)};
    ms_field* two = ms_field_sum(p, 3);
    ms_field* one = ms_field_sphere(c1, 1e-4, Hb, 10);
    ms_field* second = ms_field_sphere_perturbation(c2, 1e-4, Hb, 10);
    assert_non_null(two);
    double x[3] = {1.5e-4, 0.3e-4, -0.2e-4}, H2[3], H1[3], Hp[3];
    eval1(two, x, H2, NULL);
    eval1(one, x, H1, NULL);
    eval1(second, x, Hp, NULL);
    for (int i = 0; i < 3; i++) CHECK_NEAR(H2[i], H1[i] + Hp[i], 1e-9);
    ms_field_destroy(&two);
    ms_field_destroy(&one);
    ms_field_destroy(&second);

    // A NULL part: the sum fails and frees the other parts (ASan checks for the leak).
    ms_field* q[2] = {ms_field_uniform(Hb), ms_field_sphere(c1, -1, Hb, 10)};
    assert_null(q[1]);
    assert_null(ms_field_sum(q, 2));
    assert_null(q[0]);
    assert_non_null(strstr(ms_last_error(), "radius"));
}

// ---- field maps: helpers -------------------------------------------------------------------------

// A cubic (in each variable jointly of total degree <= 3) vector field and its gradient.
static void cubic_field(const double x[3], double H[3], double G[9])
{
    double X = x[0], Y = x[1], Z = x[2];
    H[0] = 1 + 2 * X - Y + 0.5 * Z + X * X * Y - 0.3 * Z * Z * Z + X * Y * Z;
    H[1] = -2 + X * X - 3 * Y * Z + 0.7 * Y * Y * Y - X * Z * Z;
    H[2] = 0.5 + Z - X * Y * Y + 0.2 * X * X * X + Y * Z;
    if (G) {
        double g[9] = {2 + 2 * X * Y + Y * Z, -1 + X * X + X * Z, 0.5 - 0.9 * Z * Z + X * Y,
                       2 * X - Z * Z,         -3 * Z + 2.1 * Y * Y, -3 * Y - 2 * X * Z,
                       -Y * Y + 0.6 * X * X,  -2 * X * Y + Z,     1 + Y};
        memcpy(G, g, sizeof g);
    }
}

// Sample a field on a grid (x fastest).
static double* sample_grid(const ms_field* f, void (*fn)(const double*, double*, double*), int dims,
                           const size_t n[3], const double o[3], const double h[3])
{
    size_t nz = dims == 3 ? n[2] : 1, total = n[0] * n[1] * nz;
    double* H = malloc(3 * total * sizeof *H);
    assert_non_null(H);
    for (size_t k = 0; k < nz; k++)
        for (size_t j = 0; j < n[1]; j++)
            for (size_t i = 0; i < n[0]; i++) {
                size_t g = i + n[0] * (j + n[1] * k);
                double x[3] = {o[0] + (double)i * h[0], o[1] + (double)j * h[1],
                               dims == 3 ? o[2] + (double)k * h[2] : 0.0};
                if (f)
                    eval1(f, x, H + 3 * g, NULL);
                else
                    fn(x, H + 3 * g, NULL);
            }
    return H;
}

static void test_map_cubic_exact(void** state)
{
    (void)state;
    const size_t n[3] = {5, 6, 7};
    const double o[3] = {-0.3, 0.1, -1.0}, h[3] = {0.2, 0.15, 0.3};
    double* Hs = sample_grid(NULL, cubic_field, 3, n, o, h);
    ms_field* m = NULL;
    assert_int_equal(ms_field_map_from_grid(3, n, o, h, Hs, MS_FIELDMAP_ZERO, &m), MS_OK);
    assert_string_equal(ms_field_kind(m), "map");
    double lo[3], hi[3];
    assert_int_equal(ms_field_map_extent(m, lo, hi), MS_OK);
    for (int d = 0; d < 3; d++) {
        CHECK_NEAR(lo[d], o[d], 1e-15);
        CHECK_NEAR(hi[d], o[d] + (double)(n[d] - 1) * h[d], 1e-15);
    }
    for (int k = 0; k < 500; k++) {
        double x[3], H[3], G[9], Hr[3], Gr[9];
        for (int d = 0; d < 3; d++) x[d] = urange(lo[d], hi[d]);
        if (k < 8)  // corners
            for (int d = 0; d < 3; d++) x[d] = (k >> d) & 1 ? hi[d] : lo[d];
        eval1(m, x, H, G);
        cubic_field(x, Hr, Gr);
        for (int i = 0; i < 3; i++) CHECK_NEAR(H[i], Hr[i], 1e-12);
        for (int i = 0; i < 9; i++) CHECK_NEAR(G[i], Gr[i], 1e-11);
    }
    assert_int_equal(ms_field_outside_count(m), 0);
    ms_field_destroy(&m);

    // Bad grids.
    const size_t n3[3] = {3, 6, 7};
    assert_int_equal(ms_field_map_from_grid(3, n3, o, h, Hs, MS_FIELDMAP_ZERO, &m), MS_ERR_INPUT);
    assert_non_null(strstr(ms_last_error(), "at least 4"));
    assert_null(m);
    const double hbad[3] = {0.1, 0, 0.1};
    assert_int_equal(ms_field_map_from_grid(3, n, o, hbad, Hs, MS_FIELDMAP_ZERO, &m), MS_ERR_INPUT);
    Hs[3 * 17 + 1] = NAN;
    assert_int_equal(ms_field_map_from_grid(3, n, o, h, Hs, MS_FIELDMAP_ZERO, &m), MS_ERR_NAN);
    free(Hs);

    // 2D: a cubic in (x, y), extruded along z.
    const size_t n2[3] = {4, 9, 0};
    double* H2 = sample_grid(NULL, cubic_field, 2, n2, o, h);
    assert_int_equal(ms_field_map_from_grid(2, n2, o, h, H2, MS_FIELDMAP_FLAG, &m), MS_OK);
    for (int k = 0; k < 200; k++) {
        double x[3] = {urange(o[0], o[0] + 3 * h[0]), urange(o[1], o[1] + 8 * h[1]), urange(-100, 100)};
        double x0[3] = {x[0], x[1], 0}, H[3], G[9], Hr[3], Gr[9];
        uint8_t out = 1;
        assert_int_equal(ms_field_eval(m, 1, x, H, G, &out), MS_OK);
        assert_int_equal(out, 0);
        cubic_field(x0, Hr, Gr);
        for (int i = 0; i < 3; i++) CHECK_NEAR(H[i], Hr[i], 1e-12);
        for (int a = 0; a < 3; a++) {
            CHECK_NEAR(G[3 * a], Gr[3 * a], 1e-11);
            CHECK_NEAR(G[3 * a + 1], Gr[3 * a + 1], 1e-11);
            assert_true(G[3 * a + 2] == 0.0);
        }
    }
    ms_field_destroy(&m);
    free(H2);

}

// Write a 3D grid as CSV (m, A/m, points in grid order) and as a COMSOL export (mm, B in T,
// points shuffled).
static void write_csv3(const char* path, const size_t n[3], const double o[3], const double h[3],
                       const double* H)
{
    FILE* fp = fopen(path, "w");
    assert_non_null(fp);
    fprintf(fp, "x,y,z,Hx,Hy,Hz\n");
    for (size_t k = 0; k < n[2]; k++)
        for (size_t j = 0; j < n[1]; j++)
            for (size_t i = 0; i < n[0]; i++) {
                const double* v = H + 3 * (i + n[0] * (j + n[1] * k));
                fprintf(fp, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", o[0] + (double)i * h[0],
                        o[1] + (double)j * h[1], o[2] + (double)k * h[2], v[0], v[1], v[2]);
            }
    fclose(fp);
}

static void write_comsol3(const char* path, const size_t n[3], const double o[3], const double h[3],
                          const double* H)
{
    size_t total = n[0] * n[1] * n[2];
    size_t* perm = malloc(total * sizeof *perm);
    assert_non_null(perm);
    for (size_t g = 0; g < total; g++) perm[g] = g;
    for (size_t g = total - 1; g > 0; g--) {
        size_t r = (size_t)(urand() * (double)(g + 1));
        size_t t = perm[g];
        perm[g] = perm[r];
        perm[r] = t;
    }
    FILE* fp = fopen(path, "w");
    assert_non_null(fp);
    fprintf(fp,
            "%% Model:              sphere_field.mph\n%% Version:            COMSOL 6.1.0.252\n"
            "%% Date:               Jan 1 2024, 12:00\n%% Dimension:          3\n"
            "%% Nodes:              %zu\n%% Expressions:        3\n"
            "%% Description:        Magnetic flux density, x component, Magnetic flux density, y "
            "component, Magnetic flux density, z component\n"
            "%% Length unit:        mm\n"
            "%% x                        y                        z                        "
            "mf.Bx (T)                mf.By (T)                mf.Bz (T)\n",
            total);
    for (size_t p = 0; p < total; p++) {
        size_t g = perm[p], i = g % n[0], j = (g / n[0]) % n[1], k = g / (n[0] * n[1]);
        const double* v = H + 3 * g;
        fprintf(fp, "%-24.17g %-24.17g %-24.17g %-24.17g %-24.17g %.17g\n",
                1e3 * (o[0] + (double)i * h[0]), 1e3 * (o[1] + (double)j * h[1]),
                1e3 * (o[2] + (double)k * h[2]), MS_MU0 * v[0], MS_MU0 * v[1], MS_MU0 * v[2]);
    }
    fclose(fp);
    free(perm);
}

// Max errors of H and G of map m against the reference field at np points.
static void map_errors(const ms_field* m, const ms_field* ref, size_t np, const double* x, double* eH,
                       double* eG)
{
    double* H = malloc(np * 3 * sizeof *H);
    double* G = malloc(np * 9 * sizeof *G);
    double* Hr = malloc(np * 3 * sizeof *Hr);
    double* Gr = malloc(np * 9 * sizeof *Gr);
    assert_non_null(H);
    assert_non_null(G);
    assert_non_null(Hr);
    assert_non_null(Gr);
    assert_int_equal(ms_field_eval(m, np, x, H, G, NULL), MS_OK);
    assert_int_equal(ms_field_eval(ref, np, x, Hr, Gr, NULL), MS_OK);
    double mh = 0, mg = 0, sh = 0, sg = 0;
    for (size_t i = 0; i < np * 3; i++) {
        mh = fmax(mh, fabs(H[i] - Hr[i]));
        sh = fmax(sh, fabs(Hr[i]));
    }
    for (size_t i = 0; i < np * 9; i++) {
        mg = fmax(mg, fabs(G[i] - Gr[i]));
        sg = fmax(sg, fabs(Gr[i]));
    }
    *eH = mh / sh;
    *eG = mg / sg;
    free(H);
    free(G);
    free(Hr);
    free(Gr);
}

// ---- field maps: 3D convergence through CSV and COMSOL files ----------------------------------

static void test_map_convergence_3d(void** state)
{
    (void)state;
    // A sphere's field sampled in a box beside it (smooth there): sphere a = 1 mm at the origin,
    // box [1.5, 2.5] x [-0.5, 0.5] x [-0.5, 0.5] mm.
    const double c0[3] = {0, 0, 0}, H0[3] = {3e4, -1e4, 8e4};
    ms_field* ref = ms_field_sphere(c0, 1e-3, H0, 20.0);
    assert_non_null(ref);
    const double o[3] = {1.5e-3, -0.5e-3, -0.5e-3}, L = 1e-3;
    enum { NRES = 3, NP = 4000 };
    const size_t ns[NRES] = {9, 17, 33};
    double* x = malloc(NP * 3 * sizeof *x);
    assert_non_null(x);
    for (int p = 0; p < NP; p++)
        for (int d = 0; d < 3; d++) x[3 * p + d] = o[d] + L * urand();
    double eH[NRES], eG[NRES];
    printf("  3D map of a sphere's field (CSV, COMSOL mm + T, shuffled):\n"
           "  %5s %12s %12s %12s %8s %8s\n", "n", "h (m)", "err H", "err gradH", "order H", "order G");
    for (int r = 0; r < NRES; r++) {
        size_t n[3] = {ns[r], ns[r], ns[r]};
        double hh = L / (double)(ns[r] - 1), h[3] = {hh, hh, hh};
        double* Hs = sample_grid(ref, NULL, 3, n, o, h);
        char csv[4200], com[4200];
        snprintf(csv, sizeof csv, "%s/sphere_%zu.csv", tmp_dir(), ns[r]);
        snprintf(com, sizeof com, "%s/sphere_%zu.txt", tmp_dir(), ns[r]);
        write_csv3(csv, n, o, h, Hs);
        write_comsol3(com, n, o, h, Hs);
        ms_fieldmap_def d = ms_fieldmap_def_default();
        d.path = csv;
        d.format = MS_FIELDMAP_FORMAT_CSV;
        ms_field *mc = NULL, *mm = NULL, *mg = NULL;
        ms_status st = ms_field_map_load(&d, &mc);
        if (st != MS_OK) fail_msg("%s", ms_last_error());
        d = ms_fieldmap_def_default();
        d.path = com;  // auto format, units from the header
        st = ms_field_map_load(&d, &mm);
        if (st != MS_OK) fail_msg("%s", ms_last_error());
        assert_int_equal(ms_field_map_from_grid(3, n, o, h, Hs, MS_FIELDMAP_ZERO, &mg), MS_OK);
        double lo[3], hi[3];
        assert_int_equal(ms_field_map_extent(mm, lo, hi), MS_OK);
        for (int dd = 0; dd < 3; dd++) {
            CHECK_NEAR(lo[dd], o[dd], 1e-15);
            CHECK_NEAR(hi[dd], o[dd] + L, 1e-15);
        }
        map_errors(mc, ref, NP, x, &eH[r], &eG[r]);
        // The three routes give the same interpolant (up to the round-off of units).
        double dH, dG, dH2, dG2;
        map_errors(mm, mc, NP, x, &dH, &dG);
        map_errors(mg, mc, NP, x, &dH2, &dG2);
        assert_true(dH < 1e-12 && dG < 1e-10);
        assert_true(dH2 < 1e-14 && dG2 < 1e-12);
        if (r == 0)
            printf("  %5zu %12.4e %12.4e %12.4e\n", ns[r], hh, eH[r], eG[r]);
        else
            printf("  %5zu %12.4e %12.4e %12.4e %8.3f %8.3f\n", ns[r], hh, eH[r], eG[r],
                   log2(eH[r - 1] / eH[r]), log2(eG[r - 1] / eG[r]));
        ms_field_destroy(&mc);
        ms_field_destroy(&mm);
        ms_field_destroy(&mg);
        free(Hs);
    }
    // Cubic spline, not-a-knot: H O(h^4), grad H O(h^3).
    double pH = log2(eH[NRES - 2] / eH[NRES - 1]), pG = log2(eG[NRES - 2] / eG[NRES - 1]);
    assert_true(pH > 3.6);
    assert_true(pG > 2.6);
    assert_true(log2(eH[0] / eH[1]) > 3.3);
    assert_true(log2(eG[0] / eG[1]) > 2.3);
    assert_true(eH[NRES - 1] < 1e-5);
    free(x);
    ms_field_destroy(&ref);
}

// grad H of the interpolant is continuous across cell faces and is the derivative of its H.
static void test_map_smoothness(void** state)
{
    (void)state;
    const double c0[3] = {0, 0, 0}, H0[3] = {3e4, -1e4, 8e4};
    ms_field* ref = ms_field_sphere(c0, 1e-3, H0, 20.0);
    const size_t n[3] = {9, 7, 8};
    const double o[3] = {1.5e-3, -0.5e-3, -0.5e-3}, h[3] = {0.125e-3, 0.15e-3, 0.13e-3};
    double* Hs = sample_grid(ref, NULL, 3, n, o, h);
    ms_field* m = NULL;
    assert_int_equal(ms_field_map_from_grid(3, n, o, h, Hs, MS_FIELDMAP_ZERO, &m), MS_OK);
    for (int k = 0; k < 200; k++) {
        double x[3];
        for (int d = 0; d < 3; d++) x[d] = o[d] + h[d] * urange(0.5, (double)n[d] - 1.5);
        double H[3], G[9], Gfd[9];
        eval1(m, x, H, G);
        fd_gradient(m, x, 1e-4 * h[0], Gfd);
        double gs = max_abs9(G);
        for (int i = 0; i < 9; i++) CHECK_NEAR(G[i], Gfd[i], 1e-6 * gs);
        // Across a face normal to axis d: both sides agree to O(eps).
        int d = k % 3;
        size_t face = 1 + (size_t)(urand() * (double)(n[d] - 2));
        double xm[3] = {x[0], x[1], x[2]}, xp[3] = {x[0], x[1], x[2]}, Hm[3], Hp[3], Gm[9], Gp[9];
        xm[d] = o[d] + ((double)face - 1e-9) * h[d];
        xp[d] = o[d] + ((double)face + 1e-9) * h[d];
        eval1(m, xm, Hm, Gm);
        eval1(m, xp, Hp, Gp);
        for (int i = 0; i < 9; i++) CHECK_NEAR(Gm[i], Gp[i], 1e-7 * gs);
    }
    ms_field_destroy(&m);
    ms_field_destroy(&ref);
    free(Hs);
}

// ---- field maps: 2D extruded --------------------------------------------------------------------

static void test_map_2d(void** state)
{
    (void)state;
    // A wire along z (a = 25 um), H0 across it plus an axial part; box [1.5a, 3.5a] x [-a, a].
    ms_wire_def w;
    memset(&w, 0, sizeof w);
    w.axis[2] = 1;
    w.radius = 25e-6;
    w.H0[0] = 2e5;
    w.H0[2] = 3e4;
    w.mu_r = 1000;
    w.Ms = 1.6e6;
    ms_field* ref = ms_field_wire(&w);
    assert_non_null(ref);
    const double a = w.radius, o[3] = {1.5 * a, -a, 0};
    enum { NRES = 4, NP = 3000 };
    const size_t ns[NRES] = {11, 21, 41, 81};
    double* x = malloc(NP * 3 * sizeof *x);
    assert_non_null(x);
    for (int p = 0; p < NP; p++) {
        x[3 * p] = o[0] + 2 * a * urand();
        x[3 * p + 1] = o[1] + 2 * a * urand();
        x[3 * p + 2] = urange(-1, 1);  // anywhere along the axis
    }
    double eH[NRES], eG[NRES];
    printf("  2D (extruded) map of a wire's field (COMSOL um + kA/m):\n"
           "  %5s %12s %12s %12s %8s %8s\n", "n", "h (m)", "err H", "err gradH", "order H", "order G");
    for (int r = 0; r < NRES; r++) {
        size_t n[3] = {ns[r], ns[r], 1};
        double hh = 2 * a / (double)(ns[r] - 1), h[3] = {hh, hh, 0};
        double* Hs = sample_grid(ref, NULL, 2, n, o, h);
        char path[4200];
        snprintf(path, sizeof path, "%s/wire2d_%zu.txt", tmp_dir(), ns[r]);
        FILE* fp = fopen(path, "w");
        assert_non_null(fp);
        fprintf(fp, "%% Model: wire.mph\n%% Dimension: 2\n%% Length unit: um\n"
                    "%% x y mf.Hx (kA/m) @ t=0 mf.Hy (kA/m) @ t=0 mf.Hz (kA/m) @ t=0\n");
        for (size_t j = 0; j < n[1]; j++)
            for (size_t i = 0; i < n[0]; i++) {
                const double* v = Hs + 3 * (i + n[0] * j);
                fprintf(fp, "%.17g\t%.17g\t%.17g\t%.17g\t%.17g\n", 1e6 * (o[0] + (double)i * hh),
                        1e6 * (o[1] + (double)j * hh), 1e-3 * v[0], 1e-3 * v[1], 1e-3 * v[2]);
            }
        fclose(fp);
        ms_fieldmap_def d = ms_fieldmap_def_default();
        d.path = path;
        d.format = MS_FIELDMAP_FORMAT_COMSOL;
        ms_field* m = NULL;
        if (ms_field_map_load(&d, &m) != MS_OK) fail_msg("%s", ms_last_error());
        map_errors(m, ref, NP, x, &eH[r], &eG[r]);
        if (r == 0)
            printf("  %5zu %12.4e %12.4e %12.4e\n", ns[r], hh, eH[r], eG[r]);
        else
            printf("  %5zu %12.4e %12.4e %12.4e %8.3f %8.3f\n", ns[r], hh, eH[r], eG[r],
                   log2(eH[r - 1] / eH[r]), log2(eG[r - 1] / eG[r]));
        if (r == 1) {
            // z-independence and no z derivative.
            double xa[3] = {2 * a, 0.3 * a, -5}, xb[3] = {2 * a, 0.3 * a, 7}, Ha[3], Hb[3], Ga[9];
            eval1(m, xa, Ha, Ga);
            eval1(m, xb, Hb, NULL);
            for (int i = 0; i < 3; i++) assert_true(Ha[i] == Hb[i]);
            for (int i = 0; i < 3; i++) assert_true(Ga[3 * i + 2] == 0.0);
            double lo[3], hi[3];
            assert_int_equal(ms_field_map_extent(m, lo, hi), MS_OK);
            assert_true(isinf(lo[2]) && lo[2] < 0 && isinf(hi[2]));
        }
        ms_field_destroy(&m);
        free(Hs);
    }
    double pH = log2(eH[NRES - 2] / eH[NRES - 1]), pG = log2(eG[NRES - 2] / eG[NRES - 1]);
    assert_true(pH > 3.6);
    assert_true(pG > 2.6);
    free(x);

    // A planar slice exported from 3D (x, y, z with one z value) loads with dims = 2 only.
    char path[4200];
    snprintf(path, sizeof path, "%s/slice.csv", tmp_dir());
    FILE* fp = fopen(path, "w");
    assert_non_null(fp);
    fprintf(fp, "x (mm),y (mm),z (mm),Hx (A/m),Hy (A/m),Hz (A/m)\n");
    for (int j = 0; j < 5; j++)
        for (int i = 0; i < 4; i++) fprintf(fp, "%d,%d,2.5,%d,%d,7\n", i, j, 10 * i, 3 * j);
    fclose(fp);
    ms_fieldmap_def d = ms_fieldmap_def_default();
    d.path = path;
    ms_field* m = NULL;
    assert_int_equal(ms_field_map_load(&d, &m), MS_ERR_INPUT);
    assert_non_null(strstr(ms_last_error(), "dims = 2"));
    d.dims = 2;
    if (ms_field_map_load(&d, &m) != MS_OK) fail_msg("%s", ms_last_error());
    double xs[3] = {1.5e-3, 2.25e-3, 99}, Hq[3], Gq[9];
    eval1(m, xs, Hq, Gq);
    CHECK_NEAR(Hq[0], 15, 1e-12);
    CHECK_NEAR(Hq[1], 6.75, 1e-12);
    CHECK_NEAR(Hq[2], 7, 1e-12);
    CHECK_NEAR(Gq[0], 1e4, 1e-8);  // 10 A/m per mm
    CHECK_NEAR(Gq[4], 3e3, 1e-8);
    ms_field_destroy(&m);
    ms_field_destroy(&ref);
}

// ---- field maps: outside policies ---------------------------------------------------------------

static void test_map_outside(void** state)
{
    (void)state;
    const size_t n[3] = {5, 6, 7};
    const double o[3] = {-0.3, 0.1, -1.0}, h[3] = {0.2, 0.15, 0.3};
    double* Hs = sample_grid(NULL, cubic_field, 3, n, o, h);
    const double hi[3] = {o[0] + 4 * h[0], o[1] + 5 * h[1], o[2] + 6 * h[2]};
    // Points: inside, outside in x (above), outside in y (below) and z (above), inside on a corner.
    double x[15] = {0.1, 0.5, 0.0,  hi[0] + 0.3, 0.5, 0.0,  0.1, o[1] - 0.2, hi[2] + 1.0,
                    o[0], o[1], o[2], 0.0, 0.0, NAN};
    const int is_out[5] = {0, 1, 1, 0, 1};
    ms_fieldmap_outside pol[3] = {MS_FIELDMAP_ZERO, MS_FIELDMAP_CLAMP, MS_FIELDMAP_FLAG};
    for (int p = 0; p < 3; p++) {
        ms_field* m = NULL;
        assert_int_equal(ms_field_map_from_grid(3, n, o, h, Hs, pol[p], &m), MS_OK);
        double H[15], G[45];
        uint8_t out[5];
        memset(out, 9, sizeof out);
        assert_int_equal(ms_field_eval(m, 5, x, H, G, out), MS_OK);
        assert_int_equal(ms_field_outside_count(m), 3);
        assert_int_equal(ms_field_eval(m, 5, x, H, NULL, NULL), MS_OK);
        assert_int_equal(ms_field_outside_count(m), 6);
        assert_int_equal(ms_field_eval(m, 5, x, H, G, out), MS_OK);
        for (int i = 0; i < 5; i++) {
            double Hr[3], Gr[9];
            assert_int_equal(out[i], pol[p] == MS_FIELDMAP_FLAG ? is_out[i] : 0);
            if (!is_out[i]) {
                cubic_field(x + 3 * i, Hr, Gr);
                for (int c = 0; c < 3; c++) CHECK_NEAR(H[3 * i + c], Hr[c], 1e-12);
                continue;
            }
            if (pol[p] != MS_FIELDMAP_CLAMP || i == 4) {  // NaN positions always give zero
                for (int c = 0; c < 3; c++) assert_true(H[3 * i + c] == 0.0);
                for (int c = 0; c < 9; c++) assert_true(G[9 * i + c] == 0.0);
                continue;
            }
            // Clamp: the value at the nearest point of the box, no derivative along clamped axes.
            double xc[3];
            int cl[3];
            for (int d = 0; d < 3; d++) {
                xc[d] = fmin(fmax(x[3 * i + d], o[d]), hi[d]);
                cl[d] = xc[d] != x[3 * i + d];
            }
            cubic_field(xc, Hr, Gr);
            for (int c = 0; c < 3; c++) CHECK_NEAR(H[3 * i + c], Hr[c], 1e-12);
            for (int a = 0; a < 3; a++)
                for (int d = 0; d < 3; d++)
                    CHECK_NEAR(G[9 * i + 3 * a + d], cl[d] ? 0.0 : Gr[3 * a + d], 1e-11);
        }
        // Through a sum, outside flags propagate and the sum counts.
        const double Hb[3] = {1, 2, 3};
        ms_field* parts[2] = {ms_field_uniform(Hb), m};
        ms_field* s = ms_field_sum(parts, 2);
        assert_non_null(s);
        assert_int_equal(ms_field_eval(s, 5, x, H, NULL, out), MS_OK);
        assert_int_equal(ms_field_outside_count(s), 3);
        assert_int_equal(out[1], pol[p] == MS_FIELDMAP_FLAG ? 1 : 0);
        if (pol[p] != MS_FIELDMAP_CLAMP) CHECK_NEAR(H[3], 1.0, 0);
        ms_field_destroy(&s);
    }
    free(Hs);
}

// ---- field maps: a COMSOL file from the repository, and malformed files ------------------------

static void test_map_comsol_file(void** state)
{
    (void)state;
    // tests/data/field/comsol_linear.txt: H = H0 + G x on a 4x4x4 grid in mm, B in mT, shuffled.
    const double H0[3] = {1e4, -2e4, 5e4};
    const double G[9] = {1e6, 2e5, 0, 2e5, -4e5, 3e5, 0, 3e5, -6e5};
    ms_fieldmap_def d = ms_fieldmap_def_default();
    d.path = data_path("comsol_linear.txt");
    ms_field* m = NULL;
    if (ms_field_map_load(&d, &m) != MS_OK) fail_msg("%s", ms_last_error());
    double lo[3], hi[3];
    assert_int_equal(ms_field_map_extent(m, lo, hi), MS_OK);
    const double elo[3] = {0, -0.5e-3, 1e-3}, ehi[3] = {1.5e-3, 1e-3, 2.5e-3};
    for (int c = 0; c < 3; c++) {
        CHECK_NEAR(lo[c], elo[c], 1e-15);
        CHECK_NEAR(hi[c], ehi[c], 1e-15);
    }
    for (int k = 0; k < 100; k++) {
        double x[3], Hm[3], Gm[9];
        for (int c = 0; c < 3; c++) x[c] = urange(lo[c], hi[c]);
        eval1(m, x, Hm, Gm);
        for (int a = 0; a < 3; a++) {
            double ref = H0[a] + G[3 * a] * x[0] + G[3 * a + 1] * x[1] + G[3 * a + 2] * x[2];
            CHECK_NEAR(Hm[a], ref, 1e-8 * 6e4);  // the file has 11 significant digits
            for (int b = 0; b < 3; b++) CHECK_NEAR(Gm[3 * a + b], G[3 * a + b], 1e-6 * 1e6);
        }
    }
    ms_field_destroy(&m);
    // Asking for H when the file has B is an error; a B file read with mu_f scales by 1/mu_f.
    d.quantity = MS_FIELDMAP_H;
    assert_int_equal(ms_field_map_load(&d, &m), MS_ERR_INPUT);
    assert_non_null(strstr(ms_last_error(), "hold B"));
    d.quantity = MS_FIELDMAP_B;
    d.mu_f = 2 * MS_MU0;
    d.length_scale = 1e-2;  // override the header: cm
    d.field_scale = 3.0;
    assert_int_equal(ms_field_map_load(&d, &m), MS_OK);
    double x[3] = {1e-2, 0, 1.5e-2}, Hm[3], xm[3] = {1e-3, 0, 1.5e-3};
    eval1(m, x, Hm, NULL);
    for (int a = 0; a < 3; a++) {
        double ref = H0[a] + G[3 * a] * xm[0] + G[3 * a + 1] * xm[1] + G[3 * a + 2] * xm[2];
        CHECK_NEAR(Hm[a], 1.5 * ref, 1e-8 * 1e5);
    }
    ms_field_destroy(&m);
}

typedef struct bad_file {
    const char* name;
    ms_status status;
    const char* what[3];  // substrings the message must contain
} bad_file;

static void test_map_malformed(void** state)
{
    (void)state;
    static const bad_file cases[] = {
        {"nonuniform.csv", MS_ERR_INPUT, {"nonuniform.csv:3:", "x = 1 m is not on a regular grid", "spacing"}},
        {"missing.csv", MS_ERR_INPUT, {"missing.csv:", "(2, 1, 0) m is missing", "4 x 4 x 1 grid has 16 points, the file 15"}},
        {"duplicate.csv", MS_ERR_INPUT, {"duplicate.csv:12:", "duplicate grid point (1, 2, 0)", "also on line 11"}},
        {"columns.csv", MS_ERR_INPUT, {"columns.csv:8:", "expected 4 columns", "found 3"}},
        {"badnumber.csv", MS_ERR_INPUT, {"badnumber.csv:6:", "cannot read '1003.0abc' as a number", NULL}},
        {"badunit.txt", MS_ERR_INPUT, {"badunit.txt:1:", "unknown length unit 'furlong'", NULL}},
        {"too_few.csv", MS_ERR_INPUT, {"too_few.csv", "only 3 distinct x values", "at least 4"}},
        {"mixed_hb.csv", MS_ERR_INPUT, {"mixed_hb.csv", "mix H and B", NULL}},
        {"seven_columns.txt", MS_ERR_INPUT, {"seven_columns.txt:1:", "7 columns and no header", NULL}},
        {"no_such_file.csv", MS_ERR_IO, {"no_such_file.csv", NULL, NULL}},
    };
    for (size_t c = 0; c < sizeof cases / sizeof *cases; c++) {
        ms_fieldmap_def d = ms_fieldmap_def_default();
        d.path = data_path(cases[c].name);
        ms_field* m = (ms_field*)1;
        ms_status st = ms_field_map_load(&d, &m);
        printf("  %-18s -> %s\n", cases[c].name, ms_last_error());
        assert_null(m);
        if (st != cases[c].status) fail_msg("%s: status %d, expected %d", cases[c].name, st, cases[c].status);
        for (int k = 0; k < 3 && cases[c].what[k]; k++)
            if (!strstr(ms_last_error(), cases[c].what[k]))
                fail_msg("%s: message '%s' lacks '%s'", cases[c].name, ms_last_error(), cases[c].what[k]);
    }
    // NaN (COMSOL's mark outside the exported domains): refused with inside = body, filled by
    // default (tests/unit/test_fieldmap_fill.c checks the fill against the analytic wire).
    ms_fieldmap_def d = ms_fieldmap_def_default();
    ms_field* m = NULL;
    d.path = data_path("nan.txt");
    d.inside = MS_FIELDMAP_INSIDE_BODY;
    assert_int_equal(ms_field_map_load(&d, &m), MS_ERR_INPUT);
    printf("  nan.txt (inside: body) -> %s\n", ms_last_error());
    assert_non_null(strstr(ms_last_error(), "1 grid points hold NaN (the first at (0.002, 0.001, 0) m)"));
    d.inside = MS_FIELDMAP_INSIDE_SLURRY;
    if (ms_field_map_load(&d, &m) != MS_OK) fail_msg("%s", ms_last_error());
    ms_fieldmap_info info;
    assert_int_equal(ms_field_map_info(m, &info), MS_OK);
    assert_int_equal(info.nan_points, 1);
    assert_int_equal(info.filled_points, 1);
    double xq[3] = {2e-3, 1e-3, 0}, Hq[3];
    assert_int_equal(ms_field_eval(m, 1, xq, Hq, NULL, NULL), MS_OK);
    printf("  nan.txt (inside: slurry): H at the NaN point (%g, %g) A/m\n", Hq[0], Hq[1]);
    // near its neighbours (Hx 1013 .. 1033, Hy -500 .. -492); the file's field is not harmonic
    // (div H != 0), so the harmonic fit of the fill can only approximate it
    CHECK_NEAR(Hq[0], 1023.0, 5.0);
    CHECK_NEAR(Hq[1], -496.0, 5.0);
    ms_field_destroy(&m);
    // Bad definitions.
    d = ms_fieldmap_def_default();
    assert_int_equal(ms_field_map_load(&d, &m), MS_ERR_INPUT);
    d.path = data_path("comsol_linear.txt");
    d.dims = 4;
    assert_int_equal(ms_field_map_load(&d, &m), MS_ERR_INPUT);
    assert_null(m);
}

// ---- determinism and threads --------------------------------------------------------------------

static void test_determinism(void** state)
{
    (void)state;
#ifdef MS_HAVE_OPENMP
    const double c0[3] = {0, 0, 0}, H0[3] = {3e4, -1e4, 8e4};
    ms_field* ref = ms_field_sphere(c0, 1e-3, H0, 20.0);
    const size_t n[3] = {9, 9, 9};
    const double o[3] = {1.5e-3, -0.5e-3, -0.5e-3}, h[3] = {0.125e-3, 0.125e-3, 0.125e-3};
    double* Hs = sample_grid(ref, NULL, 3, n, o, h);
    ms_field* m = NULL;
    assert_int_equal(ms_field_map_from_grid(3, n, o, h, Hs, MS_FIELDMAP_FLAG, &m), MS_OK);
    ms_field* parts[2] = {ref, m};
    ms_field* s = ms_field_sum(parts, 2);
    enum { NP = 20000 };
    double* x = malloc(NP * 3 * sizeof *x);
    double* H1 = malloc(NP * 12 * sizeof *H1);
    double* H4 = malloc(NP * 12 * sizeof *H4);
    uint8_t* o1 = malloc(NP);
    uint8_t* o4 = malloc(NP);
    for (int p = 0; p < NP; p++)
        for (int d = 0; d < 3; d++) x[3 * p + d] = o[d] + 1.2e-3 * urand() - 0.1e-3;
    int nt = omp_get_max_threads();
    omp_set_num_threads(1);
    assert_int_equal(ms_field_eval(s, NP, x, H1, H1 + 3 * NP, o1), MS_OK);
    omp_set_num_threads(4);
    assert_int_equal(ms_field_eval(s, NP, x, H4, H4 + 3 * NP, o4), MS_OK);
    omp_set_num_threads(nt);
    assert_memory_equal(H1, H4, NP * 12 * sizeof *H1);
    assert_memory_equal(o1, o4, NP);
    size_t nout = 0;
    for (int p = 0; p < NP; p++) nout += o1[p];
    assert_int_equal(ms_field_outside_count(s), 2 * nout);
    assert_true(nout > 0);
    free(x);
    free(H1);
    free(H4);
    free(o1);
    free(o4);
    free(Hs);
    ms_field_destroy(&s);
#else
    skip();
#endif
}


// ---- field maps: the block of coefficients a rank keeps (docs/parallel.md) --------------------

static void wavy_field(const double x[3], double H[3], double G[9])
{
    H[0] = sin(3 * x[0]) * cos(2 * x[1]) + x[2];
    H[1] = cos(x[0] + x[2]) * sin(2.5 * x[1]);
    H[2] = exp(0.3 * x[0]) * cos(x[1] * x[2]);
    if (G) memset(G, 0, 9 * sizeof *G);
}

// A map cut to the block of a box evaluates bitwise as the whole map at every point the box
// reads (inside, and outside the extent under clamp), and is an error (never a value) elsewhere.
static void test_map_block(void** state)
{
    (void)state;
    for (int dims = 2; dims <= 3; dims++) {
        const size_t n[3] = {14, 11, dims == 3 ? 9 : 1};
        const double o[3] = {-0.4, 0.2, -0.5}, h[3] = {0.1, 0.12, 0.15};
        double* Hs = sample_grid(NULL, wavy_field, dims, n, o, h);
        ms_field *whole = NULL, *part = NULL;
        assert_int_equal(ms_field_map_from_grid(dims, n, o, h, Hs, MS_FIELDMAP_CLAMP, &whole), MS_OK);
        assert_int_equal(ms_field_map_from_grid(dims, n, o, h, Hs, MS_FIELDMAP_CLAMP, &part), MS_OK);
        assert_true(field_is_map(part));
        // the box: a middle slab along x, reaching out of the extent along y (clamped points)
        const double blo[3] = {0.15, -INFINITY, -0.2}, bhi[3] = {0.45, 0.7, 0.4};
        size_t a[3], b[3], ca[3], cb[3], m[3];
        field_map_range(part, blo, bhi, a, b);
        const double* c = field_map_block(part, ca, cb, m);
        for (int d = 0; d < 3; d++) { assert_int_equal(ca[d], 0); assert_int_equal(cb[d], m[d]); }
        assert_true(b[0] - a[0] < m[0]); // a real cut
        size_t vol = (b[0] - a[0]) * (b[1] - a[1]) * (b[2] - a[2]);
        double* kc = malloc(3 * vol * sizeof(double));
        assert_non_null(kc);
        size_t q = 0;
        for (size_t k = a[2]; k < b[2]; k++)
            for (size_t j = a[1]; j < b[1]; j++)
                for (size_t i = a[0]; i < b[0]; i++, q++)
                    for (int e = 0; e < 3; e++) kc[3 * q + e] = c[3 * (i + m[0] * (j + m[1] * k)) + e];
        double* mc = ms_alloc(3 * vol * sizeof(double));
        memcpy(mc, kc, 3 * vol * sizeof(double));
        field_map_set_block(part, a, b, mc, 3 * vol * sizeof(double));
        assert_int_equal(field_map_bytes(part), 3 * vol * sizeof(double));
        enum { NP = 400 };
        double x[3 * NP], Hw[3 * NP], Hp[3 * NP], Gw[9 * NP], Gp[9 * NP];
        for (int i = 0; i < NP; i++) {
            x[3 * i] = urange(blo[0], bhi[0]);
            x[3 * i + 1] = urange(o[1] - 0.5, bhi[1]); // below the extent: clamped onto its face
            x[3 * i + 2] = urange(blo[2], bhi[2]);
        }
        x[0] = blo[0]; x[3] = bhi[0]; // the box's faces
        assert_int_equal(ms_field_eval(whole, NP, x, Hw, Gw, NULL), MS_OK);
        assert_int_equal(ms_field_eval(part, NP, x, Hp, Gp, NULL), MS_OK);
        assert_memory_equal(Hw, Hp, sizeof Hw);
        assert_memory_equal(Gw, Gp, sizeof Gw);
        // the same block kept in place (field_map_shrink_block: the first localisation of a
        // distributed run), through an intermediate block so that the second shrink starts from
        // a block that is not the whole map: bitwise the same values, the storage of the block
        ms_field* shr = NULL;
        assert_int_equal(ms_field_map_from_grid(dims, n, o, h, Hs, MS_FIELDMAP_CLAMP, &shr), MS_OK);
        size_t ia[3], ib[3];
        for (int d = 0; d < 3; d++) { ia[d] = a[d] > 0 ? a[d] - 1 : 0; ib[d] = b[d] < m[d] ? b[d] + 1 : m[d]; }
        assert_int_equal(field_map_shrink_block(shr, ia, ib), MS_OK);
        assert_int_equal(field_map_shrink_block(shr, a, b), MS_OK);
        assert_int_equal(field_map_bytes(shr), (3 * vol + 1) * sizeof(double));
        double Hs2[3 * NP], Gs2[9 * NP];
        assert_int_equal(ms_field_eval(shr, NP, x, Hs2, Gs2, NULL), MS_OK);
        assert_memory_equal(Hw, Hs2, sizeof Hw);
        assert_memory_equal(Gw, Gs2, sizeof Gw);
        assert_int_equal(field_map_shrink_block(shr, ia, ib), MS_ERR_INTERNAL); // larger than what it keeps
        ms_field_destroy(&shr);
        // a point outside the box's cells but inside the map (and one inside a sum): an error
        double xo[6] = {x[6], x[7], x[8], bhi[0] + 2 * h[0], 0.5 * (o[1] + bhi[1]), 0.0};
        assert_int_equal(ms_field_eval(part, 2, xo, Hp, Gp, NULL), MS_ERR_RANGE);
        assert_non_null(strstr(ms_last_error(), "outside the part of the map"));
        const double Hb[3] = {1, 2, 3};
        ms_field* parts[2] = {ms_field_uniform(Hb), part};
        ms_field* sum = ms_field_sum(parts, 2);
        assert_non_null(sum);
        assert_int_equal(field_map_bytes(sum), 3 * vol * sizeof(double));
        assert_int_equal(ms_field_eval(sum, 2, xo, Hp, NULL, NULL), MS_ERR_RANGE);
        assert_int_equal(ms_field_eval(sum, 1, xo, Hp, NULL, NULL), MS_OK);
        ms_field_destroy(&sum);
        ms_field_destroy(&whole);
        free(kc);
        free(Hs);
    }
}

// A map built per block (field_map_defer, a distributed run's FEM map, docs/parallel.md "The
// field map under MPI") from the rows of the samples: each block's coefficients equal, bit for
// bit, the same block of the whole map of the same samples (the block needs every x line but
// computes only its columns), the samples are released once, and before its block is built the
// map holds nothing (every point is outside its part). The same from the x coefficients of the
// lines (a map sampled by parts under MPI, ms_parallel_fem_map).
typedef struct rows_ctx { const double* H; size_t n0, n1; int calls, released; size_t nan_row; } rows_ctx;
static ms_status grid_row(void* ctx, size_t j, size_t k, double* H)
{
    rows_ctx* r = ctx;
#pragma omp atomic
    r->calls++;
    memcpy(H, r->H + 3 * r->n0 * (j + r->n1 * k), 3 * r->n0 * sizeof(double));
    if (j + r->n1 * k == r->nan_row) H[4] = NAN;
    return MS_OK;
}
static void grid_release(void* ctx) { ((rows_ctx*)ctx)->released++; }
// The x pass of a map sampled by parts (src/parallel/localmap.c) on one process: the lines'
// x coefficients (field_map_xfilter_lines of every line) give the block's columns.
typedef struct xpass_ctx { const double* X; size_t m0, nl; int released; } xpass_ctx;
static ms_status grid_xpass(void* ctx, double* c, size_t a0, size_t b0)
{
    xpass_ctx* r = ctx;
    if (!c) return MS_ERR_NOMEM;
    for (size_t L = 0; L < r->nl; L++) memcpy(c + 3 * (b0 - a0) * L, r->X + 3 * r->m0 * L + 3 * a0, 3 * (b0 - a0) * sizeof(double));
    return MS_OK;
}
static void grid_xrelease(void* ctx) { ((xpass_ctx*)ctx)->released++; }

static void test_map_deferred_block(void** state)
{
    (void)state;
    for (int dims = 2; dims <= 3; dims++) {
        const size_t n[3] = {14, 11, dims == 3 ? 9 : 1};
        const double o[3] = {-0.4, 0.2, -0.5}, h[3] = {0.1, 0.12, 0.15};
        double* Hs = sample_grid(NULL, wavy_field, dims, n, o, h);
        ms_field* whole = NULL;
        assert_int_equal(ms_field_map_from_grid(dims, n, o, h, Hs, MS_FIELDMAP_CLAMP, &whole), MS_OK);
        size_t wa[3], wb[3], m[3];
        const double* wc = field_map_block(whole, wa, wb, m);
        // blocks: a middle slab along x; cut along y only (rows w1 < n1: compacted); cut along z
        // only (3-D); a corner; the whole map
        const size_t blocks[5][6] = {{3, 0, 0, 9, m[1], m[2]}, {0, 2, 0, m[0], 6, m[2]}, {0, 0, dims == 3 ? 1 : 0, m[0], m[1], dims == 3 ? 5 : 1},
                                     {m[0] - 4, m[1] - 5, 0, m[0], m[1], dims == 3 ? 4 : 1}, {0, 0, 0, m[0], m[1], m[2]}};
        // every line's x coefficients, filtered in place (pitch m0), for the x pass by parts
        const size_t nl = n[1] * n[2];
        double* X = calloc(3 * m[0] * nl, sizeof(double));
        assert_non_null(X);
        for (size_t L = 0; L < nl; L++) memcpy(X + 3 * m[0] * L, Hs + 3 * n[0] * L, 3 * n[0] * sizeof(double));
        assert_int_equal(field_map_xfilter_lines(n[0], nl, X), MS_OK);
        for (int t = 0; t < 10; t++) {
            const size_t* a = blocks[t % 5];
            const size_t* b = blocks[t % 5] + 3;
            rows_ctx rc = {Hs, n[0], n[1], 0, 0, (size_t)-1};
            xpass_ctx xc = {X, m[0], nl, 0};
            // t < 5: from the rows; t >= 5: from the x pass by parts
            const field_map_rows rows = t < 5 ? (field_map_rows){grid_row, grid_release, &rc, NULL}
                                              : (field_map_rows){NULL, grid_xrelease, &xc, grid_xpass};
            ms_field* part = NULL;
            assert_int_equal(field_map_defer(dims, n, o, h, MS_FIELDMAP_CLAMP, &rows, &part), MS_OK);
            assert_true(field_map_deferred(part));
            assert_int_equal(field_map_bytes(part), 0);
            const double x0[3] = {0.1, 0.5, 0.0};
            double H[3], G[9];
            assert_int_equal(ms_field_eval(part, 1, x0, H, G, NULL), MS_ERR_RANGE);
            ms_status bs = field_map_build_block(part, a, b);
            if (bs != MS_OK) fprintf(stderr, "block %d: %s\n", t, ms_last_error());
            assert_int_equal(bs, MS_OK);
            assert_false(field_map_deferred(part));
            assert_int_equal(rc.released + xc.released, 1);
            if (t < 5) assert_int_equal(rc.calls, (int)(n[1] * n[2])); // every x line, once
            size_t pa[3], pb[3];
            const double* pc = field_map_block(part, pa, pb, NULL);
            const size_t w0 = b[0] - a[0], w1 = b[1] - a[1];
            assert_int_equal(field_map_bytes(part), 3 * w0 * w1 * (b[2] - a[2]) * sizeof(double));
            size_t diff = 0;
            for (size_t k = a[2]; k < b[2]; k++)
                for (size_t j = a[1]; j < b[1]; j++)
                    diff += memcmp(pc + 3 * ((j - a[1]) * w0 + (k - a[2]) * w0 * w1), wc + 3 * (a[0] + m[0] * (j + m[1] * k)),
                                   3 * w0 * sizeof(double)) != 0;
            assert_int_equal(diff, 0);
            assert_int_equal(field_map_build_block(part, a, b), MS_ERR_INTERNAL); // built once
            ms_field_destroy(&part);
            assert_int_equal(rc.released + xc.released, 1);
        }
        free(X);
        // in a sum, built whole (a run that is not distributed): the whole map's field, bitwise
        {
            rows_ctx rc = {Hs, n[0], n[1], 0, 0, (size_t)-1};
            const field_map_rows rows = {grid_row, grid_release, &rc, NULL};
            ms_field* part = NULL;
            assert_int_equal(field_map_defer(dims, n, o, h, MS_FIELDMAP_CLAMP, &rows, &part), MS_OK);
            const double Hb[3] = {0, 0, 0};
            ms_field* parts[2] = {ms_field_uniform(Hb), part};
            ms_field* sum = ms_field_sum(parts, 2);
            assert_int_equal(field_maps_build_whole(sum), MS_OK);
            assert_int_equal(rc.released, 1);
            assert_int_equal(field_map_bytes(sum), field_map_bytes(whole));
            enum { NW = 200 };
            double x[3 * NW], H1[3 * NW], H2[3 * NW], G1[9 * NW], G2[9 * NW];
            for (int i = 0; i < NW; i++)
                for (int d = 0; d < 3; d++) x[3 * i + d] = urange(o[d] - 0.1, o[d] + (double)n[d] * h[d]);
            assert_int_equal(ms_field_eval(whole, NW, x, H1, G1, NULL), MS_OK);
            assert_int_equal(ms_field_eval(sum, NW, x, H2, G2, NULL), MS_OK);
            assert_memory_equal(H1, H2, sizeof H1);
            assert_memory_equal(G1, G2, sizeof G1);
            ms_field_destroy(&sum);
        }
        // a NaN sample: an error naming it; a map destroyed unbuilt releases its samples
        rows_ctx rc = {Hs, n[0], n[1], 0, 0, 2};
        const field_map_rows rows = {grid_row, grid_release, &rc, NULL};
        ms_field* part = NULL;
        assert_int_equal(field_map_defer(dims, n, o, h, MS_FIELDMAP_CLAMP, &rows, &part), MS_OK);
        assert_int_equal(field_map_build_block(part, blocks[0], blocks[0] + 3), MS_ERR_NAN);
        assert_non_null(strstr(ms_last_error(), "sample (1, 2, 0) component y is nan"));
        assert_int_equal(rc.released, 1);
        ms_field_destroy(&part);
        rc.released = 0;
        assert_int_equal(field_map_defer(dims, n, o, h, MS_FIELDMAP_CLAMP, &rows, &part), MS_OK);
        ms_field_destroy(&part);
        assert_int_equal(rc.released, 1);
        ms_field_destroy(&whole);
        free(Hs);
    }
}


// The held evaluation (field_eval_held, docs/magnetics.md "The held applied field") on the
// closed-form wire field (the parallel example's wire, saturating): points evaluated anew get the
// bits of ms_field_eval; points moved less than dmax are carried by the Taylor step, whose error
// against the closed form falls as d^2 in H and as d in grad H (observed orders over three
// displacements); points moved farther, and a reset, are evaluated anew; the result is the same
// on one and on two threads.
static void test_held_eval(void** state)
{
    (void)state;
    const double a = 5e-4;
    ms_wire_def wd = {{3e-3, 2.5e-3, 2e-4}, {0, 0, 1}, a, {4e5, 0, 0}, 1000.0, 1.35e6};
    ms_field* f = ms_field_wire(&wd);
    assert_non_null(f);
    enum { N = 600 }; // above FIELD_PARALLEL_MIN: the loop runs on a team when threads are there
    static double x0[3 * N], x[3 * N], u[3 * N], hold[FIELD_HOLD_STRIDE * N], H[3 * N], G[9 * N], He[3 * N], Ge[9 * N];
    for (int i = 0; i < N; i++) {
        const double r = a * urange(1.1, 3.0), t = urange(0.0, 2.0 * PI);
        x0[3 * i] = wd.center[0] + r * cos(t); x0[3 * i + 1] = wd.center[1] + r * sin(t); x0[3 * i + 2] = urange(0.0, 4e-4);
        double v[3] = {urange(-1, 1), urange(-1, 1), urange(-1, 1)}, l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        for (int c = 0; c < 3; c++) u[3 * i + c] = v[c] / l;
    }
    const double ds[3] = {8e-6, 4e-6, 2e-6};
    double eh[3], eg[3];
    size_t ne = 0;
    for (int k = 0; k < 3; k++) {
        const double dmax = ds[k];
        memset(hold, 0, sizeof hold);
        // first call: no valid hold, every point evaluated, the bits of ms_field_eval
        assert_int_equal(field_eval_held(f, N, x0, H, G, NULL, hold, dmax, false, &ne), MS_OK);
        assert_int_equal(ne, N);
        assert_int_equal(ms_field_eval(f, N, x0, He, Ge, NULL), MS_OK);
        assert_memory_equal(H, He, sizeof H);
        assert_memory_equal(G, Ge, sizeof G);
        // moved just inside dmax: held (nothing evaluated), against the closed form
        for (int i = 0; i < 3 * N; i++) x[i] = x0[i] + 0.999 * dmax * u[i];
        assert_int_equal(field_eval_held(f, N, x, H, G, NULL, hold, dmax, false, &ne), MS_OK);
        assert_int_equal(ne, 0);
        assert_int_equal(ms_field_eval(f, N, x, He, Ge, NULL), MS_OK);
        eh[k] = eg[k] = 0.0;
        for (int i = 0; i < N; i++) {
            double hn = 0, gn = 0, dh = 0, dg = 0;
            for (int c = 0; c < 3; c++) { hn += He[3 * i + c] * He[3 * i + c]; dh = fmax(dh, fabs(H[3 * i + c] - He[3 * i + c])); }
            for (int c = 0; c < 9; c++) { gn += Ge[9 * i + c] * Ge[9 * i + c]; dg = fmax(dg, fabs(G[9 * i + c] - Ge[9 * i + c])); }
            eh[k] = fmax(eh[k], dh / sqrt(hn));
            eg[k] = fmax(eg[k], dg / sqrt(gn));
        }
        assert_true(eh[k] > 0.0 && eg[k] > 0.0); // the hold did carry the values (not re-evaluated)
        // a reset evaluates every point
        assert_int_equal(field_eval_held(f, N, x, H, G, NULL, hold, dmax, true, &ne), MS_OK);
        assert_int_equal(ne, N);
        assert_memory_equal(H, He, sizeof H);
        // moved just beyond dmax from there: evaluated anew
        for (int i = 0; i < 3 * N; i++) x[i] += 1.001 * dmax * u[i];
        assert_int_equal(field_eval_held(f, N, x, H, G, NULL, hold, dmax, false, &ne), MS_OK);
        assert_int_equal(ne, N);
        assert_int_equal(ms_field_eval(f, N, x, He, Ge, NULL), MS_OK);
        assert_memory_equal(H, He, sizeof H);
        assert_memory_equal(G, Ge, sizeof G);
    }
    printf("  held field: d (um)   max rel err H    max rel err grad H\n");
    for (int k = 0; k < 3; k++) printf("              %6.1f   %.3e      %.3e\n", 1e6 * ds[k], eh[k], eg[k]);
    for (int k = 1; k < 3; k++) {
        const double ph = log(eh[k - 1] / eh[k]) / log(2.0), pg = log(eg[k - 1] / eg[k]) / log(2.0);
        printf("              order H %.2f, grad H %.2f\n", ph, pg);
        assert_true(ph > 1.8 && ph < 2.2);
        assert_true(pg > 0.8 && pg < 1.2);
    }
#ifdef MS_HAVE_OPENMP
    // thread independence: the same bits on one and two threads
    static double H1[3 * N], G1[9 * N], hold1[FIELD_HOLD_STRIDE * N];
    const int nt = omp_get_max_threads();
    for (int run = 0; run < 2; run++) {
        omp_set_num_threads(run == 0 ? 1 : 2);
        double* hh = run == 0 ? hold1 : hold;
        memset(hh, 0, sizeof hold);
        assert_int_equal(field_eval_held(f, N, x0, run ? H : H1, run ? G : G1, NULL, hh, ds[0], false, &ne), MS_OK);
        for (int i = 0; i < 3 * N; i++) x[i] = x0[i] + (i % 2 ? 0.5 : 1.5) * ds[0] * u[i]; // half held, half not
        assert_int_equal(field_eval_held(f, N, x, run ? H : H1, run ? G : G1, NULL, hh, ds[0], false, &ne), MS_OK);
    }
    omp_set_num_threads(nt);
    assert_memory_equal(H, H1, sizeof H);
    assert_memory_equal(G, G1, sizeof G);
#endif
    assert_int_equal(field_eval_held(f, N, x, H, G, NULL, hold, -1.0, false, &ne), MS_ERR_INPUT);
    ms_field_destroy(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_uniform_gradient, reseed),
        cmocka_unit_test_setup(test_wire_closed_form, reseed),
        cmocka_unit_test_setup(test_wire_gradient, reseed),
        cmocka_unit_test_setup(test_wire_interface, reseed),
        cmocka_unit_test_setup(test_sphere, reseed),
        cmocka_unit_test_setup(test_sum, reseed),
        cmocka_unit_test_setup(test_map_cubic_exact, reseed),
        cmocka_unit_test_setup(test_map_convergence_3d, reseed),
        cmocka_unit_test_setup(test_map_smoothness, reseed),
        cmocka_unit_test_setup(test_map_2d, reseed),
        cmocka_unit_test_setup(test_map_outside, reseed),
        cmocka_unit_test_setup(test_map_comsol_file, reseed),
        cmocka_unit_test_setup(test_map_malformed, reseed),
        cmocka_unit_test_setup(test_determinism, reseed),
        cmocka_unit_test_setup(test_map_block, reseed),
        cmocka_unit_test_setup(test_map_deferred_block, reseed),
        cmocka_unit_test_setup(test_held_eval, reseed),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
