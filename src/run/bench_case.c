// `magsep bench case`: a case file's coupled step, timed (bench/README.md, "case").
//
// The set-up of ms_run() without its output: the FEM field (if the case has a `fem:` section),
// the magnetic module, the fluid, the insertion at t = 0; then the case is stepped untimed up
// to the start time, and S steps are timed one by one. Per timed step the interacting magnetic
// pairs (each once), the magnetic candidates, the cycles, the particles and the magnetic
// module's wall time are summed, so that
//   pairs_per_particle = sum pairs / sum particles,
//   ns_per_pair_step   = magnetic seconds / sum pairs,
//   particle_steps_per_s = sum particles / wall time of the steps (fluid, DEM, magnetics).
// The stepping is the same as ms_run()'s (ms_fluid_world_step, which is ms_world_step without a
// fluid solver), so the counts equal those of a normal run's timeseries.csv over the same steps.
#include <math.h>
#include <string.h>
#include <time.h>

#ifdef MS_HAVE_OPENMP
#include <omp.h>
#endif

#include "magsep/fem.h"
#include "field/field.h"
#include "magsep/fluid.h"
#include "magsep/io.h"
#include "magsep/magnetic.h"
#include "magsep/parallel.h"
#include "case/case_magnetic.h"

/// Processor time of the process, s (all threads).
static double cpu_time(void)
{
    struct timespec ts;
    return clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts) == 0 ? (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec : 0.0;
}

ms_status ms_bench_case(const ms_case* c, const ms_bench_case_def* d, ms_bench_case_result* r)
{
    memset(r, 0, sizeof *r);
    if (d->steps < 1) return ms_error(MS_ERR_INPUT, "bench case: steps = %lld, allowed: >= 1", (long long)d->steps);
    if (!(d->start >= 0.0)) return ms_error(MS_ERR_INPUT, "bench case: start = %g s, allowed: >= 0", d->start);
    int threads = 1;
#ifdef MS_HAVE_OPENMP
    if (d->threads > 0) omp_set_num_threads(d->threads);
    threads = omp_get_max_threads();
#endif
    r->threads = threads;
    ms_status st;
    ms_world_def wd = c->world;
    if (d->parallel_min_particles >= 0) wd.parallel_min_particles = (size_t)d->parallel_min_particles;
    ms_world* w = ms_world_create(&wd, &st);
    if (!w) return st;
    ms_magnetic* mag = NULL;
    ms_fluid* fl = NULL;
    ms_fem_result* fem = NULL;
    ms_field* fem_map = NULL;
    double t0 = ms_wtime();
    if (c->fem) {
        st = ms_fem_solve(c->fem, &fem);
        if (st == MS_OK) st = ms_fem_result_field(fem, &fem_map);
        if (st != MS_OK) goto out;
    }
    if (c->magnetic && c->magnetic->enabled) {
        st = ms_magnetic_attach(w, &c->magnetic->def, fem_map ? fem_map : c->magnetic->field, &mag);
        if (st != MS_OK) goto out;
    }
    st = ms_fluid_attach(w, &c->fluid, &fl);
    if (st == MS_OK) st = ms_world_step(w, 0); // insertion at t = 0 and the first force evaluation
    if (st != MS_OK) goto out;
    {
        const double dt = c->world.dt;
        const int64_t pre = (int64_t)ceil(d->start / dt - 1e-6); // as ms_run() counts steps in time
        if (pre > 0) st = ms_fluid_world_step(fl, w, pre);
        if (st != MS_OK) goto out;
    }
    r->setup_seconds = ms_wtime() - t0;
    ms_magnetic_stats m0, m1;
    ms_world_stats ws0, ws;
    ms_magnetic_stats_get(mag, &m0);
    ms_world_stats_get(w, &ws0);
    double sum_particles = 0, sum_pairs = 0, sum_cand = 0, wall = 0, chg_max = 0;
    ms_par_reset(); // the thread-use record of the timed steps only
    double cpu = 0;
    for (int64_t s = 0; s < d->steps; s++) {
        const double ta = ms_wtime(), ca = cpu_time();
        st = ms_fluid_world_step(fl, w, 1);
        cpu += cpu_time() - ca; // the step only: the statistics below (energies, pair counts) are the bench's, not the run's
        wall += ms_wtime() - ta;
        if (st != MS_OK) goto out;
        ms_world_stats_get(w, &ws);
        ms_magnetic_stats_get(mag, &m1);
        sum_particles += (double)ws.particles;
        sum_pairs += (double)m1.pairs;
        sum_cand += (double)m1.candidates;
        if (m1.interaction_steps > m0.interaction_steps && m1.interaction_change > chg_max) chg_max = m1.interaction_change;
    }
    r->cpu_seconds = cpu;
    for (int k = 0; k < MS_PAR_NREGIONS; k++) { // regions per step; all runs of a region count as on a team once any ran on one (its record is the largest team)
        const double runs = (double)ms_par_region_runs((ms_par_region)k) / (double)d->steps;
        r->regions_per_step += runs;
        if (ms_par_threads_used((ms_par_region)k) > 1) r->parallel_regions_per_step += runs;
    }
    r->steps = d->steps;
    r->particles = ws.particles;
    r->seconds = wall;
    r->magnetic_seconds = m1.seconds - m0.seconds;
    r->pairs_per_particle = sum_particles > 0 ? sum_pairs / sum_particles : 0.0;
    r->candidates_per_pair = sum_pairs > 0 ? sum_cand / sum_pairs : 0.0;
    r->cycles_per_step = (double)(m1.total_cycles - m0.total_cycles) / (double)d->steps;
    r->ns_per_pair_step = sum_pairs > 0 ? 1e9 * r->magnetic_seconds / sum_pairs : 0.0;
    r->particle_steps_per_s = wall > 0 ? sum_particles / wall : 0.0;
    r->list_builds = ws.list_builds - ws0.list_builds;
    r->mean_particles = sum_particles / (double)d->steps;
    r->interaction_steps = m1.interaction_steps - m0.interaction_steps;
    r->interaction_every = m1.interaction_every;
    r->interaction_change_max = chg_max;
    r->interaction_change_mean = r->interaction_steps > 0 ? (m1.interaction_change_sum - m0.interaction_change_sum) / (double)r->interaction_steps : 0.0;
    r->digest = ms_world_digest(w);
out:
    ms_world_destroy(&w); // first: the world calls the fluid and the magnetic module
    ms_fluid_destroy(&fl);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&fem_map);
    ms_fem_result_destroy(&fem);
    return st;
}
