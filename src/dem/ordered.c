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

#include "dem/history.h"

static ms_status ordered_reduce(ms_world* w, double* v, int k, int op) { return w->par_ops->reduce(w, v, k, op); }
static ms_status ordered_ghosts(ms_world* w) { return w->par_ops->update(w); }
static ms_status ordered_save(const ms_world* w, const char* path) { return w->par_ops->save(w, path); } // rank 0, id order

// ---------------------------------------------------------------------------------------------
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
        dem_hist_table t = {0};
        MS_TRY(dem_hist_init(&t, np));
        for (size_t k = 0; k < np; k++) dem_hist_put(&t, w->pending_hist[k].a, w->pending_hist[k].b, w->pending_hist[k].h);
        size_t c = 0;
        for (size_t k = 0; k < np; k++) {
            const dem_hist_rec* r = &w->pending_hist[k];
            w->ohist[c++] = *r;
            if (!dem_hist_get(&t, r->b, r->a)) w->ohist[c++] = (dem_hist_rec){r->b, r->a, {-r->h[0], -r->h[1], -r->h[2]}};
        }
        dem_hist_free(&t);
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
        for (int64_t k = w->oc.start[i]; k < w->oc.start[i + 1]; k++) cnt += dem_nonzero3(&w->oc.hist[3 * k]);
    size_t wc = 0;
    for (size_t i = 0; i < nb && w->wpairs.start; i++)
        for (int64_t k = w->wpairs.start[i]; k < w->wpairs.start[i + 1]; k++) wc += dem_nonzero3(&w->wpairs.hist[3 * k]);
    MS_TRY(ohist_reserve(w, cnt + wc));
    size_t c = 0;
    for (size_t i = 0; i < nb; i++)
        for (int64_t k = w->oc.start[i]; k < w->oc.start[i + 1]; k++) {
            const double* h = &w->oc.hist[3 * k];
            if (dem_nonzero3(h)) w->ohist[c++] = (dem_hist_rec){p->id[i], w->oc.jid_cache ? w->oc.jid_cache[k] : -1, {h[0], h[1], h[2]}};
        }
    w->nohist = c;
    for (size_t i = 0; i < nb && w->wpairs.start; i++)
        for (int64_t k = w->wpairs.start[i]; k < w->wpairs.start[i + 1]; k++) {
            const double* h = &w->wpairs.hist[3 * k];
            if (dem_nonzero3(h)) w->ohist[c++] = (dem_hist_rec){p->id[i], w->wpairs.wall[k], {h[0], h[1], h[2]}};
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

static ms_status full_list_build(ms_world* w, dem_grid* g, double range, dem_full_list* L, bool hist)
{
    const size_t n = w->p.n;
    DEM_GROW(L->start, int64_t, L->start_cap, n + 1);
    MS_TRY(dem_list_pass(w, g, range, true, 0, L->start, NULL));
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
    MS_TRY(dem_list_pass(w, g, range, true, 1, L->start, L->j));
    L->n = ne;
    return MS_OK;
}

static ms_status ordered_build(ms_world* w)
{
    dem_particles* p = &w->p;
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
    double halo = dem_pair_cut_max(w);
    MS_TRY(dem_periodic_check(w, halo));
    // migration, re-sorting and ghosts (other ranks' particles and periodic images)
    MS_TRY(w->par_ops->exchange(w, halo));
    const size_t n = p->n, m = p->n + p->ng;

    MS_TRY(dem_grid_build(p->x, m, 2.0 * w->rmax + w->skin, &w->grid));
    MS_TRY(full_list_build(w, &w->grid, 0.0, &w->oc, true));
    // several laws: each row by law, id order within a law (world.h), before the springs are carried
    if (w->law_rows) MS_TRY(dem_law_rows(w, n, w->oc.start, w->oc.j, &w->oc.seg, &w->oc.seg_cap));
    if (w->range > 0) {
        MS_TRY(dem_grid_build(p->x, m, w->range + w->skin, &w->rgrid));
        MS_TRY(full_list_build(w, &w->rgrid, w->range, &w->orr, false));
    } else w->orr.n = 0;

    // carry the directed springs
    dem_hist_table ht = {0}, wt = {0};
    MS_TRY(dem_hist_tables(w->ohist, w->nohist, w->nowhist, &ht, &wt));
    const bool pc = w->def.particle_contacts; // off: no spring carried (contact_loops.h, half_pairs)
    for (size_t i = 0; i < n; i++)
        for (int64_t k = w->oc.start[i]; k < w->oc.start[i + 1]; k++) {
            int64_t b = p->id[w->oc.j[k]];
            const double* h = pc ? dem_hist_get(&ht, p->id[i], b) : NULL;
            double* d = &w->oc.hist[3 * k];
            w->oc.jid_cache[k] = b;
            if (h) { d[0] = h[0]; d[1] = h[1]; d[2] = h[2]; } else d[0] = d[1] = d[2] = 0.0;
        }
    ms_status st = dem_wall_candidates_build(w, &wt); // as in the serial list (wall order)
    w->nohist = w->nowhist = 0;
    if (st == MS_OK) st = dem_lists_built(w);
    dem_hist_free(&ht);
    dem_hist_free(&wt);
    return st;
}

// ---------------------------------------------------------------------------------------------
// Insertion: every rank places the same particles (same random numbers) against every rank's
// particles, and keeps those it owns.
//
// The first insertion, before any decomposition (the particles placed at t = 0 by count or
// fraction): without a decomposition every particle would be rank 0's until the first list
// build, so rank 0 would hold them all (and every rank would have grown its store to them all)
// and send them out at the first migration. Instead the placed particles are kept as records
// (dem_placed, a fifth of a stored particle), the decomposition is computed from them (the same
// one as the first build would compute: the same positions, wrapped, and the same counts summed
// over the ranks), and each rank adds to its store only the particles of its box, in placement
// order and with the ids of that order, which is the order in which the first migration used to
// deliver them (docs/parallel.md "Memory per rank").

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

// The particles placed by the first insertion (w->placed): the decomposition from their
// positions, then this rank's ones into the store.
static ms_status keep_placed(ms_world* w)
{
    const size_t np = w->nplaced;
    if (np == 0) return MS_OK; // (the same on every rank) the first list build decomposes
    const int64_t id_end = w->next_id, id0 = id_end - (int64_t)np, inserted = w->inserted;
    // the positions as the list build wraps them; each rank counts a share of them (the
    // decomposition sums the counts over the ranks)
    const size_t a = np * (size_t)w->rank / (size_t)w->nranks, b = np * (size_t)(w->rank + 1) / (size_t)w->nranks;
    double* xs = ms_alloc(sizeof(double) * 3 * (b - a + 1));
    if (!xs) return ms_error(MS_ERR_NOMEM, "out of memory (insertion)");
    for (size_t k = a; k < b; k++)
        for (int c = 0; c < 3; c++) {
            double x = w->placed[k].x[c];
            xs[3 * (k - a) + c] = w->def.periodic[c] ? dem_wrap_coord(x, w->def.lo[c], w->def.hi[c]) : x;
        }
    ms_status st = w->par_ops->decompose(w, xs, b - a);
    ms_free(xs, 0);
    for (size_t k = 0; k < np && st == MS_OK; k++) {
        const dem_placed* q = &w->placed[k];
        double y[3];
        for (int c = 0; c < 3; c++) y[c] = w->def.periodic[c] ? dem_wrap_coord(q->x[c], w->def.lo[c], w->def.hi[c]) : q->x[c];
        if (!w->par_ops->owns(w, y)) continue;
        w->next_id = id0 + (int64_t)k;
        st = dem_add_particle(w, q->x, q->v, q->w, q->r, q->mat, q->set, NULL);
    }
    w->next_id = id_end;
    w->inserted = inserted;
    return st;
}

static ms_status ordered_insert(ms_world* w)
{
    if (!insert_pending(w)) return MS_OK;
    size_t no = 0;
    double *xo = NULL, *ro = NULL;
    MS_TRY(w->par_ops->gather_xr(w, &no, &xo, &ro));
    w->ins_n = no; w->ins_x = xo; w->ins_r = ro;
    dem_particles* p = &w->p;
    size_t n0 = p->n;
    // the first insertion, no particle stored on any rank yet: as records, then by box (above)
    double q = (double)p->n;
    ms_status st = w->nranks > 1 && !w->par_ops->decomposed(w) ? dem_reduce(w, &q, 1, 1) : MS_OK;
    w->placing = st == MS_OK && w->nranks > 1 && !w->par_ops->decomposed(w) && q == 0.0;
    w->nplaced = 0;
    if (st == MS_OK) st = dem_insert_due(w);
    w->ins_n = 0; w->ins_x = w->ins_r = NULL;
    ms_free(xo, 0); ms_free(ro, 0); // ms_alloc'ed by gather_xr (src/parallel/decomp.c)
    if (w->placing) {
        w->placing = false;
        if (st == MS_OK) st = keep_placed(w);
        ms_free(w->placed, sizeof(dem_placed) * w->placed_cap);
        w->placed = NULL; w->nplaced = w->placed_cap = 0;
        return st;
    }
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
// Elastic energy, contacts, wall contacts and pairs of this rank's lists: each pair is in the
// lists of both members, so it counts half from each.
static void ordered_contact_stats(const ms_world* w, double q[4])
{
    if (!w->lists_valid || !w->oc.start) return;
    double e;
    for (size_t i = 0; i < w->n_built && i < w->p.n; i++) {
        for (int64_t k = w->oc.start[i]; k < w->oc.start[i + 1]; k++)
            if (dem_pair_energy(w, i, (size_t)w->oc.j[k], &e)) { q[0] += 0.5 * e; q[1] += 0.5; }
        for (int64_t k = w->wpairs.start[i]; k < w->wpairs.start[i + 1]; k++)
            if (dem_wall_energy(w, i, k, &e)) { q[0] += e; q[2] += 1.0; }
    }
    q[3] = 0.5 * (double)w->oc.n;
}

const dem_mode_ops dem_ordered_ops = {"ordered",      DEM_LISTS_FULL, ordered_build,         ordered_insert,
                                      ordered_ghosts, ordered_reduce, ordered_contact_stats, ordered_save};
