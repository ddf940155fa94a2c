// The near-field correction of close pairs in the DEM magnetic path (src/magnetic/nearfield.c;
// docs/magnetics.md, "The near-field correction in the DEM path"). A narrow interface to the
// solve controller (mutual.c) and the force pass (force.c):
//   mag_nf_prepare   per evaluation of the interactions, before the moments are solved: the close
//                    pairs, their coefficients from the two-sphere tables, the per-particle moment
//                    correction D_i (and, model pair, the pair force residuals);
//   mag_nf_dm        D (3 per owned particle) for the cycles: m_i = law(h_i) + w_i D_i;
//   mag_nf_forces    after the final moments: the residual force of every owned particle (nothing
//                    to do for `pair` with linear laws: mag_nf_prepare summed those with D);
//   mag_nf_force     those forces (3 per owned particle), added to the pair sums.
#ifndef MS_MAGNETIC_NEARFIELD_H
#define MS_MAGNETIC_NEARFIELD_H

#include "magnetic/magnetic_internal.h"

/// The exact pair of two equal spheres of susceptibility chi as a table over L = centre distance /
/// radius, in u = (L - 2 + NF_G0)^(1/4) on a uniform grid (the contact region resolved), cubic
/// (4-point Lagrange) interpolation of A_par, A_perp, F_par, F_perp (ms_two_sphere units: a = H0 =
/// mu_f = 1). L below 2 (overlap) takes the contact value.
typedef struct mag_nf_table {
    double chi;
    double u0, du;  // first node, spacing
    int nt;         // nodes
    double* v;      // 4 nt: A_par, A_perp, F_par, F_perp at node k in v[4k .. 4k + 3]
    double* c;      // 5 nt: the correction's coefficients b_par, b_perp, R_par, R_perp, R_t at node k
                    // (nearfield.c), from v and the node's L: interpolated directly in the DEM path
} mag_nf_table;

/// Build the table of chi for 2 <= L <= Lmax (radii): nt nodes (<= 0: the default).
ms_status mag_nf_table_build(double chi, double Lmax, int nt, mag_nf_table* t);
void mag_nf_table_free(mag_nf_table* t);
/// out = A_par, A_perp, F_par, F_perp at L (radii).
void mag_nf_table_eval(const mag_nf_table* t, double L, double out[4]);

typedef struct mag_nf mag_nf;
ms_status mag_nf_create(const ms_magnetic_def* d, int nmat, mag_nf** out);
void mag_nf_free(mag_nf* nf);
ms_status mag_nf_prepare(ms_magnetic* M);
const double* mag_nf_dm(const ms_magnetic* M);
ms_status mag_nf_forces(ms_magnetic* M);
const double* mag_nf_force(const ms_magnetic* M);

#endif
