// Internal state of the magnetic module (src/magnetic only).
//
// Pair data layout (mutual.c). The world's long-range half list w->rpairs holds each pair once,
// in the row of its first (owned) particle i, the second one j owned (j > i) or a periodic ghost.
// At every list rebuild the module keeps the magnetic pairs of it as CANDIDATES (row-wise, in
// the world's order), and per step compacts each row to the interacting pairs
// (r < cutoff (r_i + r_j)), storing their geometry once (n = (x_j - x_i)/r, the tensor weight c
// and q = 1/r: 40 bytes) next to a 4-byte code of the second particle. The cycles and the force pass stream these
// records, each pair ONCE: the contribution to i is summed in registers, the one to j is
// scattered.
//
// Deterministic scatter without atomics: the owned particles are split into chunks of C
// consecutive indices (C is chosen from the list, never from the thread count). A pair whose
// second particle lies in the same or the next chunk is NEAR and is added straight into the
// accumulator of j; chunks are processed in two phases (even chunks, then odd chunks), so no
// two chunks running at once write the same accumulator, and each chunk runs its rows in
// order. Other pairs (j further away, or a ghost, whose owner may be anywhere) are FAR: their
// contribution goes into a slot, and the slots are gathered per owner in slot order. Every sum
// thus has a fixed order: results are bitwise independent of the number of threads. Ghosts
// are never read for moments: a far code names the owner, i.e. moments are "copied to the
// ghosts" implicitly and ghost contributions are folded into their owners in a fixed order.
// The pair force is computed once and added to j and subtracted from i: Newton's third law
// holds exactly.
#ifndef MS_MAGNETIC_INTERNAL_H
#define MS_MAGNETIC_INTERNAL_H

#include "dem/world.h"
#include "field/field.h"
#include "magsep/magnetic.h"

#define MAG_INV_4PI 0.07957747154594766788 // 1/(4 pi)

/// One interacting pair (i, j): n = (x_j - x_i)/r; c = S(r)/(4 pi r^3), the weight of the dipole
/// tensor T = c (3 n n^T - I); q = 1/r (the force weight is 3 mu_f c q). S = 1 except in the
/// optional taper below the cut-off.
typedef struct mag_rec { double n[3]; double c; double q; } mag_rec;

/// Material law parameters of one particle.
/// A particle's moment law: V chi_eff, V Ms and, for Froehlich-Kennelly, V chi, chi/Ms and
/// 1 + chi/3 (the law acts on the internal field; dipole.c).
typedef struct mag_law { double vchi; double vms; int law; double vchi_in, chi_ms, b0; } mag_law;

struct ms_magnetic {
    ms_world* w;
    ms_magnetic_def def;
    const ms_field* field;

    // ---- topology: candidates, rebuilt when w->builds changes ----
    int64_t builds_seen;        // w->builds of the current topology (-1: none)
    size_t n_topo;              // owned particles of the current topology
    size_t ng_topo;
    int64_t* fstart; size_t fstart_cap;   // n + 1: candidates of row i
    int32_t* cj; size_t cj_cap;           // E: >= 0 near second particle (owned index), < 0 -(slot+1) far
    size_t nent;                // candidates E
    size_t chunk;               // C
    size_t nfar;                // far slots
    int32_t* farpos; size_t farpos_cap;   // nfar: position index of the second particle (owned or ghost)
    int32_t* farown; size_t farown_cap;   // nfar: its owner
    int64_t* fts; size_t fts_cap;         // n + 1: far slots of owner o are ftp[fts[o] .. fts[o+1])
    int32_t* ftp; size_t ftp_cap;         // nfar
    double* fslot; size_t fslot_cap;      // 3 nfar: contribution of a far pair to its second particle

    // ---- per step: active (interacting) pairs, compacted at the start of each row ----
    int32_t* acnt; size_t acnt_cap;       // n: active pairs of row i
    int32_t* aj; size_t aj_cap;           // E: code of the second particle (as cj)
    mag_rec* rec; size_t rec_cap;         // E

    // ---- per particle (owned), capacity pcap ----
    size_t pcap;
    double* H0;      // 3n applied field
    double* G0;      // 9n applied gradient
    uint8_t* outside;// n
    uint8_t* magn;   // n: 1 if the particle's material has chi > 0
    mag_law* law;    // n
    double* m0;      // 3n fixed moments law(H0)
    double* ma;      // 3n iterate (input of a cycle)
    double* mb;      // 3n cycle output law(h)
    double* h;       // 3n local field of the last cycle
    double* mprev;   // 3n moments of the evaluation before the last (extrapolation)
    double* acc;     // 3n scatter accumulator of a pass (fields or forces)
    // Anderson history (allocated on first use): depth columns of dF and dG, plus f, g of last
    int and_cap_depth;
    size_t and_cap_n;
    double* dF; double* dG; double* fprev; double* gprev;
    double* blk;     // per-block partial sums (deterministic reductions)
    size_t blk_cap;

    // ---- extrapolation history ----
    int hist;                  // evaluations since the last topology change (0, 1, 2+)
    double t_last, t_prev;     // times of the last two evaluations

    // ---- statistics ----
    ms_magnetic_stats st;
    struct { double field, tensor, cycle, anderson, force; int64_t cycle_passes; } t; // seconds per pass kind
    double mom_floor;          // 1e-12 x largest fixed moment of this step
    int64_t warned_nc;         // warning thresholds already logged
    bool range_warned;

    // ---- ordered (distributed) mode: moments of owned + ghost particles ----
    double* oma; double* omb; size_t ocap; // 3 (n + ng)
};

// dipole.c
void mag_law_from_material(const ms_material_def* mat, double radius, mag_law* out);
/// m = law(h) for one particle (inline kernel used by the cycles).
static inline void mag_apply_law(const mag_law* L, const double h[3], double m[3])
{
    const double v = L->vchi;
    if (L->law == MS_MAGNETISATION_LINEAR) {
        m[0] = v * h[0]; m[1] = v * h[1]; m[2] = v * h[2];
        return;
    }
    double hh = __builtin_sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    double s;
    if (L->law == MS_MAGNETISATION_SATURATING)
        s = (v * hh > L->vms) ? L->vms / hh : v;
    else if (hh > 0.0) {
        // Froehlich-Kennelly M = chi x/(1 + chi x/Ms) of the internal field x = |H| - M/3:
        // (chi/Ms) x^2 + b x - |H| = 0 with b = 1 + chi/3 - chi |H|/Ms; the positive root in the
        // form without cancellation for either sign of b (dipole.c).
        const double c = L->chi_ms, b = L->b0 - c * hh, q = __builtin_sqrt(b * b + 4.0 * c * hh);
        const double x = b >= 0.0 ? 2.0 * hh / (b + q) : (q - b) / (2.0 * c);
        s = L->vchi_in * x / (hh * (1.0 + c * x));
    } else
        s = v;
    m[0] = s * h[0]; m[1] = s * h[1]; m[2] = s * h[2];
}

/// Below this many particles the loops run on one thread: a parallel region costs more than it
/// saves (and spinning threads on a busy machine cost far more). Results do not depend on it;
/// the thread-independence test lowers it to 0. Default 4096 (dipole.c).
extern size_t mag_par_min;
#define MAG_PAR_MIN mag_par_min

/// Run rows in the two chunk phases (see magnetic_internal.h): fixed order, no write conflicts.
#define MAG_CHUNK_PHASES(M, n, BODY)                                                        \
    do {                                                                                    \
        const size_t C_ = (M)->chunk, nchk_ = ((n) + C_ - 1) / C_;                          \
        for (size_t par_ = 0; par_ < 2; par_++) {                                           \
            _Pragma("omp parallel for schedule(dynamic, 1) if ((n) >= MAG_PAR_MIN)")                                \
            for (size_t c_ = par_; c_ < nchk_; c_ += 2) {                                   \
                const size_t i1_ = (c_ + 1) * C_ < (n) ? (c_ + 1) * C_ : (n);               \
                for (size_t i = c_ * C_; i < i1_; i++) { BODY; }                            \
            }                                                                               \
        }                                                                                   \
    } while (0)

// mutual.c
ms_status mag_topology(ms_magnetic* m);
ms_status mag_solve(ms_magnetic* m);
ms_status mag_reserve_particles(ms_magnetic* m, size_t n);

// force.c
ms_status mag_evaluate(ms_magnetic* m, double* f);
/// H0, grad H0 and the fixed moments law(H0) of the owned particles.
ms_status mag_field_pass(ms_magnetic* m);
// ordered.c: the same step for a distributed world (full lists in id order, ghost moments
// exchanged every cycle, convergence decided over all ranks)
ms_status mag_evaluate_ordered(ms_magnetic* m, double* f);

/// After the field h of a particle is known: mo = law(h) and the cycle statistics q (max
/// relative change, weighted change norm, max |m|, non-finite flag); mi is the input moment.
static inline void mag_finish_particle(const mag_law* L, const double h[3], const double* mi, double* mo, double floor,
                                       double* q)
{
    mag_apply_law(L, h, mo);
    double d0 = mo[0] - mi[0], d1 = mo[1] - mi[1], d2 = mo[2] - mi[2];
    double dd = d0 * d0 + d1 * d1 + d2 * d2;
    double mm = mo[0] * mo[0] + mo[1] * mo[1] + mo[2] * mo[2];
    double nm = __builtin_sqrt(mm);
    double den = nm > floor ? nm : floor;
    double rel = __builtin_sqrt(dd) / den;
    if (!(rel == rel) || !(mm <= __DBL_MAX__) || !(dd <= __DBL_MAX__)) q[3] = 1.0;
    if (rel > q[0]) q[0] = rel;
    q[1] += dd / L->vchi;
    if (nm > q[2]) q[2] = nm;
}

/// Grow *ptr (capacity *cap elements of elem bytes) to hold at least need elements (mutual.c).
ms_status mag_grow(void** ptr, size_t* cap, size_t need, size_t elem);
#define GROW(ptr, cap, need) mag_grow((void**)&(ptr), &(cap), (need), sizeof *(ptr))

#endif
