// Chain formation: magnetisable spheres in a uniform field, with Stokes drag in water, gather into
// chains along the field. The bond angles of touching pairs, isotropic at |cos| = 0.5 on average,
// must end clearly aligned with the field. Runs through the normal DEM step with the magnetic
// force term (model cyclic).
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "field/field.h"
#include "magsep/magnetic.h"
#include "test_util.h"

typedef struct drag { double gamma; } drag;

// F = -gamma v (Stokes drag 3 pi eta d in a fluid at rest)
static ms_status drag_apply(void* ctx, ms_world* w, double* f, double* t)
{
    (void)t;
    const drag* d = ctx;
    ms_particle_view v = ms_world_particles(w);
    for (size_t i = 0; i < 3 * v.n; i++) f[i] -= d->gamma * v.v[i];
    return MS_OK;
}

/// Mean |cos| of the angle between the field (z) and the bonds of touching pairs; count of bonds.
static double bond_alignment(const ms_world* w, double L, size_t* nb)
{
    ms_particle_view v = ms_world_particles(w);
    double s = 0.0;
    *nb = 0;
    for (size_t i = 0; i < v.n; i++)
        for (size_t j = i + 1; j < v.n; j++) {
            double r[3], r2 = 0;
            for (int c = 0; c < 3; c++) { r[c] = v.x[3 * j + c] - v.x[3 * i + c]; r[c] -= L * nearbyint(r[c] / L); r2 += r[c] * r[c]; }
            double touch = 1.05 * (v.radius[i] + v.radius[j]);
            if (r2 >= touch * touch) continue;
            s += fabs(r[2]) / sqrt(r2);
            (*nb)++;
        }
    return *nb ? s / (double)*nb : 0.0;
}

static void test_chain_formation(void** state)
{
    (void)state;
    const int n = 300;
    const double d = 1e-4, a = 0.5 * d, phi = 0.08;
    const double L = cbrt(n * (4.0 / 3.0) * M_PI * a * a * a / phi);
    ms_material_def m;
    memset(&m, 0, sizeof m);
    strcpy(m.name, "magnetite");
    m.density = 5000; m.youngs_modulus = 1e7; m.poisson_ratio = 0.3; m.restitution = 0.3; m.friction = 0.3;
    m.chi = 3.0;
    ms_world_def def = ms_world_def_default();
    for (int c = 0; c < 3; c++) { def.lo[c] = 0; def.hi[c] = L; def.periodic[c] = true; def.gravity[c] = 0; }
    def.nmaterials = 1; def.materials = &m;
    double G = m.youngs_modulus / (2 * (1 + m.poisson_ratio));
    def.dt = 0.2 * M_PI * a * sqrt(m.density / G) / (0.1631 * m.poisson_ratio + 0.8766);
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    assert_non_null(w);
    gsl_rng* g = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(g, 2024);
    double xs[3 * 300];
    int placed = 0;
    while (placed < n) {
        double x[3];
        for (int c = 0; c < 3; c++) x[c] = L * gsl_rng_uniform(g);
        bool ok = true;
        for (int q = 0; q < placed && ok; q++) {
            double r2 = 0;
            for (int c = 0; c < 3; c++) { double dd = x[c] - xs[3 * q + c]; dd -= L * nearbyint(dd / L); r2 += dd * dd; }
            ok = r2 > 1.3 * 1.3 * d * d;
        }
        if (!ok) continue;
        memcpy(&xs[3 * placed], x, sizeof x);
        assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, a, 0, 0, NULL), MS_OK);
        placed++;
    }
    gsl_rng_free(g);
    const double H0[3] = {0, 0, 5e4};
    ms_field* f = ms_field_uniform(H0);
    ms_magnetic_def md = ms_magnetic_def_default();
    md.model = MS_INTERACT_CYCLIC;
    ms_magnetic* mag = NULL;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_OK);
    drag dr = {3.0 * M_PI * 1e-3 * d};
    ms_force_term term = {"drag", drag_apply, &dr, NULL};
    assert_int_equal(ms_world_add_force_term(w, &term), MS_OK);
    size_t nb0;
    double c0 = bond_alignment(w, L, &nb0);
    assert_int_equal(nb0, 0);
    (void)c0;
    const int64_t steps = 2000;
    double t0 = ms_wtime();
    for (int k = 0; k < 6; k++) {
        assert_int_equal(ms_world_step(w, steps / 6), MS_OK);
        size_t nb;
        double c = bond_alignment(w, L, &nb);
        ms_magnetic_stats s;
        ms_magnetic_stats_get(mag, &s);
        printf("  t = %.3g ms: %zu touching pairs, mean |cos| = %.3f, cycles/step %.2f, nonconverged %lld\n",
               1e3 * ms_world_time(w), nb, c, (double)s.total_cycles / (double)s.steps, (long long)s.nonconverged_steps);
    }
    size_t nb;
    double c = bond_alignment(w, L, &nb);
    printf("  %lld steps of %d particles in %.2f s\n", (long long)steps, n, ms_wtime() - t0);
    assert_true(nb > (size_t)n / 2);  // most particles are in chains
    assert_true(c > 0.7);             // bonds along the field (isotropic: 0.5; chains later bundle sideways)
    ms_magnetic_stats s;
    ms_magnetic_stats_get(mag, &s);
    assert_int_equal(s.nonconverged_steps, 0);
    ms_world_destroy(&w);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_chain_formation)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
