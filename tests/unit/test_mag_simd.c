// The AVX2 rows of the magnetic pair sweeps (src/magnetic/pairs.c, issue 12) against the scalar
// rows: the same moving cluster is stepped once with the AVX2 kernels (core_simd_set(1)) and once
// without (core_simd_set(0)), and the moments, local fields, magnetic forces and positions are
// compared entry by entry. Both paths do the same IEEE operations in the same order (the sums
// into i pair by pair in list order), so the expected agreement is exact: the test fails on any
// difference. Polydisperse spheres (radii 6-15 um) in a box periodic in x and z, so that rows have
// tails of 0-3 pairs, partners in the next chunk, far slots and periodic ghosts; hard cut-off and
// taper; 30 DEM steps with warm starts and several cycles each. Without an AVX2 CPU (or with
// MS_DISABLE_SIMD) both runs take the same path and the test only checks that they run.
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/simd.h"
#include "field/field.h"
#include "magnetic/magnetic_internal.h"
#include "magsep/magnetic.h"
#include "test_util.h"

typedef struct run { size_t n; double* a; size_t nfar, pairs; double cycles; int64_t fused, made, steps, builds; } run;

/// After a step whose forces came from the fused last cycle: the pair sums of that cycle's forces
/// and fields (gathered per particle) must be bitwise those of the separate force sweep and field
/// sweep on the same input moments (M->ma). Returns the entries that differ.
static size_t fused_vs_separate(ms_magnetic* M)
{
    const size_t n = M->w->p.n;
    double* g = malloc(sizeof(double) * 6 * n);
    assert_non_null(g);
    for (size_t i = 0; i < n; i++) mag_gather(M, i, &g[3 * i]); // forces (taken from acc2)
    mag_take_fused_forces(M); // swap back: acc = the fused cycle's fields
    for (size_t i = 0; i < n; i++) mag_gather(M, i, &g[3 * (n + i)]);
    mag_take_fused_forces(M);
    size_t nd = 0;
    double s[3];
    mag_force_sweep(M, M->ma, NULL);
    for (size_t i = 0; i < n; i++) { mag_gather(M, i, s); nd += memcmp(s, &g[3 * i], sizeof s) != 0; }
    mag_field_sweep(M, false, true, M->ma, NULL);
    for (size_t i = 0; i < n; i++) { mag_gather(M, i, s); nd += memcmp(s, &g[3 * (n + i)], sizeof s) != 0; }
    free(g);
    return nd;
}

static int g_predictor = 0; // magnetic.predictor of cluster_run (the default: linear)
static int g_precision = 0; // magnetic.precision of cluster_run (the default: double)
static double g_scale = 1.0; // length scale of cluster_run's cluster (1: radii 6-15 um)
static double g_tol = 1e-8;  // magnetic.tol of cluster_run
static int g_steps = 30;     // steps of cluster_run
static double g_skin = 3e-6; // world skin of cluster_run (m, times g_scale)
static int g_sort = -1;      // world sort_every of cluster_run (-1: the default)

static void cluster_run(double taper, int mode, bool no_jump, bool fused, run* out)
{
    core_simd_set(mode);
    ms_material_def mat;
    memset(&mat, 0, sizeof mat);
    mat.density = 5000; mat.youngs_modulus = 1e7; mat.poisson_ratio = 0.3; mat.restitution = 0.5;
    mat.friction = 0.5; mat.chi = 1.5; mat.magnetisation_law = MS_MAGNETISATION_LINEAR;
    snprintf(mat.name, sizeof mat.name, "mag");
    ms_world_def def = ms_world_def_default();
    const double L[3] = {6e-4 * g_scale, 5e-4 * g_scale, 4.5e-4 * g_scale};
    const bool per[3] = {true, false, true};
    for (int c = 0; c < 3; c++) {
        def.lo[c] = -0.5 * L[c]; def.hi[c] = 0.5 * L[c]; def.periodic[c] = per[c]; def.gravity[c] = 0.0;
    }
    def.dt = 1e-6 * g_scale; // (the motion per step in radii does not depend on the scale)
    def.skin = g_skin * g_scale;
    if (g_sort >= 0) def.sort_every = g_sort;
    def.nmaterials = 1; def.materials = &mat;
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    assert_non_null(w);
    gsl_rng* g = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(g, 7);
    const int n = 1500;
    double* xs = malloc(sizeof(double) * 4 * (size_t)n);
    int placed = 0;
    while (placed < n) {
        double x[3], v[3];
        for (int c = 0; c < 3; c++) x[c] = def.lo[c] + L[c] * gsl_rng_uniform(g);
        double r = (6e-6 + 9e-6 * gsl_rng_uniform(g) * gsl_rng_uniform(g)) * g_scale;
        bool ok = true;
        for (int q = 0; q < placed && ok; q++) {
            double d2 = 0;
            for (int c = 0; c < 3; c++) {
                double dx = x[c] - xs[4 * q + c];
                if (per[c]) dx -= L[c] * round(dx / L[c]);
                d2 += dx * dx;
            }
            ok = d2 > 1.1 * (r + xs[4 * q + 3]) * (r + xs[4 * q + 3]);
        }
        if (!ok) continue;
        for (int c = 0; c < 3; c++) { xs[4 * placed + c] = x[c]; v[c] = 2e-3 * (gsl_rng_uniform(g) - 0.5); }
        xs[4 * placed + 3] = r;
        assert_int_equal(ms_world_add_particle(w, x, v, NULL, r, 0, 0, NULL), MS_OK);
        placed++;
    }
    free(xs);
    gsl_rng_free(g);
    const double H0[3] = {2e3, -1e3, 8e3};
    ms_field* f = ms_field_uniform(H0);
    assert_non_null(f);
    ms_magnetic_def md = ms_magnetic_def_default();
    md.model = MS_INTERACT_CYCLIC;
    md.cutoff = 3.0;
    md.taper = taper;
    md.tol = g_tol;
    md.fused_force = fused;
    md.predictor = g_predictor;
    md.precision = g_precision;
    ms_magnetic* mag = NULL;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_OK);
    mag->no_jump = no_jump;
    int checked = 0;
    for (int k = 0; k < g_steps; k++) {
        assert_int_equal(ms_world_step(w, 1), MS_OK);
        if (mag->fused_ok && checked < 3) { // the step took its forces from the fused cycle
            assert_int_equal(fused_vs_separate(mag), 0);
            checked++;
        }
    }
    ms_magnetic_stats s;
    ms_magnetic_stats_get(mag, &s);
    out->fused = mag->t.fused_used;
    out->made = mag->t.fused_passes;
    out->steps = s.steps;
    if (fused && g_steps >= 30) assert_int_equal(checked, 3);
    out->nfar = mag->nfar;
    out->pairs = s.pairs;
    out->cycles = (double)s.total_cycles / (double)s.steps;
    ms_particle_view v = ms_world_particles(w);
    out->n = v.n;
    out->a = malloc(sizeof(double) * 12 * v.n);
    assert_non_null(out->a);
    memcpy(out->a, v.moment, sizeof(double) * 3 * v.n);
    memcpy(out->a + 3 * v.n, v.hloc, sizeof(double) * 3 * v.n);
    memcpy(out->a + 6 * v.n, v.fmag, sizeof(double) * 3 * v.n);
    memcpy(out->a + 9 * v.n, v.x, sizeof(double) * 3 * v.n);
    // in the order of the ids (0 .. n - 1 as added), so that runs whose lists re-sorted the
    // particles differently compare particle by particle
    double* byid = malloc(sizeof(double) * 12 * v.n);
    assert_non_null(byid);
    for (size_t i = 0; i < v.n; i++) {
        assert_true(v.id[i] >= 0 && (size_t)v.id[i] < v.n);
        for (int q = 0; q < 4; q++) memcpy(&byid[3 * (q * v.n + (size_t)v.id[i])], &out->a[3 * (q * v.n + i)], sizeof(double) * 3);
    }
    free(out->a);
    out->a = byid;
    ms_world_stats ws;
    ms_world_stats_get(w, &ws);
    out->builds = ws.list_builds;
    ms_world_destroy(&w);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&f);
    core_simd_set(-1);
}

// Largest |r1 - r0| over the quantity q (0 moment, 1 field, 2 force, 3 position: 3n entries each)
// in *dmax, the largest magnitude of that quantity in the run ref (r0 or r1) in *scale; returns
// how many of its entries differ bitwise.
static size_t run_diff(const run* r0, const run* r1, const run* ref, int q, double* dmax, double* scale)
{
    size_t ndiff = 0;
    *dmax = 0.0;
    *scale = 0.0;
    for (size_t k = 3 * r0->n * (size_t)q; k < 3 * r0->n * (size_t)(q + 1); k++) {
        double d = fabs(r1->a[k] - r0->a[k]);
        if (!(d <= *dmax)) *dmax = d;
        if (fabs(ref->a[k]) > *scale) *scale = fabs(ref->a[k]);
        ndiff += memcmp(&r1->a[k], &r0->a[k], sizeof(double)) != 0;
    }
    return ndiff;
}

static void paths(double taper)
{
    run r[2];
    for (int mode = 0; mode < 2; mode++) cluster_run(taper, mode, false, true, &r[mode]);
    assert_int_equal(r[0].n, r[1].n);
    const char* what[4] = {"moment", "field", "force", "position"};
    size_t ndiff = 0;
    for (int q = 0; q < 4; q++) {
        double dmax, scale;
        ndiff += run_diff(&r[0], &r[1], &r[0], q, &dmax, &scale);
        print_message("taper %.2g: %s: largest difference AVX2 - scalar %.3e (of %.3e)\n", taper, what[q], dmax, scale);
    }
    print_message("taper %.2g: AVX2 %s; %zu pairs, %zu far slots, %.2f cycles per step; %zu entries differ\n", taper,
                  core_simd_avx2() ? "available" : "NOT available", r[0].pairs, r[0].nfar, r[0].cycles, ndiff);
    assert_true(r[0].nfar > 0);          // the far-slot branch of the scatter ran
    assert_true(r[0].cycles > 1.5);      // cycles beyond the first (geometry) pass
    assert_true(r[0].fused > r[0].steps / 2 && r[1].fused == r[0].fused); // the fused rows ran
    assert_int_equal(ndiff, 0);
    free(r[0].a); free(r[1].a);
}

// The jump predictor (src/magnetic/mutual.c): with the hard cut-off the warm start adds the
// moments' answer to the pairs that began or ceased to interact and leaves the last step's jumps
// out of the extrapolation. It changes the starting point only: the converged moments, fields
// and forces agree with those without it to the tolerance (tol 1e-8 here; measured ~1e-9
// relative), and the steps need fewer cycles than the linear warm start it corrects (the
// quadratic one, without the jump predictor, gives 4.03 cycles per step here: the jump
// predictor keeps the linear start; docs/magnetics.md "Convergence control").
static void test_jump_predictor(void** st)
{
    (void)st;
    run r[2];
    g_predictor = 0; // (the default)
    for (int k = 0; k < 2; k++) cluster_run(0.0, -1, k == 1, true, &r[k]);
    const char* what[4] = {"moment", "field", "force", "position"};
    double worst = 0.0;
    for (int q = 0; q < 3; q++) {
        double dmax, scale;
        run_diff(&r[0], &r[1], &r[1], q, &dmax, &scale);
        print_message("jump predictor: %s: largest difference to the plain warm start %.3e relative\n", what[q], dmax / scale);
        if (!(dmax / scale <= worst)) worst = dmax / scale;
    }
    print_message("jump predictor: %.2f cycles per step, plain warm start %.2f\n", r[0].cycles, r[1].cycles);
    assert_true(worst < 1e-6);
    assert_true(r[0].cycles < r[1].cycles - 0.2);
    free(r[0].a); free(r[1].a);
}

// The fused last cycle (src/magnetic/mutual.c, cycling): the forces of a step come from the input
// moments of its last cycle instead of its result, which differ by less than tol (1e-8 here)
// relative. Against the separate force sweep on the result (fused_force off), 30 steps of the
// moving cluster, hard cut-off and taper: moments, fields and forces agree to better than 1e-6
// relative (measured ~1e-8), and most steps use the fused forces. (The bitwise identity of the
// fused sums with the separate sweeps on the same moments is checked in cluster_run.)
static void fused(double taper)
{
    run r[2];
    for (int k = 0; k < 2; k++) cluster_run(taper, -1, false, k == 0, &r[k]);
    const char* what[3] = {"moment", "field", "force"};
    double worst = 0.0;
    for (int q = 0; q < 3; q++) {
        double dmax, scale;
        run_diff(&r[0], &r[1], &r[1], q, &dmax, &scale);
        print_message("fused last cycle, taper %.2g: %s: largest difference to the separate force sweep %.3e relative\n",
                      taper, what[q], dmax / scale);
        if (!(dmax / scale <= worst)) worst = dmax / scale;
    }
    print_message("fused last cycle, taper %.2g: fused forces used in %lld of %lld steps (%lld fused cycles made); %.2f "
                  "cycles per step (separate: %.2f)\n", taper, (long long)r[0].fused, (long long)r[0].steps,
                  (long long)r[0].made, r[0].cycles, r[1].cycles);
    assert_true(worst < 1e-6);
    assert_true(r[0].fused > r[0].steps / 2);
    assert_int_equal(r[1].fused, 0);
    free(r[0].a); free(r[1].a);
}
// The warm start across list builds (src/magnetic/mutual.c, mag_evaluate; docs/magnetics.md
// "Convergence control"): the moment history travels with the particles through a build's
// re-sort, and the count of evaluations is kept, so the extrapolated start does not depend on when
// the lists are built. The moving cluster (taper 0.5: no jump predictor) once with a wide skin
// (one build at the start) and once with the lists built and the particles re-sorted at every step:
// both take the extrapolated start at every step but the first two, so they need the same cycles
// per step (a history restarted at every build would never extrapolate: more cycles; one not
// permuted with the particles would extrapolate from another particle's moments: many more), and
// the moments, fields and forces agree to the tolerance (1e-8; the list order differs, so not
// bitwise).
static void test_history_across_builds(void** st)
{
    (void)st;
    run r[2];
    for (int k = 0; k < 2; k++) {
        g_skin = k == 0 ? 3e-5 : 1e-15;
        g_sort = k == 0 ? -1 : 1;
        cluster_run(0.5, -1, false, true, &r[k]);
    }
    g_skin = 3e-6; g_sort = -1;
    const char* what[3] = {"moment", "field", "force"};
    double worst = 0.0;
    for (int q = 0; q < 3; q++) {
        double dmax, scale;
        run_diff(&r[0], &r[1], &r[0], q, &dmax, &scale);
        print_message("history across builds: %s: largest difference to one list %.3e relative\n", what[q], dmax / scale);
        if (!(dmax / scale <= worst)) worst = dmax / scale;
    }
    print_message("history across builds: %lld / %lld list builds, %.3f / %.3f cycles per step\n", (long long)r[0].builds,
                  (long long)r[1].builds, r[0].cycles, r[1].cycles);
    assert_true(r[0].builds <= 2 && r[1].builds >= r[1].steps); // one list against a build (and sort) at every step
    assert_true(worst < 1e-6);
    assert_true(fabs(r[1].cycles - r[0].cycles) < 0.05);
    free(r[0].a); free(r[1].a);
}
static void test_fused_hard_cutoff(void** st) { (void)st; fused(0.0); }
static void test_fused_taper(void** st) { (void)st; fused(0.5); }

static void test_paths_hard_cutoff(void** st) { (void)st; paths(0.0); }
static void test_paths_taper(void** st) { (void)st; paths(0.5); }

// Single precision (magnetic.precision single; src/magnetic/pairs.c "Single precision", issue 12):
// the AVX2 rows (8 float pairs a vector, the last one of a row masked) against the scalar rows
// that emulate their 8 lanes: bitwise equal, as for double precision (30 moving steps, far slots,
// ghosts, tails of every length, the fused last cycle checked against the separate sweeps).
static void single_paths(double taper)
{
    g_precision = 1;
    g_tol = 1e-6;
    run r[2];
    for (int mode = 0; mode < 2; mode++) cluster_run(taper, mode, false, true, &r[mode]);
    g_precision = 0;
    g_tol = 1e-8;
    const char* what[4] = {"moment", "field", "force", "position"};
    size_t ndiff = 0;
    for (int q = 0; q < 4; q++) {
        double dmax, scale;
        ndiff += run_diff(&r[0], &r[1], &r[0], q, &dmax, &scale);
        print_message("single, taper %.2g: %s: largest difference AVX2 - scalar %.3e (of %.3e)\n", taper, what[q], dmax, scale);
    }
    print_message("single, taper %.2g: %.2f cycles per step, %lld of %lld steps fused; %zu entries differ\n", taper, r[0].cycles,
                  (long long)r[0].fused, (long long)r[0].steps, ndiff);
    assert_true(r[0].fused > r[0].steps / 2);
    assert_int_equal(ndiff, 0);
    free(r[0].a); free(r[1].a);
}
static void test_single_paths_hard_cutoff(void** st) { (void)st; single_paths(0.0); }
static void test_single_paths_taper(void** st) { (void)st; single_paths(0.5); }

/// Largest relative difference of particle vectors q (0 moment, 2 force) of r against ref: per
/// particle |r - ref| / |ref| (moments), or against the largest |ref| (forces, whose net values
/// can cancel to near zero).
static double rel_err(const run* r, const run* ref, int q, bool per_particle)
{
    double big = 0.0, worst = 0.0;
    const double* a = r->a + 3 * r->n * (size_t)q;
    const double* b = ref->a + 3 * ref->n * (size_t)q;
    for (size_t i = 0; i < r->n; i++) big = fmax(big, sqrt(b[3 * i] * b[3 * i] + b[3 * i + 1] * b[3 * i + 1] + b[3 * i + 2] * b[3 * i + 2]));
    for (size_t i = 0; i < r->n; i++) {
        const double d0 = a[3 * i] - b[3 * i], d1 = a[3 * i + 1] - b[3 * i + 1], d2 = a[3 * i + 2] - b[3 * i + 2];
        const double nb = sqrt(b[3 * i] * b[3 * i] + b[3 * i + 1] * b[3 * i + 1] + b[3 * i + 2] * b[3 * i + 2]);
        const double e = sqrt(d0 * d0 + d1 * d1 + d2 * d2) / (per_particle ? nb : big);
        if (!(e <= worst)) worst = e;
    }
    return worst;
}

// The accuracy of single precision: the first solve of the cluster (from law(H0), many cycles, at
// tol 1e-6) in single precision against the same solve in double precision converged to 1e-12
// (the fixed point to round-off), at the same positions. The moments must be within 1e-6
// relative of that reference for every particle (the tolerance; the double path at tol
// 1e-6 is shown beside it), the pair forces within 2e-6 of the largest force (measured: moments 3e-8,
// forces 3e-7; without the scaling, 7e-6 at the small scale). At the length
// scale of the tests (radii 6-15 um) and at 1e-3 of it (6-15 nm, moments ~1e-20 A m^2, whose
// products underflow float without the scaling 2^ks of pairs.c).
static void single_accuracy(double taper, double scale)
{
    run ref, dbl, sgl;
    g_scale = scale;
    g_steps = 1;
    g_tol = 1e-12;
    cluster_run(taper, -1, false, true, &ref);
    g_tol = 1e-6;
    cluster_run(taper, -1, false, true, &dbl);
    g_precision = 1;
    cluster_run(taper, -1, false, true, &sgl);
    g_precision = 0; g_scale = 1.0; g_steps = 30; g_tol = 1e-8;
    const double ms = rel_err(&sgl, &ref, 0, true), md = rel_err(&dbl, &ref, 0, true);
    const double fs = rel_err(&sgl, &ref, 2, false), fd = rel_err(&dbl, &ref, 2, false);
    print_message("single precision, taper %.2g, length scale %.0e: moments within %.3e relative of the converged double "
                  "(double at tol 1e-6: %.3e); forces within %.3e of the largest (double %.3e); %.0f cycles (double %.0f)\n",
                  taper, scale, ms, md, fs, fd, sgl.cycles, dbl.cycles);
    assert_true(ms < 1e-6);
    assert_true(fs < 2e-6);
    free(ref.a); free(dbl.a); free(sgl.a);
}
static void test_single_accuracy(void** st)
{
    (void)st;
    single_accuracy(0.0, 1.0);
    single_accuracy(0.5, 1.0);
    single_accuracy(0.0, 1e-3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_paths_hard_cutoff),
        cmocka_unit_test(test_paths_taper),
        cmocka_unit_test(test_jump_predictor),
        cmocka_unit_test(test_fused_hard_cutoff),
        cmocka_unit_test(test_fused_taper),
        cmocka_unit_test(test_history_across_builds),
        cmocka_unit_test(test_single_paths_hard_cutoff),
        cmocka_unit_test(test_single_paths_taper),
        cmocka_unit_test(test_single_accuracy),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
