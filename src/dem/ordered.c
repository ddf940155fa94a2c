// The ORDERED mode of the particle world, used when the world is distributed over MPI ranks
// (src/parallel). Results must not depend on how the particles are split among the ranks, so:
//   - neighbour lists are FULL lists: every owned particle i lists every partner j (owned or
//     ghost) within the cut, sorted by the partner's id;
//   - the force, torque and field of i are computed from i's side (x_j - x_i, v_i - v_j) and
//     summed over its partners in that id order, then over the walls in wall order;
//   - the tangential spring of a contact is DIRECTED: i keeps its own copy (i relative to j),
//     keyed (id_i, id_j), integrated from i's side; it migrates with i;
//   - every decision that changes the state (list rebuild, blow-up, convergence) is taken from
//     quantities reduced over all ranks (max or sum of integer-valued counts).
// Each pair is thus evaluated twice (once by each member) and Newton's third law holds to
// round-off instead of exactly; in exchange a particle's force is a function of the particle
// and its neighbours only, bitwise the same on any number of ranks and threads.
// A serial world never enters this mode; its results are unchanged.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dem/world.h"

ms_status dem_reduce(ms_world* w, double* v, int k, int op)
{
    if (!w->ordered || !w->par_ops) return MS_OK;
    return w->par_ops->reduce(w, v, k, op);
}

// ---------------------------------------------------------------------------------------------
// (owner id, partner id) -> spring, open addressing.
typedef struct okey { int64_t a, b; const double* h; } okey;
typedef struct otable { okey* e; size_t mask, bytes; } otable;

static inline size_t oslot(int64_t a, int64_t b, size_t mask)
{
    uint64_t x = (uint64_t)a * 0x9E3779B97F4A7C15ULL ^ ((uint64_t)b + 0x632BE59BD9B4E019ULL);
    x ^= x >> 33; x *= 0xff51afd7ed558ccdULL; x ^= x >> 33;
    return (size_t)(x & mask);
}
static ms_status otable_init(otable* t, size_t count)
{
    size_t cap = 16;
    while (cap < 2 * count + 16) cap <<= 1;
    t->bytes = cap * sizeof(okey);
    t->e = ms_alloc(t->bytes);
    if (!t->e) return ms_error(MS_ERR_NOMEM, "out of memory (contact history table)");
    for (size_t i = 0; i < cap; i++) t->e[i].h = NULL;
    t->mask = cap - 1;
    return MS_OK;
}
static void otable_put(otable* t, int64_t a, int64_t b, const double* h)
{
    size_t s = oslot(a, b, t->mask);
    while (t->e[s].h) {
        if (t->e[s].a == a && t->e[s].b == b) return; // keep the first
        s = (s + 1) & t->mask;
    }
    t->e[s].a = a; t->e[s].b = b; t->e[s].h = h;
}
static const double* otable_get(const otable* t, int64_t a, int64_t b)
{
    size_t s = oslot(a, b, t->mask);
    while (t->e[s].h) {
        if (t->e[s].a == a && t->e[s].b == b) return t->e[s].h;
        s = (s + 1) & t->mask;
    }
    return NULL;
}
static void otable_free(otable* t) { ms_free(t->e, t->bytes); t->e = NULL; }

static inline bool nz3(const double* h) { return h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0; }

static ms_status ohist_reserve(ms_world* w, size_t need)
{
    if (need <= w->ohist_cap) return MS_OK;
    size_t nc = need + need / 2 + 64;
    dem_hist_rec* q = ms_realloc(w->ohist, sizeof(dem_hist_rec) * w->ohist_cap, sizeof(dem_hist_rec) * nc);
    if (!q) return ms_error(MS_ERR_NOMEM, "out of memory (contact history)");
    w->ohist = q;
    w->ohist_cap = nc;
    return MS_OK;
}

// Directed records of the current lists (or of a checkpoint read since) into w->ohist:
// particle records (owner, partner) first, then wall records (owner, wall).
static ms_status collect_history(ms_world* w)
{
    const dem_particles* p = &w->p;
    w->nohist = w->nowhist = 0;
    if (w->pending_hist) {
        // A checkpoint may hold each pair once (serial runs: first member only): add the
        // reverse record (b, a, -h) where it is missing.
        size_t np = w->npending_hist, nw = w->npending_whist;
        MS_TRY(ohist_reserve(w, 2 * np + nw));
        otable t = {0};
        MS_TRY(otable_init(&t, np));
        for (size_t k = 0; k < np; k++) otable_put(&t, w->pending_hist[k].a, w->pending_hist[k].b, w->pending_hist[k].h);
        size_t c = 0;
        for (size_t k = 0; k < np; k++) {
            const dem_hist_rec* r = &w->pending_hist[k];
            w->ohist[c++] = *r;
            if (!otable_get(&t, r->b, r->a)) w->ohist[c++] = (dem_hist_rec){r->b, r->a, {-r->h[0], -r->h[1], -r->h[2]}};
        }
        otable_free(&t);
        w->nohist = c;
        for (size_t k = 0; k < nw; k++) w->ohist[c++] = w->pending_hist[np + k];
        w->nowhist = nw;
        ms_free(w->pending_hist, 0);
        w->pending_hist = NULL;
        w->npending_hist = w->npending_whist = 0;
        return MS_OK;
    }
    if (!w->oc.start || w->n_built == 0) return MS_OK;
    const size_t nb = w->n_built < p->n ? w->n_built : p->n;
    size_t cnt = 0;
    for (size_t i = 0; i < nb; i++)
        for (int64_t k = w->oc.start[i]; k < w->oc.start[i + 1]; k++) cnt += nz3(&w->oc.hist[3 * k]);
    size_t wc = 0;
    for (size_t i = 0; i < nb && w->wpairs.start; i++)
        for (int64_t k = w->wpairs.start[i]; k < w->wpairs.start[i + 1]; k++) wc += nz3(&w->wpairs.hist[3 * k]);
    MS_TRY(ohist_reserve(w, cnt + wc));
    size_t c = 0;
    for (size_t i = 0; i < nb; i++)
        for (int64_t k = w->oc.start[i]; k < w->oc.start[i + 1]; k++) {
            const double* h = &w->oc.hist[3 * k];
            if (nz3(h)) w->ohist[c++] = (dem_hist_rec){p->id[i], w->oc.jid_cache ? w->oc.jid_cache[k] : -1, {h[0], h[1], h[2]}};
        }
    w->nohist = c;
    for (size_t i = 0; i < nb && w->wpairs.start; i++)
        for (int64_t k = w->wpairs.start[i]; k < w->wpairs.start[i + 1]; k++) {
            const double* h = &w->wpairs.hist[3 * k];
            if (nz3(h)) w->ohist[c++] = (dem_hist_rec){p->id[i], w->wpairs.wall[k], {h[0], h[1], h[2]}};
        }
    w->nowhist = wc;
    return MS_OK;
}

static int rec_cmp(const void* x, const void* y)
{
    const dem_hist_rec* a = x; const dem_hist_rec* b = y;
    if (a->a != b->a) return a->a < b->a ? -1 : 1;
    return a->b < b->b ? -1 : (a->b > b->b);
}

ms_status dem_ordered_history(const ms_world* w, dem_hist_rec** out, size_t* npair, size_t* nwall)
{
    // collect into a scratch copy of the world's record buffer (the world itself is unchanged)
    ms_world tmp = *w;
    tmp.ohist = NULL; tmp.ohist_cap = 0;
    if (w->pending_hist) { // keep the world's pending records: collect from a copy
        size_t nh = w->npending_hist + w->npending_whist;
        tmp.pending_hist = ms_alloc(sizeof(dem_hist_rec) * (nh + 1));
        if (!tmp.pending_hist) return ms_error(MS_ERR_NOMEM, "out of memory (contact history)");
        memcpy(tmp.pending_hist, w->pending_hist, sizeof(dem_hist_rec) * nh);
    }
    ms_status st = collect_history(&tmp);
    ms_free(tmp.pending_hist, 0);
    if (st != MS_OK) { ms_free(tmp.ohist, 0); return st; }
    if (tmp.nohist) qsort(tmp.ohist, tmp.nohist, sizeof(dem_hist_rec), rec_cmp);
    if (tmp.nowhist) qsort(tmp.ohist + tmp.nohist, tmp.nowhist, sizeof(dem_hist_rec), rec_cmp);
    if (!tmp.ohist) tmp.ohist = ms_alloc(sizeof(dem_hist_rec));
    *out = tmp.ohist;
    *npair = tmp.nohist;
    *nwall = tmp.nowhist;
    return MS_OK;
}

// ---------------------------------------------------------------------------------------------
// Full lists.

#define OGROW(ptr, type, capv, need)                                                         \
    do {                                                                                     \
        if ((need) > (capv)) {                                                               \
            size_t nc_ = (need) + (need) / 2 + 16;                                           \
            type* q_ = ms_realloc(ptr, sizeof(type) * (capv), sizeof(type) * nc_);           \
            if (!q_) return ms_error(MS_ERR_NOMEM, "out of memory (neighbour list)");        \
            ptr = q_; capv = nc_;                                                            \
        }                                                                                    \
    } while (0)

// One pass over the grid: pass 0 counts into start[i + 1], pass 1 fills j from start[i] and
// sorts each row by partner id. range <= 0: contact cut r_i + r_j + skin, else range + skin.
static void full_pass(const ms_world* w, const dem_grid* g, double range, int pass, int64_t* start, int64_t* jout)
{
    const dem_particles* p = &w->p;
    const size_t n = p->n;
    const double skin = w->skin;
    const double* x = p->x;
    const double* rad = p->radius;
    const int64_t* id = p->id;
    const double rcut2 = (range + skin) * (range + skin);
#pragma omp parallel for schedule(dynamic, 256) if (DEM_PAR(w, n))
    for (size_t i = 0; i < n; i++) {
        MS_PAR_NOTE(DEM_ORDERED_LIST, i == 0);
        int64_t c = g->cof[i];
        int cx = (int)(c % g->nc[0]), cy = (int)((c / g->nc[0]) % g->nc[1]), cz = (int)(c / ((int64_t)g->nc[0] * g->nc[1]));
        int64_t cnt = 0, pos = pass ? start[i] : 0;
        for (int dz = -1; dz <= 1; dz++) {
            int z = cz + dz;
            if (z < 0 || z >= g->nc[2]) continue;
            for (int dy = -1; dy <= 1; dy++) {
                int y = cy + dy;
                if (y < 0 || y >= g->nc[1]) continue;
                for (int dx = -1; dx <= 1; dx++) {
                    int xx = cx + dx;
                    if (xx < 0 || xx >= g->nc[0]) continue;
                    int64_t cc = ((int64_t)z * g->nc[1] + y) * g->nc[0] + xx;
                    for (int64_t q = g->start[cc]; q < g->start[cc + 1]; q++) {
                        size_t k = (size_t)g->idx[q];
                        if (id[k] == id[i]) continue; // itself or its own periodic image
                        double d0 = x[3 * k] - x[3 * i], d1 = x[3 * k + 1] - x[3 * i + 1], d2 = x[3 * k + 2] - x[3 * i + 2];
                        double dd = d0 * d0 + d1 * d1 + d2 * d2;
                        double cut2 = rcut2;
                        if (range <= 0) { double cut = rad[i] + rad[k] + skin; cut2 = cut * cut; }
                        if (dd < cut2) {
                            if (pass) jout[pos++] = (int64_t)k;
                            cnt++;
                        }
                    }
                }
            }
        }
        if (!pass) start[i + 1] = cnt;
        else { // insertion sort of the row by partner id (rows are short)
            int64_t* r = &jout[start[i]];
            for (int64_t a = 1; a < cnt; a++) {
                int64_t v = r[a], b = a - 1;
                while (b >= 0 && id[r[b]] > id[v]) { r[b + 1] = r[b]; b--; }
                r[b + 1] = v;
            }
        }
    }
}

static ms_status full_list_build(ms_world* w, dem_grid* g, double range, dem_full_list* L, bool hist)
{
    const size_t n = w->p.n;
    OGROW(L->start, int64_t, L->start_cap, n + 1);
    full_pass(w, g, range, 0, L->start, NULL);
    L->start[0] = 0;
    for (size_t i = 0; i < n; i++) L->start[i + 1] += L->start[i];
    size_t ne = (size_t)L->start[n];
    if (ne + 1 > L->cap) {
        size_t nc = ne + ne / 2 + 64;
        int64_t* q = ms_realloc(L->j, sizeof(int64_t) * L->cap, sizeof(int64_t) * nc);
        if (!q) return ms_error(MS_ERR_NOMEM, "out of memory (neighbour list)");
        L->j = q;
        if (hist) {
            double* h = ms_realloc(L->hist, sizeof(double) * 3 * L->cap, sizeof(double) * 3 * nc);
            if (!h) return ms_error(MS_ERR_NOMEM, "out of memory (neighbour list)");
            L->hist = h;
            int64_t* ji = ms_realloc(L->jid_cache, sizeof(int64_t) * L->cap, sizeof(int64_t) * nc);
            if (!ji) return ms_error(MS_ERR_NOMEM, "out of memory (neighbour list)");
            L->jid_cache = ji;
        }
        L->cap = nc;
    }
    full_pass(w, g, range, 1, L->start, L->j);
    L->n = ne;
    return MS_OK;
}

ms_status dem_ordered_build(ms_world* w)
{
    dem_particles* p = &w->p;
    dem_wall_pairs* W = &w->wpairs;
    // Replicated scalars that a particle added by hand on one rank changes there only: the
    // largest radius (halo, cells, skin), the next id and the insertion count.
    double rq[3] = {w->rmax, (double)w->next_id, (double)w->inserted};
    MS_TRY(dem_reduce(w, rq, 3, 1));
    w->rmax = rq[0]; w->next_id = (int64_t)rq[1]; w->inserted = (int64_t)rq[2];
    if (w->skin <= 0) w->skin = w->rmax > 0 ? 0.2 * w->rmax : 1e-6;
    MS_TRY(collect_history(w));
    dem_particles_compact(w);
    p->ng = 0;
    dem_wrap_periodic(w);
    double halo = 2.0 * w->rmax;
    if (w->range > halo) halo = w->range;
    halo += w->skin;
    for (int d = 0; d < 3; d++)
        if (w->def.periodic[d] && w->def.hi[d] - w->def.lo[d] <= 2.0 * halo)
            return ms_error(MS_ERR_INPUT,
                            "periodic length %g m along %c is too small for the neighbour range %g m "
                            "(need more than twice the range: 2 x (largest diameter or interaction range + skin))",
                            w->def.hi[d] - w->def.lo[d], "xyz"[d], halo);
    // migration, re-sorting and ghosts (other ranks' particles and periodic images)
    MS_TRY(w->par_ops->exchange(w, halo));
    const size_t n = p->n, m = p->n + p->ng;

    MS_TRY(dem_grid_build(p->x, m, 2.0 * w->rmax + w->skin, &w->grid));
    MS_TRY(full_list_build(w, &w->grid, 0.0, &w->oc, true));
    if (w->range > 0) {
        MS_TRY(dem_grid_build(p->x, m, w->range + w->skin, &w->rgrid));
        MS_TRY(full_list_build(w, &w->rgrid, w->range, &w->orr, false));
    } else w->orr.n = 0;

    // carry the directed springs
    otable ht = {0}, wt = {0};
    MS_TRY(otable_init(&ht, w->nohist));
    ms_status st = otable_init(&wt, w->nowhist);
    if (st != MS_OK) { otable_free(&ht); return st; }
    for (size_t k = 0; k < w->nohist; k++) otable_put(&ht, w->ohist[k].a, w->ohist[k].b, w->ohist[k].h);
    for (size_t k = 0; k < w->nowhist; k++) {
        const dem_hist_rec* r = &w->ohist[w->nohist + k];
        otable_put(&wt, r->a, r->b, r->h);
    }
    for (size_t i = 0; i < n; i++)
        for (int64_t k = w->oc.start[i]; k < w->oc.start[i + 1]; k++) {
            int64_t b = p->id[w->oc.j[k]];
            const double* h = otable_get(&ht, p->id[i], b);
            double* d = &w->oc.hist[3 * k];
            w->oc.jid_cache[k] = b;
            if (h) { d[0] = h[0]; d[1] = h[1]; d[2] = h[2]; } else d[0] = d[1] = d[2] = 0.0;
        }
    // particle-wall candidates, as in the serial list (wall order)
    if (n + 1 > W->start_cap) {
        size_t nc = n + 1 + n / 2 + 16;
        int64_t* q = ms_realloc(W->start, sizeof(int64_t) * W->start_cap, sizeof(int64_t) * nc);
        if (!q) { st = ms_error(MS_ERR_NOMEM, "out of memory (wall list)"); goto done; }
        W->start = q; W->start_cap = nc;
    }
    W->start[0] = 0;
    size_t cnt = 0;
    for (size_t i = 0; i < n; i++) {
        for (int q = 0; q < w->nwalls; q++) {
            double dist, nrm[3];
            if (dem_wall_distance(&w->walls[q], &p->x[3 * i], &dist, nrm) && dist < p->radius[i] + w->skin) {
                if (cnt + 1 > W->cap) {
                    size_t nc = 2 * W->cap + 64;
                    int32_t* a = ms_realloc(W->wall, sizeof(int32_t) * W->cap, sizeof(int32_t) * nc);
                    if (!a) { st = ms_error(MS_ERR_NOMEM, "out of memory (wall list)"); goto done; }
                    W->wall = a;
                    double* b = ms_realloc(W->hist, sizeof(double) * 3 * W->cap, sizeof(double) * 3 * nc);
                    if (!b) { st = ms_error(MS_ERR_NOMEM, "out of memory (wall list)"); goto done; }
                    W->hist = b;
                    W->cap = nc;
                }
                W->wall[cnt] = q;
                const double* h = otable_get(&wt, p->id[i], q);
                double* d = &W->hist[3 * cnt];
                if (h) { d[0] = h[0]; d[1] = h[1]; d[2] = h[2]; } else d[0] = d[1] = d[2] = 0.0;
                cnt++;
            }
        }
        W->start[i + 1] = (int64_t)cnt;
    }
    W->npairs = cnt;
    w->nohist = w->nowhist = 0;
    st = dem_lists_built(w);
done:
    otable_free(&ht);
    otable_free(&wt);
    return st;
}

// ---------------------------------------------------------------------------------------------
// Insertion: every rank places the same particles (same random numbers) against every rank's
// particles, and keeps those it owns.

static bool insert_pending(const ms_world* w)
{
    const double eps = 1e-9 * w->def.dt;
    for (int si = 0; si < w->nsets; si++) {
        const dem_set_state* ss = &w->set_state[si];
        const ms_insert_def* ins = &w->sets[si].insert;
        if (ss->done || w->time + eps < ins->t_start) continue;
        if (ins->mode != MS_INSERT_RATE) return true;
        if (ins->t_stop > 0 && w->time + eps >= ins->t_stop) return true;
        double next = ss->next_time;
        if (next == 0 && ins->t_start > 0) next = ins->t_start;
        if (w->time + eps >= next) return true;
    }
    return false;
}

ms_status dem_ordered_insert(ms_world* w)
{
    if (!insert_pending(w)) return MS_OK;
    size_t no = 0;
    double *xo = NULL, *ro = NULL;
    MS_TRY(w->par_ops->gather_xr(w, &no, &xo, &ro));
    w->ins_n = no; w->ins_x = xo; w->ins_r = ro;
    dem_particles* p = &w->p;
    size_t n0 = p->n;
    ms_status st = dem_insert_due(w);
    w->ins_n = 0; w->ins_x = w->ins_r = NULL;
    free(xo); free(ro);
    if (st != MS_OK) return st;
    size_t k = n0;
    for (size_t i = n0; i < p->n; i++) {
        if (!w->par_ops->owns(w, &p->x[3 * i])) continue;
        if (k != i) dem_particles_copy(p, k, i);
        k++;
    }
    p->n = k;
    return MS_OK;
}

// ---------------------------------------------------------------------------------------------
void dem_ordered_stats(ms_world* w, ms_world_stats* s)
{
    memset(s, 0, sizeof *s);
    const dem_particles* p = &w->p;
    s->step = ms_world_step_count(w);
    s->time = w->time;
    s->inserted = w->inserted;
    s->list_builds = w->builds;
    double q[12] = {0};
    q[0] = (double)p->n; q[1] = (double)p->ng; q[2] = (double)w->removed;
    for (size_t i = 0; i < p->n; i++) {
        const double* v = &p->v[3 * i];
        const double* om = &p->w[3 * i];
        q[3] += 0.5 * p->mass[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        q[4] += 0.5 / p->inv_inertia[i] * (om[0] * om[0] + om[1] * om[1] + om[2] * om[2]);
        for (int c = 0; c < 3; c++) q[5 + c] += p->mass[i] * v[c];
    }
    if (w->lists_valid && w->oc.start) {
        for (size_t i = 0; i < w->n_built && i < p->n; i++) {
            for (int64_t k = w->oc.start[i]; k < w->oc.start[i + 1]; k++) {
                size_t j = (size_t)w->oc.j[k];
                double d[3] = {p->x[3 * j] - p->x[3 * i], p->x[3 * j + 1] - p->x[3 * i + 1], p->x[3 * j + 2] - p->x[3 * i + 2]};
                double dn = p->radius[i] + p->radius[j] - sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                if (dn <= 0) continue;
                q[9] += 0.5; // each contact is seen by both members
                double rs = p->radius[i] * p->radius[j] / (p->radius[i] + p->radius[j]);
                q[8] += 0.5 * (8.0 / 15.0) * w->coef[p->material[i] * w->nmat + p->material[j]].estar * sqrt(rs) * pow(dn, 2.5);
            }
            for (int64_t k = w->wpairs.start[i]; k < w->wpairs.start[i + 1]; k++) {
                const dem_wall* wl = &w->walls[w->wpairs.wall[k]];
                double dist, nv[3];
                if (!dem_wall_distance(wl, &p->x[3 * i], &dist, nv) || dist >= p->radius[i]) continue;
                q[10] += 1.0;
                double dn = p->radius[i] - dist;
                q[8] += (8.0 / 15.0) * w->coef[p->material[i] * w->nmat + wl->material].estar * sqrt(p->radius[i]) * pow(dn, 2.5);
            }
        }
        q[11] = 0.5 * (double)w->oc.n;
    }
    dem_reduce(w, q, 12, 0);
    double mo = w->max_overlap_last;
    dem_reduce(w, &mo, 1, 1);
    s->particles = (size_t)q[0]; s->ghosts = (size_t)q[1]; s->removed = (int64_t)q[2];
    s->kinetic_energy = q[3]; s->rotational_energy = q[4];
    s->momentum[0] = q[5]; s->momentum[1] = q[6]; s->momentum[2] = q[7];
    s->elastic_energy = q[8]; s->contacts = (size_t)q[9]; s->wall_contacts = (size_t)q[10]; s->pairs = (size_t)q[11];
    s->max_overlap = mo;
}
