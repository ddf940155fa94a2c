// The pair store of the magnetic module: candidates, per-step geometry, and the two sweeps over
// the interacting pairs (docs/magnetics.md section 4), shared by both back-ends (the layout and
// the chunk phases are explained in magnetic_internal.h).
//
// For an interacting pair (i, j), n = (x_j - x_i)/r, the record holds n, q = 1/r and the weight
//   c = S(r)/(4 pi r^3)  of the dipole tensor  T = c (3 n n^T - I),
// with the taper S = 1 - 3u^2 + 2u^3, u = max(0, (r/(r_i + r_j) - cutoff + taper)/taper), S = 1
// without taper (docs/magnetics.md, "The cut-off and the taper"). The field sweep adds T m_j to i
// (and, half list, T m_i to j: T is even in n); the force sweep adds the force on j from i
//   F_ij = 3 mu_f c q [ (m_i.n) m_j + (m_j.n) m_i + (m_i.m_j - 5 (m_i.n)(m_j.n)) n ]
// to j (half list) and subtracts it from i [Jones 1995; Keaveny & Maxey 2008]. Each formula is
// written once (row_geometry, row_field, force_row) and used by both back-ends, so both round alike.
#include <float.h>
#include <math.h>
#include <string.h>

#include "magnetic/magnetic_internal.h"

#define MAG_FULL_CHUNK 256 // rows per chunk with the full list (no scatter: any size is safe)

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
    RP(m0, 3); RP(h, 3); RP(acc, 3); RP(img, 4);
#undef RP
    M->pcap = nc;
    return MS_OK;
}

/// The iterates ma, mb with room for nm particles (owned, and ghosts with the full list).
static ms_status reserve_iterates(ms_magnetic* M, size_t nm)
{
    if (3 * nm <= M->mcap) return MS_OK;
    size_t ca = M->mcap, cb = M->mcap;
    MS_TRY(GROW(M->ma, ca, 3 * nm));
    MS_TRY(GROW(M->mb, cb, 3 * nm));
    M->mcap = ca;
    return MS_OK;
}

// ---------------------------------------------------------------------------------------------
// Topology: the magnetic candidate pairs of the back-end's list, near/far classification (half
// list), far slots.

static inline int ceil_log2(uint64_t v)
{
    int b = 0;
    while (b < 63 && ((uint64_t)1 << b) < v) b++;
    return b;
}

/// Chunk size of the half list: the smallest power of two (>= 64) for which at most 1% of the
/// owned pairs reach beyond the next chunk (index gap > C), but at most max(256, n/8) so that
/// there are chunks to share among threads. A function of the list only.
static size_t chunk_size(const int64_t hist[64], int64_t owned, size_t n)
{
    size_t cap = n / 8 > 256 ? n / 8 : 256;
    int b = 6;
    int64_t beyond = owned;
    for (int q = 0; q <= b; q++) beyond -= hist[q];
    while (b < 62 && ((size_t)1 << b) < cap && beyond > owned / 100) { b++; beyond -= hist[b]; }
    size_t C = (size_t)1 << b;
    return C > cap ? cap : C;
}

/// One sweep over the magnetic candidates (both particles magnetic) of the owned magnetic
/// particles, in the list's order. fill = false: count them per row into fstart[i + 1] and
/// (half list) histogram the index gaps of the owned pairs. fill = true: store their codes,
/// numbering the far slots in candidate order.
static ms_status scan(ms_magnetic* M, const int64_t* rs, const int64_t* rj, bool fill, int64_t hist[64], int64_t* owned)
{
    const ms_world* w = M->w;
    const dem_particles* p = &w->p;
    const size_t n = p->n, C = M->chunk;
    const bool half = M->be->half;
    const uint8_t* mg = M->magn;
    size_t e = 0, s = 0;
    for (size_t i = 0; i < n; i++) {
        if (!mg[i]) continue;
        for (int64_t k = rs[i]; k < rs[i + 1]; k++) {
            const size_t j = (size_t)rj[k];
            // the owner of a periodic ghost (half list); a ghost of another rank is its own code
            const size_t o = j < n || !half ? j : (size_t)p->ghost_src[j];
            if (!(o < n ? mg[o] : w->materials[p->material[o]].chi > 0.0)) continue;
            if (!fill) {
                M->fstart[i + 1]++;
                if (half && j < n) { hist[ceil_log2(j - i)]++; (*owned)++; }
            } else if (half && (j >= n || j / C > i / C + 1)) {
                MS_TRY(GROW(M->farpos, M->farpos_cap, s + 1));
                MS_TRY(GROW(M->farown, M->farown_cap, s + 1));
                M->farpos[s] = (int32_t)j;
                M->farown[s] = (int32_t)o;
                M->fts[o + 1]++;
                M->cj[e++] = -(int32_t)(s + 1);
                s++;
            } else M->cj[e++] = (int32_t)j;
        }
    }
    if (fill) M->nfar = s;
    return MS_OK;
}

ms_status mag_topology(ms_magnetic* M)
{
    ms_world* w = M->w;
    const dem_particles* p = &w->p;
    const size_t n = p->n;
    const bool half = M->be->half;
    MS_TRY(mag_reserve_particles(M, n));
    MS_TRY(reserve_iterates(M, half ? n : n + p->ng));
    MS_TRY(GROW(M->fstart, M->fstart_cap, n + 1));
    MS_TRY(GROW(M->acnt, M->acnt_cap, n + 1));
    MS_TRY(GROW(M->astart, M->astart_cap, n + 1));
    MS_TRY(GROW(M->gcnt, M->gcnt_cap, n + 1));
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
    M->chunk = half ? (n > 0 ? n : 1) : MAG_FULL_CHUNK;
    const int64_t* rs;
    const int64_t* rj;
    M->be->pair_list(w, &rs, &rj);
    if (M->def.model != MS_INTERACT_NONE && w->range > 0 && rs && n > 0) {
        int64_t hist[64];
        memset(hist, 0, sizeof hist);
        int64_t owned = 0;
        MS_TRY(scan(M, rs, rj, false, hist, &owned));
        if (half) M->chunk = chunk_size(hist, owned, n);
        for (size_t i = 0; i < n; i++) fs[i + 1] += fs[i];
        const size_t E = (size_t)fs[n];
        MS_TRY(GROW(M->cj, M->cj_cap, E + 1));
        for (int k = 0; k < 3; k++) MS_TRY(GROW(M->rn[k], M->rn_cap[k], E + 1));
        MS_TRY(GROW(M->rc, M->rc_cap, E + 1));
        MS_TRY(GROW(M->rq, M->rq_cap, E + 1));
        MS_TRY(GROW(M->rown, M->rown_cap, E + 1));
        MS_TRY(GROW(M->rdst, M->rdst_cap, E + 1));
        MS_TRY(scan(M, rs, rj, true, hist, &owned));
        const size_t nfar = M->nfar;
        MS_TRY(GROW(M->ftp, M->ftp_cap, nfar + 1));
        MS_TRY(GROW(M->fslot, M->fslot_cap, 3 * nfar + 3));
        MS_TRY(GROW(M->fact, M->fact_cap, nfar + 1));
        MS_TRY(GROW(M->gftp, M->gftp_cap, nfar + 1));
        int64_t* fts = M->fts;
        for (size_t o = 0; o < n; o++) fts[o + 1] += fts[o];
        // transposed far index: slots of each owner in slot order
        int64_t* cur = (int64_t*)M->acc; // 3n doubles of scratch, >= n int64
        for (size_t o = 0; o < n; o++) cur[o] = fts[o];
        for (size_t t = 0; t < nfar; t++) M->ftp[cur[M->farown[t]]++] = (int32_t)t;
        M->nent = E;
    }
    M->st.candidates = M->nent;
    memset(M->acnt, 0, sizeof *M->acnt * (n + 1));
    memset(M->astart, 0, sizeof *M->astart * (n + 1));
    memset(M->gcnt, 0, sizeof *M->gcnt * (n + 1));
    M->builds_seen = w->builds;
    M->n_topo = n;
    M->ng_topo = p->ng;
    M->hist = 0; // the extrapolation needs two evaluations with this topology
    return MS_OK;
}

// ---------------------------------------------------------------------------------------------
// Sweeps over the pairs. half is a constant at each call site, so each list gets its own
// compiled loop from this one source.

/// Geometry of row i: store its interacting pairs as records, densely after the previous row of
/// the same chunk (rows of a chunk run in order on one thread; a chunk's records start at its
/// first candidate), and mark the far slots of its candidates as interacting or not.
static inline __attribute__((always_inline)) void row_geometry(ms_magnetic* M, bool half, size_t i)
{
    const dem_particles* p = &M->w->p;
    const double* restrict x = p->x;
    const double* restrict rad = p->radius;
    const int64_t c0 = M->fstart[i], c1 = M->fstart[i + 1];
    const int64_t a0 = i % M->chunk == 0 ? c0 : M->astart[i - 1] + M->acnt[i - 1];
    M->astart[i] = a0;
    if (c1 == c0) { M->acnt[i] = 0; return; }
    const int32_t* restrict cj = M->cj;
    const int32_t* restrict farpos = M->farpos;
    const int32_t* restrict farown = M->farown;
    uint8_t* restrict fact = M->fact;
    double* restrict rn0 = M->rn[0];
    double* restrict rn1 = M->rn[1];
    double* restrict rn2 = M->rn[2];
    double* restrict rc = M->rc;
    double* restrict rq = M->rq;
    int32_t* restrict rown = M->rown;
    int32_t* restrict rdst = M->rdst;
    const double cutoff = M->def.cutoff, taper = M->def.taper;
    const double cut0 = cutoff - taper, itaper = taper > 0.0 ? 1.0 / taper : 0.0;
    const double xi0 = x[3 * i], xi1 = x[3 * i + 1], xi2 = x[3 * i + 2], ri = rad[i];
    int64_t a = a0;
    double rb_last = -1.0, isum = 0.0;
    for (int64_t e = c0; e < c1; e++) {
        const int32_t code = cj[e];
        const bool far = half && code < 0;
        const size_t pj = far ? (size_t)farpos[-(int64_t)code - 1] : (size_t)code;
        double d0 = x[3 * pj] - xi0, d1 = x[3 * pj + 1] - xi1, d2 = x[3 * pj + 2] - xi2;
        double r2 = d0 * d0 + d1 * d1 + d2 * d2;
        double cut = cutoff * (ri + rad[pj]);
        // Branch-free compaction: the record is always written at the next free place and
        // kept only if the pair interacts (the skin makes a few candidates in ten misses).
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
        rn0[a] = d0 * iq; rn1[a] = d1 * iq; rn2[a] = d2 * iq;
        rc[a] = sw * (MAG_INV_4PI * (iq * iq * iq));
        rq[a] = iq;
        rown[a] = far ? farown[-(int64_t)code - 1] : code;
        rdst[a] = code;
        if (far) fact[-(int64_t)code - 1] = (uint8_t)active;
        a += active;
    }
    M->acnt[i] = (int32_t)(a - a0);
}

/// Row i of a field sweep: add T m_j to particle i (in registers) and, half list, T m_i to j
/// (accumulator, or stored in the pair's far slot) for each stored pair.
static inline __attribute__((always_inline)) void row_field(ms_magnetic* M, bool half, size_t i, const double* restrict min,
                                                            double* restrict acc)
{
    const int64_t e0 = M->astart[i], e1 = e0 + M->acnt[i];
    const double* restrict rn0 = M->rn[0];
    const double* restrict rn1 = M->rn[1];
    const double* restrict rn2 = M->rn[2];
    const double* restrict rc = M->rc;
    const int32_t* restrict rown = M->rown;
    const int32_t* restrict rdst = M->rdst;
    double* restrict fslot = M->fslot;
    const double mi0 = min[3 * i], mi1 = min[3 * i + 1], mi2 = min[3 * i + 2];
    double h0 = 0.0, h1 = 0.0, h2 = 0.0;
    for (int64_t e = e0; e < e1; e++) {
        const double* mo = &min[3 * (size_t)rown[e]];
        const double n0 = rn0[e], n1 = rn1[e], n2 = rn2[e], c = rc[e];
        const double so = 3.0 * (n0 * mo[0] + n1 * mo[1] + n2 * mo[2]);
        h0 += c * (so * n0 - mo[0]);
        h1 += c * (so * n1 - mo[1]);
        h2 += c * (so * n2 - mo[2]);
        if (half) {
            const double si = 3.0 * (n0 * mi0 + n1 * mi1 + n2 * mi2);
            const double v0 = c * (si * n0 - mi0), v1 = c * (si * n1 - mi1), v2 = c * (si * n2 - mi2);
            const int32_t code = rdst[e];
            if (code >= 0) {
                double* t = &acc[3 * (size_t)code];
                t[0] += v0; t[1] += v1; t[2] += v2;
            } else { // the pair's own slot: stored (the slot of a pair that does not interact is never read)
                double* t = &fslot[3 * (size_t)(-(int64_t)code - 1)];
                t[0] = v0; t[1] = v1; t[2] = v2;
            }
        }
    }
    acc[3 * i] += h0; acc[3 * i + 1] += h1; acc[3 * i + 2] += h2;
}

/// Zero the accumulator of a sweep (far slots are stored, not added, and need no clearing).
static void clear_sums(ms_magnetic* M)
{
    const size_t n = M->w->p.n;
    const size_t nb = (n + MAG_BLOCK - 1) / MAG_BLOCK;
    double* restrict acc = M->acc;
#pragma omp parallel for schedule(static) if (MAG_PAR_LIGHT(M, n))
    for (size_t b = 0; b < nb; b++) {
        MS_PAR_NOTE(MAG_CLEAR, b == 0);
        size_t i0 = b * MAG_BLOCK, i1 = (b + 1) * MAG_BLOCK < n ? (b + 1) * MAG_BLOCK : n;
        memset(&acc[3 * i0], 0, sizeof(double) * 3 * (i1 - i0));
    }
}

/// After the geometry: for each owner the far slots of its interacting pairs, in slot order
/// (compacted within the owner's range of the transposed far index).
static void far_compact(ms_magnetic* M)
{
    const size_t n = M->w->p.n;
    const int64_t* restrict fts = M->fts;
    const int32_t* restrict ftp = M->ftp;
    const uint8_t* restrict fact = M->fact;
    int32_t* restrict gftp = M->gftp;
    int32_t* restrict gcnt = M->gcnt;
#pragma omp parallel for schedule(static) if (MAG_PAR_LIGHT(M, n))
    for (size_t o = 0; o < n; o++) {
        MS_PAR_NOTE(MAG_CLEAR, o == 0);
        int64_t g = fts[o];
        for (int64_t k = fts[o]; k < fts[o + 1]; k++) {
            const int32_t t = ftp[k];
            gftp[g] = t;
            g += fact[t];
        }
        gcnt[o] = (int32_t)(g - fts[o]);
    }
}

void mag_field_sweep(ms_magnetic* M, bool geom, bool field, const double* min)
{
    const size_t n = M->w->p.n;
    const uint8_t* restrict mg = M->magn;
    double* restrict acc = M->acc;
    if (field) clear_sums(M);
    if (M->nent == 0) return;
    if (M->be->half) {
        MAG_CHUNK_PHASES(M, n, MAG_ROWS, {
            if (geom) row_geometry(M, true, i);
            if (field && mg[i]) row_field(M, true, i, min, acc);
        });
    } else {
        MAG_CHUNK_PHASES(M, n, MAG_ROWS, {
            if (geom) row_geometry(M, false, i);
            if (field && mg[i]) row_field(M, false, i, min, acc);
        });
    }
    if (geom && M->nfar) far_compact(M);
}

/// Row i of the force sweep: for each stored pair the force on j from i, subtracted from i (in
/// registers) and, half list, added to j (accumulator, or stored in the pair's far slot).
static inline __attribute__((always_inline)) void force_row(ms_magnetic* M, bool half, size_t i, const double* restrict mom,
                                                            double* restrict acc, double c3)
{
    const int64_t e0 = M->astart[i], e1 = e0 + M->acnt[i];
    const double* restrict rn0 = M->rn[0];
    const double* restrict rn1 = M->rn[1];
    const double* restrict rn2 = M->rn[2];
    const double* restrict rc = M->rc;
    const double* restrict rq = M->rq;
    const int32_t* restrict rown = M->rown;
    const int32_t* restrict rdst = M->rdst;
    double* restrict fslot = M->fslot;
    const double mi0 = mom[3 * i], mi1 = mom[3 * i + 1], mi2 = mom[3 * i + 2];
    double f0 = 0.0, f1 = 0.0, f2 = 0.0;
    for (int64_t e = e0; e < e1; e++) {
        const double* mj = &mom[3 * (size_t)rown[e]];
        const double n0 = rn0[e], n1 = rn1[e], n2 = rn2[e];
        const double a = n0 * mi0 + n1 * mi1 + n2 * mi2;
        const double b = n0 * mj[0] + n1 * mj[1] + n2 * mj[2];
        const double pp = mi0 * mj[0] + mi1 * mj[1] + mi2 * mj[2];
        const double c = c3 * (rc[e] * rq[e]);
        const double t = pp - 5.0 * (a * b);
        const double F0 = c * (a * mj[0] + b * mi0 + t * n0);
        const double F1 = c * (a * mj[1] + b * mi1 + t * n1);
        const double F2 = c * (a * mj[2] + b * mi2 + t * n2);
        f0 -= F0; f1 -= F1; f2 -= F2;
        if (half) {
            const int32_t code = rdst[e];
            if (code >= 0) {
                double* d = &acc[3 * (size_t)code];
                d[0] += F0; d[1] += F1; d[2] += F2;
            } else {
                double* d = &fslot[3 * (size_t)(-(int64_t)code - 1)];
                d[0] = F0; d[1] = F1; d[2] = F2;
            }
        }
    }
    acc[3 * i] += f0; acc[3 * i + 1] += f1; acc[3 * i + 2] += f2;
}

void mag_force_sweep(ms_magnetic* M, const double* mom)
{
    const size_t n = M->w->p.n;
    const uint8_t* restrict mg = M->magn;
    double* restrict acc = M->acc;
    const double c3 = 3.0 * M->def.mu_f;
    clear_sums(M);
    if (M->def.model == MS_INTERACT_NONE || M->nent == 0) return;
    if (M->be->half) MAG_CHUNK_PHASES(M, n, MAG_FORCE_ROWS, if (mg[i]) force_row(M, true, i, mom, acc, c3));
    else MAG_CHUNK_PHASES(M, n, MAG_FORCE_ROWS, if (mg[i]) force_row(M, false, i, mom, acc, c3));
}
