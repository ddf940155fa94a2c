// Domain decomposition of the particle world over MPI (docs/parallel.md).
//
// Decomposition: recursive coordinate bisection (RCB) of the domain box on particle count. A
// node of ranks [r0, r1) is cut across its longest side at the coordinate that leaves
// floor((r1 - r0)/2)/(r1 - r0) of its particles on the left; the cut is found by bisection
// (RCB_ITER halvings of the interval) with one MPI_Allreduce of the per-node counts per
// halving, for all nodes of a tree level at once. Counts are integers, so the cuts are
// bitwise the same on every rank. The decomposition is recomputed at a list rebuild when
// (max owned)/(mean owned) exceeds the imbalance threshold. The outermost faces of the boxes
// are infinite in non-periodic directions (a particle is never without an owner).
//
// At every list rebuild (src/dem/ordered.c calls exchange):
//   1. migration: particles outside this rank's box go to their owner with their complete
//      state and their directed contact-history records (records are keyed by the particle's
//      id, so they need no translation);
//   2. optional re-sort of the owned particles by cell (memory locality);
//   3. ghosts: each owned particle within `halo` of another rank's box, or whose periodic image
//      is within `halo` of a box (this rank's included), is sent there with its image shift.
//      The send lists (index, shift) are kept: every step the ghosts' x, v, omega are updated
//      through them (update), and every dipole cycle their moments (ghost_vec3), with
//      point-to-point messages between neighbouring ranks only.
// Checkpoints are gathered on rank 0 in id order (save), so a checkpoint does not depend on the
// rank count and restarts on any.
#include <math.h>
#include <mpi.h>
#include <stdlib.h>
#include <string.h>

#include "dem/world.h"
#include "parallel/parallel_internal.h"

#define RCB_ITER 60

// ---------------------------------------------------------------------------------------------
// Particle records (migration, ghosts, gathers): the travelling columns of the particle table
// (dem_record_pack, src/dem/particles.c), x first; a ghost's x carries its image shift.
typedef struct hrec { dem_hist_rec r; int64_t wall; } hrec; // wall: 0 particle record, 1 wall record

static void pack(const dem_particles* p, size_t i, const double* shift, unsigned char* r)
{
    dem_record_pack(p, i, r);
    if (!shift) return;
    double x[3] = {p->x[3 * i] + shift[0], p->x[3 * i + 1] + shift[1], p->x[3 * i + 2] + shift[2]};
    memcpy(r, x, sizeof x);
}

static ms_status mpi_fail(int rc, const char* what)
{
    char s[MPI_MAX_ERROR_STRING];
    int l = 0;
    MPI_Error_string(rc, s, &l);
    return ms_error(MS_ERR_IO, "MPI: %s failed: %s", what, s);
}
#define MPI_TRY(call, what) do { int rc_ = (call); if (rc_ != MPI_SUCCESS) return mpi_fail(rc_, what); } while (0)

static void* xgrow(void* p, size_t* cap, size_t need, size_t elem)
{
    if (need <= *cap) return p;
    size_t nc = need + need / 2 + 16;
    void* q = ms_realloc(p, 0, nc * elem);
    if (!q) return NULL;
    *cap = nc;
    return q;
}

// ---------------------------------------------------------------------------------------------
// RCB.

int par_owner(const ms_par* P, const double x[3])
{
    if (!P->have_decomp) return 0;
    int k = 0;
    while (P->node[k].axis >= 0) k = x[P->node[k].axis] < P->node[k].cut ? P->node[k].left : P->node[k].right;
    return P->node[k].r0;
}

// The decomposition of the n positions x[3 i] of this rank (every rank's count summed).
static ms_status rcb(ms_par* P, ms_world* w, const double* x, size_t n)
{
    const int R = P->size;
    P->nnode = 1;
    P->node[0] = (par_node){-1, 0.0, -1, -1, 0, R, {0}, {0}};
    for (int c = 0; c < 3; c++) { P->node[0].lo[c] = w->def.lo[c]; P->node[0].hi[c] = w->def.hi[c]; }
    int* pn = ms_calloc(n + 1, sizeof *pn); // node of each particle
    int* act = ms_alloc(sizeof(int) * (size_t)(2 * R + 1));
    double* cnt = ms_alloc(sizeof(double) * (size_t)(4 * R + 4));
    double* blo = ms_alloc(sizeof(double) * (size_t)(2 * R + 1));
    double* bhi = ms_alloc(sizeof(double) * (size_t)(2 * R + 1));
    if (!pn || !act || !cnt || !blo || !bhi) {
        ms_free(pn, 0); ms_free(act, 0); ms_free(cnt, 0); ms_free(blo, 0); ms_free(bhi, 0);
        return ms_error(MS_ERR_NOMEM, "out of memory (decomposition)");
    }
    ms_status st = MS_OK;
    for (;;) {
        int na = 0;
        for (int k = 0; k < P->nnode; k++)
            if (P->node[k].axis < 0 && P->node[k].r1 - P->node[k].r0 > 1) act[na++] = k;
        if (na == 0) break;
        for (int a = 0; a < na; a++) {
            par_node* q = &P->node[act[a]];
            int ax = 0;
            for (int c = 1; c < 3; c++) if (q->hi[c] - q->lo[c] > q->hi[ax] - q->lo[ax]) ax = c;
            q->axis = ax; // provisional: children are made below
            blo[a] = q->lo[ax]; bhi[a] = q->hi[ax];
        }
        // total per node
        int* slot = ms_alloc(sizeof(int) * (size_t)P->nnode);
        if (!slot) { st = ms_error(MS_ERR_NOMEM, "out of memory (decomposition)"); break; }
        for (int k = 0; k < P->nnode; k++) slot[k] = -1;
        for (int a = 0; a < na; a++) slot[act[a]] = a;
        for (int a = 0; a < 2 * na; a++) cnt[a] = 0.0;
        for (size_t i = 0; i < n; i++) if (slot[pn[i]] >= 0) cnt[na + slot[pn[i]]] += 1.0;
        if (MPI_Allreduce(MPI_IN_PLACE, cnt + na, na, MPI_DOUBLE, MPI_SUM, P->comm) != MPI_SUCCESS) {
            ms_free(slot, 0); st = ms_error(MS_ERR_IO, "MPI_Allreduce failed (decomposition)"); break;
        }
        double* total = ms_alloc(sizeof(double) * (size_t)na);
        for (int a = 0; a < na; a++) total[a] = cnt[na + a];
        for (int it = 0; it < RCB_ITER; it++) {
            for (int a = 0; a < na; a++) cnt[a] = 0.0;
            for (size_t i = 0; i < n; i++) {
                int a = slot[pn[i]];
                if (a < 0) continue;
                const par_node* q = &P->node[act[a]];
                if (x[3 * i + q->axis] < 0.5 * (blo[a] + bhi[a])) cnt[a] += 1.0;
            }
            MPI_Allreduce(MPI_IN_PLACE, cnt, na, MPI_DOUBLE, MPI_SUM, P->comm);
            for (int a = 0; a < na; a++) {
                const par_node* q = &P->node[act[a]];
                int nr = q->r1 - q->r0, nl = nr / 2;
                double target = total[a] * nl / nr;
                double mid = 0.5 * (blo[a] + bhi[a]);
                if (cnt[a] < target) blo[a] = mid; else bhi[a] = mid;
            }
        }
        for (int a = 0; a < na; a++) {
            int k = act[a];
            par_node q = P->node[k];
            int nl = (q.r1 - q.r0) / 2;
            double cut = 0.5 * (blo[a] + bhi[a]);
            par_node L = q, Rn = q;
            L.axis = Rn.axis = -1;
            L.r1 = q.r0 + nl; Rn.r0 = q.r0 + nl;
            L.hi[q.axis] = cut; Rn.lo[q.axis] = cut;
            P->node[k].cut = cut;
            P->node[k].left = P->nnode; P->node[P->nnode++] = L;
            P->node[k].right = P->nnode; P->node[P->nnode++] = Rn;
        }
        for (size_t i = 0; i < n; i++) {
            int k = pn[i];
            if (slot[k] < 0) continue;
            pn[i] = x[3 * i + P->node[k].axis] < P->node[k].cut ? P->node[k].left : P->node[k].right;
        }
        ms_free(slot, 0); ms_free(total, 0);
    }
    ms_free(pn, 0); ms_free(act, 0); ms_free(cnt, 0); ms_free(blo, 0); ms_free(bhi, 0);
    if (st != MS_OK) return st;
    // boxes of the leaves, the outermost faces infinite in non-periodic directions
    for (int k = 0; k < P->nnode; k++) {
        const par_node* q = &P->node[k];
        if (q->axis >= 0) continue;
        double* b = &P->boxes[6 * q->r0];
        for (int c = 0; c < 3; c++) {
            b[c] = q->lo[c]; b[3 + c] = q->hi[c];
            if (!w->def.periodic[c]) {
                if (q->lo[c] <= w->def.lo[c]) b[c] = -INFINITY;
                if (q->hi[c] >= w->def.hi[c]) b[3 + c] = INFINITY;
            }
        }
    }
    P->have_decomp = true;
    P->rebalances++;
    return MS_OK;
}

// ---------------------------------------------------------------------------------------------
// Migration.

static int cmp_i64pair(const void* a, const void* b)
{
    const int64_t* x = a; const int64_t* y = b;
    return x[0] < y[0] ? -1 : (x[0] > y[0]);
}

static ms_status alltoallv_bytes(ms_par* P, const void* sbuf, const int* scnt, void** rbuf, int* rcnt, size_t elem, size_t* nrecv)
{
    const int R = P->size;
    int *sd = P->i_a, *rd = P->i_b, *sc = P->i_c, *rc = P->i_d;
    MPI_TRY(MPI_Alltoall(scnt, 1, MPI_INT, rcnt, 1, MPI_INT, P->comm), "MPI_Alltoall");
    size_t tot = 0, stot = 0;
    for (int r = 0; r < R; r++) {
        sd[r] = (int)(stot * elem); sc[r] = (int)((size_t)scnt[r] * elem); stot += (size_t)scnt[r];
        rd[r] = (int)(tot * elem); rc[r] = (int)((size_t)rcnt[r] * elem); tot += (size_t)rcnt[r];
    }
    *rbuf = ms_alloc(tot * elem + 1);
    if (!*rbuf) return ms_error(MS_ERR_NOMEM, "out of memory (particle exchange)");
    MPI_TRY(MPI_Alltoallv(sbuf, sc, sd, MPI_BYTE, *rbuf, rc, rd, MPI_BYTE, P->comm), "MPI_Alltoallv");
    for (int r = 0; r < R; r++) if (r != P->rank) P->bytes_rebuild += (double)sc[r];
    *nrecv = tot;
    return MS_OK;
}

static ms_status migrate(ms_par* P, ms_world* w)
{
    dem_particles* p = &w->p;
    const int R = P->size;
    const size_t n = p->n;
    int* dest = ms_alloc(sizeof(int) * (n + 1));
    int* scnt = ms_calloc((size_t)R, sizeof(int));
    int* rcnt = ms_calloc((size_t)R, sizeof(int));
    if (!dest || !scnt || !rcnt) { ms_free(dest, 0); ms_free(scnt, 0); ms_free(rcnt, 0); return ms_error(MS_ERR_NOMEM, "out of memory (migration)"); }
    size_t nleave = 0;
    for (size_t i = 0; i < n; i++) {
        dest[i] = par_owner(P, &p->x[3 * i]);
        if (dest[i] != P->rank) { scnt[dest[i]]++; nleave++; }
    }
    // particles, grouped by destination
    int* off = ms_calloc((size_t)R + 1, sizeof(int));
    const size_t rs = dem_record_size(p);
    unsigned char* sb = ms_alloc(rs * (nleave + 1));
    int64_t* leave = ms_alloc(sizeof(int64_t) * 2 * (nleave + 1)); // (id, dest) sorted by id
    ms_status st = MS_OK;
    if (!off || !sb || !leave) { st = ms_error(MS_ERR_NOMEM, "out of memory (migration)"); goto out; }
    for (int r = 0; r < R; r++) off[r + 1] = off[r] + scnt[r];
    {
        int* cur = P->i_a;
        for (int r = 0; r < R; r++) cur[r] = off[r];
        size_t k = 0, nl = 0;
        for (size_t i = 0; i < n; i++) {
            if (dest[i] == P->rank) { if (k != i) dem_particles_copy(p, k, i); k++; continue; }
            pack(p, i, NULL, &sb[rs * (size_t)cur[dest[i]]++]);
            leave[2 * nl] = p->id[i]; leave[2 * nl + 1] = dest[i]; nl++;
        }
        p->n = k;
        qsort(leave, nl, 2 * sizeof(int64_t), cmp_i64pair);
    }
    P->migrated += (int64_t)nleave;
    void* rb = NULL;
    size_t nr = 0;
    st = alltoallv_bytes(P, sb, scnt, &rb, rcnt, rs, &nr);
    if (st != MS_OK) goto out;
    st = dem_particles_reserve(p, p->n + nr + 1);
    if (st != MS_OK) { ms_free(rb, 0); goto out; }
    for (size_t k = 0; k < nr; k++) dem_record_unpack(p, p->n + k, (unsigned char*)rb + rs * k);
    p->n += nr;
    ms_free(rb, 0);
    // history records follow their owner (particle records first, then wall records)
    {
        const size_t nh = w->nohist + w->nowhist;
        memset(scnt, 0, sizeof(int) * (size_t)R);
        int* hd = ms_alloc(sizeof(int) * (nh + 1));
        hrec* hb = ms_alloc(sizeof(hrec) * (nh + 1));
        hrec* keep = ms_alloc(sizeof(hrec) * (nh + 1));
        if (!hd || !hb || !keep) { ms_free(hd, 0); ms_free(hb, 0); ms_free(keep, 0); st = ms_error(MS_ERR_NOMEM, "out of memory (migration)"); goto out; }
        for (size_t k = 0; k < nh; k++) {
            int64_t key[2] = {w->ohist[k].a, 0};
            const int64_t* f = nleave ? bsearch(key, leave, nleave, 2 * sizeof(int64_t), cmp_i64pair) : NULL;
            hd[k] = f ? (int)f[1] : P->rank;
            if (f) scnt[hd[k]]++;
        }
        for (int r = 0; r < R; r++) off[r + 1] = off[r] + scnt[r];
        int* cur = P->i_a;
        for (int r = 0; r < R; r++) cur[r] = off[r];
        size_t nk = 0;
        for (size_t k = 0; k < nh; k++) {
            hrec h = {w->ohist[k], k >= w->nohist};
            if (hd[k] != P->rank) hb[cur[hd[k]]++] = h;
            else keep[nk++] = h;
        }
        void* hr = NULL;
        size_t nhr = 0;
        st = alltoallv_bytes(P, hb, scnt, &hr, rcnt, sizeof(hrec), &nhr);
        if (st == MS_OK && nk + nhr + 1 > w->ohist_cap) {
            ms_free(w->ohist, 0);
            w->ohist_cap = nk + nhr + 1;
            w->ohist = ms_alloc(sizeof(dem_hist_rec) * w->ohist_cap);
            if (!w->ohist) { w->ohist_cap = 0; st = ms_error(MS_ERR_NOMEM, "out of memory (migration)"); }
        }
        if (st == MS_OK) {
            const hrec* in = hr;
            size_t c = 0;
            for (int wall = 0; wall < 2; wall++) {
                for (size_t k = 0; k < nk; k++) if (keep[k].wall == wall) w->ohist[c++] = keep[k].r;
                for (size_t k = 0; k < nhr; k++) if (in[k].wall == wall) w->ohist[c++] = in[k].r;
                if (wall == 0) w->nohist = c;
            }
            w->nowhist = c - w->nohist;
        }
        ms_free(hr, 0); ms_free(hd, 0); ms_free(hb, 0); ms_free(keep, 0);
    }
out:
    ms_free(dest, 0); ms_free(scnt, 0); ms_free(rcnt, 0); ms_free(off, 0); ms_free(sb, 0); ms_free(leave, 0);
    return st;
}

// ---------------------------------------------------------------------------------------------
// Ghosts.

static double box_dist2(const double* b, const double y[3])
{
    double s = 0.0;
    for (int c = 0; c < 3; c++) {
        double d = 0.0;
        if (y[c] < b[c]) d = b[c] - y[c];
        else if (y[c] > b[3 + c]) d = y[c] - b[3 + c];
        s += d * d;
    }
    return s;
}

static ms_status build_ghosts(ms_par* P, ms_world* w, double halo)
{
    dem_particles* p = &w->p;
    const int R = P->size;
    const size_t n = p->n;
    const double* my = &P->boxes[6 * P->rank];
    double L[3];
    for (int c = 0; c < 3; c++) L[c] = w->def.hi[c] - w->def.lo[c];
    P->ns = 0;
    memset(P->scount, 0, sizeof(int) * (size_t)R);
    const double h2 = halo * halo;
    // candidates: within halo of a face of this rank's box (others are interior)
    for (int pass = 0; pass < 2; pass++) {
        int* cur = P->i_a;
        if (pass == 1) {
            P->sdispl[0] = 0;
            for (int r = 0; r < R; r++) P->sdispl[r + 1] = P->sdispl[r] + P->scount[r];
            for (int r = 0; r < R; r++) cur[r] = P->sdispl[r];
            size_t ns = (size_t)P->sdispl[R];
            P->sidx = xgrow(P->sidx, &P->sidx_cap, ns + 1, sizeof(int64_t));
            P->sshift = xgrow(P->sshift, &P->sshift_cap, 3 * ns + 3, sizeof(double));
            if (!P->sidx || !P->sshift) return ms_error(MS_ERR_NOMEM, "out of memory (ghost lists)");
            P->ns = ns;
        }
        for (size_t i = 0; i < n; i++) {
            const double* x = &p->x[3 * i];
            double inner = INFINITY;
            for (int c = 0; c < 3; c++) {
                double a = x[c] - my[c], b = my[3 + c] - x[c];
                if (a < inner) inner = a;
                if (b < inner) inner = b;
            }
            if (inner >= halo) continue;
            for (int sz = -1; sz <= 1; sz++)
                for (int sy = -1; sy <= 1; sy++)
                    for (int sx = -1; sx <= 1; sx++) {
                        int s[3] = {sx, sy, sz};
                        bool okk = true;
                        for (int c = 0; c < 3; c++) if (s[c] && !w->def.periodic[c]) okk = false;
                        if (!okk) continue;
                        double sh[3];
                        for (int c = 0; c < 3; c++) sh[c] = s[c] * L[c];
                        double y[3] = {x[0] + sh[0], x[1] + sh[1], x[2] + sh[2]};
                        bool self_shift = sx == 0 && sy == 0 && sz == 0;
                        for (int r = 0; r < R; r++) {
                            if (r == P->rank && self_shift) continue;
                            if (box_dist2(&P->boxes[6 * r], y) >= h2) continue;
                            if (pass == 0) { P->scount[r]++; continue; }
                            int q = cur[r]++;
                            P->sidx[q] = (int64_t)i;
                            P->sshift[3 * q] = sh[0]; P->sshift[3 * q + 1] = sh[1]; P->sshift[3 * q + 2] = sh[2];
                        }
                    }
        }
    }
    MPI_TRY(MPI_Alltoall(P->scount, 1, MPI_INT, P->rcount, 1, MPI_INT, P->comm), "MPI_Alltoall");
    P->rdispl[0] = 0;
    for (int r = 0; r < R; r++) P->rdispl[r + 1] = P->rdispl[r] + P->rcount[r];
    const size_t ng = (size_t)P->rdispl[R];
    P->nnb = 0;
    for (int r = 0; r < R; r++)
        if (r != P->rank && (P->scount[r] || P->rcount[r])) P->nb[P->nnb++] = r;
    // full records to the neighbours
    const size_t rs = dem_record_size(p);
    unsigned char* sb = ms_alloc(rs * (P->ns + 1));
    if (!sb) return ms_error(MS_ERR_NOMEM, "out of memory (ghosts)");
    for (size_t q = 0; q < P->ns; q++) pack(p, (size_t)P->sidx[q], &P->sshift[3 * q], sb + rs * q);
    void* rb = NULL;
    size_t nr = 0;
    ms_status st = alltoallv_bytes(P, sb, P->scount, &rb, P->rcount, rs, &nr);
    ms_free(sb, 0);
    if (st != MS_OK) return st;
    st = dem_particles_reserve(p, n + ng + 1);
    if (st == MS_OK) {
        for (size_t k = 0; k < ng; k++) {
            dem_record_unpack(p, n + k, (unsigned char*)rb + rs * k);
            p->flags[n + k] = 0;
            p->ghost_src[n + k] = -1;
        }
        p->ng = ng;
    }
    ms_free(rb, 0);
    return st;
}

// Send, for every send-list entry, k doubles produced by fill(i, shift, out), and write the
// received tuples with put(ghost index, in). Point-to-point with the neighbours only; this
// rank's own periodic images are copied directly.
typedef void (*fill_fn)(const ms_world* w, const double* a, size_t i, const double* shift, double* out);
typedef void (*put_fn)(ms_world* w, double* a, size_t g, const double* in);

static ms_status halo_exchange(ms_par* P, ms_world* w, double* a, int k, fill_fn fill, put_fn put, double* bytes)
{
    const size_t ns = P->ns, ng = (size_t)P->rdispl[P->size];
    P->sbuf = xgrow(P->sbuf, &P->sbuf_cap, (size_t)k * ns + 1, sizeof(double));
    P->rbuf = xgrow(P->rbuf, &P->rbuf_cap, (size_t)k * ng + 1, sizeof(double));
    if (!P->sbuf || !P->rbuf) return ms_error(MS_ERR_NOMEM, "out of memory (ghost update)");
    for (size_t q = 0; q < ns; q++) fill(w, a, (size_t)P->sidx[q], &P->sshift[3 * q], &P->sbuf[(size_t)k * q]);
    int nreq = 0;
    for (int t = 0; t < P->nnb; t++) {
        int r = P->nb[t];
        if (P->rcount[r])
            MPI_Irecv(&P->rbuf[(size_t)k * (size_t)P->rdispl[r]], k * P->rcount[r], MPI_DOUBLE, r, 7, P->comm, &P->req[nreq++]);
    }
    for (int t = 0; t < P->nnb; t++) {
        int r = P->nb[t];
        if (P->scount[r]) {
            MPI_Isend(&P->sbuf[(size_t)k * (size_t)P->sdispl[r]], k * P->scount[r], MPI_DOUBLE, r, 7, P->comm, &P->req[nreq++]);
            *bytes += 8.0 * k * P->scount[r];
        }
    }
    // own images
    memcpy(&P->rbuf[(size_t)k * (size_t)P->rdispl[P->rank]], &P->sbuf[(size_t)k * (size_t)P->sdispl[P->rank]],
           sizeof(double) * (size_t)k * (size_t)P->scount[P->rank]);
    MPI_TRY(MPI_Waitall(nreq, P->req, MPI_STATUSES_IGNORE), "MPI_Waitall (ghost update)");
    const size_t n = w->p.n;
    for (size_t g = 0; g < ng; g++) put(w, a, n + g, &P->rbuf[(size_t)k * g]);
    return MS_OK;
}

// Every step: the ghosted columns (x with the image shift, v, w: DEM_COL_GHOSTED), in table order.
static void fill_ghosted(const ms_world* w, const double* a, size_t i, const double* sh, double* o)
{
    (void)a;
    const dem_particles* p = &w->p;
    for (int k = 0; k < p->ncols; k++) {
        if (p->col[k].def.mpi != DEM_COL_GHOSTED) continue;
        const int m = p->col[k].def.ncomp;
        const double* d = dem_col(p, k);
        for (int c = 0; c < m; c++) *o++ = k == 0 ? d[(size_t)m * i + (size_t)c] + sh[c] : d[(size_t)m * i + (size_t)c]; // column 0 is x
    }
}
static void put_ghosted(ms_world* w, double* a, size_t g, const double* in)
{
    (void)a;
    dem_particles* p = &w->p;
    for (int k = 0; k < p->ncols; k++) {
        if (p->col[k].def.mpi != DEM_COL_GHOSTED) continue;
        const int m = p->col[k].def.ncomp;
        double* d = dem_col(p, k);
        for (int c = 0; c < m; c++) d[(size_t)m * g + (size_t)c] = *in++;
    }
}
static void fill_v3(const ms_world* w, const double* a, size_t i, const double* sh, double* o)
{
    (void)w; (void)sh;
    o[0] = a[3 * i]; o[1] = a[3 * i + 1]; o[2] = a[3 * i + 2];
}
static void put_v3(ms_world* w, double* a, size_t g, const double* in)
{
    (void)w;
    a[3 * g] = in[0]; a[3 * g + 1] = in[1]; a[3 * g + 2] = in[2];
}
static void fill_vn(const ms_world* w, const double* a, size_t i, const double* sh, double* o)
{
    (void)sh;
    const size_t k = (size_t)((const ms_par*)w->par)->vec_k;
    memcpy(o, &a[k * i], sizeof(double) * k);
}
static void put_vn(ms_world* w, double* a, size_t g, const double* in)
{
    const size_t k = (size_t)((const ms_par*)w->par)->vec_k;
    memcpy(&a[k * g], in, sizeof(double) * k);
}

// ---------------------------------------------------------------------------------------------
// The ops.

static ms_par* PAR(const ms_world* w) { return (ms_par*)w->par; }

static ms_status op_exchange(ms_world* w, double halo)
{
    ms_par* P = PAR(w);
    double q[2] = {(double)w->p.n, (double)w->p.n};
    MPI_TRY(MPI_Allreduce(MPI_IN_PLACE, q, 1, MPI_DOUBLE, MPI_MAX, P->comm), "MPI_Allreduce");
    MPI_TRY(MPI_Allreduce(MPI_IN_PLACE, q + 1, 1, MPI_DOUBLE, MPI_SUM, P->comm), "MPI_Allreduce");
    double mean = q[1] / P->size;
    double imb = mean > 0 ? q[0] / mean : 1.0;
    // A canonical build (after a checkpoint, and the first build of a restart; docs/parallel.md,
    // "Restarts"): a new decomposition and the order (cell, id), both functions of the positions
    // and ids alone, so that a restarted run holds the same particles in the same order on every
    // rank as the uninterrupted run, and the sums over a rank's particles (the fluid coupling's)
    // repeat bit for bit.
    const bool canon = w->canonical_build;
    w->canonical_build = false;
    // (a decomposition just computed from the first insertion's particles, op_decompose, is
    // the one this first build would compute)
    if (canon || !P->have_decomp || (imb > P->threshold && !P->fresh)) MS_TRY(rcb(P, w, w->p.x, w->p.n));
    P->fresh = false;
    MS_TRY(migrate(P, w));
    MS_TRY(par_maps_localise(P, w)); // the part of the field maps this box reads (localmap.c)
    if (canon) MS_TRY(dem_sort_canonical(w, halo));
    else if (w->def.sort_every > 0 && w->builds % w->def.sort_every == 0) MS_TRY(dem_sort_by_cell(w, halo));
    double q2[2] = {(double)w->p.n, (double)w->p.n};
    MPI_Allreduce(MPI_IN_PLACE, q2, 1, MPI_DOUBLE, MPI_MAX, P->comm);
    MPI_Allreduce(MPI_IN_PLACE, q2 + 1, 1, MPI_DOUBLE, MPI_SUM, P->comm);
    P->imbalance = q2[1] > 0 ? q2[0] / (q2[1] / P->size) : 1.0;
    return build_ghosts(P, w, halo);
}

static ms_status op_update(ms_world* w)
{
    ms_par* P = PAR(w);
    P->ghost_updates++;
    int k = 0;
    for (int c = 0; c < w->p.ncols; c++) k += w->p.col[c].def.mpi == DEM_COL_GHOSTED ? w->p.col[c].def.ncomp : 0;
    return halo_exchange(P, w, NULL, k, fill_ghosted, put_ghosted, &P->bytes_step);
}

static ms_status op_ghost_vec3(ms_world* w, double* a)
{
    ms_par* P = PAR(w);
    P->moment_exchanges++;
    return halo_exchange(P, w, a, 3, fill_v3, put_v3, &P->bytes_moments);
}

static ms_status op_ghost_vecn(ms_world* w, double* a, int k)
{
    ms_par* P = PAR(w);
    if (k <= 0) return MS_OK;
    P->vec_k = k;
    return halo_exchange(P, w, a, k, fill_vn, put_vn, &P->bytes_moments);
}

static ms_status op_reduce(ms_world* w, double* v, int k, int op)
{
    ms_par* P = PAR(w);
    MPI_Op o = op == 0 ? MPI_SUM : (op == 1 ? MPI_MAX : MPI_MIN);
    MPI_TRY(MPI_Allreduce(MPI_IN_PLACE, v, k, MPI_DOUBLE, o, P->comm), "MPI_Allreduce");
    return MS_OK;
}

static ms_status op_gather_xr(ms_world* w, size_t* nout, double** xo, double** ro)
{
    ms_par* P = PAR(w);
    const dem_particles* p = &w->p;
    const int R = P->size;
    int mine = (int)p->n;
    int* cnt = P->i_c;
    int* dsp = P->i_d;
    MPI_TRY(MPI_Allgather(&mine, 1, MPI_INT, cnt, 1, MPI_INT, P->comm), "MPI_Allgather");
    size_t tot = 0;
    for (int r = 0; r < R; r++) tot += (size_t)cnt[r];
    double* buf = ms_alloc(sizeof(double) * 4 * (tot + 1));
    double* sb = ms_alloc(sizeof(double) * 4 * (p->n + 1));
    if (!buf || !sb) { ms_free(buf, 0); ms_free(sb, 0); return ms_error(MS_ERR_NOMEM, "out of memory (insertion)"); }
    for (size_t i = 0; i < p->n; i++) {
        sb[4 * i] = p->x[3 * i]; sb[4 * i + 1] = p->x[3 * i + 1]; sb[4 * i + 2] = p->x[3 * i + 2]; sb[4 * i + 3] = p->radius[i];
    }
    int* c4 = P->i_a;
    int* d4 = P->i_b;
    size_t o = 0;
    for (int r = 0; r < R; r++) { c4[r] = 4 * cnt[r]; d4[r] = (int)(4 * o); dsp[r] = (int)o; o += (size_t)cnt[r]; }
    int rc = MPI_Allgatherv(sb, 4 * mine, MPI_DOUBLE, buf, c4, d4, MPI_DOUBLE, P->comm);
    ms_free(sb, 0);
    if (rc != MPI_SUCCESS) { ms_free(buf, 0); return mpi_fail(rc, "MPI_Allgatherv"); }
    size_t no = tot - p->n;
    double* x = ms_alloc(sizeof(double) * 3 * (no + 1));
    double* r = ms_alloc(sizeof(double) * (no + 1));
    if (!x || !r) { ms_free(x, 0); ms_free(r, 0); ms_free(buf, 0); return ms_error(MS_ERR_NOMEM, "out of memory (insertion)"); }
    size_t k = 0;
    for (int q = 0; q < R; q++) {
        if (q == P->rank) continue;
        for (int i = 0; i < cnt[q]; i++) {
            const double* b = &buf[4 * ((size_t)dsp[q] + (size_t)i)];
            x[3 * k] = b[0]; x[3 * k + 1] = b[1]; x[3 * k + 2] = b[2]; r[k] = b[3];
            k++;
        }
    }
    ms_free(buf, 0);
    *nout = no; *xo = x; *ro = r;
    return MS_OK;
}

static bool op_owns(ms_world* w, const double x[3]) { return par_owner(PAR(w), x) == PAR(w)->rank; }

static bool op_decomposed(const ms_world* w) { return PAR(w)->have_decomp; }

// The owned particles' positions and the n points x: rcb counts one array, so a rank holding
// both (only when particles were added before the first insertion) copies them together.
static ms_status op_decompose(ms_world* w, const double* x, size_t n)
{
    ms_par* P = PAR(w);
    const size_t m = w->p.n;
    double* all = (double*)x;
    if (m > 0) {
        all = ms_alloc(sizeof(double) * 3 * (m + n + 1));
        if (!all) return ms_error(MS_ERR_NOMEM, "out of memory (decomposition)");
        memcpy(all, w->p.x, sizeof(double) * 3 * m);
        if (n) memcpy(all + 3 * m, x, sizeof(double) * 3 * n);
    }
    ms_status st = rcb(P, w, all, m + n);
    if (all != x) ms_free(all, 0);
    if (st == MS_OK) P->fresh = true;
    return st;
}

// Gather the owned particles (and optionally the history records) on rank 0, sorted by id.
static int rec_cmp(const void* x, const void* y)
{
    const dem_hist_rec* a = x; const dem_hist_rec* b = y;
    if (a->a != b->a) return a->a < b->a ? -1 : 1;
    return a->b < b->b ? -1 : (a->b > b->b);
}

static ms_status gatherv_bytes(ms_par* P, const void* sb, size_t ns, size_t elem, void** rb, size_t* nr)
{
    const int R = P->size;
    int mine = (int)ns;
    int* cnt = P->i_c;
    MPI_TRY(MPI_Gather(&mine, 1, MPI_INT, cnt, 1, MPI_INT, 0, P->comm), "MPI_Gather");
    size_t tot = 0;
    if (P->rank == 0)
        for (int r = 0; r < R; r++) { P->i_a[r] = (int)((size_t)cnt[r] * elem); P->i_b[r] = (int)(tot * elem); tot += (size_t)cnt[r]; }
    *rb = ms_alloc(tot * elem + 1);
    if (!*rb) return ms_error(MS_ERR_NOMEM, "out of memory (gather)");
    MPI_TRY(MPI_Gatherv(sb, (int)(ns * elem), MPI_BYTE, *rb, P->i_a, P->i_b, MPI_BYTE, 0, P->comm), "MPI_Gatherv");
    *nr = tot;
    return MS_OK;
}

// The records travel in pieces of about PAR_GATHER_PIECE bytes, rank after rank, and rank 0 unpacks
// each piece as it arrives: rank 0 holds the gathered store and one piece (not also a buffer of
// every record, which doubled its peak at every output: docs/parallel.md "Memory per rank"), a
// sender one piece (not a packed copy of its particles). The store is filled in the order of
// the one gather it replaces (rank order, index order within a rank), so it is the same.
#define GATHER_TAG 11
ms_status par_gather_particles(ms_par* P, const ms_world* w, dem_particles* out)
{
    const dem_particles* p = &w->p;
    const size_t rs = dem_record_size(p);
    const size_t per = PAR_GATHER_PIECE / rs > 0 ? PAR_GATHER_PIECE / rs : 1; // records per piece
    const int R = P->size;
    int mine = (int)p->n;
    int* cnt = P->i_c;
    MPI_TRY(MPI_Gather(&mine, 1, MPI_INT, cnt, 1, MPI_INT, 0, P->comm), "MPI_Gather");
    dem_particles_init_like(out, p);
    unsigned char* buf = ms_alloc(rs * per);
    if (!buf) return ms_error(MS_ERR_NOMEM, "out of memory (gather)");
    if (P->rank != 0) {
        for (size_t k0 = 0; k0 < p->n; k0 += per) {
            const size_t m = p->n - k0 < per ? p->n - k0 : per;
            for (size_t k = 0; k < m; k++) pack(p, k0 + k, NULL, buf + rs * k);
            int rc = MPI_Send(buf, (int)(m * rs), MPI_BYTE, 0, GATHER_TAG, P->comm);
            if (rc != MPI_SUCCESS) { ms_free(buf, 0); return mpi_fail(rc, "MPI_Send"); }
        }
        ms_free(buf, 0);
        return MS_OK;
    }
    size_t tot = 0;
    for (int r = 0; r < R; r++) tot += (size_t)cnt[r];
    ms_status st = dem_particles_reserve(out, tot + 1);
    size_t o = 0;
    for (int r = 0; r < R; r++)
        for (size_t k0 = 0; k0 < (size_t)cnt[r]; k0 += per) {
            const size_t m = (size_t)cnt[r] - k0 < per ? (size_t)cnt[r] - k0 : per;
            if (r != 0) { // received after a failure here too, so that no sender waits for ever
                int rc = MPI_Recv(buf, (int)(m * rs), MPI_BYTE, r, GATHER_TAG, P->comm, MPI_STATUS_IGNORE);
                if (rc != MPI_SUCCESS && st == MS_OK) st = mpi_fail(rc, "MPI_Recv");
            } else if (st == MS_OK)
                for (size_t k = 0; k < m; k++) pack(p, k0 + k, NULL, buf + rs * k);
            if (st == MS_OK) for (size_t k = 0; k < m; k++) dem_record_unpack(out, o + k, buf + rs * k);
            o += m;
        }
    ms_free(buf, 0);
    out->n = st == MS_OK ? tot : 0;
    if (st == MS_OK) st = dem_particles_sort(out, out->id); // ids are unique: id order
    return st;
}

static ms_status op_save(const ms_world* w, const char* path)
{
    ms_par* P = PAR(w);
    dem_particles all;
    ms_status st = par_gather_particles(P, w, &all);
    dem_hist_rec* rec = NULL;
    size_t np = 0, nw = 0;
    if (st == MS_OK) st = dem_ordered_history(w, &rec, &np, &nw);
    double removed = (double)w->removed;
    MPI_Allreduce(MPI_IN_PLACE, &removed, 1, MPI_DOUBLE, MPI_SUM, P->comm);
    if (st == MS_OK) {
        // particle records, then wall records, each gathered and sorted
        hrec* hb = ms_alloc(sizeof(hrec) * (np + nw + 1));
        if (!hb) st = ms_error(MS_ERR_NOMEM, "out of memory (checkpoint)");
        else {
            for (size_t k = 0; k < np + nw; k++) hb[k] = (hrec){rec[k], k >= np};
            void* rb = NULL;
            size_t nr = 0;
            st = gatherv_bytes(P, hb, np + nw, sizeof(hrec), &rb, &nr);
            ms_free(hb, 0);
            if (st == MS_OK && P->rank == 0) {
                dem_hist_rec* all_rec = ms_alloc(sizeof(dem_hist_rec) * (nr + 1));
                size_t cp = 0;
                for (size_t k = 0; k < nr; k++) if (((hrec*)rb)[k].wall == 0) all_rec[cp++] = ((hrec*)rb)[k].r;
                size_t c = cp;
                for (size_t k = 0; k < nr; k++) if (((hrec*)rb)[k].wall != 0) all_rec[c++] = ((hrec*)rb)[k].r;
                qsort(all_rec, cp, sizeof(dem_hist_rec), rec_cmp);
                qsort(all_rec + cp, c - cp, sizeof(dem_hist_rec), rec_cmp);
                ms_world tmp = *w;
                tmp.removed = (int64_t)removed;
                st = dem_checkpoint_write(&tmp, &all, all_rec, cp, c - cp, path);
                ms_free(all_rec, 0);
            }
            ms_free(rb, 0);
        }
    }
    ms_free(rec, 0);
    if (P->rank == 0) dem_particles_free(&all);
    // every rank returns rank 0's status (the message travels with the status code only)
    int code = (int)st;
    MPI_Bcast(&code, 1, MPI_INT, 0, P->comm);
    if (code != MS_OK && P->rank != 0) return ms_error((ms_status)code, "writing checkpoint %s failed on rank 0", path);
    return (ms_status)code;
}

static const dem_par_ops OPS = {op_exchange, op_update,  op_ghost_vec3, op_ghost_vecn, op_reduce,
                                op_gather_xr, op_owns,    op_decomposed, op_decompose,  op_save};

ms_status par_attach(ms_world* w, MPI_Comm comm, double threshold)
{
    if (w->step >= 0) return ms_error(MS_ERR_INPUT, "ms_parallel_attach: attach before the first step");
    ms_par* P = ms_calloc(1, sizeof *P);
    if (!P) return ms_error(MS_ERR_NOMEM, "out of memory");
    P->comm = comm;
    MPI_Comm_rank(comm, &P->rank);
    MPI_Comm_size(comm, &P->size);
    const size_t R = (size_t)P->size;
    P->threshold = threshold > 1.0 ? threshold : 1.2;
    P->node = ms_calloc(2 * R + 1, sizeof *P->node);
    P->boxes = ms_calloc(6 * R, sizeof(double));
    P->scount = ms_calloc(R, sizeof(int)); P->rcount = ms_calloc(R, sizeof(int));
    P->sdispl = ms_calloc(R + 1, sizeof(int)); P->rdispl = ms_calloc(R + 1, sizeof(int));
    P->i_a = ms_calloc(R + 1, sizeof(int)); P->i_b = ms_calloc(R + 1, sizeof(int));
    P->i_c = ms_calloc(R + 1, sizeof(int)); P->i_d = ms_calloc(R + 1, sizeof(int));
    P->nb = ms_calloc(R, sizeof(int));
    P->req = ms_calloc(2 * R + 2, sizeof(MPI_Request));
    if (!P->node || !P->boxes || !P->scount || !P->rcount || !P->sdispl || !P->rdispl || !P->i_a || !P->i_b || !P->i_c ||
        !P->i_d || !P->nb || !P->req) {
        par_free(P);
        return ms_error(MS_ERR_NOMEM, "out of memory");
    }
    w->par = P;
    w->par_ops = &OPS;
    w->ops = &dem_ordered_ops;
    w->rank = P->rank;
    w->nranks = P->size;
    w->free_par = par_free_void;
    return MS_OK;
}

void par_free(ms_par* P)
{
    if (!P) return;
    ms_free(P->node, 0); ms_free(P->boxes, 0); ms_free(P->scount, 0); ms_free(P->rcount, 0); ms_free(P->sdispl, 0); ms_free(P->rdispl, 0);
    ms_free(P->i_a, 0); ms_free(P->i_b, 0); ms_free(P->i_c, 0); ms_free(P->i_d, 0); ms_free(P->nb, 0); ms_free(P->req, 0);
    ms_free(P->sidx, 0); ms_free(P->sshift, 0); ms_free(P->sbuf, 0); ms_free(P->rbuf, 0);
    ms_free(P->maps, 0);
    ms_free(P, 0);
}
void par_free_void(void* p) { par_free((ms_par*)p); }

void par_stats(const ms_world* w, ms_parallel_stats* s)
{
    memset(s, 0, sizeof *s);
    const ms_par* P = PAR(w); // NULL unless attached
    if (!P) { s->ranks = 1; s->owned = w->p.n; s->ghosts = w->p.ng; s->imbalance = 1.0; return; }
    s->ranks = P->size;
    s->rebalances = P->rebalances;
    s->migrated = P->migrated;
    s->bytes_step = P->bytes_step;
    s->bytes_moments = P->bytes_moments;
    s->bytes_rebuild = P->bytes_rebuild;
    s->ghost_updates = P->ghost_updates;
    s->moment_exchanges = P->moment_exchanges;
    s->owned = w->p.n;
    s->ghosts = w->p.ng;
    s->imbalance = P->imbalance;
    s->map_moves = P->map_moves;
    s->bytes_map = P->bytes_map;
}
