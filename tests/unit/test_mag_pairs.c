// The magnetic pair list against brute force (issue 12): the world's long-range list holds each
// pair within cutoff (r_i + r_j) + skin of its own sizes, not within cutoff x the largest
// diameter + skin, and the magnetic results do not depend on which of the two lists they come
// from (docs/magnetics.md section 4).
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/simd.h"
#include "field/field.h"
#include "magnetic/magnetic_internal.h"
#include "magsep/magnetic.h"
#include "pair_ids.h"
#include "test_util.h"

typedef struct setup { ms_world* w; ms_field* f; ms_magnetic* mag; ms_material_def mat; double L[3]; bool per[3]; } setup;

/// n particles, radii 6-15 um (a feed as wide as bench/cases/parallel-100k.yaml), random in a
/// box with the periodic directions of per (apart: without overlaps, for the solve; else the
/// lists do not care), the module
/// attached with cut-off `cutoff`, cyclic model, hard cut-off. Lists not built yet.
static void setup_make(setup* s, int n, const bool per[3], double cutoff, uint64_t seed, bool apart)
{
    memset(s, 0, sizeof *s);
    s->mat.density = 5000; s->mat.youngs_modulus = 1e7; s->mat.poisson_ratio = 0.3; s->mat.restitution = 0.5;
    s->mat.friction = 0.5; s->mat.chi = 1.0; s->mat.magnetisation_law = MS_MAGNETISATION_LINEAR;
    snprintf(s->mat.name, sizeof s->mat.name, "mag");
    ms_world_def def = ms_world_def_default();
    const double L[3] = {6e-4, 5e-4, 4.5e-4};
    for (int c = 0; c < 3; c++) {
        def.lo[c] = -0.5 * L[c]; def.hi[c] = 0.5 * L[c]; def.periodic[c] = per[c]; def.gravity[c] = 0.0;
        s->L[c] = L[c]; s->per[c] = per[c];
    }
    def.dt = 1e-7;
    def.skin = 3e-6;
    def.nmaterials = 1; def.materials = &s->mat;
    ms_status st;
    s->w = ms_world_create(&def, &st);
    assert_non_null(s->w);
    gsl_rng* g = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(g, seed);
    double* xs = malloc(sizeof(double) * 4 * (size_t)n);
    int placed = 0;
    while (placed < n) {
        double x[3];
        for (int c = 0; c < 3; c++) x[c] = def.lo[c] + L[c] * gsl_rng_uniform(g);
        double r = 6e-6 + 9e-6 * gsl_rng_uniform(g) * gsl_rng_uniform(g);
        bool ok = true;
        for (int q = 0; q < placed && ok && apart; q++) {
            double d2 = 0;
            for (int c = 0; c < 3; c++) {
                double dx = x[c] - xs[4 * q + c];
                if (per[c]) dx -= L[c] * round(dx / L[c]);
                d2 += dx * dx;
            }
            ok = d2 > 1.1 * (r + xs[4 * q + 3]) * (r + xs[4 * q + 3]);
        }
        if (!ok) continue;
        for (int c = 0; c < 3; c++) xs[4 * placed + c] = x[c];
        xs[4 * placed + 3] = r;
        assert_int_equal(ms_world_add_particle(s->w, x, NULL, NULL, r, 0, 0, NULL), MS_OK);
        placed++;
    }
    free(xs);
    gsl_rng_free(g);
    const double H0[3] = {2e3, -1e3, 8e3};
    s->f = ms_field_uniform(H0);
    assert_non_null(s->f);
    ms_magnetic_def md = ms_magnetic_def_default();
    md.model = MS_INTERACT_CYCLIC;
    md.cutoff = cutoff;
    md.tol = 1e-10;
    assert_int_equal(ms_magnetic_attach(s->w, &md, s->f, &s->mag), MS_OK);
}

static void setup_free(setup* s)
{
    ms_world_destroy(&s->w);
    ms_magnetic_destroy(&s->mag);
    ms_field_destroy(&s->f);
}

// The long-range list after ms_magnetic_attach equals, pair for pair, the brute-force set
// {r < cutoff (r_i + r_j) + skin} (minimum image), in boxes with 0 to 3 periodic directions;
// and it is much smaller than the set a single range cutoff x 2 r_max + skin would give.
static void test_range_list_per_pair(void** state)
{
    (void)state;
    const double cutoff = 3.0;
    for (int trial = 0; trial < 4; trial++) {
        const bool per[3] = {trial >= 1, trial >= 2, trial >= 3};
        setup s;
        setup_make(&s, 1200, per, cutoff, 11 + (uint64_t)trial, false);
        ms_world* w = s.w;
        assert_int_equal(dem_neighbour_build(w), MS_OK);
        const dem_particles* p = &w->p;
        const double skin = w->skin, rmax = w->rmax;
        const size_t np = w->rpairs.npairs;
        pr* got = pr_of_list(p, w->rpairs.start, w->rpairs.j, np);
        size_t cap = 4096, nb = 0, nuni = 0, ninter = 0;
        pr* ref = malloc(sizeof(pr) * cap);
        for (size_t i = 0; i < p->n; i++)
            for (size_t j = i + 1; j < p->n; j++) {
                double d2 = 0;
                for (int c = 0; c < 3; c++) {
                    double dx = p->x[3 * j + c] - p->x[3 * i + c];
                    if (per[c]) dx -= s.L[c] * round(dx / s.L[c]);
                    d2 += dx * dx;
                }
                const double rin = cutoff * (p->radius[i] + p->radius[j]);
                const double cut = rin + skin, uni = cutoff * 2.0 * rmax + skin;
                nuni += d2 < uni * uni;
                ninter += d2 < rin * rin;
                if (d2 < cut * cut) {
                    pr_push(&ref, &nb, &cap, p->id[i], p->id[j]);
                }
            }
        qsort(ref, nb, sizeof(pr), pr_cmp);
        print_message("periodic %d%d%d: list %zu, brute force per pair %zu, interacting %zu, single range %zu\n", per[0],
                      per[1], per[2], np, nb, ninter, nuni);
        assert_int_equal(np, nb);
        for (size_t k = 0; k < nb; k++) {
            assert_int_equal(got[k].a, ref[k].a);
            assert_int_equal(got[k].b, ref[k].b);
        }
        // the point of the per-pair range: candidates close to the interacting pairs
        assert_true((double)np < 1.5 * (double)ninter);
        assert_true((double)nuni > 2.0 * (double)np);
        free(got); free(ref);
        setup_free(&s);
    }
}

// Moments, local fields and magnetic forces with the per-pair list equal those with the single-
// range list (a superset holding the same interacting pairs) to round-off: the sums may be taken
// in another order only where the list's chunk size changes (magnetic_internal.h).
static void test_per_pair_same_results(void** state)
{
    (void)state;
    const bool per[3] = {true, false, true};
    double* ref = NULL;
    size_t nref = 0, cand[2] = {0, 0}, pairs[2] = {0, 0};
    for (int pass = 0; pass < 2; pass++) {
        setup s;
        setup_make(&s, 1500, per, 3.0, 5, true);
        if (pass == 1) s.w->range_factor = 0.0; // the single range cutoff x 2 r_max for every pair
        assert_int_equal(ms_magnetic_evaluate(s.mag), MS_OK);
        ms_magnetic_stats st;
        ms_magnetic_stats_get(s.mag, &st);
        cand[pass] = st.candidates;
        pairs[pass] = st.pairs;
        ms_particle_view v = ms_world_particles(s.w);
        if (pass == 0) {
            nref = v.n;
            ref = malloc(sizeof(double) * 9 * nref);
        }
        assert_int_equal(v.n, nref);
        double emax[3] = {0, 0, 0}, scale[3] = {0, 0, 0};
        for (size_t i = 0; i < v.n; i++)
            for (int c = 0; c < 3; c++) {
                const double val[3] = {v.moment[3 * i + c], v.hloc[3 * i + c], v.fmag[3 * i + c]};
                for (int q = 0; q < 3; q++) {
                    double* r = &ref[9 * i + 3 * q + c];
                    if (pass == 0) *r = val[q];
                    else if (fabs(val[q] - *r) > emax[q]) emax[q] = fabs(val[q] - *r);
                    if (fabs(val[q]) > scale[q]) scale[q] = fabs(val[q]);
                }
            }
        if (pass == 1) {
            print_message("candidates %zu (per pair) vs %zu (single range), interacting %zu vs %zu; max differences "
                          "relative to the largest value: moment %.2e, field %.2e, force %.2e\n", cand[0], cand[1],
                          pairs[0], pairs[1], emax[0] / scale[0], emax[1] / scale[1], emax[2] / scale[2]);
            assert_int_equal(pairs[0], pairs[1]);
            assert_true(cand[1] > 2 * cand[0]);
            for (int q = 0; q < 3; q++) assert_true(emax[q] <= 1e-12 * scale[q]);
        }
        setup_free(&s);
    }
    free(ref);
}

// The list builds skip the neighbour cells beyond a particle's reach (src/dem/neighbour.c
// list_row): the range list and the contact list, row by row and in their order, are those of the
// full 27-cell scan, in boxes with 0 to 3 periodic directions and with the single range (no
// per-pair factor) too. Both scans are also run on the scalar candidate loop (list_cands) and on
// its AVX2 version (list_cands_avx2, where the CPU has it): four lists, the same. So are the full
// range lists of the ordered mode (every partner, rows by partner id) from the same grid, and each
// full row holds at least the partners of the half row.
static int64_t* full_range_codes(ms_world* w, int64_t** start_out)
{
    const dem_particles* p = &w->p;
    int64_t* start = malloc(sizeof(int64_t) * (p->n + 1));
    assert_int_equal(dem_list_pass(w, &w->rgrid, w->range, true, 0, start, NULL), MS_OK);
    start[0] = 0;
    for (size_t i = 0; i < p->n; i++) start[i + 1] += start[i];
    int64_t* j = malloc(sizeof(int64_t) * ((size_t)start[p->n] + 1));
    assert_int_equal(dem_list_pass(w, &w->rgrid, w->range, true, 1, start, j), MS_OK);
    for (int64_t k = 0; k < start[p->n]; k++) j[k] = p->id[j[k]] * 4 + (j[k] >= (int64_t)p->n);
    *start_out = start;
    return j;
}

static void test_range_list_pruned(void** state)
{
    (void)state;
    for (int trial = 0; trial < 5; trial++) {
        const bool per[3] = {trial >= 1, trial >= 2, trial >= 3};
        setup s;
        setup_make(&s, 1200, per, 3.0, 31 + (uint64_t)trial, false);
        ms_world* w = s.w;
        if (trial == 4) w->range_factor = 0.0;
        int64_t* ref[2] = {NULL, NULL};
        int64_t* cref[2] = {NULL, NULL};
        int64_t *fstart0 = NULL, *fj0 = NULL;
        size_t nref = 0, ncref = 0;
        for (int pass = 0; pass < 4; pass++) {
            w->no_range_prune = (pass & 1) == 1;
            core_simd_set(pass >= 2 ? 0 : -1);
            assert_int_equal(dem_neighbour_build(w), MS_OK);
            const dem_particles* p = &w->p;
            const size_t np = w->rpairs.npairs;
            int64_t* fstart = NULL;
            int64_t* fj = full_range_codes(w, &fstart);
            for (size_t i = 0; i < p->n; i++) // each half row's partners are in the full row (sorted by id)
                for (int64_t k = w->rpairs.start[i]; k < w->rpairs.start[i + 1]; k++) {
                    const int64_t code = p->id[w->rpairs.j[k]] * 4 + (w->rpairs.j[k] >= (int64_t)p->n);
                    bool found = false;
                    for (int64_t q = fstart[i]; q < fstart[i + 1] && !found; q++) found = fj[q] == code;
                    assert_true(found);
                }
            if (pass == 0) { fstart0 = fstart; fj0 = fj; }
            else {
                for (size_t i = 0; i <= p->n; i++) assert_int_equal(fstart[i], fstart0[i]);
                for (int64_t k = 0; k < fstart[p->n]; k++) assert_int_equal(fj[k], fj0[k]);
                free(fstart); free(fj);
            }
            if (pass == 0) {
                nref = np;
                ref[0] = malloc(sizeof(int64_t) * (p->n + 1));
                ref[1] = malloc(sizeof(int64_t) * (np + 1));
                for (size_t i = 0; i <= p->n; i++) ref[0][i] = w->rpairs.start[i];
                for (size_t k = 0; k < np; k++) ref[1][k] = p->id[w->rpairs.j[k]] * 4 + (w->rpairs.j[k] >= (int64_t)p->n);
                ncref = w->pairs.npairs;
                cref[0] = malloc(sizeof(int64_t) * (p->n + 1));
                cref[1] = malloc(sizeof(int64_t) * (ncref + 1));
                for (size_t i = 0; i <= p->n; i++) cref[0][i] = w->pairs.start[i];
                for (size_t k = 0; k < ncref; k++) cref[1][k] = p->id[w->pairs.j[k]] * 4 + (w->pairs.j[k] >= (int64_t)p->n);
                continue;
            }
            print_message("trial %d, %s: contact list %zu pairs pruned, %zu %s\n", trial, pass >= 2 ? "scalar" : "vector", ncref,
                          w->pairs.npairs, pass & 1 ? "scanning all cells" : "pruned");
            assert_int_equal(w->pairs.npairs, ncref);
            for (size_t i = 0; i <= p->n; i++) assert_int_equal(w->pairs.start[i], cref[0][i]);
            for (size_t k = 0; k < ncref; k++)
                assert_int_equal(p->id[w->pairs.j[k]] * 4 + (w->pairs.j[k] >= (int64_t)p->n), cref[1][k]);
            print_message("trial %d, %s: range list %zu pairs pruned, %zu %s\n", trial, pass >= 2 ? "scalar" : "vector", nref, np,
                          pass & 1 ? "scanning all cells" : "pruned");
            assert_int_equal(np, nref);
            for (size_t i = 0; i <= p->n; i++) assert_int_equal(w->rpairs.start[i], ref[0][i]);
            for (size_t k = 0; k < np; k++)
                assert_int_equal(p->id[w->rpairs.j[k]] * 4 + (w->rpairs.j[k] >= (int64_t)p->n), ref[1][k]);
        }
        core_simd_set(-1);
        print_message("trial %d: full range list %lld entries, half list %zu\n", trial, (long long)fstart0[w->p.n], nref);
        if (trial == 0) assert_int_equal(fstart0[w->p.n], 2 * (int64_t)nref); // no ghosts: each pair twice
        free(fstart0); free(fj0);
        free(ref[0]); free(ref[1]); free(cref[0]); free(cref[1]);
        setup_free(&s);
    }
}

/// The field H0 + sum_j T_ij x_j at each particle, of the moments x (3 per particle), summed here by
/// brute force over all pairs within cutoff (r_i + r_j) (minimum image; hard cut-off) into h.
static void brute_field(const setup* s, double cutoff, const double* x, double* h)
{
    ms_particle_view v = ms_world_particles(s->w);
    const double H0[3] = {2e3, -1e3, 8e3};
    for (size_t i = 0; i < v.n; i++) {
        double* hi = &h[3 * i];
        hi[0] = H0[0]; hi[1] = H0[1]; hi[2] = H0[2];
        for (size_t j = 0; j < v.n; j++) {
            if (j == i) continue;
            double d[3], r2 = 0.0;
            for (int c = 0; c < 3; c++) {
                d[c] = v.x[3 * j + c] - v.x[3 * i + c];
                if (s->per[c]) d[c] -= s->L[c] * round(d[c] / s->L[c]);
                r2 += d[c] * d[c];
            }
            const double rc = cutoff * (v.radius[i] + v.radius[j]);
            if (r2 >= rc * rc) continue;
            const double r = sqrt(r2), *m = &x[3 * j];
            const double nm = (d[0] * m[0] + d[1] * m[1] + d[2] * m[2]) / r;
            for (int c = 0; c < 3; c++) hi[c] += (3.0 * nm * d[c] / r - m[c]) / (4.0 * M_PI * r2 * r);
        }
    }
}

// The active set of the cycles (magnetic.active_set, src/magnetic/active.c), in a solve from the
// fixed moments (1500 particles, tol 1e-8): sparse cycles run, and the local fields they update
// incrementally are the fields of the final input moments x (the cycles' last input) to round-off,
// by a brute-force sum; the converged moments are a fixed point |law(h(m)) - m| < tol |m| (brute
// force) and agree with plain cycling's to a few tol.
static void test_active_set(void** state)
{
    (void)state;
    const bool per[3] = {true, false, true};
    const double tol = 1e-8, cutoff = 3.0;
    double* ref = NULL;
    size_t nref = 0;
    for (int pass = 0; pass < 2; pass++) {
        setup s;
        setup_make(&s, 1500, per, cutoff, 7, true);
        s.mag->def.tol = tol;
        s.mag->def.active_set = pass == 1;
        assert_int_equal(ms_magnetic_evaluate(s.mag), MS_OK);
        ms_particle_view v = ms_world_particles(s.w);
        const size_t n = v.n;
        double* h = malloc(sizeof(double) * 3 * n);
        // the fixed point: the residual of the result m by brute force
        brute_field(&s, cutoff, v.moment, h);
        double res = 0.0;
        for (size_t i = 0; i < n; i++) {
            const double vchi = s.mag->law[i].vchi, *m = &v.moment[3 * i];
            double dd = 0.0, mm = 0.0;
            for (int c = 0; c < 3; c++) { dd += (vchi * h[3 * i + c] - m[c]) * (vchi * h[3 * i + c] - m[c]); mm += m[c] * m[c]; }
            if (sqrt(dd / mm) > res) res = sqrt(dd / mm);
        }
        assert_true(res < tol);
        if (pass == 0) {
            nref = n;
            ref = malloc(sizeof(double) * 3 * nref);
            memcpy(ref, v.moment, sizeof(double) * 3 * nref);
            print_message("plain cycling: fixed-point residual %.2e (tol %.0e)\n", res, tol);
        } else {
            // the incremental fields: hloc = H0 + T x of the last input x (M->ma)
            brute_field(&s, cutoff, s.mag->ma, h);
            double eh = 0.0, sh = 0.0, emax = 0.0, scale = 0.0;
            for (size_t i = 0; i < 3 * n; i++) {
                if (fabs(v.hloc[i] - h[i]) > eh) eh = fabs(v.hloc[i] - h[i]);
                if (fabs(h[i]) > sh) sh = fabs(h[i]);
                if (fabs(v.moment[i] - ref[i]) > emax) emax = fabs(v.moment[i] - ref[i]);
                if (fabs(ref[i]) > scale) scale = fabs(ref[i]);
            }
            print_message("active set: %lld sparse cycles recomputing %.1f of %zu particles each; fields against brute "
                          "force %.2e of the largest; fixed-point residual %.2e; moments differ from plain cycling's by "
                          "%.2e of the largest\n", (long long)s.mag->sparse_passes,
                          (double)s.mag->sparse_touched / (double)s.mag->sparse_passes, n, eh / sh, res, emax / scale);
            assert_int_equal(v.n, nref);
            assert_true(s.mag->sparse_passes > 0);
            // a sparse cycle recomputes only the flagged particles and their partners (active.c)
            assert_true(s.mag->sparse_touched > 0 && s.mag->sparse_touched < s.mag->sparse_passes * (int64_t)n / 2);
            assert_true(eh <= 1e-12 * sh);
            assert_true(emax <= 5.0 * tol * scale);
        }
        free(h);
        setup_free(&s);
    }
    free(ref);
}

// The active set runs in double precision only (its sparse cycles read the double records): with
// magnetic.precision single the cycles stay dense (mutual.c solve) and the solve still converges.
static void test_active_set_single(void** state)
{
    (void)state;
    const bool per[3] = {true, false, true};
    setup s;
    setup_make(&s, 1500, per, 3.0, 7, true);
    s.mag->def.tol = 1e-8;
    s.mag->def.active_set = true;
    s.mag->def.precision = 1;
    assert_int_equal(ms_magnetic_evaluate(s.mag), MS_OK);
    assert_int_equal(s.mag->sparse_passes, 0);
    ms_magnetic_stats st;
    ms_magnetic_stats_get(s.mag, &st);
    assert_true(st.cycles > 2 && st.residual < 1e-8);
    setup_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_range_list_per_pair),
        cmocka_unit_test(test_per_pair_same_results),
        cmocka_unit_test(test_range_list_pruned),
        cmocka_unit_test(test_active_set),
        cmocka_unit_test(test_active_set_single),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
