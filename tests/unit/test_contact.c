// Contact law against Hertz theory, an independent ODE integration of the same force law,
// and rigid-body theory of oblique impacts (Chung & Ooi 2011).
#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>
#include <math.h>
#include <string.h>

#include "magsep/verify.h"
#include "test_util.h"

// Hertz closed forms written out here (not taken from the library).
static void hertz(double R, double E, double nu, double rho, bool wall, double v, double* dn, double* f, double* tc)
{
    double m = rho * 4.0 / 3.0 * M_PI * R * R * R;
    double es = wall ? E / (1 - nu * nu) : E / (2 * (1 - nu * nu));
    double rs = wall ? R : R / 2, ms = wall ? m : m / 2;
    *dn = pow(15 * ms * v * v / (16 * es * sqrt(rs)), 0.4);
    *f = 4.0 / 3.0 * es * sqrt(rs) * pow(*dn, 1.5);
    *tc = 2.94328 * *dn / v;
}

static void test_hertz_impacts(void** state)
{
    (void)state;
    struct { bool wall; double R, E, nu, rho, v; } c[] = {
        {false, 0.01, 4.8e10, 0.2, 2800, 20}, {false, 0.01, 4.8e10, 0.2, 2800, 10},
        {false, 0.01, 2.0e10, 0.25, 2500, 20}, {false, 0.01, 2.0e10, 0.25, 2500, 10},
        {true, 0.1, 7.0e10, 0.33, 2700, 0.2}, {true, 0.1, 4.0e10, 0.35, 1800, 0.2},
    };
    for (size_t k = 0; k < sizeof c / sizeof c[0]; k++) {
        ms_impact_def d = {c[k].wall, c[k].R, c[k].E, c[k].nu, c[k].rho, 1.0, 0.0, c[k].v, 0, 0};
        ms_impact_result r;
        assert_int_equal(ms_impact_run(&d, &r), MS_OK);
        double dn, f, tc;
        hertz(c[k].R, c[k].E, c[k].nu, c[k].rho, c[k].wall, c[k].v, &dn, &f, &tc);
        ASSERT_REL(r.max_overlap, dn, 0.01);
        ASSERT_REL(r.max_force, f, 0.01);
        ASSERT_REL(r.contact_time, tc, 0.01);
        ASSERT_REL(r.restitution, 1.0, 1e-6); // elastic
    }
}

// Independent integration of the normal force law (docs/models.md "Hertz-Mindlin contact") for a sphere on a rigid wall:
// m x'' = -(4/3) E* sqrt(R) x^1.5 - 2 sqrt(5/6) |beta| sqrt(2 E* sqrt(R x) m) x'
typedef struct ode_par { double m, es, R, damp; } ode_par;
static int rhs(double t, const double y[], double dy[], void* p)
{
    (void)t;
    const ode_par* q = p;
    double x = y[0] > 0 ? y[0] : 0;
    double sn = 2 * q->es * sqrt(q->R * x);
    double f = -(4.0 / 3.0) * q->es * sqrt(q->R) * pow(x, 1.5) - q->damp * sqrt(sn * q->m) * y[1];
    dy[0] = y[1];
    dy[1] = f / q->m;
    return GSL_SUCCESS;
}

static double ode_rebound(double R, double E, double nu, double rho, double e, double v)
{
    double le = log(e);
    ode_par p = {rho * 4.0 / 3.0 * M_PI * R * R * R, E / (1 - nu * nu), R, 2 * sqrt(5.0 / 6.0) * fabs(le / sqrt(le * le + M_PI * M_PI))};
    gsl_odeiv2_system sys = {rhs, NULL, 2, &p};
    double dn, f, tc;
    hertz(R, E, nu, rho, true, v, &dn, &f, &tc);
    gsl_odeiv2_driver* drv = gsl_odeiv2_driver_alloc_y_new(&sys, gsl_odeiv2_step_rk8pd, tc * 1e-6, 1e-13, 1e-13);
    double t = 0, y[2] = {0, v};
    double h = tc / 20000;
    // march until the overlap returns to zero, then locate the crossing by bisection on time
    for (int k = 0; k < 400000; k++) {
        double y0[2] = {y[0], y[1]}, t0 = t;
        gsl_odeiv2_driver_apply(drv, &t, t + h, y);
        if (k > 10 && y[0] <= 0) {
            // linear interpolation of the velocity at the crossing (h is tiny)
            double s = y0[0] / (y0[0] - y[0]);
            (void)t0;
            gsl_odeiv2_driver_free(drv);
            return -(y0[1] + s * (y[1] - y0[1])) / v;
        }
    }
    gsl_odeiv2_driver_free(drv);
    return NAN;
}

static void test_restitution_vs_ode(void** state)
{
    (void)state;
    const double es[] = {0.1, 0.2, 0.4, 0.6, 0.8, 0.95};
    const double vs[] = {0.5, 3.9};
    for (size_t a = 0; a < sizeof es / sizeof es[0]; a++)
        for (size_t b = 0; b < 2; b++) {
            ms_impact_def d = {true, 0.0025, 3.8e11, 0.23, 4000, es[a], 0.0, vs[b], 0, 0};
            ms_impact_result r;
            assert_int_equal(ms_impact_run(&d, &r), MS_OK);
            double ref = ode_rebound(0.0025, 3.8e11, 0.23, 4000, es[a], vs[b]);
            print_message("e = %.2f v = %.1f: magsep %.6f  ODE %.6f\n", es[a], vs[b], r.restitution, ref);
            ASSERT_ABS(r.restitution, ref, 1e-3);
            ASSERT_ABS(ref, es[a], 1e-3); // the damping form gives e itself (docs/models.md "Analytic checks of the contact law")
        }
}

static void test_oblique_gross_sliding(void** state)
{
    (void)state;
    const double mu = 0.092, e = 0.98, R = 0.0025, v = 3.9;
    int checked = 0;
    for (int deg = 5; deg <= 85; deg += 5) {
        double th = deg * M_PI / 180;
        if (tan(th) < 3.5 * mu * (1 + e)) continue;
        ms_impact_def d = {true, R, 3.8e11, 0.23, 4000, e, mu, v, deg, 0};
        ms_impact_result r;
        assert_int_equal(ms_impact_run(&d, &r), MS_OK);
        double vn = v * cos(th), vt = v * sin(th);
        double vt_ref = (vt - mu * (1 + e) * vn) / vt;
        double w_ref = 2.5 * mu * (1 + e) * vn / R;
        ASSERT_REL(r.tangential_ratio, vt_ref, 0.02);
        ASSERT_REL(r.spin, w_ref, 0.02);
        checked++;
    }
    assert_true(checked >= 10);
}

static void test_restitution_speed_independent(void** state)
{
    (void)state;
    double first = 0;
    const double vs[] = {0.01, 0.1, 1, 10};
    for (int k = 0; k < 4; k++) {
        ms_impact_def d = {false, 0.001, 1e8, 0.3, 2500, 0.3, 0.0, vs[k], 0, 0};
        ms_impact_result r;
        assert_int_equal(ms_impact_run(&d, &r), MS_OK);
        if (k == 0) first = r.restitution;
        ASSERT_ABS(r.restitution, first, 1e-4);
        ASSERT_ABS(r.restitution, 0.3, 2e-3);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hertz_impacts),
        cmocka_unit_test(test_restitution_vs_ode),
        cmocka_unit_test(test_oblique_gross_sliding),
        cmocka_unit_test(test_restitution_speed_independent),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
