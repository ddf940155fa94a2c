// `magsep bench dipole`: the cost of the magnetic step (applied field, converged moments,
// forces) per interacting pair, in a DEM world of n random non-overlapping spheres in a
// periodic cube and a uniform field. Every step moves the particles by a typical DEM step
// (constant random velocities, |v| dt = move x d) through the normal integrator, so the
// moments are warm-started exactly as in a run. Times are the minimum over the repetitions.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifdef MS_HAVE_OPENMP
#include <omp.h>
#endif

#include <gsl/gsl_rng.h>

#include "magnetic/magnetic_internal.h"
#include "magsep/parallel.h"
#include "magsep/verify.h"

// Random sequential addition in a periodic cube with a cell grid (cells of one diameter).
static ms_status place(ms_world* w, int64_t n, double L, double d, bool periodic, const double vel, gsl_rng* r)
{
    int nc = (int)floor(L / d);
    if (nc < 1) nc = 1;
    const double cs = L / nc;
    const int cap = 8;
    size_t ncell = (size_t)nc * nc * nc;
    const size_t pos_bytes = sizeof(double) * 3 * (size_t)cap * ncell;
    int32_t* cnt = ms_calloc(ncell, sizeof *cnt);
    double* pos = ms_alloc(pos_bytes);
    if (!cnt || !pos) {
        ms_free(cnt, ncell * sizeof *cnt);
        ms_free(pos, pos_bytes);
        return ms_error(MS_ERR_NOMEM, "out of memory (bench placement)");
    }
    ms_status st = MS_OK;
    const double lo = periodic ? 0.0 : 0.5 * d, span = periodic ? L : L - d;
    for (int64_t k = 0; k < n && st == MS_OK; k++) {
        int tries = 0;
        for (;;) {
            if (++tries > 100000) { st = ms_error(MS_ERR_INPUT, "bench dipole: cannot place %lld particles at this volume fraction", (long long)n); break; }
            double x[3];
            for (int c = 0; c < 3; c++) x[c] = lo + span * gsl_rng_uniform(r);
            int ci[3];
            for (int c = 0; c < 3; c++) { ci[c] = (int)(x[c] / cs); if (ci[c] >= nc) ci[c] = nc - 1; }
            bool ok = true;
            for (int dz = -1; dz <= 1 && ok; dz++)
                for (int dy = -1; dy <= 1 && ok; dy++)
                    for (int dx = -1; dx <= 1 && ok; dx++) {
                        int q[3] = {ci[0] + dx, ci[1] + dy, ci[2] + dz};
                        bool skip = false;
                        for (int c = 0; c < 3; c++) {
                            if (q[c] < 0 || q[c] >= nc) { if (!periodic) skip = true; q[c] = (q[c] + nc) % nc; }
                        }
                        if (skip) continue;
                        size_t cell = ((size_t)q[2] * nc + q[1]) * nc + q[0];
                        for (int m = 0; m < cnt[cell] && ok; m++) {
                            double d2 = 0.0;
                            for (int c = 0; c < 3; c++) {
                                double dd = pos[3 * (cap * cell + m) + c] - x[c];
                                if (periodic) dd -= L * nearbyint(dd / L);
                                d2 += dd * dd;
                            }
                            if (d2 < d * d * (1.0 + 1e-9)) ok = false;
                        }
                    }
            size_t cell = ((size_t)ci[2] * nc + ci[1]) * nc + ci[0];
            if (!ok || cnt[cell] >= cap) continue;
            for (int c = 0; c < 3; c++) pos[3 * (cap * cell + cnt[cell]) + c] = x[c];
            cnt[cell]++;
            double u[3], un;
            do {
                for (int c = 0; c < 3; c++) u[c] = 2.0 * gsl_rng_uniform(r) - 1.0;
                un = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
            } while (un > 1.0 || un < 1e-6);
            un = sqrt(un);
            for (int c = 0; c < 3; c++) u[c] *= vel / un;
            st = ms_world_add_particle(w, x, u, NULL, 0.5 * d, 0, 0, NULL);
            break;
        }
    }
    ms_free(cnt, ncell * sizeof *cnt);
    ms_free(pos, pos_bytes);
    return st;
}

ms_status ms_magnetic_bench(const ms_dipole_bench_def* d0, ms_dipole_bench_result* r)
{
    memset(r, 0, sizeof *r);
    ms_dipole_bench_def d = *d0;
    if (d.n <= 0) d.n = 100000;
    if (!(d.phi > 0)) d.phi = 0.1;
    if (!(d.cutoff > 0)) d.cutoff = 4.0;
    if (!(d.chi > 0)) d.chi = 1.0;
    if (d.steps <= 0) d.steps = 20;
    if (d.repeats <= 0) d.repeats = 3;
    if (!(d.move > 0)) d.move = 2e-4;
    if (d.model == MS_INTERACT_NONE) d.model = MS_INTERACT_CYCLIC;
    if (d.phi > 0.4) return ms_error(MS_ERR_INPUT, "bench dipole: volume fraction %g too high for random placement (at most 0.4)", d.phi);
#ifdef MS_HAVE_OPENMP
    if (d.threads > 0) omp_set_num_threads(d.threads);
    r->threads = omp_get_max_threads();
#else
    r->threads = 1;
#endif
    const double dia = 1e-3, a = 0.5 * dia;
    const double L = cbrt((double)d.n * (4.0 / 3.0) * M_PI * a * a * a / d.phi);
    ms_material_def mat;
    memset(&mat, 0, sizeof mat);
    strcpy(mat.name, "magnetite-like");
    mat.density = 2500; mat.youngs_modulus = 1e7; mat.poisson_ratio = 0.3; mat.restitution = 0.5; mat.friction = 0.5;
    mat.chi = d.chi;
    ms_world_def wd = ms_world_def_default();
    const double skin = 0.1 * dia;
    const bool periodic = L > 2.0 * (d.cutoff * dia + skin) * 1.05;
    for (int c = 0; c < 3; c++) { wd.lo[c] = 0.0; wd.hi[c] = L; wd.periodic[c] = periodic; wd.gravity[c] = 0.0; }
    wd.skin = skin;
    wd.nmaterials = 1; wd.materials = &mat;
    // dt = 0.2 Rayleigh times of the spheres
    double G = mat.youngs_modulus / (2.0 * (1.0 + mat.poisson_ratio));
    double tr = M_PI * a * sqrt(mat.density / G) / (0.1631 * mat.poisson_ratio + 0.8766);
    wd.dt = 0.2 * tr;
    ms_status st;
    ms_world* w = ms_world_create(&wd, &st);
    if (!w) return st;
    // under mpirun: distributed, the particles placed on rank 0 (they migrate at the first build)
    const bool dist = ms_parallel_active();
    if (dist && (st = ms_parallel_attach(w, 0)) != MS_OK) { ms_world_destroy(&w); return st; }
    gsl_rng* rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 12345);
    if (!dist || ms_parallel_rank() == 0) st = place(w, d.n, L, dia, periodic, d.move * dia / wd.dt, rng);
    st = ms_parallel_agree(st, true);
    if (dist) { // the other ranks hold no particle yet: the module needs the largest radius at attach
        double rm = w->rmax;
        ms_parallel_reduce(&rm, 1, 1);
        w->rmax = rm;
    }
    gsl_rng_free(rng);
    ms_field* field = NULL;
    ms_magnetic* mag = NULL;
    if (st == MS_OK) {
        const double H0[3] = {0.0, 0.0, 1e4};
        field = ms_field_uniform(H0);
        if (!field) st = ms_error(MS_ERR_NOMEM, "out of memory");
    }
    if (st == MS_OK) {
        ms_magnetic_def md = ms_magnetic_def_default();
        md.model = d.model;
        md.cutoff = d.cutoff;
        md.tol = 1e-6;
        md.taper = d.taper;
        md.near_field = d.near_field;
        md.fused_force = !d.separate_force;
        if (d.quadratic_predictor) md.predictor = 1;
        if (d.single_precision) md.precision = 1;
        md.active_set = d.active_set;
        st = ms_magnetic_attach(w, &md, field, &mag);
    }
    if (st == MS_OK) st = ms_world_step(w, 4); // lists, first full solve, warm-up
    ms_parallel_stats p0, p1;
    ms_parallel_stats_get(w, &p0);
    int64_t timed = 0;
    double best_step = INFINITY, best_dem = INFINITY, best_cyc = INFINITY, best_ten = INFINITY, best_for = INFINITY;
    double cyc_per_step = 0.0;
    int64_t builds = 0;
    for (int rep = 0; rep < d.repeats && st == MS_OK; rep++) {
        ms_magnetic_stats s0;
        ms_magnetic_stats_get(mag, &s0);
        double tc0 = mag->t.cycle, tt0 = mag->t.tensor, tf0 = mag->t.force;
        int64_t b0 = w->builds;
        double t0 = ms_wtime();
        st = ms_world_step(w, d.steps);
        double wall = ms_wtime() - t0;
        timed += d.steps;
        if (st != MS_OK) break;
        ms_magnetic_stats s1;
        ms_magnetic_stats_get(mag, &s1);
        builds += w->builds - b0;
        double steps = (double)(s1.steps - s0.steps);
        double cyc = (double)(s1.total_cycles - s0.total_cycles);
        double pairs = (double)s1.pairs;
        double per_step = (s1.seconds - s0.seconds) / steps;
        cyc_per_step = cyc / steps;
        if (per_step < best_step) best_step = per_step;
        if (wall / steps < best_dem) best_dem = wall / steps;
        double extra = cyc - steps; // cycles beyond the first (fused with the tensor pass)
        if (extra > 0) { double c = (mag->t.cycle - tc0) / extra / pairs; if (c < best_cyc) best_cyc = c; }
        double tt = (mag->t.tensor - tt0) / steps / pairs;
        if (tt < best_ten) best_ten = tt;
        double tf = (mag->t.force - tf0) / steps / pairs;
        if (tf < best_for) best_for = tf;
    }
    if (st == MS_OK) {
        ms_magnetic_stats s;
        ms_magnetic_stats_get(mag, &s);
        ms_world_stats ws;
        ms_world_stats_get(w, &ws); // collective under MPI
        ms_parallel_stats_get(w, &p1);
        double bytes = (p1.bytes_step + p1.bytes_rebuild + p1.bytes_moments) - (p0.bytes_step + p0.bytes_rebuild + p0.bytes_moments);
        ms_parallel_reduce(&bytes, 1, 0);
        r->ranks = p1.ranks;
        r->bytes_per_step = timed > 0 ? bytes / (double)timed : 0.0;
        const double ntot = (double)ws.particles;
        r->n = (int64_t)ws.particles;
        r->pairs_per_particle = (double)s.pairs / ntot;
        r->cycles_per_step = cyc_per_step;
        r->ns_per_pair = 1e9 * best_step / (double)s.pairs;
        r->ns_per_pair_cycle = isfinite(best_cyc) ? 1e9 * best_cyc : 0.0;
        r->ns_per_pair_tensor = 1e9 * best_ten;
        r->ns_per_pair_force = 1e9 * best_for;
        r->particle_steps_per_s = ntot / best_step;
        r->dem_particle_steps_per_s = ntot / best_dem;
        r->box = L;
        r->list_builds = builds;
        r->solves = s.steps;
        r->fused_made = mag->t.fused_passes;
        r->fused_used = mag->t.fused_used;
        r->sparse_passes = mag->sparse_passes;
        r->sparse_touched = mag->sparse_passes ? (double)mag->sparse_touched / (double)mag->sparse_passes : 0.0;
        r->sparse_skipped = mag->sparse_skipped;
        r->digest = ms_world_digest(w);
    }
    ms_world_destroy(&w);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&field);
    return st;
}
