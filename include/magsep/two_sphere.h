/// @file two_sphere.h
/// Exact reference for two identical linear magnetisable spheres in a uniform field
/// (multipole re-expansion, docs/magnetics.md "Two-sphere multipole solution") and the closed forms of the dipole models
/// (docs/magnetics.md "Two-sphere closed forms of the dipole models").
///
/// Reduced units throughout: sphere radius a = 1, applied field H0 = 1, fluid permeability
/// mu_f = 1. Lengths are in units of a (so the centre distance L = 2 at contact and L/d = L/2),
/// dipole coefficients A_1 = m/(4 pi a^3 H0) (dimensionless; A_1 = K = chi/(3+chi) for an
/// isolated sphere), forces in units of mu_f H0^2 a^2 (multiply by mu_f H0^2 a^2 for newtons).
/// Force sign convention: the force on sphere 1 towards sphere 2, positive = attraction.
#ifndef MS_MAGNETIC_TWO_SPHERE_H
#define MS_MAGNETIC_TWO_SPHERE_H

#include "magsep/base.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Default relative tolerance of ms_two_sphere_exact() (used when tol <= 0).
#define MS_TWO_SPHERE_TOL_DEFAULT 1e-10
/// Default largest number of multipoles of ms_two_sphere_exact() (used when nmax <= 0).
#define MS_TWO_SPHERE_NMAX_DEFAULT 2048

/// Converged exact solution for one centre distance, both field orientations.
typedef struct ms_two_sphere {
    double F_par;      ///< force along the line of centres, field parallel to it [mu_f H0^2 a^2], + = attraction
    double F_perp;     ///< force along the line of centres, field perpendicular to it [mu_f H0^2 a^2], + = attraction
    double A1_par;     ///< dipole coefficient A_1 = m/(4 pi a^3 H0) of each sphere, parallel field [-]
    double A1_perp;    ///< dipole coefficient A_1 of each sphere, perpendicular field [-]
    int n_par;         ///< multipoles used for the parallel field
    int n_perp;        ///< multipoles used for the perpendicular field
    double rel_change; ///< largest relative change of F or A_1 at the last doubling of the order [-]
} ms_two_sphere;

/// Exact forces and dipoles of two identical spheres of susceptibility chi at centre distance L.
/// For each orientation the number of multipoles starts at 8 + c/sqrt(L - 2) (c = 4 parallel,
/// 2 perpendicular; at most 256 and nmax/2) and is doubled until the relative change of both F
/// and A_1 is below tol. Near contact the parallel case needs about 14/sqrt(L - 2) multipoles for
/// 1e-10 when chi >> 1; for finite chi the count saturates at contact (about 65 for chi = 1,
/// 350 for chi = 10), while for chi -> infinity the parallel force diverges at contact.
/// @param chi  susceptibility, mu_p/mu_f = 1 + chi, chi > -1 [-]
/// @param L    centre distance in units of the radius, L >= 2 (L = 2 touching; the series then
///             converges only algebraically and usually needs a loose tol) [a]
/// @param tol  relative tolerance (<= 0: MS_TWO_SPHERE_TOL_DEFAULT) [-]
/// @param nmax largest number of multipoles (<= 0: MS_TWO_SPHERE_NMAX_DEFAULT); the dense solve
///             costs about 1 s at 2000 multipoles [-]
/// @param out  result (filled with the last values also on MS_ERR_NOT_CONVERGED)
/// @return MS_OK, MS_ERR_INPUT / MS_ERR_RANGE for bad arguments, MS_ERR_NOT_CONVERGED if nmax is
///         reached first, MS_ERR_NOMEM, MS_ERR_NAN.
MS_API ms_status ms_two_sphere_exact(double chi, double L, double tol, int nmax, ms_two_sphere* out);

/// Multipole series truncated at a fixed order N (for convergence studies).
/// @param chi   susceptibility, chi > -1 [-]
/// @param L     centre distance, L >= 2 [a]
/// @param m     azimuthal order: 0 = field along the line of centres, 1 = across it
/// @param N     number of multipoles n = 1..N, N >= 1 (N = 1 is the self-consistent dipole model)
/// @param force force along the line of centres [mu_f H0^2 a^2], + = attraction (may be NULL)
/// @param A1    dipole coefficient of each sphere [-] (may be NULL)
MS_API ms_status ms_two_sphere_series(double chi, double L, int m, int N, double* force, double* A1);

/// Force for a field at angle alpha to the line of centres (in the plane of field and line).
/// @param s       converged solution at this L
/// @param L       centre distance [a] (the same as for s)
/// @param alpha   angle between the field and the line of centres [rad]
/// @param F_r     force on sphere 1 along the line of centres, + = attraction [mu_f H0^2 a^2]
/// @param F_theta force on sphere 1 across the line of centres, in the plane of the field;
///                + = the pair of forces (equal and opposite on the two spheres) turns the line
///                of centres towards the field direction [mu_f H0^2 a^2]. Either may be NULL.
MS_API void ms_two_sphere_angle(const ms_two_sphere* s, double L, double alpha, double* F_r, double* F_theta);

/// Dipole moment models (docs/magnetics.md "Interaction models").
typedef enum ms_dipole_model {
    MS_DIPOLE_FIXED,          ///< m = V chi_eff H0: A_1 = K
    MS_DIPOLE_MULTI,          ///< one correction (one Jacobi step from the fixed dipoles)
    MS_DIPOLE_SELFCONSISTENT  ///< exact solution of the dipole-only linear system
} ms_dipole_model;

/// Dipole coefficient A_1 of each sphere in a dipole model, K = chi/(3+chi) = (mu-1)/(mu+2).
/// @param perpendicular 0: field along the line of centres, nonzero: across it
/// @return A_1 [-]; NaN for an unknown model
MS_API double ms_two_sphere_dipole_A1(ms_dipole_model model, double chi, double L, int perpendicular);

/// Dipole-pair force of a dipole model: parallel +24 pi A_1^2/L^4, perpendicular -12 pi A_1^2/L^4.
/// @return force along the line of centres [mu_f H0^2 a^2], + = attraction
MS_API double ms_two_sphere_dipole_force(ms_dipole_model model, double chi, double L, int perpendicular);


/// Converged exact solution of two spheres of unequal radii and susceptibilities on a line
/// (ms_two_sphere_unequal_exact): sphere 1 of radius 1 at the origin, sphere 2 of radius R at L e_z.
typedef struct ms_two_sphere_unequal {
    double F_par;      ///< force on sphere 1 towards sphere 2, field along the line [mu_f H0^2 a_1^2], + = attraction
    double F_perp;     ///< the same, field across the line [mu_f H0^2 a_1^2]
    double A1_par[2];  ///< moment / (4 pi a_1^3 H0) of sphere 1 and of sphere 2, field along the line [-]
    double A1_perp[2]; ///< the same, field across the line [-]
    int n_par;         ///< multipoles per sphere used for the parallel field
    int n_perp;        ///< multipoles per sphere used for the perpendicular field
    double rel_change; ///< largest relative change of F or an A_1 at the last doubling of the order [-]
} ms_two_sphere_unequal;

/// Exact forces and dipoles of two spheres of radii 1 and R (units of sphere 1's radius a_1) and
/// susceptibilities chi1, chi2 at centre distance L >= 1 + R (docs/magnetics.md, "Unequal spheres:
/// the exact pair and its table"). The order (multipoles per sphere) starts at 8 + c/sqrt(gap/min(1, R))
/// (c = 4 along, 2 across; at most 64) and is raised by 1.5 until F and both A_1 change by less than
/// tol; at contact it converges for finite chi (about 96 for chi = 1, 200-730 for chi = 10 at 1e-7). R = 1 and chi1 = chi2 gives ms_two_sphere_exact.
/// @return as ms_two_sphere_exact.
MS_API ms_status ms_two_sphere_unequal_exact(double chi1, double chi2, double R, double L, double tol, int nmax,
                                             ms_two_sphere_unequal* out);

/// The unequal series truncated at N multipoles per sphere (m = 0 along, 1 across); A1 receives
/// the A_1 of sphere 1 and of sphere 2. Either output may be NULL.
MS_API ms_status ms_two_sphere_unequal_series(double chi1, double chi2, double R, double L, int m, int N, double* force,
                                              double A1[2]);

/// Force on sphere 1 for a field at angle alpha to the line of centres (as ms_two_sphere_angle):
/// F_r = cos^2 F_par + sin^2 F_perp, F_theta = 2 pi (S_par - S_perp) sin(2 alpha)/L, S the sum of
/// the two A_1.
MS_API void ms_two_sphere_unequal_angle(const ms_two_sphere_unequal* s, double L, double alpha, double* F_r,
                                        double* F_theta);

#ifdef __cplusplus
}
#endif
#endif
