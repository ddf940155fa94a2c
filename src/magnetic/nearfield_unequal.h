// The near-field correction of unequal pairs (radii or materials differ): tables of the exact
// unequal two-sphere solution over the gap and the radius ratio, per ordered pair of materials
// (src/magnetic/nearfield_unequal.c; docs/magnetics.md, "Unequal spheres: the exact pair and its
// table"). Used by nearfield.c through one call per close pair.
#ifndef MS_MAGNETIC_NEARFIELD_UNEQUAL_H
#define MS_MAGNETIC_NEARFIELD_UNEQUAL_H

#include "magnetic/magnetic_internal.h"

/// Exact pair of a sphere of radius 1 and susceptibility chi1 (sphere 1) and one of radius R and
/// chi2 (sphere 2), over t = log(L/d - 1 + g0), L/d = centre distance / (1 + R), and s = log R,
/// both on uniform grids with one node beyond each end, bicubic (4 x 4 point Lagrange)
/// interpolation of the six exact values A1_par(1), A1_par(2), A1_perp(1), A1_perp(2), F_par, F_perp
/// (ms_two_sphere_unequal units: a_1 = H0 = mu_f = 1; the nodes hold sphere 2's A_1 divided by R^3).
typedef struct mag_nfu_table {
    double chi1, chi2;
    double t0, dt; int nt; // gap nodes
    double s0, ds; int ns; // ratio nodes
    double rmax;           // the largest ratio covered (pairs beyond take it)
    double* v;             // 6 nt ns: node (k gap, l ratio) at v[6 (l nt + k)]
} mag_nfu_table;

/// Build the table for 1 <= L/d <= ldmax and 1 <= R <= rmax with nt gap and ns ratio nodes (<= 0:
/// the defaults). Nodes are independent solves, spread over threads (results do not depend on them).
ms_status mag_nfu_table_build(double chi1, double chi2, double ldmax, double rmax, int nt, int ns, mag_nfu_table* t);
void mag_nfu_table_free(mag_nfu_table* t);
/// out = the six exact values at L/d (>= 1; below: the contact value) and R (1 <= R <= rmax; clamped).
void mag_nfu_table_eval(const mag_nfu_table* t, double ld, double R, double out[6]);

/// The correction's coefficients of an unequal pair from the six exact values ex at centre distance
/// L (units of sphere 1's radius) and ratio R, K1, K2 = chi/(chi + 3) of the two: the moment
/// coefficients of sphere 1 (b1[0] along, b1[1] across) and of sphere 2 (b2), per own volume, and
/// the pair's force residuals R_par, R_perp, R_t (units mu_f H0^2 a_1^2).
void mag_nfu_coefs(const double ex[6], double K1, double K2, double L, double R, double b1[2], double b2[2], double res[3]);

/// The per-world set: one table per ordered pair of materials (small sphere's, large sphere's),
/// built when first met.
typedef struct mag_nfu mag_nfu;
ms_status mag_nfu_create(int nmat, double ratio_max, mag_nfu** out);
void mag_nfu_free(mag_nfu* u);
/// Make sure the table of the pair (mi, ri), (mj, rj) exists (topology, serial).
ms_status mag_nfu_need(mag_nfu* u, const ms_world* w, int mi, double ri, int mj, double rj, double ldmax);
/// One close pair (first i, second j) at centre distance r: co[0..1] the moment coefficients of i,
/// co2[0..1] those of j, co[2..4] the residual coefficients, co[5] = mu_f a_s^2 (a_s the radius of
/// the table's sphere 1). The table must exist (mag_nfu_need).
void mag_nfu_record(const mag_nfu* u, const ms_world* w, int mi, double ri, int mj, double rj, double r, double mu,
                    double co[6], double co2[2]);

#endif
