// The active set of the cyclic iteration (def.active_set; docs/magnetics.md, "Convergence
// control"). After a few cycles of a warm-started step most particles no longer change by more
// than tol; only those that do (particles snapping together, their chains) keep the iteration
// going. A sparse cycle then moves only the flagged particles A = {i : |dm_i| / |m_i| > tol} of the
// last cycle to their last output and updates the pair sums of every particle incrementally:
//   x_i <- y_i (i in A), x_i kept (i not in A),   S_k <- S_k + sum_{i in A} T_ki (y_i - x_i),
//   h_k = H0_k + S_k (+ the wall image of x_k),   y_k = law(h_k),
// so h stays the field of the current inputs x (up to the round-off of the increments) and the
// stopping test is the plain one: max_k |y_k - x_k| / |y_k| < tol over ALL particles (the ones
// not recomputed keep their last, exact, change). The fixed point is the same; the converged
// result differs from plain cycling by the O(tol) freedom that any stopping test leaves.
// Only the records with a flagged member are evaluated; the scatter to the second particle uses
// the chunk phases and far slots of the pair store (magnetic_internal.h) into arrays of its own
// (dS, dfs), which are zero outside a sparse cycle: every sum has a fixed order, results are
// bitwise independent of the thread count. Serial back-end (half list) only.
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
    const size_t ds_old = M->dS_cap;
    MS_TRY(GROW(M->dS, M->dS_cap, MAG_ACC_STRIDE * (n + 1)));
    if (M->dS_cap != ds_old) memset(M->dS, 0, sizeof(double) * M->dS_cap);
    const size_t df_old = M->dfs_cap;
    MS_TRY(GROW(M->dfs, M->dfs_cap, MAG_ACC_STRIDE * (M->nfar + 1)));
    if (M->dfs_cap != df_old || M->dfs_builds != M->builds_seen) { // a new topology: clear once
        memset(M->dfs, 0, sizeof(double) * M->dfs_cap);
        M->dfs_builds = M->builds_seen;
    }
    return MS_OK;
}

/// The term T d of the moment change d = D[3 j] at the other particle of record e: c (3 (n.d) n - d).
static inline void tensor_apply(const ms_magnetic* M, int64_t e, const double* d, double v[3])
{
    const double n0 = M->rn[0][e], n1 = M->rn[1][e], n2 = M->rn[2][e], c = M->rc[e];
    const double s = 3.0 * (n0 * d[0] + n1 * d[1] + n2 * d[2]);
    v[0] = c * (s * n0 - d[0]);
    v[1] = c * (s * n1 - d[1]);
    v[2] = c * (s * n2 - d[2]);
}

/// Row i of a sparse cycle: T d_j of its flagged partners into the row's sum, and, when i is
/// flagged, T d_i to each partner (its dS entry, near, or the pair's far slot).
static inline void sparse_row(ms_magnetic* M, size_t i)
{
    if (!M->magn[i]) return;
    const uint8_t* restrict act = M->act;
    const double* restrict D = M->D;
    double* restrict dS = M->dS;
    double* restrict dfs = M->dfs;
    const int32_t* restrict rown = M->rown;
    const int32_t* restrict rdst = M->rdst;
    const int64_t e0 = M->astart[i], e1 = e0 + M->acnt[i];
    const bool ai = act[i] != 0;
    const double* di = &D[3 * i];
    double h0 = 0.0, h1 = 0.0, h2 = 0.0;
    for (int64_t e = e0; e < e1; e++) {
        const int32_t j = rown[e];
        if (act[j]) {
            double v[3];
            tensor_apply(M, e, &D[3 * (size_t)j], v);
            h0 += v[0]; h1 += v[1]; h2 += v[2];
        }
        if (ai) {
            double v[3];
            tensor_apply(M, e, di, v);
            const int32_t code = rdst[e];
            if (code >= 0) {
                double* t = &dS[MAG_ACC_STRIDE * (size_t)code];
                t[0] += v[0]; t[1] += v[1]; t[2] += v[2];
            } else {
                double* t = &dfs[MAG_ACC_STRIDE * (size_t)(-(int64_t)code - 1)];
                t[0] = v[0]; t[1] = v[1]; t[2] = v[2];
            }
        }
    }
    double* a = &dS[MAG_ACC_STRIDE * i];
    a[0] += h0; a[1] += h1; a[2] += h2;
}

void mag_active_pass(ms_magnetic* M, double out[MAG_NQ])
{
    const size_t n = M->w->p.n;
    const size_t nb = (n + MAG_BLOCK - 1) / MAG_BLOCK;
    const uint8_t* restrict mg = M->magn;
    const uint8_t* restrict act = M->act;
    uint8_t* restrict act2 = M->act2;
    double* restrict x = M->ma;
    double* restrict y = M->mb;
    double* restrict D = M->D;
    double* restrict dS = M->dS;
    double* restrict dfs = M->dfs;
    double* restrict S = M->S;
    double t0 = ms_wtime();
    // 1. the flagged particles move to their last output
#pragma omp parallel for schedule(static) if (MAG_PAR_LIGHT(M, n))
    for (size_t i = 0; i < n; i++) {
        MS_PAR_NOTE(MAG_GUESS, i == 0);
        if (!act[i]) continue;
        for (int c = 0; c < 3; c++) { D[3 * i + c] = y[3 * i + c] - x[3 * i + c]; x[3 * i + c] = y[3 * i + c]; }
    }
    // 2. the records with a flagged member: T d_j into row i's sum, T d_i to the second particle
    //    (its dS entry, near, or its far slot), in the chunk phases of the pair store
    MAG_CHUNK_PHASES(M, n, MAG_ROWS, sparse_row(M, i));
    // 3. per particle: the change of its pair sum (its dS entry, then its interacting far slots in
    //    slot order, as mag_gather), zeroed as read; h and law(h) anew where the sum or the input
    //    changed; the statistics of every particle, the new flags
    const double* restrict H0 = M->H0;
    const mag_law* restrict law = M->law;
    const double floor = M->mom_floor, tol = M->def.tol;
    const double* restrict img = M->def.wall_image ? M->img : NULL;
    const double* restrict nfd = mag_nf_dm(M);
    double* restrict hout = M->h;
    double* restrict blk = M->blk;
    int64_t* restrict cblk = M->cblk;
#pragma omp parallel for schedule(static) if (MAG_PAR(M, n))
    for (size_t b = 0; b < nb; b++) {
        MS_PAR_NOTE(MAG_REDUCE, b == 0);
        double q[MAG_NQ] = {0.0, 0.0, 0.0, 0.0};
        int64_t cnt = 0;
        size_t i1 = (b + 1) * MAG_BLOCK < n ? (b + 1) * MAG_BLOCK : n;
        for (size_t i = b * MAG_BLOCK; i < i1; i++) {
            act2[i] = 0;
            double* a = &dS[MAG_ACC_STRIDE * i];
            double s0 = a[0], s1 = a[1], s2 = a[2];
            a[0] = a[1] = a[2] = 0.0;
            for (int64_t k = M->fts[i], k1 = k + M->gcnt[i]; k < k1; k++) {
                double* f = &dfs[MAG_ACC_STRIDE * (size_t)M->gftp[k]];
                s0 += f[0]; s1 += f[1]; s2 += f[2];
                f[0] = f[1] = f[2] = 0.0;
            }
            if (!mg[i]) continue; // no moment; h = H0 from the full pass (the sums above only cleared)
            double rel;
            if (s0 != 0.0 || s1 != 0.0 || s2 != 0.0 || act[i]) {
                double* Si = &S[3 * i];
                Si[0] += s0; Si[1] += s1; Si[2] += s2;
                double s[3] = {Si[0], Si[1], Si[2]};
                if (img && img[4 * i] != 0.0) mag_image_field(&img[4 * i], &x[3 * i], s);
                double* hi = &hout[3 * i];
                hi[0] = H0[3 * i] + s[0]; hi[1] = H0[3 * i + 1] + s[1]; hi[2] = H0[3 * i + 2] + s[2];
                rel = mag_finish_particle(&law[i], hi, &x[3 * i], &y[3 * i], floor, q, nfd ? &nfd[3 * i] : NULL);
            } else
                rel = mag_cycle_stats(&law[i], &x[3 * i], &y[3 * i], floor, q);
            if (!(rel < tol)) { act2[i] = 1; cnt++; } // the complement of the stopping test
        }
        for (int k = 0; k < MAG_NQ; k++) blk[MAG_NQ * b + k] = q[k];
        cblk[b] = cnt;
    }
    out[0] = out[1] = out[2] = out[3] = 0.0;
    size_t na = 0;
    for (size_t b = 0; b < nb; b++) {
        const double* q = &blk[MAG_NQ * b];
        if (q[0] > out[0]) out[0] = q[0];
        out[1] += q[1];
        if (q[2] > out[2]) out[2] = q[2];
        if (q[3] != 0.0) out[3] = 1.0;
        na += (size_t)cblk[b];
    }
    uint8_t* t = M->act; M->act = M->act2; M->act2 = t;
    size_t tc = M->act_cap; M->act_cap = M->act2_cap; M->act2_cap = tc;
    M->nact = na;
    M->sparse_passes++;
    M->t.cycle_passes++;
    M->t.cycle += ms_wtime() - t0;
}
