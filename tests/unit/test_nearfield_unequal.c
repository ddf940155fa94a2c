// The near-field correction of unequal pairs (src/magnetic/nearfield_unequal.c,
// src/magnetic/two_sphere_unequal.c; docs/magnetics.md, "Unequal spheres: the exact pair and its
// table"):
//   - the unequal two-sphere series against the equal one (ms_two_sphere_exact) at R = 1 and
//     against the general cluster solver (ms_cluster_exact, an independent implementation: any
//     positions, spherical-harmonic translations) for unequal radii and susceptibilities, field
//     along, across and at 45 degrees;
//   - the table against the series between its nodes (argument `table`: validate label);
//   - two unequal spheres through the DEM path (near_field: pair) against the exact pair at
//     contact and at L/d 1.5, chi 1, 3, 10 (and a mixed pair), field at 45 degrees: within 0.1 %,
//     where the mean-radius model (near_field_unequal: mean_radius) is 0.8-14 % off.
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "field/field.h"
#include "magnetic/magnetic_internal.h"
#include "magnetic/nearfield_unequal.h"
#include "magsep/cluster.h"
#include "magsep/magnetic.h"
#include "magsep/two_sphere.h"
#include "test_util.h"
#include "magnetic_world.h"

static const double PI = 3.14159265358979323846;

static void test_series(void** state)
{
    (void)state;
    // R = 1, one chi: the equal pair
    clock_t t0 = clock();
    const double chis[] = {1.0, 10.0}, Ls[] = {2.05, 2.5};
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++) {
            ms_two_sphere e;
            ms_two_sphere_unequal u;
            assert_int_equal(ms_two_sphere_exact(chis[a], Ls[b], 1e-10, 0, &e), MS_OK);
            assert_int_equal(ms_two_sphere_unequal_exact(chis[a], chis[a], 1.0, Ls[b], 1e-10, 0, &u), MS_OK);
            ASSERT_REL(u.F_par, e.F_par, 1e-9);
            ASSERT_REL(u.F_perp, e.F_perp, 1e-9);
            for (int s = 0; s < 2; s++) {
                ASSERT_REL(u.A1_par[s], e.A1_par, 1e-9);
                ASSERT_REL(u.A1_perp[s], e.A1_perp, 1e-9);
            }
        }
    // unequal radii and chi against the cluster solver: sphere 1 (radius 1, chi1) at the origin,
    // sphere 2 (radius R, chi2) at +L e_z
    clock_t t1 = clock();
    const double cases[][4] = {{3.0, 10.0, 10.0, 1.2}, {1.5, 10.0, 0.5, 1.2}, {2.0, 0.5, 10.0, 1.3}};
    for (int c = 0; c < 3; c++) {
        const double R = cases[c][0], chi1 = cases[c][1], chi2 = cases[c][2], L = cases[c][3] * (1.0 + R);
        ms_two_sphere_unequal u;
        assert_int_equal(ms_two_sphere_unequal_exact(chi1, chi2, R, L, 1e-10, 0, &u), MS_OK);
        for (int f = 2; f < 3; f++) { // 45 degrees: both orders in the moments and the forces (f = 0, 1: along, across)
            const double al = f == 0 ? 0.0 : (f == 1 ? 0.5 * PI : 0.25 * PI);
            ms_cluster_def d;
            memset(&d, 0, sizeof d);
            d.n = 2;
            d.radius[0] = 1.0; d.radius[1] = R;
            d.chi[0] = chi1; d.chi[1] = chi2;
            d.x[1][2] = L;
            d.H0[0] = sin(al); d.H0[2] = cos(al);
            ms_cluster_result ex;
            ms_status st = ms_cluster_exact(&d, 1e-6, 0, &ex);
            assert_true(st == MS_OK || (st == MS_ERR_NOT_CONVERGED && ex.rel_change < 1e-6));
            double Fr, Ft;
            ms_two_sphere_unequal_angle(&u, L, al, &Fr, &Ft);
            const double Fn = hypot(ex.F[0][0], ex.F[0][2]);
            ASSERT_ABS(Fr, ex.F[0][2], 1e-5 * Fn);
            ASSERT_ABS(-Ft, ex.F[0][0], 1e-5 * Fn); // + turns the line (+z) towards the field (+x): sphere 1 to -x
            const double c0 = cos(al), s0 = sin(al);
            const double m1[3] = {4 * PI * u.A1_perp[0] * s0, 0, 4 * PI * u.A1_par[0] * c0};
            const double m2[3] = {4 * PI * u.A1_perp[1] * s0, 0, 4 * PI * u.A1_par[1] * c0};
            for (int q = 0; q < 3; q += 2) {
                ASSERT_ABS(m1[q], ex.m[0][q], 1e-6 * 4 * PI);
                ASSERT_ABS(m2[q], ex.m[1][q], 1e-6 * 4 * PI * R * R * R);
            }
        }
    }
    print_message("processor time: equal pairs %.2f s, against the cluster solver %.2f s\n", (double)(t1 - t0) / CLOCKS_PER_SEC,
                  (double)(clock() - t1) / CLOCKS_PER_SEC);
}

// The table between its nodes (gap and ratio midpoints) against the series.
static void test_table(void** state)
{
    (void)state;
    mag_nfu_table t;
    double t0 = ms_wtime();
    assert_int_equal(mag_nfu_table_build(10.0, 3.0, 3.05, 2.0, 0, 0, &t), MS_OK);
    double tb = ms_wtime() - t0, worst = 0.0;
    for (int l = 1; l < t.ns - 2; l++)
        for (int k = 1; k < t.nt - 2; k++) {
            const double R = exp(t.s0 + (l + 0.5) * t.ds), ld = 1.0 + exp(t.t0 + (k + 0.5) * t.dt) - 0.01;
            if (R > 2.0 || ld > 3.0) continue;
            ms_two_sphere_unequal s;
            ms_status st = ms_two_sphere_unequal_exact(10.0, 3.0, R, ld * (1.0 + R), 1e-9, 0, &s);
            assert_true(st == MS_OK || (st == MS_ERR_NOT_CONVERGED && s.rel_change < 1e-6));
            const double ex[6] = {s.A1_par[0], s.A1_par[1], s.A1_perp[0], s.A1_perp[1], s.F_par, s.F_perp};
            double v[6];
            mag_nfu_table_eval(&t, ld, R, v);
            const double fs = fabs(s.F_par) + fabs(s.F_perp);
            for (int q = 0; q < 6; q++) {
                const double e = fabs(v[q] - ex[q]) / (q < 4 ? fabs(ex[q]) : fs);
                if (e > worst) worst = e;
            }
        }
    print_message("unequal table (chi 10, 3; %d x %d nodes): built in %.2f s, worst relative interpolation error %.2e\n",
                  t.nt, t.ns, tb, worst);
    assert_true(worst < 1e-3);
    mag_nfu_table_free(&t);
}

// Unequal pairs through the DEM path, all in one world far apart (one table per pair of
// materials): small sphere of radius 1 m and material ms, large of radius R and material ml,
// H0 = 1 A/m at 45 degrees to the line of centres, mu_f = 1; the force on the small sphere and
// both moments of each pair.
#define NP 7
static const double MAT_CHI[4] = {1.0, 3.0, 10.0, 0.5};
// R, material of the small sphere, of the large one, L/d
static const double PAIRS[NP][4] = {{1.7, 0, 0, 1.0}, {1.7, 1, 1, 1.0}, {1.7, 2, 2, 1.0}, {1.7, 0, 0, 1.5},
                                    {1.7, 1, 1, 1.5}, {1.7, 2, 2, 1.5}, {1.5, 2, 3, 1.0}};

static void run_pairs(bool mean, double F1[NP][3], double m[NP][2][3])
{
    ms_material_def mt[4];
    for (int k = 0; k < 4; k++) {
        memset(&mt[k], 0, sizeof mt[k]);
        snprintf(mt[k].name, sizeof mt[k].name, "m%d", k);
        mt[k].density = 5000; mt[k].youngs_modulus = 1e7; mt[k].poisson_ratio = 0.3; mt[k].restitution = 0.5;
        mt[k].friction = 0.5; mt[k].chi = MAT_CHI[k]; mt[k].magnetisation_law = MS_MAGNETISATION_LINEAR;
    }
    ms_world_def def = ms_world_def_default();
    for (int c = 0; c < 3; c++) { def.lo[c] = -30.0; def.hi[c] = 30.0; def.gravity[c] = 0.0; }
    def.hi[0] = 200.0 * NP;
    def.dt = 2e-6;
    def.nmaterials = 4; def.materials = mt;
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    assert_non_null(w);
    int64_t id[NP][2];
    const int np = mean ? NP - 1 : NP; // the mean-radius model is for one material
    for (int g = 0; g < np; g++) {
        const double R = PAIRS[g][0], L = PAIRS[g][3] * (1.0 + R);
        double x1[3] = {200.0 * g + 0.1, -0.2, -0.5 * L + 0.3}, x2[3] = {200.0 * g + 0.1, -0.2, 0.5 * L + 0.3};
        assert_int_equal(ms_world_add_particle(w, x1, NULL, NULL, 1.0, (int)PAIRS[g][1], 0, &id[g][0]), MS_OK);
        assert_int_equal(ms_world_add_particle(w, x2, NULL, NULL, R, (int)PAIRS[g][2], 0, &id[g][1]), MS_OK);
    }
    const double s = sqrt(0.5);
    double H0[3] = {s, 0.0, s};
    ms_field* f = ms_field_uniform(H0);
    ms_magnetic_def md = md_exact_pair(12.0, MS_NEAR_FIELD_PAIR);
    md.near_field_ratio_max = 2.0; // R = 1.7 and 1.5 between the ratio nodes
    md.near_field_mean_radius = mean;
    ms_magnetic* mag = NULL;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_OK);
    assert_int_equal(ms_world_step(w, 0), MS_OK);
    ms_particle_view v = ms_world_particles(w);
    for (int g = 0; g < np; g++) {
        size_t i = 0, j = 0;
        for (size_t k = 0; k < v.n; k++) {
            if (v.id[k] == id[g][0]) i = k;
            if (v.id[k] == id[g][1]) j = k;
        }
        for (int c = 0; c < 3; c++) {
            F1[g][c] = v.fmag[3 * i + c];
            m[g][0][c] = v.moment[3 * i + c];
            m[g][1][c] = v.moment[3 * j + c];
            ASSERT_ABS(v.fmag[3 * j + c], -v.fmag[3 * i + c], 1e-12 * fabs(v.fmag[3 * i + 2]) + 1e-300); // Newton
        }
    }
    ms_world_destroy(&w);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&f);
}

static void test_dem_pairs(void** state)
{
    (void)state;
    static double F[2][NP][3], m[2][NP][2][3];
    clock_t t0 = clock();
    run_pairs(false, F[0], m[0]);
    clock_t t1 = clock();
    run_pairs(true, F[1], m[1]);
    print_message("processor time: exact tables %.2f s, mean radius %.2f s\n", (double)(t1 - t0) / CLOCKS_PER_SEC,
                  (double)(clock() - t1) / CLOCKS_PER_SEC);
    for (int g = 0; g < NP; g++) {
        const double R = PAIRS[g][0], chi1 = MAT_CHI[(int)PAIRS[g][1]], chi2 = MAT_CHI[(int)PAIRS[g][2]];
        const double L = PAIRS[g][3] * (1.0 + R);
        ms_two_sphere_unequal u;
        ms_status st = ms_two_sphere_unequal_exact(chi1, chi2, R, L, PAIRS[g][3] < 1.01 ? 1e-6 : 1e-9, 0, &u);
        assert_true(st == MS_OK || (st == MS_ERR_NOT_CONVERGED && u.rel_change < 1e-5));
        const double al = 0.25 * PI, sa = sin(al), ca = cos(al);
        double Fr, Ft;
        ms_two_sphere_unequal_angle(&u, L, al, &Fr, &Ft);
        const double Fex[3] = {-Ft, 0.0, Fr};
        const double mex[2][3] = {{4 * PI * u.A1_perp[0] * sa, 0, 4 * PI * u.A1_par[0] * ca},
                                  {4 * PI * u.A1_perp[1] * sa, 0, 4 * PI * u.A1_par[1] * ca}};
        double err[2] = {NAN, NAN}, merr[2] = {NAN, NAN};
        for (int mean = 0; mean < (chi1 == chi2 ? 2 : 1); mean++) {
            double e2 = 0, f2 = 0;
            merr[mean] = 0.0;
            for (int q = 0; q < 3; q++) { e2 += (F[mean][g][q] - Fex[q]) * (F[mean][g][q] - Fex[q]); f2 += Fex[q] * Fex[q]; }
            err[mean] = sqrt(e2 / f2);
            for (int k = 0; k < 2; k++) {
                double d2 = 0, n2 = 0;
                for (int q = 0; q < 3; q++) {
                    const double d = m[mean][g][k][q] - mex[k][q];
                    d2 += d * d;
                    n2 += mex[k][q] * mex[k][q];
                }
                merr[mean] = fmax(merr[mean], sqrt(d2 / n2));
            }
        }
        print_message("R %g chi %g/%g L/d %g: force error exact table %.2e (mean radius %.2e), moments %.2e (%.2e)\n", R,
                      chi1, chi2, PAIRS[g][3], err[0], err[1], merr[0], merr[1]);
        assert_true(err[0] < 1e-3);
        assert_true(merr[0] < 1e-4);
        if (chi1 == chi2) assert_true(err[1] > 1e-3); // the mean-radius model fails the test: it can tell them apart
    }
}

// `table` (the validate-label test test_nearfield_unequal_table): the table sweep only; otherwise
// the series and the DEM pairs (unit tier).
int main(int argc, char** argv)
{
    if (argc > 1 && !strcmp(argv[1], "table")) {
        const struct CMUnitTest tests[] = {cmocka_unit_test(test_table)};
        return cmocka_run_group_tests(tests, NULL, NULL);
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_series),
        cmocka_unit_test(test_dem_pairs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
