// Particle insertion: size distributions (GSL random variates) and overlap-free random
// placement in a box or cylinder region, by count, by volume fraction or at a rate.
#include <gsl/gsl_randist.h>
#include <math.h>
#include <string.h>

#include "dem/world.h"

double dem_size_sample(const ms_size_def* s, gsl_rng* r)
{
    for (int tries = 0; tries < 10000; tries++) {
        double d;
        switch (s->dist) {
        case MS_SIZE_MONO: return s->diameter;
        case MS_SIZE_NORMAL: d = s->diameter + gsl_ran_gaussian(r, s->std); break;
        case MS_SIZE_LOGNORMAL: d = gsl_ran_lognormal(r, log(s->diameter), s->sigma); break;
        case MS_SIZE_ROSIN_RAMMLER: d = gsl_ran_weibull(r, s->diameter, s->spread); break;
        default: return NAN;
        }
        if (d <= 0) continue;
        if (s->min > 0 && d < s->min) continue;
        if (s->max > 0 && d > s->max) continue;
        return d;
    }
    return NAN;
}

// Probability density (unnormalised) of the diameter distribution at d > 0.
static double size_pdf(const ms_size_def* s, double d)
{
    switch (s->dist) {
    case MS_SIZE_NORMAL: { double z = (d - s->diameter) / s->std; return exp(-0.5 * z * z); }
    case MS_SIZE_LOGNORMAL: { double z = log(d / s->diameter) / s->sigma; return exp(-0.5 * z * z) / d; }
    case MS_SIZE_ROSIN_RAMMLER: { double x = d / s->diameter; return pow(x, s->spread - 1) * exp(-pow(x, s->spread)); }
    default: return 0;
    }
}

// E[d^3] of the sampled diameters: the distribution restricted to d > 0 and to [min, max] when
// clipped (dem_size_sample redraws outside), by composite Simpson quadrature of d^3 f(d) / f(d)
// over the support, which covers every part of it that matters: 6 std / 6 sigma / to
// P(D > d) = 1e-9 (dem_size_max). Mono and zero-width distributions: d^3.
double ms_size_mean_cube(const ms_size_def* s)
{
    const double d0 = s->diameter;
    if (s->dist == MS_SIZE_MONO || (s->dist == MS_SIZE_NORMAL && s->std <= 0) ||
        (s->dist == MS_SIZE_LOGNORMAL && s->sigma <= 0))
        return d0 * d0 * d0;
    double lo = 0, hi = dem_size_max(s);
    if (s->dist == MS_SIZE_NORMAL) lo = fmax(0.0, d0 - 6 * s->std);
    if (s->dist == MS_SIZE_LOGNORMAL) lo = d0 * exp(-6 * s->sigma);
    if (s->min > 0 && s->min > lo) lo = s->min;
    if (s->max > 0 && s->max < hi) hi = s->max;
    if (!(hi > lo)) return NAN;
    enum { N = 20000 }; // even
    const double h = (hi - lo) / N;
    double m0 = 0, m3 = 0;
    for (int i = 0; i <= N; i++) {
        double d = lo + i * h;
        double wgt = (i == 0 || i == N) ? 1 : (i % 2 ? 4 : 2);
        double f = d > 0 ? size_pdf(s, d) : 0;
        m0 += wgt * f;
        m3 += wgt * f * d * d * d;
    }
    return m0 > 0 ? m3 / m0 : NAN;
}

// A small diameter of the distribution (for the Rayleigh time): the clip or a low percentile.
double dem_size_min_estimate(const ms_size_def* s)
{
    double d = s->diameter;
    switch (s->dist) {
    case MS_SIZE_MONO: return d;
    case MS_SIZE_NORMAL: d = s->diameter - 3 * s->std; if (d < 0.1 * s->diameter) d = 0.1 * s->diameter; break;
    case MS_SIZE_LOGNORMAL: d = s->diameter * exp(-3 * s->sigma); break;
    case MS_SIZE_ROSIN_RAMMLER: d = s->diameter * pow(-log1p(-1e-3), 1.0 / s->spread); break;
    }
    if (s->min > 0 && d < s->min) d = s->min;
    return d;
}

double dem_size_max(const ms_size_def* s)
{
    if (s->dist == MS_SIZE_MONO) return s->diameter;
    if (s->max > 0) return s->max;
    switch (s->dist) {
    case MS_SIZE_NORMAL: return s->diameter + 6 * s->std;
    case MS_SIZE_LOGNORMAL: return s->diameter * exp(6 * s->sigma);
    case MS_SIZE_ROSIN_RAMMLER: return s->diameter * pow(log(1e9), 1.0 / s->spread);
    default: return s->diameter;
    }
}

ms_status dem_size_check(const ms_size_def* s)
{
    if (!(s->diameter > 0)) return ms_error(MS_ERR_INPUT, "diameter must be > 0");
    if (s->dist == MS_SIZE_NORMAL && !(s->std >= 0)) return ms_error(MS_ERR_INPUT, "std must be >= 0");
    if (s->dist == MS_SIZE_LOGNORMAL && !(s->sigma >= 0)) return ms_error(MS_ERR_INPUT, "sigma must be >= 0");
    if (s->dist == MS_SIZE_ROSIN_RAMMLER && !(s->spread > 0)) return ms_error(MS_ERR_INPUT, "spread must be > 0");
    if (s->min > 0 && s->max > 0 && s->min >= s->max) return ms_error(MS_ERR_INPUT, "min must be < max");
    return MS_OK;
}

static double region_volume(const ms_region_def* g)
{
    if (g->type == MS_REGION_BOX) return (g->hi[0] - g->lo[0]) * (g->hi[1] - g->lo[1]) * (g->hi[2] - g->lo[2]);
    return M_PI * g->radius * g->radius * g->length;
}

static void region_bbox(const ms_region_def* g, double lo[3], double hi[3])
{
    if (g->type == MS_REGION_BOX) { memcpy(lo, g->lo, 24); memcpy(hi, g->hi, 24); return; }
    double al = sqrt(g->axis[0] * g->axis[0] + g->axis[1] * g->axis[1] + g->axis[2] * g->axis[2]);
    for (int c = 0; c < 3; c++) {
        double a = g->axis[c] / al;
        double ext = 0.5 * g->length * fabs(a) + g->radius * sqrt(fmax(0.0, 1.0 - a * a));
        lo[c] = g->center[c] - ext; hi[c] = g->center[c] + ext;
    }
}

// Uniform point in the region shrunk by r (so that the whole sphere lies inside). false if none fits.
static bool region_sample(const ms_region_def* g, double r, gsl_rng* rng, double x[3])
{
    if (g->type == MS_REGION_BOX) {
        for (int c = 0; c < 3; c++) {
            double a = g->lo[c] + r, b = g->hi[c] - r;
            if (a > b) return false;
            x[c] = a + (b - a) * gsl_rng_uniform(rng);
        }
        return true;
    }
    double R = g->radius - r, h = 0.5 * g->length - r;
    if (R < 0 || h < 0) return false;
    double al = sqrt(g->axis[0] * g->axis[0] + g->axis[1] * g->axis[1] + g->axis[2] * g->axis[2]);
    double a[3] = {g->axis[0] / al, g->axis[1] / al, g->axis[2] / al};
    double e[3] = {fabs(a[0]) < 0.9 ? 1 : 0, fabs(a[0]) < 0.9 ? 0 : 1, 0};
    double ea = e[0] * a[0] + e[1] * a[1] + e[2] * a[2];
    double u[3] = {e[0] - ea * a[0], e[1] - ea * a[1], e[2] - ea * a[2]};
    double ul = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    u[0] /= ul; u[1] /= ul; u[2] /= ul;
    double vv[3] = {a[1] * u[2] - a[2] * u[1], a[2] * u[0] - a[0] * u[2], a[0] * u[1] - a[1] * u[0]};
    double rho = R * sqrt(gsl_rng_uniform(rng)), phi = 2 * M_PI * gsl_rng_uniform(rng);
    double t = -h + 2 * h * gsl_rng_uniform(rng);
    for (int c = 0; c < 3; c++) x[c] = g->center[c] + t * a[c] + rho * (cos(phi) * u[c] + sin(phi) * vv[c]);
    return true;
}

// Spatial hash of sphere centres for overlap checks during placement.
typedef struct place_grid {
    double cs;
    size_t mask;
    int64_t* head;
    int64_t* next;
    double* x; double* r;
    size_t n, cap;
} place_grid;

static inline size_t cell_hash(int64_t ix, int64_t iy, int64_t iz, size_t mask)
{
    uint64_t h = (uint64_t)ix * 73856093ULL ^ (uint64_t)iy * 19349663ULL ^ (uint64_t)iz * 83492791ULL;
    h ^= h >> 29; h *= 0xbf58476d1ce4e5b9ULL; h ^= h >> 32;
    return (size_t)(h & mask);
}

static ms_status pg_add(place_grid* g, const double x[3], double r)
{
    if (g->n == g->cap) {
        size_t nc = g->cap ? 2 * g->cap : 1024;
        int64_t* nn = ms_realloc(g->next, 8 * g->cap, 8 * nc);
        if (!nn) return ms_error(MS_ERR_NOMEM, "out of memory (insertion)");
        g->next = nn;
        double* nx = ms_realloc(g->x, 24 * g->cap, 24 * nc);
        if (!nx) return ms_error(MS_ERR_NOMEM, "out of memory (insertion)");
        g->x = nx;
        double* nr = ms_realloc(g->r, 8 * g->cap, 8 * nc);
        if (!nr) return ms_error(MS_ERR_NOMEM, "out of memory (insertion)");
        g->r = nr;
        g->cap = nc;
    }
    size_t k = g->n++;
    memcpy(&g->x[3 * k], x, 24);
    g->r[k] = r;
    size_t h = cell_hash((int64_t)floor(x[0] / g->cs), (int64_t)floor(x[1] / g->cs), (int64_t)floor(x[2] / g->cs), g->mask);
    g->next[k] = g->head[h];
    g->head[h] = (int64_t)k;
    return MS_OK;
}

static bool pg_free_at(const place_grid* g, const double x[3], double r)
{
    int64_t cx = (int64_t)floor(x[0] / g->cs), cy = (int64_t)floor(x[1] / g->cs), cz = (int64_t)floor(x[2] / g->cs);
    for (int64_t dz = -1; dz <= 1; dz++)
        for (int64_t dy = -1; dy <= 1; dy++)
            for (int64_t dx = -1; dx <= 1; dx++) {
                size_t h = cell_hash(cx + dx, cy + dy, cz + dz, g->mask);
                for (int64_t k = g->head[h]; k >= 0; k = g->next[k]) {
                    double a = g->x[3 * k] - x[0], b = g->x[3 * k + 1] - x[1], c = g->x[3 * k + 2] - x[2];
                    double s = g->r[k] + r;
                    if (a * a + b * b + c * c < s * s) return false;
                }
            }
    return true;
}

static bool clear_of_walls(const ms_world* w, const double x[3], double r)
{
    for (int q = 0; q < w->nwalls; q++) {
        double d, nv[3];
        if (dem_wall_distance(&w->walls[q], x, &d, nv) && d < r) return false;
    }
    for (int c = 0; c < 3; c++)
        if (!w->def.periodic[c] && (x[c] - r < w->def.lo[c] || x[c] + r > w->def.hi[c])) return false;
    return true;
}

// count >= 0: that many particles; count < 0: particles up to a solid volume target_volume, m^3
// (metered: while the placed volume is below it, so it ends in [target, target + one particle);
// else: stop before the particle that would overshoot it by more than half its volume).
static ms_status insert_batch(ms_world* w, int si, int64_t count, double target_volume, bool metered, bool strict,
                              int64_t* placed_out, double* volume_out)
{
    const ms_particle_set_def* s = &w->sets[si];
    const ms_insert_def* ins = &s->insert;
    const ms_material_def* mt = &w->materials[s->material];
    double blo[3], bhi[3];
    region_bbox(&ins->region, blo, bhi);
    double dmax = dem_size_max(&s->size);
    double cs = fmax(2.0 * w->rmax, dmax);
    place_grid g = {0};
    g.cs = cs;
    size_t hs = 1024;
    size_t expect = (size_t)(count > 0 ? count : 0) + w->p.n + w->nplaced;
    while (hs < 2 * expect) hs <<= 1;
    g.mask = hs - 1;
    g.head = ms_alloc(8 * hs);
    if (!g.head) return ms_error(MS_ERR_NOMEM, "out of memory (insertion)");
    for (size_t k = 0; k < hs; k++) g.head[k] = -1;
    ms_status st = MS_OK;
    // existing particles near the region (with periodic images)
    for (size_t i = 0; i < w->p.n && st == MS_OK; i++) {
        const double* xi = &w->p.x[3 * i];
        bool near = true;
        for (int c = 0; c < 3; c++)
            if (!w->def.periodic[c] && (xi[c] < blo[c] - 2 * cs || xi[c] > bhi[c] + 2 * cs)) near = false;
        if (near) st = pg_add(&g, xi, w->p.radius[i]);
    }
    // the first insertion of a distributed world: the particles placed so far, not in the
    // store (the sets before this one; ordered_insert, src/dem/ordered.c)
    for (size_t i = 0; i < w->nplaced && st == MS_OK; i++) {
        const double* xi = w->placed[i].x;
        bool near = true;
        for (int c = 0; c < 3; c++)
            if (!w->def.periodic[c] && (xi[c] < blo[c] - 2 * cs || xi[c] > bhi[c] + 2 * cs)) near = false;
        if (near) st = pg_add(&g, xi, w->placed[i].r);
    }
    // under MPI: the other ranks' particles (ordered_insert, src/dem/ordered.c)
    for (size_t i = 0; i < w->ins_n && st == MS_OK; i++) {
        const double* xi = &w->ins_x[3 * i];
        bool near = true;
        for (int c = 0; c < 3; c++)
            if (!w->def.periodic[c] && (xi[c] < blo[c] - 2 * cs || xi[c] > bhi[c] + 2 * cs)) near = false;
        if (near) st = pg_add(&g, xi, w->ins_r[i]);
    }
    int64_t placed = 0;
    double vol = 0.0;
    int max_att = ins->max_attempts > 0 ? ins->max_attempts : 1000;
    for (int64_t k = 0; st == MS_OK; k++) {
        if (count >= 0 && k >= count) break;
        if (count < 0 && metered && vol >= target_volume) break;
        double d = dem_size_sample(&s->size, w->rng);
        if (!(d > 0)) { st = ms_error(MS_ERR_INPUT, "particle set '%s': the size distribution yields no diameter inside [min, max]", s->name); break; }
        double r = 0.5 * d, v = M_PI / 6.0 * d * d * d;
        if (count < 0 && !metered && vol + 0.5 * v > target_volume) break;
        bool ok = false;
        double x[3];
        for (int a = 0; a < max_att && !ok; a++) {
            if (!region_sample(&ins->region, r, w->rng, x)) break;
            if (!clear_of_walls(w, x, r)) continue;
            ok = pg_free_at(&g, x, r);
            // periodic images of the candidate
            for (int c = 0; c < 3 && ok; c++) {
                if (!w->def.periodic[c]) continue;
                double L = w->def.hi[c] - w->def.lo[c];
                double y[3] = {x[0], x[1], x[2]};
                if (x[c] - w->def.lo[c] < 2 * cs) { y[c] = x[c] + L; ok = pg_free_at(&g, y, r); }
                if (ok && w->def.hi[c] - x[c] < 2 * cs) { y[c] = x[c] - L; ok = pg_free_at(&g, y, r); }
            }
        }
        if (!ok) {
            if (strict) {
                double region_v = region_volume(&ins->region);
                st = ms_error(MS_ERR_INPUT,
                              "particle set '%s': could place only %lld particles (solid fraction %.3f of the insertion region) "
                              "before a particle found no free spot in %d attempts; random placement jams near 0.3-0.35: "
                              "enlarge the region, lower the count or fraction, or use rate insertion",
                              s->name, (long long)placed, vol / region_v, max_att);
            }
            break;
        }
        st = pg_add(&g, x, r);
        if (st != MS_OK) break;
        int64_t id;
        st = dem_add_particle(w, x, ins->velocity, (double[3]){0, 0, 0}, r, s->material, si, &id);
        placed++;
        vol += v;
        (void)mt;
    }
    ms_free(g.head, 8 * hs); ms_free(g.next, 8 * g.cap); ms_free(g.x, 24 * g.cap); ms_free(g.r, 8 * g.cap);
    *placed_out = placed;
    if (volume_out) *volume_out = vol;
    return st;
}

ms_status dem_insert_due(ms_world* w)
{
    const double eps = 1e-9 * w->def.dt;
    for (int si = 0; si < w->nsets; si++) {
        dem_set_state* ss = &w->set_state[si];
        const ms_insert_def* ins = &w->sets[si].insert;
        if (ss->done || w->time + eps < ins->t_start) continue;
        int64_t placed = 0;
        if (ins->mode == MS_INSERT_COUNT) {
            MS_TRY(insert_batch(w, si, ins->count, 0, false, true, &placed, NULL));
            ss->done = true;
        } else if (ins->mode == MS_INSERT_FRACTION) {
            MS_TRY(insert_batch(w, si, -1, ins->fraction * region_volume(&ins->region), false, true, &placed, NULL));
            ss->done = true;
        } else {
            if (ins->t_stop > 0 && w->time + eps >= ins->t_stop) { ss->done = true; continue; }
            if (ss->next_time == 0 && ins->t_start > 0) ss->next_time = ins->t_start;
            if (w->time + eps < ss->next_time) continue;
            double iv = ins->interval > 0 ? ins->interval : 100 * w->def.dt;
            if (ins->mass_flow > 0) { // metered by mass: accum is the mass owed, kg (may be < 0: delivered ahead)
                const double rho = w->materials[w->sets[si].material].density;
                ss->accum += ins->mass_flow * iv;
                if (ss->accum > 0) {
                    double vol = 0;
                    MS_TRY(insert_batch(w, si, -1, ss->accum / rho, true, false, &placed, &vol));
                    if (vol < ss->accum / rho)
                        ms_log(MS_LOG_WARN, "t = %.6g s: particle set '%s' inserted %.4g of %.4g kg (region full); the rest is carried over",
                               w->time, w->sets[si].name, rho * vol, ss->accum);
                    ss->accum -= rho * vol;
                }
                ss->next_time += iv;
                if (ss->next_time <= w->time) ss->next_time = w->time + iv;
                ss->inserted += placed;
                continue;
            }
            ss->accum += ins->rate * iv;
            int64_t want = (int64_t)floor(ss->accum);
            if (want > 0) {
                MS_TRY(insert_batch(w, si, want, 0, false, false, &placed, NULL));
                ss->accum -= (double)placed;
                if (placed < want)
                    ms_log(MS_LOG_WARN, "t = %.6g s: particle set '%s' inserted %lld of %lld particles (region full); the rest are carried over",
                           w->time, w->sets[si].name, (long long)placed, (long long)want);
            }
            ss->next_time += iv;
            if (ss->next_time <= w->time) ss->next_time = w->time + iv;
        }
        ss->inserted += placed;
    }
    return MS_OK;
}
