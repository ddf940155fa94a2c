// Induced moments and the point-dipole formulas (docs/magnetics.md "Induced dipoles", "Point-dipole formulas").
//
// A sphere of radius a and volume susceptibility chi in the local field H (A/m), including its
// own demagnetisation (demagnetising factor 1/3):
//   chi_eff = 3 chi / (3 + chi) = 3 K,  K = (mu_r - 1)/(mu_r + 2),  V = 4/3 pi a^3,
//   linear               m = V chi_eff H                      (Clausius-Mossotti: m = 4 pi a^3 K H)
//   hard saturation      m = V min(chi_eff |H|, Ms) H/|H|
//   Froehlich-Kennelly   M = chi H_in / (1 + chi |H_in| / Ms) of the internal field
//                        H_in = H - M/3 (the law is the material's, the demagnetisation the
//                        sphere's), solved in closed form: with x = |H_in|,
//                        (chi/Ms) x^2 + (1 + chi/3 - chi |H|/Ms) x - |H| = 0, m = V M H/|H|;
//                        -> V chi_eff H for small H and V Ms H/|H| for |H| -> inf.
// The hard-saturation law needs no such solve: below saturation M = chi_eff H, and M reaches Ms
// exactly where chi_eff |H| = Ms, whether the law is written for H_in or for H.
// [Jones 1995, ch. 2; Froehlich-Kennelly: e.g. Jiles, Introduction to Magnetism and Magnetic
// Materials]. The moment is always parallel to H, so the magnetic torque m x mu_f H vanishes.
//
// Point dipole m at the origin, at offset r (n = r/|r|):   H = [3 (m.n) n - m] / (4 pi |r|^3).
// Force on dipole j from dipole i, r = x_j - x_i:
//   F_ij = 3 mu_f / (4 pi r^5) [ (m_i.r) m_j + (m_j.r) m_i + (m_i.m_j) r - 5 (m_i.r)(m_j.r) r / r^2 ]
// Applied-field force F = mu_f (m . grad) H0 [Jones 1995; for a linear particle
// F = 2 pi mu_f a^3 K grad |H0|^2, saturated F = mu_f V Ms grad |H0|].
#include <math.h>

#include "magnetic/magnetic_internal.h"

double ms_magnetic_chi_eff(double chi) { return 3.0 * chi / (3.0 + chi); }

void mag_law_from_material(const ms_material_def* mat, double radius, mag_law* out)
{
    const double V = (4.0 / 3.0) * M_PI * radius * radius * radius;
    out->vchi = V * ms_magnetic_chi_eff(mat->chi);
    out->law = mat->magnetisation_law;
    out->vms = mat->Ms > 0 && isfinite(mat->Ms) ? V * mat->Ms : INFINITY;
    out->vchi_in = V * mat->chi;
    out->chi_ms = out->vms < INFINITY ? mat->chi / mat->Ms : 0.0;
    out->b0 = 1.0 + mat->chi / 3.0;
    // Without a finite saturation magnetisation both nonlinear laws reduce to the linear one.
    if (!(out->vms < INFINITY)) out->law = MS_MAGNETISATION_LINEAR;
}

void ms_magnetic_moment(const ms_material_def* mat, double radius, const double H[3], double m[3])
{
    mag_law L;
    mag_law_from_material(mat, radius, &L);
    if (mat->chi == 0.0) { m[0] = m[1] = m[2] = 0.0; return; }
    double hh = sqrt(H[0] * H[0] + H[1] * H[1] + H[2] * H[2]);
    if (hh == 0.0) { m[0] = m[1] = m[2] = 0.0; return; }
    mag_apply_law(&L, H, m);
}

void ms_dipole_field(const double m[3], const double r[3], double H[3])
{
    double r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    double q = 1.0 / sqrt(r2);
    double n[3] = {r[0] * q, r[1] * q, r[2] * q};
    double c = MAG_INV_4PI * q * q * q;
    double s = 3.0 * (m[0] * n[0] + m[1] * n[1] + m[2] * n[2]);
    for (int k = 0; k < 3; k++) H[k] = c * (s * n[k] - m[k]);
}

void ms_dipole_pair_force(double mu_f, const double mi[3], const double mj[3], const double r[3], double F[3])
{
    double r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    double ir2 = 1.0 / r2;
    double ir5 = ir2 * ir2 / sqrt(r2);
    double a = mi[0] * r[0] + mi[1] * r[1] + mi[2] * r[2];
    double b = mj[0] * r[0] + mj[1] * r[1] + mj[2] * r[2];
    double p = mi[0] * mj[0] + mi[1] * mj[1] + mi[2] * mj[2];
    double c = 3.0 * mu_f * MAG_INV_4PI * ir5;
    double t = 5.0 * a * b * ir2;
    for (int k = 0; k < 3; k++) F[k] = c * (a * mj[k] + b * mi[k] + p * r[k] - t * r[k]);
}

void ms_magnetic_applied_force(double mu_f, const double m[3], const double G[9], double F[3])
{
    for (int a = 0; a < 3; a++) F[a] = mu_f * (m[0] * G[3 * a] + m[1] * G[3 * a + 1] + m[2] * G[3 * a + 2]);
}
