// Study model of a near-field correction (docs/magnetics.md, "Many-body multipoles of low order
// plus the exact pair's remainder"): the many-body multipole series truncated at degree p about
// every sphere (cluster.c, ms_cluster_series; Clercx & Bossis, Phys. Rev. E 48 (1993) 2721), plus,
// for every pair closer than the range, the exact two-sphere solution minus the same pair at
// order p, added pair by pair; the far-field plus lubrication split of Stokesian dynamics
// [Durlofsky, Brady & Bossis, J. Fluid Mech. 180 (1987) 21] in the mobility form. Reference
// implementation for measuring the idea against the exact many-body solutions; not the DEM path.
//
// Equal spheres (radius a, susceptibility chi). For a close pair (i, j) at centre distance L (in
// a), e the unit vector from j to i, and a driving field Hl, the remainder is
//   dm_i = dm_j = m_exact(Hl) - m_p(Hl),   dF_i = -dF_j = F_i,exact(Hl) - F_i,p(Hl)
// with the exact pair (two_sphere.c) m_exact = 4 pi a^3 (A_par (Hl.e) e + A_perp Hl_t),
//   F_i,exact = a^2 (-[(Hl.e)^2 F_par + |Hl_t|^2 F_perp] e + 2 T (Hl.e) Hl_t),  T = 4 pi (A_par - A_perp)/L,
// and m_p, F_p the two spheres alone solved by the same series at order p (ms_cluster_series with
// the field Hl), so that an isolated pair is the exact pair whatever p. Both are quadratic
// (forces) or linear (moments) in Hl. The drive: Hl = H0 (MS_PAIR_MODEL_MULTI1..4, pairwise
// additive), or for the forces Hl = H0 plus the dipole fields, at the pair's midpoint, of the
// order-p moments of every other sphere (pairs closer than 4 a; MS_PAIR_MODEL_MULTI1_GAP..4_GAP),
// or the uniform field in which the order-p pair alone has the pair's mean order-p moment
// mbar = (m_i + m_j)/2 of the many-body series: Hl = (mbar.e) e/(V A_par,p) + mbar_t/(V A_perp,p),
// V = 4 pi a^3 (MS_PAIR_MODEL_MULTI1_MOM..4_MOM). The moments' remainder keeps H0 (as in
// MS_PAIR_MODEL_HYBRID), but for MS_PAIR_MODEL_MULTI1_MOMB..4_MOMB, where the moment-matched field
// drives it too (one pass from the series' moments). With near finite (MS_PAIR_MODEL_MULTI4_NEAR*)
// only pairs closer than near radii couple their degrees above 1 in the series
// (cluster_series_near); a pair coupled by its dipoles takes the exact minus the dipole pair.
#include "magsep/cluster.h"
#include "magsep/two_sphere.h"

#include "magnetic/pair_multi.h"

#include <math.h>
#include <string.h>

static const double PI = 3.14159265358979323846;


// The remainder of the pair (i, j) in the field Hl: moment dm (the same on both) and force dF on i.
static ms_status pair_remainder(const ms_cluster_def* d, int i, int j, const ms_two_sphere* t, double L, const double* e,
                              int p, const double* Hl, double* dm, double* dF)
{
    const double a = d->radius[0];
    ms_cluster_def q;
    memset(&q, 0, sizeof q);
    q.n = 2;
    for (int c = 0; c < 3; c++) {
        q.x[0][c] = d->x[i][c];
        q.x[1][c] = d->x[j][c];
        q.H0[c] = Hl[c];
    }
    q.radius[0] = q.radius[1] = a;
    q.chi[0] = q.chi[1] = d->chi[0];
    ms_cluster_result r;
    MS_TRY(ms_cluster_series(&q, p, &r));
    const double he = Hl[0] * e[0] + Hl[1] * e[1] + Hl[2] * e[2];
    double ht2 = 0.0;
    for (int c = 0; c < 3; c++) ht2 += (Hl[c] - he * e[c]) * (Hl[c] - he * e[c]);
    const double T = 4.0 * PI * (t->A1_par - t->A1_perp) / L, V = 4.0 * PI * a * a * a;
    for (int c = 0; c < 3; c++) {
        const double ht = Hl[c] - he * e[c];
        const double m_ex = V * (t->A1_par * he * e[c] + t->A1_perp * ht);
        const double f_ex = a * a * (-(he * he * t->F_par + ht2 * t->F_perp) * e[c] + 2.0 * T * he * ht);
        if (dm) dm[c] = m_ex - 0.5 * (r.m[0][c] + r.m[1][c]);
        if (dF) dF[c] = f_ex - 0.5 * (r.F[0][c] - r.F[1][c]);
    }
    return MS_OK;
}

ms_status cluster_multi_model(const ms_cluster_def* d, int p_near, int drive, double range, double near, ms_cluster_result* out)
{
    if (p_near < 1 || p_near > 8) return ms_error(MS_ERR_INPUT, "multi model: order p = %d (allowed: 1 to 8)", p_near);
    const int n = d->n;
    const double a = d->radius[0], chi = d->chi[0];
    MS_TRY(cluster_series_near(d, p_near, near, out));
    double Fadd[MS_CLUSTER_MAX][3], madd[MS_CLUSTER_MAX][3];
    memset(Fadd, 0, sizeof Fadd);
    memset(madd, 0, sizeof madd);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < i; j++) {
            double e[3], r2 = 0.0;
            for (int c = 0; c < 3; c++) { e[c] = d->x[i][c] - d->x[j][c]; r2 += e[c] * e[c]; }
            const double L = sqrt(r2) / a;
            if (!(L < range)) continue;
            if (L < 2.0 * (1.0 - 1e-12))
                return ms_error(MS_ERR_RANGE, "multi model: spheres %d and %d overlap (L/a = %g)", j, i, L);
            for (int c = 0; c < 3; c++) e[c] /= L * a;
            const int p = L < near ? p_near : 1; // the order at which this pair is coupled in the series
            ms_two_sphere t;
            ms_status st = ms_two_sphere_exact(chi, fmax(L, 2.0), L < 2.02 ? 1e-7 : 1e-10, 0, &t);
            if (st != MS_OK && !(st == MS_ERR_NOT_CONVERGED && t.rel_change < 1e-5)) return st;
            double dm[3], dF[3], Hl[3];
            MS_TRY(pair_remainder(d, i, j, &t, L, e, p, d->H0, dm, drive ? NULL : dF));
            if (drive == 1) { // forces driven by the field in the gap (no sphere can sit at the midpoint of a pair closer than 4 a)
                memcpy(Hl, d->H0, sizeof Hl);
                if (L < 4.0) {
                    double mid[3];
                    for (int c = 0; c < 3; c++) mid[c] = 0.5 * (d->x[i][c] + d->x[j][c]);
                    for (int k = 0; k < n; k++)
                        if (k != i && k != j) pm_dip_field(mid, d->x[k], out->m[k], Hl);
                }
                MS_TRY(pair_remainder(d, i, j, &t, L, e, p, Hl, NULL, dF));
            } else if (drive >= 2) { // forces driven by the uniform field that gives the order-p pair the pair's mean moment
                double Ap[2], mm[3], me = 0.0;
                for (int k = 0; k < 2; k++) MS_TRY(ms_two_sphere_series(chi, fmax(L, 2.0), k, p, NULL, &Ap[k]));
                for (int c = 0; c < 3; c++) { mm[c] = 0.5 * (out->m[i][c] + out->m[j][c]); me += mm[c] * e[c]; }
                const double V = 4.0 * PI * a * a * a;
                for (int c = 0; c < 3; c++) Hl[c] = (me * e[c] / Ap[0] + (mm[c] - me * e[c]) / Ap[1]) / V;
                MS_TRY(pair_remainder(d, i, j, &t, L, e, p, Hl, drive == 3 ? dm : NULL, dF));
            }
            for (int c = 0; c < 3; c++) {
                madd[i][c] += dm[c];
                madd[j][c] += dm[c];
                Fadd[i][c] += dF[c];
                Fadd[j][c] -= dF[c];
            }
        }
    for (int i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) {
            out->m[i][c] += madd[i][c];
            out->F[i][c] += Fadd[i][c];
        }
    out->order = p_near;
    return MS_OK;
}
