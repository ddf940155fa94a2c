// The field maps of a distributed run, kept per rank (docs/parallel.md "The field map under MPI").
//
// A field map's tricubic B-spline coefficients (src/field/fieldmap.c) are read at a point x
// through the 4 x 4 (x 4) coefficients of the grid cell of x. Under MPI the magnetic step
// evaluates the map at the owned particles only, and an owned particle stays, until the next
// neighbour-list rebuild, within skin/2 of where it was at the rebuild (the rebuild criterion,
// src/dem/world.c), when it was inside its rank's RCB box (migration). So each rank needs the
// coefficients of the cells that meet its box widened by skin/2: field_map_range gives that
// block of coefficient indices (with the clamp policy's clamping into the grid).
//
// At every rebuild (exchange, after migration) each rank checks that its block covers its box
// widened by skin/2 (the box moves when the decomposition is recomputed; the adaptive skin can
// grow) and is at most 5/4 of the block of its box widened by one skin (the whole map before the
// first decomposition; a box that shrank). If any rank's is not, every rank takes the block of
// its box widened by one skin (twice the need, so that small changes do not move it again) from
// the ranks that hold it:
//   - a rank whose old block holds its whole new block keeps it in place, compacted in the old
//     block's storage (the first localisation, from the whole map every rank built, is of this
//     kind: no message, and no second block beside the whole map at the start-up peak);
//   - otherwise every rank whose old block meets the new one sends the intersection
//     (MPI_Alltoallv); overlaps are sent more than once, and the copies are equal.
// The old blocks of all ranks cover the whole coefficient grid (the boxes tile space), so the
// new block is always complete; the receiver checks that it is. The coefficients are copied,
// never recomputed, so a distributed run evaluates bitwise the same field as one rank.
// A FEM map (field_map_defer, ms_fem_result_field_local) holds no block before the first
// localisation: there each rank builds the block of its box widened by one skin from the FEM
// solution (fieldmap.c: the whole map's arithmetic on the same samples, so the same bits), with
// no message, and no rank ever holds the whole map.
#include <limits.h>
#include <mpi.h>
#include <string.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "field/field.h"
#include "magsep/internal/fileio.h"
#include "parallel/parallel_internal.h"

typedef struct blk { size_t a[3], b[3]; } blk;

static size_t blk_vol(const blk* k)
{
    size_t v = 1;
    for (int d = 0; d < 3; d++) v *= k->b[d] > k->a[d] ? k->b[d] - k->a[d] : 0;
    return v;
}

static bool blk_contains(const blk* out, const blk* in)
{
    for (int d = 0; d < 3; d++)
        if (in->a[d] < out->a[d] || in->b[d] > out->b[d]) return false;
    return true;
}

static blk blk_meet(const blk* p, const blk* q)
{
    blk r;
    for (int d = 0; d < 3; d++) {
        r.a[d] = p->a[d] > q->a[d] ? p->a[d] : q->a[d];
        r.b[d] = p->b[d] < q->b[d] ? p->b[d] : q->b[d];
        if (r.b[d] < r.a[d]) r.b[d] = r.a[d];
    }
    return r;
}

// Offset (in doubles) of index (i, j, k) in the coefficients of block k.
static size_t blk_at(const blk* k, size_t i, size_t j, size_t l)
{
    return 3 * ((i - k->a[0]) + (k->b[0] - k->a[0]) * ((j - k->a[1]) + (k->b[1] - k->a[1]) * (l - k->a[2])));
}

// Copy the part `in` of block src (coefficients s) into block dst (coefficients t), or, with
// dst NULL, into the buffer t (i fastest); with src NULL, from the buffer s. Marks what it wrote.
static void blk_copy(const blk* src, const double* s, const blk* dst, double* t, const blk* in, uint8_t* mark)
{
    size_t q = 0;
    for (size_t l = in->a[2]; l < in->b[2]; l++)
        for (size_t j = in->a[1]; j < in->b[1]; j++)
            for (size_t i = in->a[0]; i < in->b[0]; i++, q += 3) {
                const double* from = src ? s + blk_at(src, i, j, l) : s + q;
                double* to = dst ? t + blk_at(dst, i, j, l) : t + q;
                to[0] = from[0]; to[1] = from[1]; to[2] = from[2];
                if (mark) mark[blk_at(dst, i, j, l) / 3] = 1;
            }
}

static ms_status map_fail(int rc, const char* what)
{
    char s[MPI_MAX_ERROR_STRING];
    int l = 0;
    MPI_Error_string(rc, s, &l);
    return ms_error(MS_ERR_IO, "MPI: %s failed (field map): %s", what, s);
}
#define MAP_TRY(call, what) do { int rc_ = (call); if (rc_ != MPI_SUCCESS) return map_fail(rc_, what); } while (0)

// The block of this rank's box widened by `margin` (m).
static blk box_block(const ms_par* P, const ms_field* f, double margin)
{
    const double* bx = P->boxes + 6 * P->rank;
    double lo[3], hi[3];
    for (int d = 0; d < 3; d++) { lo[d] = bx[d] - margin; hi[d] = bx[3 + d] + margin; }
    blk k;
    field_map_range(f, lo, hi, k.a, k.b);
    return k;
}

// Move map f to the blocks nw (this rank's new block; every rank calls it).
static ms_status map_move(ms_par* P, ms_field* f, const blk* nw)
{
    const int R = P->size, me = P->rank;
    blk old;
    const double* oc = field_map_block(f, old.a, old.b, NULL);
    // every rank's old and new block
    int64_t mine[12];
    for (int d = 0; d < 3; d++) {
        mine[d] = (int64_t)old.a[d]; mine[3 + d] = (int64_t)old.b[d];
        mine[6 + d] = (int64_t)nw->a[d]; mine[9 + d] = (int64_t)nw->b[d];
    }
    int64_t* all = ms_alloc(sizeof(int64_t) * 12 * (size_t)R);
    blk* ob = ms_alloc(sizeof(blk) * (size_t)R);
    blk* nb = ms_alloc(sizeof(blk) * (size_t)R);
    int* cnt = ms_calloc(4 * (size_t)R + 2, sizeof(int));
    if (!all || !ob || !nb || !cnt) {
        ms_free(all, 0); ms_free(ob, 0); ms_free(nb, 0); ms_free(cnt, 0);
        return ms_error(MS_ERR_NOMEM, "out of memory (field map blocks)");
    }
    ms_status st = MS_OK;
    int rc = MPI_Allgather(mine, 12, MPI_INT64_T, all, 12, MPI_INT64_T, P->comm);
    if (rc != MPI_SUCCESS) st = map_fail(rc, "MPI_Allgather");
    for (int r = 0; r < R && st == MS_OK; r++)
        for (int d = 0; d < 3; d++) {
            ob[r].a[d] = (size_t)all[12 * r + d]; ob[r].b[d] = (size_t)all[12 * r + 3 + d];
            nb[r].a[d] = (size_t)all[12 * r + 6 + d]; nb[r].b[d] = (size_t)all[12 * r + 9 + d];
        }
    // who sends to whom: a receiver whose old block holds its new one serves itself
    int *sc = cnt, *sd = cnt + R, *rcn = cnt + 2 * R, *rd = cnt + 3 * R;
    size_t stot = 0, rtot = 0;
    for (int r = 0; r < R && st == MS_OK; r++) {
        size_t s = 0, q = 0;
        if (r != me && !blk_contains(&ob[r], &nb[r])) { blk I = blk_meet(&old, &nb[r]); s = 3 * blk_vol(&I); }
        if (r != me && !blk_contains(&old, nw)) { blk I = blk_meet(&ob[r], nw); q = 3 * blk_vol(&I); }
        if (s > INT_MAX || q > INT_MAX || stot + s > INT_MAX || rtot + q > INT_MAX)
            st = ms_error(MS_ERR_RANGE, "field map: a block of more than %d coefficients to exchange between ranks "
                          "(use more ranks, or numerics.local_field_map: false)", INT_MAX);
        sc[r] = (int)s; sd[r] = (int)stot; stot += s;
        rcn[r] = (int)q; rd[r] = (int)rtot; rtot += q;
    }
    const size_t nvol = blk_vol(nw), nbytes = sizeof(double) * 3 * nvol;
    // a rank whose old block holds its new one keeps it in place (field_map_shrink_block, after
    // it has sent its parts): no second block beside the old one (the first localisation, from
    // the whole map, is the start-up peak of the run)
    const bool self = blk_contains(&old, nw);
    double* nc = st == MS_OK && !self ? ms_alloc(nbytes + sizeof(double)) : NULL;
    uint8_t* mark = st == MS_OK && !self ? ms_calloc(nvol + 1, 1) : NULL;
    double* sbuf = st == MS_OK ? ms_alloc(sizeof(double) * (stot + 1)) : NULL;
    double* rbuf = st == MS_OK ? ms_alloc(sizeof(double) * (rtot + 1)) : NULL;
    if (st == MS_OK && ((!self && (!nc || !mark)) || !sbuf || !rbuf)) st = ms_error(MS_ERR_NOMEM, "out of memory (field map blocks)");
    // a rank that failed still takes part in the collective below (with nothing), then all agree
    st = ms_parallel_agree(st, true); // all ranks go on to the exchange, or none
    if (st != MS_OK) {
        ms_free(all, 0); ms_free(ob, 0); ms_free(nb, 0); ms_free(cnt, 0);
        ms_free(nc, 0); ms_free(mark, 0); ms_free(sbuf, 0); ms_free(rbuf, 0);
        return st;
    }
    for (int r = 0; r < R; r++)
        if (sc[r]) { blk I = blk_meet(&old, &nb[r]); blk_copy(&old, oc, NULL, sbuf + sd[r], &I, NULL); }
    rc = MPI_Alltoallv(sbuf, sc, sd, MPI_DOUBLE, rbuf, rcn, rd, MPI_DOUBLE, P->comm);
    if (rc != MPI_SUCCESS) st = map_fail(rc, "MPI_Alltoallv");
    if (st == MS_OK && self) {
        st = field_map_shrink_block(f, nw->a, nw->b);
    } else if (st == MS_OK) {
        blk I = blk_meet(&old, nw); // from this rank's own old block
        blk_copy(&old, oc, nw, nc, &I, mark);
        for (int r = 0; r < R; r++)
            if (rcn[r]) { blk J = blk_meet(&ob[r], nw); blk_copy(NULL, rbuf + rd[r], nw, nc, &J, mark); }
        for (size_t q = 0; q < nvol; q++)
            if (!mark[q]) {
                st = ms_error(MS_ERR_INTERNAL, "field map: rank %d's new block misses coefficient %zu (no rank held it)", me, q);
                break;
            }
    }
    for (int r = 0; r < R; r++) if (r != me) P->bytes_map += sizeof(double) * (double)sc[r];
    ms_free(all, 0); ms_free(ob, 0); ms_free(nb, 0); ms_free(cnt, 0);
    ms_free(mark, 0); ms_free(sbuf, 0); ms_free(rbuf, 0);
    st = ms_parallel_agree(st, true);
    if (st != MS_OK) { ms_free(nc, 0); return st; }
    if (!self) field_map_set_block(f, nw->a, nw->b, nc, nbytes + sizeof(double));
    return MS_OK;
}

ms_status par_maps_localise(ms_par* P, ms_world* w)
{
    if (!P->nmaps) return MS_OK;
    // the owned particles stay within skin/2 of their position at this rebuild (1e-6 of it and
    // a cell's round-off to spare: the criterion is d^2 > skin^2/4)
    const double need = 0.5 * w->skin * (1.0 + 1e-6), keep = w->skin;
    for (int k = 0; k < P->nmaps; k++) {
        ms_field* f = P->maps[k];
        blk cur, nd = box_block(P, f, need), nw = box_block(P, f, keep);
        field_map_block(f, cur.a, cur.b, NULL);
        // move when the block misses what the box needs, or is more than 5/4 of what it keeps
        // (the whole map before the first decomposition; a box that shrank)
        int moves = !blk_contains(&cur, &nd) || 4 * blk_vol(&cur) > 5 * blk_vol(&nw);
        // a map built per block (field_map_defer: a FEM map, ms_fem_result_field_local) holds
        // nothing until now: each rank builds its block from the samples, with no message
        const int deferred = field_map_deferred(f);
        int q[3] = {moves, deferred, !deferred};
        MAP_TRY(MPI_Allreduce(MPI_IN_PLACE, q, 3, MPI_INT, MPI_MAX, P->comm), "MPI_Allreduce");
        if (q[1] && q[2]) return ms_error(MS_ERR_INTERNAL, "field map %d is built per block on some ranks only", k);
        if (deferred) {
            MS_TRY(ms_parallel_agree(field_map_build_block(f, nw.a, nw.b), true));
            P->map_moves++;
            continue;
        }
        if (!q[0]) continue;
        MS_TRY(map_move(P, f, &nw));
        P->map_moves++;
#ifdef __GLIBC__
        malloc_trim(0); // give the freed whole map back to the system (glibc keeps freed heap otherwise)
#endif
    }
    return MS_OK;
}

ms_status ms_parallel_local_field(ms_world* w, ms_field* f)
{
    ms_par* P = (ms_par*)w->par;
    if (!f) return MS_OK;
    if (!P) return field_maps_build_whole(f); // not distributed: the world keeps the whole map
    if (w->step >= 0) return ms_error(MS_ERR_INPUT, "ms_parallel_local_field: call before the first step");
    for (int k = 0; k < ms_field_part_count(f); k++) {
        ms_field* q = (ms_field*)ms_field_part(f, k); // the parts belong to f, which the caller lets us change
        if (!field_is_map(q)) continue;
        ms_field** m = ms_realloc(P->maps, sizeof *m * (size_t)P->nmaps, sizeof *m * (size_t)(P->nmaps + 1));
        if (!m) return ms_error(MS_ERR_NOMEM, "out of memory");
        P->maps = m;
        P->maps[P->nmaps++] = q;
    }
    return MS_OK;
}

// ---- the FEM map sampled by parts (docs/parallel.md "The field map under MPI") ---------------
//
// The map grid's x lines L = j + n1 k are split in R contiguous ranges, rank r's
// [L_r, L_{r+1}) with L_r = floor(r N / R) (N = n1 n2 lines), and each rank samples only its
// lines from the FEM solution (which it keeps, 0.2 MB for hgms-small, not the samples), in
// pieces of 64 kB (CHUNK_DOUBLES) or 1/64 of the rank's share of the map if larger (at most
// about 64 pieces a rank), twice:
//   - right after the solve, for field_map.csv: rank 0 writes its own pieces, then every other
//     rank's received in rank order (the lines of ms_fem_write_map_csv, in its order: the same
//     bytes);
//   - at the first localisation, for the blocks: a rank's block [a, b) needs the x pass's
//     columns a0 .. b0 - 1 of every line (the y and z passes filter whole columns), and a
//     line's x pass needs nothing but its own samples; so each rank filters each piece of its
//     lines along x (field_map_xfilter_lines) and sends every rank its columns of it (a strided
//     MPI datatype, no send buffer) straight into the receiver's block storage; the y and z
//     passes then run there as for the whole map (fieldmap.c map_build), and the FEM solution
//     is freed.
// The same samples and the same arithmetic: bitwise the whole map's coefficients. No rank
// samples more than twice its share of the lines, and none holds more than its block and a piece.

enum { CHUNK_DOUBLES = 1 << 13 }; // at least 64 kB a piece

typedef struct map_split {
    MPI_Comm comm;
    int R, me;
    size_t n0, m0, n1, N; // samples per x line, coefficients per line, lines per plane, lines
    size_t L0, L1;        // this rank's lines
    size_t chunk;         // lines per piece
    ms_fem_result* r;     // the solution, sampled by pieces
} map_split;

static size_t split_first(size_t N, int R, int r)
{
    const size_t rr = (size_t)r, RR = (size_t)R;
    return rr * (N / RR) + rr * (N % RR) / RR; // floor(r N / R) without overflow
}

static void split_release(void* ctx)
{
    map_split* q = ctx;
    if (!q) return;
    ms_fem_result_destroy(&q->r);
    ms_free(q, sizeof *q);
}

// field_map_rows.xpass: columns a0 .. b0 - 1 of every line L into c + 3 w0 L.
static ms_status split_xpass(void* ctx, double* c, size_t a0, size_t b0)
{
    map_split* q = ctx;
    const int R = q->R;
    const size_t w0 = b0 - a0, line = 3 * q->m0, chunk = q->chunk;
    double* piece = ms_alloc(sizeof(double) * line * chunk);
    int64_t mine[2] = {(int64_t)a0, (int64_t)b0};
    int64_t* ab = ms_alloc(sizeof(int64_t) * 2 * (size_t)R);
    // the receives: every other rank's pieces
    size_t nrecv = 0;
    for (int s = 0; s < R; s++)
        if (s != q->me) nrecv += (split_first(q->N, R, s + 1) - split_first(q->N, R, s) + chunk - 1) / chunk;
    MPI_Request* rq = ms_alloc(sizeof(MPI_Request) * (nrecv + (size_t)R + 1));
    MPI_Datatype* ty = ms_alloc(sizeof(MPI_Datatype) * ((size_t)R + 1));
    int ok = c && piece && ab && rq && ty;
    MAP_TRY(MPI_Allreduce(MPI_IN_PLACE, &ok, 1, MPI_INT, MPI_MIN, q->comm), "MPI_Allreduce");
    if (!ok) {
        ms_free(piece, 0); ms_free(ab, 0); ms_free(rq, 0); ms_free(ty, 0);
        return ms_error(MS_ERR_NOMEM, "field map: out of memory for the block of columns %zu .. %zu (on this rank or another)", a0, b0);
    }
    ms_status st = MS_OK;
    int rc = MPI_Allgather(mine, 2, MPI_INT64_T, ab, 2, MPI_INT64_T, q->comm);
    if (rc != MPI_SUCCESS) st = map_fail(rc, "MPI_Allgather");
    // one datatype per receiver r: a line's 3 w_r doubles of its columns, with the extent of a
    // whole line (3 m0), so that a count of k sends k lines of a piece
    int nty = 0;
    for (int r = 0; r < R && st == MS_OK; r++) {
        const size_t wr = (size_t)(ab[2 * r + 1] - ab[2 * r]);
        if (3 * q->m0 > INT_MAX || chunk * 3 * wr > INT_MAX) {
            st = ms_error(MS_ERR_RANGE, "field map: lines of more than %d values to exchange (use numerics.local_field_map: false)", INT_MAX);
            break;
        }
        rc = MPI_Type_vector(1, (int)(3 * wr), (int)line, MPI_DOUBLE, &ty[r]);
        MPI_Datatype t1 = ty[r];
        if (rc == MPI_SUCCESS) rc = MPI_Type_create_resized(t1, 0, (MPI_Aint)(sizeof(double) * line), &ty[r]); // one line apart
        if (rc == MPI_SUCCESS) MPI_Type_free(&t1);
        if (rc == MPI_SUCCESS) rc = MPI_Type_commit(&ty[r]);
        if (rc != MPI_SUCCESS) { st = map_fail(rc, "MPI_Type_vector"); break; }
        nty = r + 1;
    }
    st = ms_parallel_agree(st, true);
    if (st != MS_OK) { // before any message: every rank returns
        for (int t = 0; t < nty; t++) MPI_Type_free(&ty[t]);
        ms_free(piece, 0); ms_free(ab, 0); ms_free(rq, 0); ms_free(ty, 0);
        return st;
    }
    int nreq = 0;
    for (int s = 0; s < R && st == MS_OK; s++) {
        if (s == q->me) continue;
        const size_t Ls = split_first(q->N, R, s), Le = split_first(q->N, R, s + 1);
        // (an MPI failure from here on is fatal under MPI's default error handler)
        for (size_t L = Ls; L < Le; L += chunk) {
            const size_t k = Le - L < chunk ? Le - L : chunk;
            rc = MPI_Irecv(c + 3 * w0 * L, (int)(3 * w0 * k), MPI_DOUBLE, s, 7, q->comm, &rq[nreq++]);
            if (rc != MPI_SUCCESS) { st = map_fail(rc, "MPI_Irecv"); break; }
        }
    }
    // this rank's pieces: sampled, filtered along x, their columns sent to every rank
    const int r0 = nreq;
    for (size_t L = q->L0; L < q->L1 && st == MS_OK; L += chunk) {
        const size_t k = q->L1 - L < chunk ? q->L1 - L : chunk;
        st = fem_result_sample_lines(q->r, L, L + k, piece, q->m0);
        if (st == MS_OK) st = field_map_xfilter_lines(q->n0, k, piece);
        if (st != MS_OK) break; // (the other ranks then wait on this rank's pieces: MPI_Abort below)
        int ns = r0;
        for (int r = 0; r < R && st == MS_OK; r++) {
            const size_t ar = (size_t)ab[2 * r];
            if (r == q->me) {
                for (size_t t = 0; t < k; t++) memcpy(c + 3 * w0 * (L + t), piece + line * t + 3 * a0, sizeof(double) * 3 * w0);
                continue;
            }
            rc = MPI_Isend(piece + 3 * ar, (int)k, ty[r], r, 7, q->comm, &rq[ns++]);
            if (rc != MPI_SUCCESS) st = map_fail(rc, "MPI_Isend");
        }
        rc = MPI_Waitall(ns - r0, rq + r0, MPI_STATUSES_IGNORE); // the piece is reused
        if (rc != MPI_SUCCESS && st == MS_OK) st = map_fail(rc, "MPI_Waitall");
    }
    if (st != MS_OK) {
        // a rank that cannot sample its lines leaves the others waiting for them: stop the run
        ms_log(MS_LOG_ERROR, "%s", ms_last_error());
        MPI_Abort(q->comm, 1);
    }
    rc = r0 ? MPI_Waitall(r0, rq, MPI_STATUSES_IGNORE) : MPI_SUCCESS;
    if (rc != MPI_SUCCESS && st == MS_OK) st = map_fail(rc, "MPI_Waitall");
    for (int t = 0; t < nty; t++) MPI_Type_free(&ty[t]);
    ms_free(piece, 0); ms_free(ab, 0); ms_free(rq, 0); ms_free(ty, 0);
    return ms_parallel_agree(st, true);
}

// field_map.csv on rank 0 from every rank's samples, lines in rank order, in pieces.
static ms_status split_write_csv(const map_split* q, int dims, const size_t n[3], const double o[3], const double h[3],
                                 const char* path)
{
    core_afile af;
    ms_status st = q->me == 0 ? core_afile_open(&af, path) : MS_OK;
    const bool opened = q->me == 0 && st == MS_OK;
    const size_t line = 3 * q->m0, chunk = q->chunk;
    double* buf = ms_alloc(sizeof(double) * line * chunk);
    if (!buf) st = ms_error(MS_ERR_NOMEM, "out of memory (field_map.csv)");
    if (line * chunk > INT_MAX) st = ms_error(MS_ERR_RANGE, "field_map.csv: map lines of more than %d values", INT_MAX);
    st = ms_parallel_agree(st, true);
    if (st != MS_OK) {
        ms_free(buf, 0);
        if (opened) core_afile_abort(&af);
        return st;
    }
    if (q->me == 0) {
        fem_map_csv_header(af.fp, dims);
        for (int s = 0; s < q->R && st == MS_OK; s++) {
            const size_t Ls = split_first(q->N, q->R, s), Le = split_first(q->N, q->R, s + 1);
            for (size_t L = Ls; L < Le && st == MS_OK; L += chunk) {
                const size_t k = Le - L < chunk ? Le - L : chunk;
                if (s == 0) st = fem_result_sample_lines(q->r, L, L + k, buf, q->m0);
                else {
                    int rc = MPI_Recv(buf, (int)(line * k), MPI_DOUBLE, s, 8, q->comm, MPI_STATUS_IGNORE);
                    if (rc != MPI_SUCCESS) st = map_fail(rc, "MPI_Recv");
                }
                if (st == MS_OK) fem_map_csv_lines(af.fp, dims, n, o, h, L, L + k, buf, q->m0);
            }
        }
        if (st == MS_OK) st = core_afile_commit(&af);
        else core_afile_abort(&af);
    } else {
        for (size_t L = q->L0; L < q->L1 && st == MS_OK; L += chunk) {
            const size_t k = q->L1 - L < chunk ? q->L1 - L : chunk;
            st = fem_result_sample_lines(q->r, L, L + k, buf, q->m0);
            int rc = st == MS_OK ? MPI_Send(buf, (int)(line * k), MPI_DOUBLE, 0, 8, q->comm) : MPI_SUCCESS;
            if (rc != MPI_SUCCESS) st = map_fail(rc, "MPI_Send");
        }
    }
    if (st != MS_OK) {
        // rank 0 waits for every rank's lines in turn: a rank that cannot sample its lines stops the run
        ms_log(MS_LOG_ERROR, "%s", ms_last_error());
        MPI_Abort(q->comm, 1);
    }
    ms_free(buf, 0);
    return ms_parallel_agree(st, true);
}

ms_status ms_parallel_fem_map(ms_world* w, ms_fem_result** rp, const char* csv, ms_field** map)
{
    if (!rp || !*rp || !map) return ms_error(MS_ERR_INPUT, "ms_parallel_fem_map: NULL argument");
    *map = NULL;
    ms_par* P = (ms_par*)w->par;
    ms_fem_result* r = *rp;
    *rp = NULL; // taken over, also on failure
    if (!P) {
        ms_fem_result_destroy(&r);
        return ms_error(MS_ERR_INPUT, "ms_parallel_fem_map: the world is not distributed (call ms_parallel_attach first)");
    }
    int dims = 0;
    size_t n[3];
    double o[3], h[3];
    ms_fieldmap_outside pol;
    ms_status st = fem_result_map_grid(r, &dims, n, o, h, &pol);
    map_split* q = st == MS_OK ? ms_calloc(1, sizeof *q) : NULL;
    if (st == MS_OK && !q) st = ms_error(MS_ERR_NOMEM, "out of memory (field map)");
    st = ms_parallel_agree(st, true); // all ranks go on, or none
    if (st != MS_OK) {
        ms_free(q, q ? sizeof *q : 0);
        ms_fem_result_destroy(&r);
        return st;
    }
    q->comm = P->comm; q->R = P->size; q->me = P->rank; q->r = r;
    q->n0 = n[0]; q->m0 = n[0] + 2; q->n1 = n[1]; q->N = n[1] * n[2];
    q->L0 = split_first(q->N, q->R, q->me); q->L1 = split_first(q->N, q->R, q->me + 1);
    const size_t share = 3 * q->m0 * (q->N / (size_t)q->R + 1) / 64;
    q->chunk = 1 + (share > CHUNK_DOUBLES ? share : CHUNK_DOUBLES) / (3 * q->m0);
    fem_result_drop_samples(r); // the solve's samples of the whole grid (without map.defer): not read
    int write = csv != NULL; // rank 0's path decides
    if (MPI_Bcast(&write, 1, MPI_INT, 0, P->comm) != MPI_SUCCESS) st = ms_error(MS_ERR_IO, "MPI: MPI_Bcast failed (field map)");
    st = ms_parallel_agree(st, true);
    if (st == MS_OK && write) st = split_write_csv(q, dims, n, o, h, csv);
    if (st != MS_OK) { split_release(q); return st; }
    const field_map_rows rows = {NULL, split_release, q, split_xpass};
    return field_map_defer(dims, n, o, h, pol, &rows, map);
}
