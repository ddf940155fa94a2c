// The near-field correction of unequal pairs (magnetic.near_field: pair, pair-hybrid; docs/
// magnetics.md, "Unequal spheres: the exact pair and its table"). A close pair whose radii or
// materials differ takes its correction from the exact solution of that pair
// (ms_two_sphere_unequal_exact) instead of the equal pair of the mean radius.
//
// Sphere 1 is the smaller (equal radii: the material of lower index), of radius a_1 = 1, chi_1;
// sphere 2 has radius R a_1 >= a_1, chi_2; L = r/a_1, L/d = r/(a_1 + a_2). From the exact
// A1_par(1), A1_par(2), A1_perp(1), A1_perp(2) (moment / (4 pi a_1^3 H0)), F_par, F_perp and
// K_i = chi_i/(chi_i + 3), the point-dipole pair of the DEM path (m_i = 4 pi a_i^3 K_i h_i + the
// correction) carries the exact moments of an isolated pair with, per own volume,
//   b1_par = A1_par(1) - K_1 (1 + 2 A1_par(2)/L^3),       b1_perp = A1_perp(1) - K_1 (1 - A1_perp(2)/L^3),
//   b2_par = A1_par(2)/R^3 - K_2 (1 + 2 A1_par(1)/L^3),   b2_perp = A1_perp(2)/R^3 - K_2 (1 - A1_perp(1)/L^3),
// and the forces of those moments are exact with the residuals (force on sphere 1, minus on 2)
//   R_par = F_par - 24 pi A1_par(1) A1_par(2)/L^4,  R_perp = F_perp + 12 pi A1_perp(1) A1_perp(2)/L^4,
//   R_t = 2 pi (S_par - S_perp)/L - 6 pi (A1_par(1) A1_perp(2) + A1_par(2) A1_perp(1))/L^4,
// S = A1(1) + A1(2) (the virtual-work transverse force of two_sphere_unequal.c less the dipole
// pair's). For R = 1 and one material these are the equal pair's coefficients of nearfield.c.
// The residual force is applied as in nearfield.c, in units of mu_f a_1^2.
//
// Table: per ordered pair of materials, over t = log(L/d - 1 + g0) (contact at node 1, one
// node below it extrapolated cubically, one beyond the range) and s = log R (R = 1 at node 1,
// one node below, R < 1, and one beyond R_max, all exact solves), bicubic Lagrange of the six
// exact values; the coefficients follow from them at the pair's own L (so an overlap, L/d < 1,
// takes the contact values with the dipole terms at its L, as nearfield.c does). Pairs with
// R > R_max (magnetic.near_field_ratio_max) take R_max.
#include <math.h>
#include <string.h>

#include "magnetic/nearfield_unequal.h"
#include "magsep/two_sphere.h"

#define NFU_G0 0.01 // offset of L/d - 1 in the gap variable t = log(L/d - 1 + g0)
#define NFU_NT 40   // gap nodes (tests/unit/test_nearfield_unequal.c: interpolation error)
#define NFU_DS 0.25 // target spacing of the ratio nodes in log R

static const double PI = 3.14159265358979323846;

static double node_ld(const mag_nfu_table* t, int k)
{
    return k == 1 ? 1.0 : 1.0 + exp(t->t0 + k * t->dt) - NFU_G0;
}

ms_status mag_nfu_table_build(double chi1, double chi2, double ldmax, double rmax, int nt, int ns, mag_nfu_table* t)
{
    memset(t, 0, sizeof *t);
    if (nt <= 0) nt = NFU_NT;
    if (!(rmax >= 1.0)) rmax = 1.0;
    if (ns <= 0) {
        ns = (int)ceil(log(rmax) / NFU_DS) + 3; // intervals + the two outer nodes + 1
        if (ns < 4) ns = 4;
    }
    if (!(ldmax > 1.0) || nt < 4 || ns < 4)
        return ms_error(MS_ERR_INPUT, "near-field unequal table: L/d max %g, %d x %d nodes", ldmax, nt, ns);
    t->v = ms_alloc(sizeof(double) * 6 * (size_t)nt * (size_t)ns);
    if (!t->v) return ms_error(MS_ERR_NOMEM, "out of memory (near-field unequal table)");
    t->chi1 = chi1; t->chi2 = chi2;
    t->nt = nt; t->ns = ns; t->rmax = rmax;
    t->t0 = log(NFU_G0);
    t->dt = (log(ldmax - 1.0 + NFU_G0) - t->t0) / (nt - 3);
    t->t0 -= t->dt;
    t->ds = rmax > 1.0 ? log(rmax) / (ns - 3) : 0.05;
    t->s0 = -t->ds;
    int bad = -1; // the first node that failed: solved again below for its message (the last error is per thread)
    const int nn = (nt - 1) * ns;
#pragma omp parallel for schedule(dynamic, 1)
    for (int q = 0; q < nn; q++) {
        const int l = q / (nt - 1), k = 1 + q % (nt - 1);
        const double R = exp(t->s0 + l * t->ds), ld = node_ld(t, k), L = ld * (1.0 + R);
        ms_two_sphere_unequal s;
        ms_status sq = ms_two_sphere_unequal_exact(chi1, chi2, R, L, ld < 1.01 ? 1e-5 : 1e-6, 0, &s);
        if (sq == MS_ERR_NOT_CONVERGED && s.rel_change < 1e-4) sq = MS_OK;
        double* v = &t->v[6 * ((size_t)l * nt + k)];
        // sphere 2's A_1 per its own volume (R^3 of it would cost cubic interpolation in log R 3e-4)
        v[0] = s.A1_par[0]; v[1] = s.A1_par[1] / (R * R * R); v[2] = s.A1_perp[0]; v[3] = s.A1_perp[1] / (R * R * R);
        v[4] = s.F_par; v[5] = s.F_perp;
        if (sq != MS_OK) {
#pragma omp critical // unnamed: a named one is a global symbol of the library (tools/check-exports.sh)
            if (bad < 0 || q < bad) bad = q;
        }
    }
    if (bad >= 0) {
        const int l = bad / (nt - 1), k = 1 + bad % (nt - 1);
        const double R = exp(t->s0 + l * t->ds), ld = node_ld(t, k);
        ms_two_sphere_unequal s;
        ms_status st = ms_two_sphere_unequal_exact(chi1, chi2, R, ld * (1.0 + R), ld < 1.01 ? 1e-5 : 1e-6, 0, &s);
        mag_nfu_table_free(t);
        return st != MS_OK ? st : ms_error(MS_ERR_INTERNAL, "near-field unequal table: node R = %g, L/d = %g failed", R, ld);
    }
    for (int l = 0; l < ns; l++) { // the gap node below contact: the cubic continuation
        double* v = &t->v[6 * (size_t)l * nt];
        for (int q = 0; q < 6; q++) v[q] = 4.0 * v[6 + q] - 6.0 * v[12 + q] + 4.0 * v[18 + q] - v[24 + q];
    }
    return MS_OK;
}

void mag_nfu_table_free(mag_nfu_table* t)
{
    if (!t) return;
    ms_free(t->v, sizeof(double) * 6 * (size_t)t->nt * (size_t)t->ns);
    memset(t, 0, sizeof *t);
}

/// Stencil start and the 4 Lagrange weights at grid coordinate x (node spacing 1).
static inline int lagrange4(double x, int n, double w[4])
{
    int k = (int)floor(x) - 1;
    if (k < 0) k = 0;
    if (k > n - 4) k = n - 4;
    const double y = x - k, y1 = y - 1.0, y2 = y - 2.0, y3 = y - 3.0;
    w[0] = -y1 * y2 * y3 * (1.0 / 6.0); w[1] = 0.5 * y * y2 * y3;
    w[2] = -0.5 * y * y1 * y3;          w[3] = y * y1 * y2 * (1.0 / 6.0);
    return k;
}

void mag_nfu_table_eval(const mag_nfu_table* t, double ld, double R, double out[6])
{
    const double g = ld > 1.0 ? ld - 1.0 : 0.0;
    if (R > t->rmax) R = t->rmax;
    if (R < 1.0) R = 1.0;
    double wt[4], ws[4];
    const int k = lagrange4((log(g + NFU_G0) - t->t0) / t->dt, t->nt, wt);
    const int l = lagrange4((log(R) - t->s0) / t->ds, t->ns, ws);
    for (int q = 0; q < 6; q++) out[q] = 0.0;
    for (int b = 0; b < 4; b++) {
        const double* v = &t->v[6 * ((size_t)(l + b) * t->nt + k)];
        double row[6] = {0, 0, 0, 0, 0, 0};
        for (int a = 0; a < 4; a++)
            for (int q = 0; q < 6; q++) row[q] += wt[a] * v[6 * a + q];
        for (int q = 0; q < 6; q++) out[q] += ws[b] * row[q];
    }
    const double R3 = R * R * R;
    out[1] *= R3;
    out[3] *= R3;
}

void mag_nfu_coefs(const double ex[6], double K1, double K2, double L, double R, double b1[2], double b2[2], double res[3])
{
    const double iL = 1.0 / L, iL3 = iL * iL * iL, iL4 = iL3 * iL, iR3 = 1.0 / (R * R * R);
    b1[0] = ex[0] - K1 * (1.0 + 2.0 * ex[1] * iL3);
    b1[1] = ex[2] - K1 * (1.0 - ex[3] * iL3);
    b2[0] = ex[1] * iR3 - K2 * (1.0 + 2.0 * ex[0] * iL3);
    b2[1] = ex[3] * iR3 - K2 * (1.0 - ex[2] * iL3);
    res[0] = ex[4] - 24.0 * PI * ex[0] * ex[1] * iL4;
    res[1] = ex[5] + 12.0 * PI * ex[2] * ex[3] * iL4;
    res[2] = 2.0 * PI * (ex[0] + ex[1] - ex[2] - ex[3]) * iL - 6.0 * PI * (ex[0] * ex[3] + ex[1] * ex[2]) * iL4;
}

// ---------------------------------------------------------------------------------------------
// The per-world set.

struct mag_nfu {
    int nmat;
    double rmax;
    mag_nfu_table* tab; // nmat x nmat: [m1 nmat + m2], m1 the material of sphere 1
    bool warned;        // a pair beyond rmax was logged
};

ms_status mag_nfu_create(int nmat, double ratio_max, mag_nfu** out)
{
    *out = NULL;
    if (nmat < 1) nmat = 1;
    mag_nfu* u = ms_calloc(1, sizeof *u);
    if (!u) return ms_error(MS_ERR_NOMEM, "out of memory (near-field unequal tables)");
    u->tab = ms_calloc((size_t)nmat * (size_t)nmat, sizeof *u->tab);
    if (!u->tab) { ms_free(u, sizeof *u); return ms_error(MS_ERR_NOMEM, "out of memory (near-field unequal tables)"); }
    u->nmat = nmat;
    u->rmax = ratio_max;
    *out = u;
    return MS_OK;
}

void mag_nfu_free(mag_nfu* u)
{
    if (!u) return;
    for (int k = 0; k < u->nmat * u->nmat; k++) mag_nfu_table_free(&u->tab[k]);
    ms_free(u->tab, 0);
    ms_free(u, sizeof *u);
}

/// Sphere 1 of the pair: the smaller; equal radii: the material of lower index (then either).
static inline bool first_is_one(int mi, double ri, int mj, double rj) { return ri < rj || (ri == rj && mi <= mj); }

ms_status mag_nfu_need(mag_nfu* u, const ms_world* w, int mi, double ri, int mj, double rj, double ldmax)
{
    const bool one = first_is_one(mi, ri, mj, rj);
    const int m1 = one ? mi : mj, m2 = one ? mj : mi;
    const double R = one ? rj / ri : ri / rj;
    if (R > u->rmax && !u->warned && w->rank == 0) {
        ms_log(MS_LOG_WARN, "magnetic.near_field: a close pair of radius ratio %.3g beyond near_field_ratio_max = %g takes "
                            "the table's value at %g (raise the key to cover it)", R, u->rmax, u->rmax);
        u->warned = true;
    }
    mag_nfu_table* t = &u->tab[m1 * u->nmat + m2];
    if (t->nt) return MS_OK;
    double t0 = ms_wtime();
    MS_TRY(mag_nfu_table_build(w->materials[m1].chi, w->materials[m2].chi, ldmax, u->rmax, 0, 0, t));
    if (w->rank == 0)
        ms_log(MS_LOG_INFO, "magnetic.near_field: exact unequal two-sphere table of materials '%s' (chi %g) and '%s' (chi %g), "
                            "%d x %d nodes, L/d 1 to %g, radius ratio 1 to %g, built in %.2f s",
               w->materials[m1].name, t->chi1, w->materials[m2].name, t->chi2, t->nt, t->ns, ldmax, u->rmax,
               ms_wtime() - t0);
    return MS_OK;
}

void mag_nfu_record(const mag_nfu* u, const ms_world* w, int mi, double ri, int mj, double rj, double r, double mu,
                    double co[6], double co2[2])
{
    const bool one = first_is_one(mi, ri, mj, rj);
    const int m1 = one ? mi : mj, m2 = one ? mj : mi;
    const double a1 = one ? ri : rj, a2 = one ? rj : ri, R = a2 / a1;
    const mag_nfu_table* t = &u->tab[m1 * u->nmat + m2];
    const double chi1 = w->materials[m1].chi, chi2 = w->materials[m2].chi;
    double ex[6], b1[2], b2[2];
    mag_nfu_table_eval(t, r / (a1 + a2), R, ex);
    const double Rt = R > t->rmax ? t->rmax : R;
    // the pair is the table's at its own L/d and R_t (R beyond the table: the smaller sphere's
    // coefficients at R_max, the pair scaled to the small radius)
    mag_nfu_coefs(ex, chi1 / (chi1 + 3.0), chi2 / (chi2 + 3.0), r / (a1 + a2) * (1.0 + Rt), Rt, b1, b2, &co[2]);
    co[0] = one ? b1[0] : b2[0]; co[1] = one ? b1[1] : b2[1];
    co2[0] = one ? b2[0] : b1[0]; co2[1] = one ? b2[1] : b1[1];
    co[5] = mu * a1 * a1;
}
