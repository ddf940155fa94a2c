// Mutual induction of the particles' dipoles (docs/magnetics.md "Interaction models") [Keaveny & Maxey 2008;
// Clercx & Bossis 1993; Jones 1995].
//
// The moment of particle n is its material law evaluated at the local field
//   m_n = law_n( H0(x_n) + sum_{k in N(n)} T_nk m_k ),   T_nk = (3 n n^T - I) / (4 pi r^3),
// with N(n) the particles with r_nk < cutoff (r_n + r_k). Models:
//   FIXED           m_n = law(H0)                      (no cycle)
//   MULTI           one cycle from the fixed moments
//   CYCLIC          cycles m^(j+1) = law(H0 + T m^(j)) (Jacobi on the fixed point, the seed's dynamic
//                   cyclic multi-dipole algorithm) until max_n |m_n^(j+1) - m_n^(j)| / |m_n^(j+1)| < tol
//   SELFCONSISTENT  the same fixed point by Anderson mixing [Walker & Ni, SIAM J. Numer. Anal. 49
//                   (2011) 1715], which converges where Jacobi stalls or diverges (spectral radius
//                   of chi_eff V T near or above 1: dense clusters of high-chi particles). For a
//                   linear law it is equivalent to GMRES on (I - chi_eff V T) m = chi_eff V H0.
// Both iterative models start from the last step's moments (extrapolated linearly in time when
// the last two steps share the neighbour list), so a step usually needs one to four cycles.
//
// Convergence control. After each cycle: the relative change above (per particle; a particle
// with |m| below 1e-12 of the largest fixed moment is measured against that floor), the norm
// sum_n |dm_n|^2 / (V_n chi_eff,n) of the change, the largest moment and a non-finite flag. A
// solve DIVERGES if a value is not finite, the largest moment exceeds 1e6 x the largest fixed
// moment, or (cycling) that norm grew in three consecutive cycles (for linear laws it shrinks in
// every cycle of a convergent iteration, the iteration matrix being symmetric in this norm, so
// this is no false alarm). A diverging CYCLIC solve is re-solved by Anderson mixing from the
// fixed moments (def.rescue, counted as rescued); if that fails too, or the rescue is off, or a
// SELFCONSISTENT solve diverges, the step uses the FIXED dipole moments law(H0) (warn) or stops
// with MS_ERR_NOT_CONVERGED (stop): a diverged moment is never used. A solve that merely runs
// out of cycles keeps its last iterate (warn) or stops (stop).
//
// Cost per cycle and pair: one 44-byte record streamed, 36 flops (bench/README-dipole.md).
// All reductions (residuals, Anderson inner products) are summed per fixed block of particles
// and then over the blocks in order: bitwise independent of the thread count.
#include <float.h>
#include <math.h>
#include <string.h>

#include "magnetic/magnetic_internal.h"

#define MAG_BLOCK 256
#define MAG_NQ 4 // per-block pass outputs: res, dm2, mmax, bad

ms_status mag_grow(void** ptr, size_t* cap, size_t need, size_t elem)
{
    if (need <= *cap) return MS_OK;
    size_t nc = need + need / 2 + 64;
    void* q = ms_realloc(*ptr, elem * *cap, elem * nc);
    if (!q) return ms_error(MS_ERR_NOMEM, "out of memory in the magnetic module (%zu x %zu bytes)", nc, elem);
    *ptr = q;
    *cap = nc;
    return MS_OK;
}

static size_t nblocks(size_t n) { return (n + MAG_BLOCK - 1) / MAG_BLOCK; }

ms_status mag_reserve_particles(ms_magnetic* M, size_t n)
{
    if (n <= M->pcap) return MS_OK;
    size_t nc = n + n / 2 + 64, oc = M->pcap;
#define RP(arr, k)                                                                              \
    do {                                                                                        \
        void* q_ = ms_realloc(M->arr, sizeof *M->arr * (k) * oc, sizeof *M->arr * (k) * nc);    \
        if (!q_) return ms_error(MS_ERR_NOMEM, "out of memory in the magnetic module (%zu particles)", nc); \
        M->arr = q_;                                                                            \
    } while (0)
    RP(H0, 3); RP(G0, 9); RP(outside, 1); RP(magn, 1); RP(law, 1);
    RP(m0, 3); RP(ma, 3); RP(mb, 3); RP(h, 3); RP(mprev, 3); RP(acc, 3);
#undef RP
    M->pcap = nc;
    return MS_OK;
}

// ---------------------------------------------------------------------------------------------
// Topology: the magnetic candidate pairs of w->rpairs, near/far classification, far slots.

static inline int ceil_log2(uint64_t v)
{
    int b = 0;
    while (b < 63 && ((uint64_t)1 << b) < v) b++;
    return b;
}

ms_status mag_topology(ms_magnetic* M)
{
    ms_world* w = M->w;
    const dem_particles* p = &w->p;
    const size_t n = p->n;
    MS_TRY(mag_reserve_particles(M, n));
    MS_TRY(GROW(M->fstart, M->fstart_cap, n + 1));
    MS_TRY(GROW(M->acnt, M->acnt_cap, n + 1));
    MS_TRY(GROW(M->fts, M->fts_cap, n + 1));
    for (size_t i = 0; i < n; i++) {
        const ms_material_def* mat = &w->materials[p->material[i]];
        M->magn[i] = mat->chi > 0.0;
        mag_law_from_material(mat, p->radius[i], &M->law[i]);
    }
    int64_t* fs = M->fstart;
    memset(fs, 0, sizeof *fs * (n + 1));
    memset(M->fts, 0, sizeof *M->fts * (n + 1));
    M->nent = 0;
    M->nfar = 0;
    M->chunk = n > 0 ? n : 1;
    const dem_range_pairs* R = &w->rpairs;
    const bool pairs = M->def.model != MS_INTERACT_NONE && w->range > 0 && R->start && n > 0;
    if (pairs) {
        const int64_t* rs = R->start;
        const int64_t* rj = R->j;
        const int64_t* gsrc = p->ghost_src;
        const uint8_t* mg = M->magn;
        // Chunk size: the smallest power of two (>= 64) for which at most 1% of the owned pairs
        // reach beyond the next chunk (index gap > C), but at most max(256, n/8) so that there
        // are chunks to share among threads. A function of the list only.
        int64_t hist[64];
        memset(hist, 0, sizeof hist);
        int64_t owned = 0;
        for (size_t i = 0; i < n; i++) {
            if (!mg[i]) continue;
            for (int64_t k = rs[i]; k < rs[i + 1]; k++) {
                size_t j = (size_t)rj[k];
                size_t o = j < n ? j : (size_t)gsrc[j];
                if (!mg[o]) continue;
                fs[i + 1]++;
                if (j < n) { hist[ceil_log2(j - i)]++; owned++; }
            }
        }
        size_t cap = n / 8 > 256 ? n / 8 : 256;
        int b = 6;
        int64_t beyond = owned;
        for (int q = 0; q <= b; q++) beyond -= hist[q];
        while (b < 62 && ((size_t)1 << b) < cap && beyond > owned / 100) { b++; beyond -= hist[b]; }
        size_t C = (size_t)1 << b;
        if (C > cap) C = cap;
        M->chunk = C;
        for (size_t i = 0; i < n; i++) fs[i + 1] += fs[i];
        const size_t E = (size_t)fs[n];
        MS_TRY(GROW(M->cj, M->cj_cap, E + 1));
        MS_TRY(GROW(M->aj, M->aj_cap, E + 1));
        MS_TRY(GROW(M->rec, M->rec_cap, E + 1));
        // classify and fill; far slots numbered in candidate order
        size_t nfar = 0;
        for (size_t i = 0; i < n; i++) {
            if (!mg[i]) continue;
            for (int64_t k = rs[i]; k < rs[i + 1]; k++) {
                size_t j = (size_t)rj[k];
                size_t o = j < n ? j : (size_t)gsrc[j];
                if (!mg[o]) continue;
                nfar += j >= n || j / C > i / C + 1;
            }
        }
        MS_TRY(GROW(M->farpos, M->farpos_cap, nfar + 1));
        MS_TRY(GROW(M->farown, M->farown_cap, nfar + 1));
        MS_TRY(GROW(M->ftp, M->ftp_cap, nfar + 1));
        MS_TRY(GROW(M->fslot, M->fslot_cap, 3 * nfar + 3));
        int32_t* cj = M->cj;
        int64_t* fts = M->fts;
        size_t e = 0, s = 0;
        for (size_t i = 0; i < n; i++) {
            if (!mg[i]) continue;
            for (int64_t k = rs[i]; k < rs[i + 1]; k++) {
                size_t j = (size_t)rj[k];
                size_t o = j < n ? j : (size_t)gsrc[j];
                if (!mg[o]) continue;
                if (j >= n || j / C > i / C + 1) {
                    M->farpos[s] = (int32_t)j;
                    M->farown[s] = (int32_t)o;
                    fts[o + 1]++;
                    cj[e++] = -(int32_t)(s + 1);
                    s++;
                } else cj[e++] = (int32_t)j;
            }
        }
        for (size_t o = 0; o < n; o++) fts[o + 1] += fts[o];
        // transposed far index: slots of each owner in slot order (pos1 as cursors)
        int64_t* cur = (int64_t*)M->acc; // 3n doubles of scratch, >= n int64
        for (size_t o = 0; o < n; o++) cur[o] = fts[o];
        for (size_t t = 0; t < nfar; t++) M->ftp[cur[M->farown[t]]++] = (int32_t)t;
        M->nent = E;
        M->nfar = nfar;
    }
    memset(M->acnt, 0, sizeof *M->acnt * (n + 1));
    M->builds_seen = w->builds;
    M->n_topo = n;
    M->ng_topo = p->ng;
    M->hist = 0; // the extrapolation needs two evaluations with this topology
    return MS_OK;
}

// ---------------------------------------------------------------------------------------------
// Passes over the pairs.

typedef enum { PASS_GEOMETRY = 0, PASS_GEOMETRY_FIELD = 1, PASS_FIELD = 2 } pass_kind;

/// One row of a pass. GEOMETRY: compact row i to its interacting pairs and store their
/// geometry. FIELD: add T m_j to particle i (in registers) and T m_i to j (accumulator or
/// far slot) for each stored pair. GEOMETRY_FIELD: both in one sweep.
static inline void row_pass(ms_magnetic* M, bool geom, bool field, size_t i, const double* restrict min,
                            double* restrict acc)
{
    const dem_particles* p = &M->w->p;
    const double* restrict x = p->x;
    const double* restrict rad = p->radius;
    const int64_t e0 = M->fstart[i];
    const int32_t* restrict farpos = M->farpos;
    const int32_t* restrict farown = M->farown;
    double* restrict fslot = M->fslot;
    int32_t* restrict aj = M->aj;
    mag_rec* restrict rec = M->rec;
    double mi0 = 0.0, mi1 = 0.0, mi2 = 0.0;
    if (field) { mi0 = min[3 * i]; mi1 = min[3 * i + 1]; mi2 = min[3 * i + 2]; }
    double h0 = 0.0, h1 = 0.0, h2 = 0.0;
    int64_t e1;
    if (geom) {
        const int32_t* restrict cj = M->cj;
        const double cutoff = M->def.cutoff, taper = M->def.taper;
        const double cut0 = cutoff - taper, itaper = taper > 0.0 ? 1.0 / taper : 0.0;
        const double xi0 = x[3 * i], xi1 = x[3 * i + 1], xi2 = x[3 * i + 2], ri = rad[i];
        int64_t a = e0;
        double rb_last = -1.0, isum = 0.0;
        for (int64_t e = e0; e < M->fstart[i + 1]; e++) {
            const int32_t code = cj[e];
            const size_t pj = code >= 0 ? (size_t)code : (size_t)farpos[-(int64_t)code - 1];
            double d0 = x[3 * pj] - xi0, d1 = x[3 * pj + 1] - xi1, d2 = x[3 * pj + 2] - xi2;
            double r2 = d0 * d0 + d1 * d1 + d2 * d2;
            double cut = cutoff * (ri + rad[pj]);
            // Branch-free compaction: the record is always written at the next free place and
            // kept only if the pair interacts (the skin makes about one candidate in ten a miss).
            const int active = (r2 < cut * cut) & (r2 > 0.0);
            double iq = 1.0 / sqrt(r2);
            double sw = 1.0;
            if (taper > 0.0) { // smooth switch-off S = 1 - 3 u^2 + 2 u^3 over the last taper (r_i + r_j)
                // 1/(r_i + r_j) is cached: one division per size pair, not per pair (the divider
                // is the bottleneck of this pass, already busy with 1/sqrt(r2))
                if (rad[pj] != rb_last) { rb_last = rad[pj]; isum = 1.0 / (ri + rb_last); }
                double u = (r2 * iq * isum - cut0) * itaper;
                u = 0.5 * (u + fabs(u)); // max(u, 0) exactly, without a branch
                sw = 1.0 - u * u * (3.0 - 2.0 * u);
            }
            mag_rec* rr = &rec[a];
            rr->n[0] = d0 * iq; rr->n[1] = d1 * iq; rr->n[2] = d2 * iq;
            rr->c = sw * (MAG_INV_4PI * (iq * iq * iq));
            rr->q = iq;
            aj[a] = code;
            a += active;
        }
        M->acnt[i] = (int32_t)(a - e0);
        e1 = a;
        if (!field) return;
    } else e1 = e0 + M->acnt[i];
    for (int64_t e = e0; e < e1; e++) {
        const mag_rec* rr = &rec[e];
        const int32_t code = aj[e];
        const size_t oj = code >= 0 ? (size_t)code : (size_t)farown[-(int64_t)code - 1];
        const double* mo = &min[3 * oj];
        const double n0 = rr->n[0], n1 = rr->n[1], n2 = rr->n[2], c = rr->c;
        const double so = 3.0 * (n0 * mo[0] + n1 * mo[1] + n2 * mo[2]);
        const double si = 3.0 * (n0 * mi0 + n1 * mi1 + n2 * mi2);
        h0 += c * (so * n0 - mo[0]);
        h1 += c * (so * n1 - mo[1]);
        h2 += c * (so * n2 - mo[2]);
        const double v0 = c * (si * n0 - mi0), v1 = c * (si * n1 - mi1), v2 = c * (si * n2 - mi2);
        double* t = code >= 0 ? &acc[3 * (size_t)code] : &fslot[3 * (size_t)(-(int64_t)code - 1)];
        t[0] += v0; t[1] += v1; t[2] += v2;
    }
    acc[3 * i] += h0; acc[3 * i + 1] += h1; acc[3 * i + 2] += h2;
}

/// One pass. GEOMETRY: compact the rows and store the geometry. GEOMETRY_FIELD: the same
/// and a cycle with the input moments min. FIELD: a cycle on the stored geometry. A cycle
/// writes h = H0 + sum T m_in and mout = law(h) for every magnetic particle and returns max
/// relative change, sum |dm|^2, max |m_out| and a non-finite flag.
static void pass(ms_magnetic* M, pass_kind kind, const double* restrict min, double* restrict mout, double* restrict hout,
                 double out[MAG_NQ])
{
    const size_t n = M->w->p.n;
    const size_t nb = nblocks(n);
    const uint8_t* restrict mg = M->magn;
    const bool geom = kind != PASS_FIELD, field = kind != PASS_GEOMETRY;
    double* restrict acc = M->acc;
    if (field) {
        if (M->nfar) memset(M->fslot, 0, sizeof(double) * 3 * M->nfar);
#pragma omp parallel for schedule(static) if (MAG_PAR(M, n))
        for (size_t b = 0; b < nb; b++) {
            MS_PAR_NOTE(MAG_CLEAR, b == 0);
            size_t i0 = b * MAG_BLOCK, i1 = (b + 1) * MAG_BLOCK < n ? (b + 1) * MAG_BLOCK : n;
            memset(&acc[3 * i0], 0, sizeof(double) * 3 * (i1 - i0));
        }
    }
    if (M->nent > 0) MAG_CHUNK_PHASES(M, n, MAG_ROWS, if (mg[i]) row_pass(M, geom, field, i, min, acc));
    out[0] = out[1] = out[2] = out[3] = 0.0;
    if (!field) return;
    const double* restrict H0 = M->H0;
    const mag_law* restrict law = M->law;
    const int64_t* restrict fts = M->fts;
    const int32_t* restrict ftp = M->ftp;
    const double* restrict fslot = M->fslot;
    const double floor = M->mom_floor;
    double* restrict blk = M->blk;
#pragma omp parallel for schedule(static) if (MAG_PAR(M, n))
    for (size_t b = 0; b < nb; b++) {
        MS_PAR_NOTE(MAG_REDUCE, b == 0);
        double q[MAG_NQ] = {0.0, 0.0, 0.0, 0.0};
        size_t i1 = (b + 1) * MAG_BLOCK < n ? (b + 1) * MAG_BLOCK : n;
        for (size_t i = b * MAG_BLOCK; i < i1; i++) {
            double* hi = &hout[3 * i];
            if (!mg[i]) { // non-magnetic: no moment, the applied field only
                mout[3 * i] = mout[3 * i + 1] = mout[3 * i + 2] = 0.0;
                hi[0] = H0[3 * i]; hi[1] = H0[3 * i + 1]; hi[2] = H0[3 * i + 2];
                continue;
            }
            double s0 = acc[3 * i], s1 = acc[3 * i + 1], s2 = acc[3 * i + 2];
            for (int64_t k = fts[i]; k < fts[i + 1]; k++) {
                const double* f = &fslot[3 * (size_t)ftp[k]];
                s0 += f[0]; s1 += f[1]; s2 += f[2];
            }
            hi[0] = H0[3 * i] + s0; hi[1] = H0[3 * i + 1] + s1; hi[2] = H0[3 * i + 2] + s2;
            mag_finish_particle(&law[i], hi, &min[3 * i], &mout[3 * i], floor, q);
        }
        for (int k = 0; k < MAG_NQ; k++) blk[MAG_NQ * b + k] = q[k];
    }
    for (size_t b = 0; b < nb; b++) {
        const double* q = &blk[MAG_NQ * b];
        if (q[0] > out[0]) out[0] = q[0];
        out[1] += q[1];
        if (q[2] > out[2]) out[2] = q[2];
        if (q[3] != 0.0) out[3] = 1.0;
    }
    M->t.cycle_passes++;
}

static void timed_pass(ms_magnetic* M, pass_kind kind, const double* min, double* mout, double* hout, double out[MAG_NQ])
{
    double t0 = ms_wtime();
    pass(M, kind, min, mout, hout, out);
    double dt = ms_wtime() - t0;
    if (kind == PASS_FIELD) M->t.cycle += dt;
    else M->t.tensor += dt;
}

// ---------------------------------------------------------------------------------------------
// Anderson mixing on the fixed point m = g(m), g(m) = law(H0 + T m).

static ms_status anderson_reserve(ms_magnetic* M, int depth, size_t n)
{
    if (depth <= M->and_cap_depth && n <= M->and_cap_n) return MS_OK;
    size_t nn = n > M->and_cap_n ? n + n / 2 + 64 : M->and_cap_n;
    int dd = depth > M->and_cap_depth ? depth : M->and_cap_depth;
    size_t ob = sizeof(double) * 3 * M->and_cap_n;
    ms_free(M->dF, ob * (size_t)M->and_cap_depth); ms_free(M->dG, ob * (size_t)M->and_cap_depth);
    ms_free(M->fprev, ob); ms_free(M->gprev, ob);
    size_t nbt = sizeof(double) * 3 * nn;
    M->dF = ms_alloc(nbt * (size_t)dd); M->dG = ms_alloc(nbt * (size_t)dd);
    M->fprev = ms_alloc(nbt); M->gprev = ms_alloc(nbt);
    M->and_cap_depth = dd; M->and_cap_n = nn;
    if (!M->dF || !M->dG || !M->fprev || !M->gprev) {
        M->and_cap_depth = 0; M->and_cap_n = 0;
        return ms_error(MS_ERR_NOMEM, "out of memory (Anderson history of the magnetic solve)");
    }
    return MS_OK;
}

// Solve the small SPD system A g = b (A: k x k row-major, regularised) by Cholesky.
static bool small_spd_solve(int k, double* A, double* b)
{
    double dmax = 0.0;
    for (int i = 0; i < k; i++) if (A[i * k + i] > dmax) dmax = A[i * k + i];
    if (!(dmax > 0.0) || !(dmax <= DBL_MAX)) return false;
    for (int i = 0; i < k; i++) A[i * k + i] += 1e-12 * dmax;
    for (int j = 0; j < k; j++) {
        double s = A[j * k + j];
        for (int l = 0; l < j; l++) s -= A[j * k + l] * A[j * k + l];
        if (!(s > 1e-14 * dmax)) return false;
        double d = sqrt(s);
        A[j * k + j] = d;
        for (int i = j + 1; i < k; i++) {
            double t = A[i * k + j];
            for (int l = 0; l < j; l++) t -= A[i * k + l] * A[j * k + l];
            A[i * k + j] = t / d;
        }
    }
    for (int i = 0; i < k; i++) { // L y = b
        double t = b[i];
        for (int l = 0; l < i; l++) t -= A[i * k + l] * b[l];
        b[i] = t / A[i * k + i];
    }
    for (int i = k - 1; i >= 0; i--) { // L^T g = y
        double t = b[i];
        for (int l = i + 1; l < k; l++) t -= A[l * k + i] * b[l];
        b[i] = t / A[i * k + i];
    }
    for (int i = 0; i < k; i++) if (!(fabs(b[i]) <= DBL_MAX)) return false;
    return true;
}

typedef enum { SOLVE_CONVERGED = 0, SOLVE_MAXCYCLES = 1, SOLVE_DIVERGED = 2 } solve_result;

static bool diverged_now(const ms_magnetic* M, const double q[MAG_NQ])
{
    double m0max = M->mom_floor * 1e12;
    return q[3] != 0.0 || (m0max > 0.0 && q[2] > 1e6 * m0max);
}

/// Anderson iteration. On entry ma = x_0, mb = g(x_0), M->h its field, q its pass output.
/// On exit mb = the accepted moments and M->h their field; *cycles counts passes made here.
static solve_result anderson(ms_magnetic* M, double q[MAG_NQ], int* cycles, ms_status* st)
{
    const size_t n = M->w->p.n;
    const size_t nb = nblocks(n);
    const int depth = M->def.anderson_depth;
    const int maxc = M->def.max_cycles;
    *st = anderson_reserve(M, depth, n);
    if (*st != MS_OK) return SOLVE_DIVERGED;
    const size_t s3 = 3 * M->and_cap_n;
    const uint8_t* mg = M->magn;
    int k = 0;      // iteration: x_k in ma, g(x_k) in mb
    int mk = 0;     // columns in the history
    int head = 0;   // slot of the newest column
    double f0 = -1.0;
    int slot_of[16];
    for (;;) {
        if (diverged_now(M, q)) return SOLVE_DIVERGED;
        if (q[0] < M->def.tol) return SOLVE_CONVERGED;
        if (f0 < 0) f0 = sqrt(q[1]);
        else if (sqrt(q[1]) > 1e4 * f0) return SOLVE_DIVERGED;
        if (*cycles >= maxc) return SOLVE_MAXCYCLES;
        double t0 = ms_wtime();
        // New history column from (f_k - f_{k-1}, g_k - g_{k-1}); Gram matrix and rhs in one pass.
        bool add = k > 0;
        if (add) {
            head = mk < depth ? mk : (head + 1) % depth;
            if (mk < depth) mk++;
        }
        // Order the columns oldest .. newest for a deterministic system.
        for (int c = 0; c < mk; c++) slot_of[c] = (head - (mk - 1) + c + depth) % depth;
        const int nq = mk * (mk + 1) / 2 + mk;
        if ((size_t)nq * nb > M->blk_cap) {
            ms_status s2 = mag_grow((void**)&M->blk, &M->blk_cap, (size_t)nq * nb + 64, sizeof(double));
            if (s2 != MS_OK) { *st = s2; return SOLVE_DIVERGED; }
        }
        double* restrict blk = M->blk;
        double* restrict dF = M->dF; double* restrict dG = M->dG;
        double* restrict fp = M->fprev; double* restrict gp = M->gprev;
        const double* restrict xa = M->ma; const double* restrict gb = M->mb;
        const int hs = head;
#pragma omp parallel for schedule(static) if (MAG_PAR(M, n))
        for (size_t b = 0; b < nb; b++) {
            MS_PAR_NOTE(MAG_ANDERSON_DOTS, b == 0);
            double acc[16 * 17 / 2 + 16];
            for (int c = 0; c < nq; c++) acc[c] = 0.0;
            size_t i1 = (b + 1) * MAG_BLOCK < n ? (b + 1) * MAG_BLOCK : n;
            for (size_t i = b * MAG_BLOCK; i < i1; i++) {
                if (!mg[i]) continue;
                for (int c3 = 0; c3 < 3; c3++) {
                    size_t r = 3 * i + (size_t)c3;
                    double fk = gb[r] - xa[r];
                    if (add) {
                        dF[(size_t)hs * s3 + r] = fk - fp[r];
                        dG[(size_t)hs * s3 + r] = gb[r] - gp[r];
                    }
                    fp[r] = fk;
                    gp[r] = gb[r];
                    int z = 0;
                    for (int a = 0; a < mk; a++) {
                        double va = dF[(size_t)slot_of[a] * s3 + r];
                        for (int c = a; c < mk; c++) acc[z++] += va * dF[(size_t)slot_of[c] * s3 + r];
                        acc[mk * (mk + 1) / 2 + a] += va * fk;
                    }
                }
            }
            for (int c = 0; c < nq; c++) blk[(size_t)nq * b + c] = acc[c];
        }
        double A[256], g[16];
        for (int c = 0; c < nq; c++) {
            double s = 0.0;
            for (size_t b = 0; b < nb; b++) s += blk[(size_t)nq * b + c];
            if (c < mk * (mk + 1) / 2) {
                // unpack the upper triangle
                int a = 0, z = c;
                while (z >= mk - a) { z -= mk - a; a++; }
                int cc = a + z;
                A[a * mk + cc] = s; A[cc * mk + a] = s;
            } else g[c - mk * (mk + 1) / 2] = s;
        }
        bool ok = mk > 0 && small_spd_solve(mk, A, g);
        if (mk > 0 && !ok) { mk = 0; head = 0; } // ill-conditioned history: restart the mixing
        // x_{k+1} = g_k - sum_c gamma_c dG_c  (into ma; mb still holds g_k)
        double* restrict xn = M->ma;
        const int mku = ok ? mk : 0;
#pragma omp parallel for schedule(static) if (MAG_PAR(M, n))
        for (size_t b = 0; b < nb; b++) {
            MS_PAR_NOTE(MAG_ANDERSON_MIX, b == 0);
            size_t i1 = (b + 1) * MAG_BLOCK < n ? (b + 1) * MAG_BLOCK : n;
            for (size_t i = b * MAG_BLOCK; i < i1; i++) {
                if (!mg[i]) continue;
                for (int c3 = 0; c3 < 3; c3++) {
                    size_t r = 3 * i + (size_t)c3;
                    double v = gb[r];
                    for (int c = 0; c < mku; c++) v -= g[c] * dG[(size_t)slot_of[c] * s3 + r];
                    xn[r] = v;
                }
            }
        }
        M->t.anderson += ms_wtime() - t0;
        timed_pass(M, PASS_FIELD, M->ma, M->mb, M->h, q);
        (*cycles)++;
        k++;
    }
}

/// Plain cycling. On entry ma = x_0, mb = g(x_0), q its pass output, *cycles = 1.
static solve_result cycling(ms_magnetic* M, double q[MAG_NQ], int* cycles)
{
    double last = -1.0;
    int grew = 0;
    for (;;) {
        if (diverged_now(M, q)) return SOLVE_DIVERGED;
        if (q[0] < M->def.tol) return SOLVE_CONVERGED;
        double dn = sqrt(q[1]);
        grew = (last >= 0 && dn > last) ? grew + 1 : 0;
        last = dn;
        if (grew >= 3) return SOLVE_DIVERGED;
        if (*cycles >= M->def.max_cycles) return SOLVE_MAXCYCLES;
        double* t = M->ma; M->ma = M->mb; M->mb = t;
        timed_pass(M, PASS_FIELD, M->ma, M->mb, M->h, q);
        (*cycles)++;
    }
}

static void log_problem(ms_magnetic* M, const char* what, double res)
{
    int64_t c = M->st.nonconverged_steps;
    bool say = c == 1;
    for (int64_t t = 10; t <= c && !say; t *= 10) say = c == t;
    if (!say) return;
    ms_log(MS_LOG_WARN, "magnetic: step %lld (t = %.6g s): %s %s (residual %.3g, tol %.3g); %lld of %lld steps so far "
                        "did not converge (%lld diverged, %lld rescued by Anderson mixing)",
           (long long)ms_world_step_count(M->w), ms_world_time(M->w), ms_interaction_model_name(M->def.model), what, res,
           M->def.tol, (long long)c, (long long)(M->st.steps + 1), (long long)M->st.diverged_steps,
           (long long)M->st.rescued_steps);
}

ms_status mag_solve(ms_magnetic* M)
{
    ms_world* w = M->w;
    dem_particles* p = &w->p;
    const size_t n = p->n;
    const ms_interaction_model model = M->def.model;
    size_t need = (size_t)MAG_NQ * nblocks(n) + 64;
    if (need > M->blk_cap) MS_TRY(mag_grow((void**)&M->blk, &M->blk_cap, need, sizeof(double)));
    double q[MAG_NQ] = {0, 0, 0, 0};
    int cycles = 0;
    const double* result = M->m0;
    const double* hres = M->H0;
    M->st.residual = 0.0;

    if (model == MS_INTERACT_FIXED) timed_pass(M, PASS_GEOMETRY, NULL, NULL, NULL, q);
    else if (model == MS_INTERACT_MULTI) {
        timed_pass(M, PASS_GEOMETRY_FIELD, M->m0, M->mb, M->h, q);
        cycles = 1;
        if (diverged_now(M, q))
            return ms_error(MS_ERR_NAN, "magnetic: the multi-dipole correction gave a non-finite moment at step %lld",
                            (long long)ms_world_step_count(w));
        result = M->mb; hres = M->h;
        M->st.residual = q[0];
    } else if (model == MS_INTERACT_CYCLIC || model == MS_INTERACT_SELFCONSISTENT) {
        // Initial guess: the last moments (extrapolated in time when possible), else law(H0).
        const double t = ms_world_time(w);
        double s = 0.0;
        const bool ex = M->def.extrapolate && M->hist >= 2 && t > M->t_last && M->t_last > M->t_prev;
        if (ex) s = (t - M->t_last) / (M->t_last - M->t_prev);
        const double* restrict mom = p->moment;
        const double* restrict mpv = M->mprev;
        const double* restrict m0 = M->m0;
        double* restrict x0 = M->ma;
        const uint8_t* mg = M->magn;
#pragma omp parallel for schedule(static) if (MAG_PAR(M, n))
        for (size_t i = 0; i < n; i++) {
            MS_PAR_NOTE(MAG_GUESS, i == 0);
            const double* mi = &mom[3 * i];
            double* xi = &x0[3 * i];
            if (!mg[i] || (mi[0] == 0.0 && mi[1] == 0.0 && mi[2] == 0.0)) {
                xi[0] = m0[3 * i]; xi[1] = m0[3 * i + 1]; xi[2] = m0[3 * i + 2];
            } else if (ex) {
                for (int c = 0; c < 3; c++) xi[c] = mi[c] + s * (mi[c] - mpv[3 * i + c]);
            } else {
                xi[0] = mi[0]; xi[1] = mi[1]; xi[2] = mi[2];
            }
        }
        timed_pass(M, PASS_GEOMETRY_FIELD, M->ma, M->mb, M->h, q);
        cycles = 1;
        ms_status ast = MS_OK;
        solve_result r = model == MS_INTERACT_CYCLIC ? cycling(M, q, &cycles) : anderson(M, q, &cycles, &ast);
        if (ast != MS_OK) return ast;
        if (r == SOLVE_DIVERGED && model == MS_INTERACT_CYCLIC && M->def.rescue) {
            // Rescue: the same fixed point by Anderson mixing, from the fixed moments.
            memcpy(M->ma, M->m0, sizeof(double) * 3 * n);
            timed_pass(M, PASS_FIELD, M->ma, M->mb, M->h, q);
            int c2 = 1;
            r = anderson(M, q, &c2, &ast);
            if (ast != MS_OK) return ast;
            cycles += c2;
            if (r != SOLVE_DIVERGED) {
                M->st.rescued_steps++;
                if (M->st.rescued_steps == 1 || M->st.rescued_steps % 1000 == 0)
                    ms_log(MS_LOG_WARN, "magnetic: step %lld: cyclic iteration diverged (dense high-susceptibility cluster?); "
                                        "solved by Anderson mixing instead (%lld such steps so far; model selfconsistent "
                                        "avoids the detour)", (long long)ms_world_step_count(w), (long long)M->st.rescued_steps);
            }
        }
        M->st.residual = q[0];
        if (r == SOLVE_CONVERGED) { result = M->mb; hres = M->h; }
        else if (r == SOLVE_MAXCYCLES) {
            M->st.nonconverged_steps++;
            if (M->def.on_nonconvergence) {
                M->st.cycles = cycles;
                M->st.total_cycles += cycles;
                return ms_error(MS_ERR_NOT_CONVERGED,
                                "magnetic: step %lld (t = %.6g s): the %s solve did not converge in %d cycles "
                                "(residual %.3g > tol %.3g); raise magnetic.max_cycles, loosen magnetic.tol or use "
                                "model selfconsistent", (long long)ms_world_step_count(w), ms_world_time(w),
                                ms_interaction_model_name(model), cycles, q[0], M->def.tol);
            }
            log_problem(M, "did not converge in max_cycles; the last iterate is used", q[0]);
            result = M->mb; hres = M->h;
        } else {
            M->st.nonconverged_steps++;
            M->st.diverged_steps++;
            if (M->def.on_nonconvergence) {
                M->st.cycles = cycles;
                M->st.total_cycles += cycles;
                return ms_error(MS_ERR_NOT_CONVERGED,
                                "magnetic: step %lld (t = %.6g s): the %s solve diverged after %d cycles%s; the dipole "
                                "model breaks down for this cluster (lower the susceptibility or the cut-off)",
                                (long long)ms_world_step_count(w), ms_world_time(w), ms_interaction_model_name(model),
                                cycles, q[3] != 0.0 ? " (non-finite moments)" : "");
            }
            log_problem(M, "diverged; the fixed dipole moments law(H0) are used for this step", q[0]);
            result = M->m0; hres = M->H0;
        }
    }
    // Keep the last moments for the extrapolation, then publish the result.
    if (M->def.extrapolate && (model == MS_INTERACT_CYCLIC || model == MS_INTERACT_SELFCONSISTENT))
        memcpy(M->mprev, p->moment, sizeof(double) * 3 * n);
    memcpy(p->moment, result, sizeof(double) * 3 * n);
    memcpy(p->hloc, hres, sizeof(double) * 3 * n);
    M->t_prev = M->t_last;
    M->t_last = ms_world_time(w);
    M->hist++;
    M->st.cycles = cycles;
    M->st.total_cycles += cycles;
    return MS_OK;
}
