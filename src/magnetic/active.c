// The active set of the cyclic iteration (def.active_set; docs/magnetics.md, "Convergence
// control"). After a few cycles of a warm-started step most particles no longer change by more
// than tol; only those that do (particles snapping together, their chains) keep the iteration
// going. A sparse cycle then moves only the flagged particles A = {i : |dm_i| / |m_i| > tol} of the
// last cycle to their last output and updates the pair sums of their partners incrementally:
//   x_i <- y_i (i in A), x_i kept (i not in A),   S_k <- S_k + sum_{i in A} T_ki (y_i - x_i),
//   h_k = H0_k + S_k (+ the wall image of x_k),   y_k = law(h_k),
// so h stays the field of the current inputs x (up to the round-off of the increments) and the
// stopping test is the plain one: max_k |y_k - x_k| / |y_k| < tol over ALL particles (the ones
// not recomputed keep their last, exact, change). The fixed point is the same; the converged
// result differs from plain cycling by the O(tol) that any stopping test leaves.
//
// Cost: a sparse cycle touches only the records of the particles it recomputes, the set
// N(A) = A and the partners of A. A record lies in the row of its first particle; for the
// partners in the other direction the first sparse cycle of a topology (list build) builds the
// TRANSPOSED candidate index (a counting sort of the candidates by their second particle), so
// that each particle k of N(A) gathers
//   dS_k = sum_{e in row k, j = rown[e] in A} T_e D_j + sum_{c in trans(k), i = row(c) in A} T_e(c) D_i
// (T_e is even in n: the same tensor for both directions), in that fixed order, D = y - x of the
// flagged particles. The record e(c) of an interacting candidate c of row i is astart[i] plus the
// number of interacting candidates of row i before c (the geometry's flags cact), counted only
// for the few candidates whose row is flagged. Each particle sums its own change (a gather, no
// scatter), so the sums have a fixed order and the results are bitwise independent of the thread
// count. A periodic ghost's candidate names its owner, so ghosts need nothing of their own.
// Besides the records of N(A), a sparse cycle costs two byte scans of the flags and the
// statistics of the blocks (MAG_BLOCK particles) that hold a particle of N(A); a block without
// one keeps the statistics of the last cycle in blk (its inputs and outputs did not change, and
// none of them is flagged), bitwise what recomputing them gives. Serial back-end (half list),
// double precision only.
#include <string.h>

#include "magnetic/magnetic_internal.h"
#include "magnetic/nearfield.h"

ms_status mag_active_reserve(ms_magnetic* M)
{
    const size_t n = M->w->p.n;
    MS_TRY(GROW(M->act, M->act_cap, n + 1));
    MS_TRY(GROW(M->act2, M->act2_cap, n + 1));
    MS_TRY(GROW(M->S, M->S_cap, 3 * n + 3));
    MS_TRY(GROW(M->D, M->D_cap, 3 * n + 3));
    const size_t nb = (n + MAG_BLOCK - 1) / MAG_BLOCK + 1;
    MS_TRY(GROW(M->cblk, M->cblk_cap, nb));
    MS_TRY(GROW(M->tstart, M->tstart_cap, n + 2));
    MS_TRY(GROW(M->tcand, M->tcand_cap, M->nent + 1));
    MS_TRY(GROW(M->trow, M->trow_cap, M->nent + 1));
    const size_t tch_old = M->tch_cap;
    MS_TRY(GROW(M->tch, M->tch_cap, n + 1));
    if (M->tch_cap != tch_old) memset(M->tch, 0, M->tch_cap);
    const size_t tb_old = M->tblk_cap;
    MS_TRY(GROW(M->tblk, M->tblk_cap, nb));
    if (M->tblk_cap != tb_old) memset(M->tblk, 0, M->tblk_cap);
    return MS_OK;
}

/// The owner of candidate c's second particle (a near code is an owned position, a far one names
/// its slot).
static inline int32_t cand_owner(const ms_magnetic* M, int64_t c)
{
    const int32_t code = M->cj[c];
    return code >= 0 ? code : M->farown[-(int64_t)code - 1];
}

/// The transposed candidate index of this topology: a counting sort of the candidates by the
/// owner of their second particle, rows in order, so the candidates of each owner are ascending.
static void build_transpose(ms_magnetic* M)
{
    const size_t n = M->w->p.n;
    const int64_t* restrict fs = M->fstart;
    int64_t* restrict ts = M->tstart;
    int64_t* restrict tc = M->tcand;
    int32_t* restrict trow = M->trow;
    memset(ts, 0, sizeof(int64_t) * (n + 1));
    for (size_t i = 0; i < n; i++)
        for (int64_t c = fs[i]; c < fs[i + 1]; c++) ts[cand_owner(M, c) + 1]++;
    for (size_t k = 0; k < n; k++) ts[k + 1] += ts[k];
    for (size_t i = 0; i < n; i++) // ts[k] runs from the start of k's candidates to the start of k + 1's
        for (int64_t c = fs[i]; c < fs[i + 1]; c++) {
            const int64_t t = ts[cand_owner(M, c)]++;
            tc[t] = c;
            trow[t] = (int32_t)i;
        }
    for (size_t k = n; k > 0; k--) ts[k] = ts[k - 1];
    ts[0] = 0;
    M->tix_builds = M->builds_seen;
}

/// The record of interacting candidate c of row i: the row's first record plus the interacting
/// candidates before c (the geometry keeps the rows' records in candidate order).
static inline int64_t cand_record(const ms_magnetic* M, size_t i, int64_t c)
{
    const uint8_t* restrict ca = M->cact;
    int64_t e = M->astart[i];
    for (int64_t q = M->fstart[i]; q < c; q++) e += ca[q];
    return e;
}

/// The term T d of the moment change d at the other particle of record e: c (3 (n.d) n - d).
static inline void tensor_apply(const ms_magnetic* M, int64_t e, const double* d, double v[3])
{
    const double n0 = M->rn[0][e], n1 = M->rn[1][e], n2 = M->rn[2][e], c = M->rc[e];
    const double s = 3.0 * (n0 * d[0] + n1 * d[1] + n2 * d[2]);
    v[0] = c * (s * n0 - d[0]);
    v[1] = c * (s * n1 - d[1]);
    v[2] = c * (s * n2 - d[2]);
}

/// The change of particle k's pair sum in a sparse cycle: T D_j of its flagged partners, those of
/// its row first, then those whose rows hold k (the transposed index), each in record order.
static inline void sparse_gather(const ms_magnetic* M, size_t k, double s[3])
{
    const uint8_t* restrict act = M->act;
    const uint8_t* restrict ca = M->cact;
    const double* restrict D = M->D;
    const int32_t* restrict rown = M->rown;
    double h0 = 0.0, h1 = 0.0, h2 = 0.0, v[3];
    for (int64_t e = M->astart[k], e1 = e + M->acnt[k]; e < e1; e++) {
        const int32_t j = rown[e];
        if (!act[j]) continue;
        tensor_apply(M, e, &D[3 * (size_t)j], v);
        h0 += v[0]; h1 += v[1]; h2 += v[2];
    }
    for (int64_t t = M->tstart[k], t1 = M->tstart[k + 1]; t < t1; t++) {
        const int32_t i = M->trow[t];
        const int64_t c = M->tcand[t];
        if (!act[i] || !ca[c]) continue;
        tensor_apply(M, cand_record(M, (size_t)i, c), &D[3 * (size_t)i], v);
        h0 += v[0]; h1 += v[1]; h2 += v[2];
    }
    s[0] = h0; s[1] = h1; s[2] = h2;
}

void mag_active_pass(ms_magnetic* M, double out[MAG_NQ])
{
    const size_t n = M->w->p.n;
    const size_t nb = (n + MAG_BLOCK - 1) / MAG_BLOCK;
    const uint8_t* restrict mg = M->magn;
    const uint8_t* restrict act = M->act;
    uint8_t* restrict act2 = M->act2;
    uint8_t* restrict tch = M->tch;
    double* restrict x = M->ma;
    double* restrict y = M->mb;
    double* restrict D = M->D;
    double* restrict S = M->S;
    double t0 = ms_wtime();
    if (M->tix_builds != M->builds_seen) build_transpose(M);
    // 1. the flagged particles move to their last output
#pragma omp parallel for schedule(static) if (MAG_PAR_LIGHT(M, n))
    for (size_t i = 0; i < n; i++) {
        MS_PAR_NOTE(MAG_GUESS, i == 0);
        if (!act[i]) continue;
        for (int c = 0; c < 3; c++) { D[3 * i + c] = y[3 * i + c] - x[3 * i + c]; x[3 * i + c] = y[3 * i + c]; }
    }
    // 2. the particles to recompute: the flagged ones and their partners in both directions
    //    (only flags are written: any order gives the same set)
    const int64_t* restrict astart = M->astart;
    const int32_t* restrict acnt = M->acnt;
    const int32_t* restrict rown = M->rown;
    const int64_t* restrict ts = M->tstart;
    const int64_t* restrict tcand = M->tcand;
    const int32_t* restrict trow = M->trow;
    const uint8_t* restrict ca = M->cact;
    uint8_t* restrict tblk = M->tblk;
    for (size_t i = 0; i < n; i++) {
        if (!act[i]) continue;
        tch[i] = 1;
        tblk[i / MAG_BLOCK] = 1;
        for (int64_t e = astart[i], e1 = e + acnt[i]; e < e1; e++) { tch[rown[e]] = 1; tblk[(size_t)rown[e] / MAG_BLOCK] = 1; }
        for (int64_t t = ts[i], t1 = ts[i + 1]; t < t1; t++)
            if (ca[tcand[t]]) { tch[trow[t]] = 1; tblk[(size_t)trow[t] / MAG_BLOCK] = 1; }
    }
    // 3. per particle: a recomputed one gathers the change of its pair sum and gets h and law(h)
    //    anew; the others keep their input and output; the statistics of every particle, the
    //    new flags
    const double* restrict H0 = M->H0;
    const double* restrict img = M->def.wall_image ? M->img : NULL;
    const double* restrict nfd = mag_nf_dm(M);
    const mag_law* restrict law = M->law;
    const double floor = M->mom_floor, tol = M->def.tol;
    double* restrict hout = M->h;
    double* restrict blk = M->blk;
    int64_t* restrict cblk = M->cblk;
    int64_t touched = 0, skipped = 0;
#pragma omp parallel for schedule(static) if (MAG_PAR(M, n)) reduction(+ : touched, skipped)
    for (size_t b = 0; b < nb; b++) {
        MS_PAR_NOTE(MAG_REDUCE, b == 0);
        size_t i1 = (b + 1) * MAG_BLOCK < n ? (b + 1) * MAG_BLOCK : n;
        if (!tblk[b] && !M->no_block_skip) { // no particle of the block changes: its statistics (blk) are the last cycle's
            memset(&act2[b * MAG_BLOCK], 0, i1 - b * MAG_BLOCK); // and none is flagged (all below tol)
            cblk[b] = 0;
            skipped++;
            continue;
        }
        tblk[b] = 0;
        double q[MAG_NQ] = {0.0, 0.0, 0.0, 0.0};
        int64_t cnt = 0;
        for (size_t i = b * MAG_BLOCK; i < i1; i++) {
            act2[i] = 0;
            const bool redo = tch[i] != 0;
            tch[i] = 0;
            if (!mg[i]) continue; // no moment; h = H0 from the full pass
            double rel;
            if (redo) {
                double s[3];
                sparse_gather(M, i, s);
                double* Si = &S[3 * i];
                Si[0] += s[0]; Si[1] += s[1]; Si[2] += s[2];
                s[0] = Si[0]; s[1] = Si[1]; s[2] = Si[2];
                rel = mag_cycle_finish(H0, law, img, nfd, floor, i, s, &x[3 * i], &y[3 * i], &hout[3 * i], q);
                touched++;
            } else
                rel = mag_cycle_stats(&law[i], &x[3 * i], &y[3 * i], floor, q);
            if (!(rel < tol)) { act2[i] = 1; cnt++; } // the complement of the stopping test
        }
        for (int k = 0; k < MAG_NQ; k++) blk[MAG_NQ * b + k] = q[k];
        cblk[b] = cnt;
    }
    const size_t na = mag_reduce_blocks(blk, cblk, nb, out);
    uint8_t* t = M->act; M->act = M->act2; M->act2 = t;
    size_t tc = M->act_cap; M->act_cap = M->act2_cap; M->act2_cap = tc;
    M->nact = na;
    M->sparse_passes++;
    M->sparse_touched += touched;
    M->sparse_skipped += skipped;
    M->t.cycle_passes++;
    M->t.cycle += ms_wtime() - t0;
}
