// Two magnetisable spheres of unequal radii and susceptibilities on a line in a uniform field:
// the exact multipole re-expansion solution (docs/magnetics.md, "Unequal spheres: the exact pair
// and its table"). It generalises two_sphere.c (same conventions; see its header for the
// potential, the re-expansion coefficients C_kn and the force formulas), without the mirror
// symmetry: each sphere carries its own coefficients.
//
// Units: the radius of sphere 1 a_1 = H0 = mu_f = 1; sphere 2 has radius R and lies at +L e_z;
// forces in mu_f H0^2 a_1^2, + = attraction; A_1 of either sphere is its moment / (4 pi a_1^3 H0).
//
// Outside sphere i, in its own coordinates, psi = sum_n [B_n(i) r^n + A_n(i) r^-(n+1)] P_n^m cos(m phi),
// B_1 = -1 from the applied field. At the surface r = a_i: A_n(i) = -gamma_n(chi_i) a_i^(2n+1) B_n(i).
// Re-expansion along the axis: the field of sphere 2 about the centre of sphere 1 and that of sphere 1
// (at -L e_z from sphere 2) about the centre of sphere 2,
//   r2^-(n+1) P_n^m(cos t2) = sum_k (-1)^(n+m) C_kn r1^k P_k^m(cos t1),
//   r1^-(n+1) P_n^m(cos t1) = sum_k (-1)^(k+m) C_kn r2^k P_k^m(cos t2),
//   C_kn = (n+k)! / ((n-m)! (k+m)!) / L^(n+k+1),
// (the second from the first by the reflection z -> -z, under which P_n^m picks up (-1)^(n+m)). With
// sphere 2's coefficients in its own radius, alpha_n = A_n(2) / R^(n+1), the system is
//   A_k(1) + gamma_k(chi_1) sum_n (-1)^(n+m) C_kn R^(n+1) alpha_n = gamma_1(chi_1) delta_k1,
//   alpha_k + gamma_k(chi_2) R^k sum_n (-1)^(k+m) C_kn A_n(1)  = gamma_1(chi_2) R delta_k1,
// whose couplings C_kn R^(n+1) and R^k C_kn are bounded for L >= 1 + R. Force on sphere 1 along
// +e_z (two_sphere.c): m = 0: F = -4 pi sum_n (n+1) A_n(1) B_(n+1)(1), m = 1: F = -2 pi sum_n n (n+1)
// (n+2) A_n(1) B_(n+1)(1), with B_(n+1)(1) = sum_j (-1)^(j+m) C_(n+1)j R^(j+1) alpha_j; sphere 2 takes
// minus it (no net force in a uniform field). A field at angle theta to the line gives the radial
// force cos^2 F_par + sin^2 F_perp and, by virtual work at fixed applied field with
// U = -(1/2) sum_i m_i . H0 = -2 pi (S_par cos^2 + S_perp sin^2), S = A_1(1) + A_1(2), the force
// across the line on sphere 1, 2 pi (S_par - S_perp) sin(2 theta) / L (sign as ms_two_sphere_angle).
// N = 1 is the self-consistent point-dipole pair. Near contact the order needed grows like
// 1/sqrt(gap) (the gap in units of the small radius), as for equal spheres.
// References: Jeffrey, Proc. R. Soc. A 335 (1973) 355; Stoy, J. Appl. Phys. 65 (1989) 2611;
// Clercx & Bossis, PRE 48 (1993) 2721.
#include "magsep/two_sphere.h"

#include "magnetic/dense.h"

#include <math.h>
#include <stdio.h>

static const double PI = 3.14159265358979323846;

static double gamma_n(double chi, int n) { return n * chi / (n * (2.0 + chi) + 1.0); }

static ms_status check_args(double chi1, double chi2, double R, double L)
{
    if (!isfinite(chi1) || chi1 <= -1.0 || !isfinite(chi2) || chi2 <= -1.0)
        return ms_error(MS_ERR_INPUT, "two_sphere_unequal: susceptibilities chi1 = %g, chi2 = %g must be finite and > -1", chi1,
                        chi2);
    if (!isfinite(R) || !(R > 0.0))
        return ms_error(MS_ERR_INPUT, "two_sphere_unequal: radius ratio R = %g must be finite and > 0", R);
    if (!isfinite(L) || L < 1.0 + R)
        return ms_error(MS_ERR_RANGE, "two_sphere_unequal: centre distance L = %g must be finite and >= 1 + R = %g", L, 1.0 + R);
    return MS_OK;
}

// The truncated system of order m with N multipoles per sphere: F (force on sphere 1 towards 2)
// and the A_1 of both spheres.
static ms_status series_solve(double chi1, double chi2, double R, double L, int m, int N, double* force, double A1[2])
{
    ms_dense D;
    MS_TRY(ms_dense_alloc(&D, (size_t)(2 * N), (size_t)(2 * N + 2), "two_sphere_unequal"));
    const double* lnf = D.lnf;
    const double* X = D.x; // A_n(1) at X[n-1], alpha_n at X[N + n - 1]
    ms_status st = MS_OK;
    const double lnL = log(L), lnR = log(R);
#define LOG_C(k, n) (lnf[(n) + (k)] - lnf[(n) - m] - lnf[(k) + m] - ((n) + (k) + 1) * lnL)
#define SGN(p) (((p) & 1) ? -1.0 : 1.0)
    for (int k = 1; k <= N; ++k) {
        const double g1 = gamma_n(chi1, k), g2 = gamma_n(chi2, k);
        for (int n = 1; n <= N; ++n) {
            const double lc = LOG_C(k, n);
            MS_DENSE_AT(&D, k - 1, k - 1) = 1.0;
            MS_DENSE_AT(&D, N + k - 1, N + k - 1) = 1.0;
            MS_DENSE_AT(&D, k - 1, N + n - 1) = g1 * SGN(n + m) * exp(lc + (n + 1) * lnR);
            MS_DENSE_AT(&D, N + k - 1, n - 1) = g2 * SGN(k + m) * exp(lc + k * lnR);
        }
    }
    D.rhs[0] = gamma_n(chi1, 1);
    D.rhs[N] = gamma_n(chi2, 1) * R;
    char what[128];
    snprintf(what, sizeof what, "chi = %g, %g, R = %g, L = %g, N = %d", chi1, chi2, R, L, N);
    st = ms_dense_solve(&D, "two_sphere_unequal", what);
    if (st != MS_OK) goto done;
    double F = 0.0;
    for (int n = 1; n <= N; ++n) {
        double B = 0.0;
        for (int j = 1; j <= N; ++j) B += SGN(j + m) * exp(LOG_C(n + 1, j) + (j + 1) * lnR) * X[N + j - 1];
        const double w = (m == 0) ? 4.0 * PI * (n + 1) : 2.0 * PI * n * (n + 1.0) * (n + 2.0);
        F -= w * X[n - 1] * B;
    }
#undef LOG_C
#undef SGN
    if (!isfinite(F) || !isfinite(X[0]) || !isfinite(X[N])) {
        st = ms_error(MS_ERR_NAN, "two_sphere_unequal: non-finite result (%s)", what);
        goto done;
    }
    *force = F;
    A1[0] = X[0];
    A1[1] = X[N] * R * R;
done:
    ms_dense_free(&D);
    return st;
}

ms_status ms_two_sphere_unequal_series(double chi1, double chi2, double R, double L, int m, int N, double* force,
                                       double A1[2])
{
    MS_TRY(check_args(chi1, chi2, R, L));
    if (m != 0 && m != 1) return ms_error(MS_ERR_INPUT, "two_sphere_unequal: order m = %d must be 0 or 1", m);
    if (N < 1) return ms_error(MS_ERR_INPUT, "two_sphere_unequal: number of multipoles N = %d must be >= 1", N);
    double f, a[2];
    MS_TRY(series_solve(chi1, chi2, R, L, m, N, &f, a));
    if (force) *force = f;
    if (A1) A1[0] = a[0], A1[1] = a[1];
    return MS_OK;
}

static double rel_diff(double a, double b, double scale)
{
    double d = fabs(a - b), ref = fmax(fabs(b), scale);
    return ref > 0.0 ? d / ref : d;
}

// The order raised by 1.5 from 8 + c / sqrt(gap) (gap in units of the small radius) until F and both
// A_1 change by less than tol.
static ms_status converge(double chi1, double chi2, double R, double L, int m, double tol, int nmax, double* F,
                          double A1[2], int* n_used, double* rel)
{
    const double amin = R < 1.0 ? R : 1.0, gap = (L - 1.0 - R) / amin;
    double n0 = gap > 0.0 ? 8.0 + (m == 0 ? 4.0 : 2.0) / sqrt(gap) : 64.0;
    if (n0 > 64.0) n0 = 64.0; // at and near contact the order needed depends on chi (60 for chi 1 to ~400 for chi 10)
    if (n0 > 0.5 * nmax) n0 = 0.5 * nmax;
    int N = n0 < 1.0 ? 1 : (int)n0;
    double F0, A0[2];
    MS_TRY(series_solve(chi1, chi2, R, L, m, N, &F0, A0));
    const double K1 = chi1 / (3.0 + chi1), K2 = chi2 / (3.0 + chi2);
    const double fscale = 1e-6 * 12.0 * PI * fabs(K1 * K2) * R * R * R / (L * L * L * L);
    *rel = INFINITY;
    for (;;) {
        if (N >= nmax) {
            *F = F0, A1[0] = A0[0], A1[1] = A0[1], *n_used = N;
            return ms_error(MS_ERR_NOT_CONVERGED,
                            "two_sphere_unequal: m = %d, chi = %g, %g, R = %g, L = %.17g not converged to %g with %d multipoles "
                            "(last change %.3g)",
                            m, chi1, chi2, R, L, tol, nmax, *rel);
        }
        int N2 = N + (N + 1) / 2; // x 1.5: the last solve dominates the cost and overshoots by at most 1.5
        if (N2 > nmax) N2 = nmax;
        double F2, A2[2];
        MS_TRY(series_solve(chi1, chi2, R, L, m, N2, &F2, A2));
        double r = fmax(rel_diff(F0, F2, fscale), fmax(rel_diff(A0[0], A2[0], 1e-300), rel_diff(A0[1], A2[1], 1e-300)));
        *rel = r;
        F0 = F2, A0[0] = A2[0], A0[1] = A2[1], N = N2;
        if (r < tol) {
            *F = F0, A1[0] = A0[0], A1[1] = A0[1], *n_used = N;
            return MS_OK;
        }
    }
}

ms_status ms_two_sphere_unequal_exact(double chi1, double chi2, double R, double L, double tol, int nmax,
                                      ms_two_sphere_unequal* out)
{
    if (!out) return ms_error(MS_ERR_INPUT, "two_sphere_unequal: NULL output");
    *out = (ms_two_sphere_unequal){0};
    MS_TRY(check_args(chi1, chi2, R, L));
    if (!(tol > 0.0)) tol = MS_TWO_SPHERE_TOL_DEFAULT;
    if (nmax <= 0) nmax = MS_TWO_SPHERE_NMAX_DEFAULT;
    if (chi1 == 0.0 && chi2 == 0.0) {
        out->n_par = out->n_perp = 1;
        return MS_OK;
    }
    double r_par = 0.0, r_perp = 0.0;
    ms_status st = converge(chi1, chi2, R, L, 0, tol, nmax, &out->F_par, out->A1_par, &out->n_par, &r_par);
    if (st == MS_OK || st == MS_ERR_NOT_CONVERGED) {
        ms_status st2 = converge(chi1, chi2, R, L, 1, tol, nmax, &out->F_perp, out->A1_perp, &out->n_perp, &r_perp);
        if (st == MS_OK) st = st2;
    }
    out->rel_change = fmax(r_par, r_perp);
    return st;
}

void ms_two_sphere_unequal_angle(const ms_two_sphere_unequal* s, double L, double alpha, double* F_r, double* F_theta)
{
    const double c = cos(alpha), sn = sin(alpha);
    const double Sp = s->A1_par[0] + s->A1_par[1], St = s->A1_perp[0] + s->A1_perp[1];
    if (F_r) *F_r = c * c * s->F_par + sn * sn * s->F_perp;
    if (F_theta) *F_theta = 2.0 * PI * (Sp - St) * sin(2.0 * alpha) / L;
}
