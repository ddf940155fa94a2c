// Exact field of a periodic row or a doubly periodic array of linear rods (infinite circular
// cylinders along z, radius a, relative permeability mu_r) in a uniform applied field H0,
// by multipole re-expansion (Rayleigh 1892; Perrins, McKenzie & McPhedran, Proc. R. Soc. Lond.
// A 369 (1979) 207). docs/magnetics.md "Field of a periodic rod array" has the derivation.
//
// Complex notation in the transverse plane (lengths in units of a internally): z = x + i y,
// the complex field h = H_x - i H_y is analytic in the fluid, h = -dW/dz with psi = Re W.
// Rod at the lattice point w carries the potential W = sum_{n=1..N} P_n (z - w)^{-n}, the same
// P_n on every rod (all rods are equivalent by a lattice translation: one rod per primitive
// cell). Its field is h = sum_n n P_n (z - w)^{-(n+1)}.
//
// Boundary condition on one rod. A regular exterior potential Re(alpha_n z^n) at a circular
// cylinder of permeability mu_r produces the response Re(-Kc conj(alpha_n) a^{2n} z^{-n}),
// Kc = (mu_r - 1)/(mu_r + 1), and inside the potential Re((1 - Kc) alpha_n z^n) (continuity of
// psi and of mu dpsi/dr at r = a). With the exterior potential at the rod at the origin
//   W_ext = -h_bg z + sum_k alpha_k z^k,
//   alpha_k = sum_m P_m (-1)^m C(m+k-1, k) G_{m+k},   G_j = sum_{w != 0} w^{-j}
// (the re-expansion of the other rods' multipoles), the coefficients solve the real-linear
// system P_n + Kc conj(alpha_n - [n = 1] h_bg) = 0, n = 1..N, truncated at N and solved densely
// (real and imaginary parts as 2N unknowns). N grows until the coefficients change by less
// than the tolerance.
//
// Lattice sums. Rows along x, period d = p_x; row l sits at l a2 with a2 = i p_y (square) or
// p_x/2 + i p_y (staggered). Along one row, S_m(z) = sum_k (z - k d)^{-m} is the (m-1)-th
// derivative of the cotangent, (pi/d) cot(pi z/d):
//   |Im z| > 0.75 d:  S_m = (pi/d)(-+2i) sum_j (-+2 pi i j/d)^{m-1}/(m-1)! q^j,
//                     q = exp(+-2 pi i z/d) (upper sign for Im z > 0), m >= 2;
//                     the rows above (and below) the point are summed over l in closed form
//                     (a geometric series in exp(2 pi i j a2/d)).
//   |Im z| <= 0.75 d: the nine nearest terms directly and the rest by its Taylor series,
//                     sum_{|k|>4} (z - kd)^{-m} = (-1)^m sum_i C(m+i-1, i) z^i d^{-m-i} tau_{m+i},
//                     tau_j = sum_{|k|>4} k^{-j} (0 for odd j).
// Rows are summed first (symmetrically), then the rows over l: the field of a row decays like
// exp(-2 pi |y|/d), so the sum over rows converges; this order of the conditionally
// convergent dipole sum G_2 is that of a slab normal to y, whose mean field is
// <H> = h_bg - P_y e_y with P = 2 pi a^2 (Re P_1, Im P_1) / (p_x p_y) the rods' magnetisation
// per unit area (the moment of a rod per unit length is 2 pi a^2 P_1). The array's applied
// field H0 is the cell-averaged H (a matrix between the poles of a magnet), so
// h_bg = H0 - i P_y for the arrays; for a single row H0 is the field far from the row and
// h_bg = H0.
//
// Fast evaluation (the default; docs/magnetics.md "Fast evaluation"). Inside the cell of the
// nearest rod (the points closer to it than to any other, |z| <= R_c) the field is that rod's
// multipoles plus the field of all the others and the background, which is analytic in
// |z| < nn (nn: the distance to the nearest other rod):
//   h(z) = sum_{n=1..N} n P_n z^{-(n+1)} + sum_{k=0..K-1} beta_k z^k,   beta_k = -(k+1) alpha_{k+1},
// the alpha_k (k up to RA_KMAX) from the same re-expansion as above with the lattice sums G_j
// up to j = N + K. The tail falls like (R_c / nn)^k; K is the first order after which every
// term |beta_k| R_c^k and k |beta_k| R_c^(k-1) stays below RA_LOCAL_EPS times the field scale
// |h_bg| + sum n |P_n|. Where no such K <= RA_KMAX exists (a row: its cell is unbounded; an
// array much longer than wide) every point is summed over the lattice as above. About 2 (N + K)
// complex multiply-adds per point instead of a lattice sum of N x several hundred terms.
#include <complex.h>
#include <math.h>
#include <string.h>

#include <gsl/gsl_linalg.h>

#include "field.h"

#define RA_PI 3.14159265358979323846
#define RA_NMAX 80          // largest multipole order
#define RA_TAYLOR_MAX 160   // Taylor terms of the row remainder
#define RA_DIRECT 4         // direct terms |k| <= RA_DIRECT along a row
#define RA_JMAX (2 * RA_NMAX + 4 + RA_TAYLOR_MAX)
#define RA_BAND 0.75        // |Im z| / d below which a row is summed near-field
#define RA_KMAX 240         // terms of the local expansion of the other rods' field
#define RA_SMAX (RA_NMAX + RA_KMAX + 4) // lattice sums S_2 .. S_{N + K + 1}
#define RA_LOCAL_EPS 1e-12  // truncation of the local expansion, relative to the field scale
#define RA_CELL_SAMPLES 128 // samples per lattice vector to find the nearest-rod cell's radius

typedef double complex cplx;

typedef struct rod_array_field {
    ms_field base;
    double c[2];       // lattice origin (a rod axis), m
    double a;          // radius, m
    double d;          // row period p_x / a
    cplx a2;           // second lattice vector / a
    double py;         // Im a2 (row spacing / a)
    int rows;          // 1 for a single row, else 0 (doubly periodic)
    double kc;         // (mu_r - 1)/(mu_r + 1)
    double H0[3];      // applied field (A/m)
    double total;      // 1: the total field; 0: total - H0
    cplx hbg;          // complex background h_bg (A/m)
    int N;             // multipole order
    cplx P[RA_NMAX + 1];     // P[1..N] (A/m, in units of a^{n+1})
    cplx alpha[RA_NMAX + 1]; // local exterior expansion at a rod, alpha[1..N]
    double tau[RA_JMAX + 1]; // tau_j = sum_{|k| > RA_DIRECT} k^{-j}
    double change;     // last change of the coefficients (convergence)
    int K;             // local expansion terms (0: none, lattice sums at every point)
    double Rc;         // radius of the nearest-rod cell covered by the local expansion (units of a)
    double local_err;  // truncation bound of the local expansion (relative to the field scale)
    int nc, nb;        // terms of the two series of local_eval
    double cs[2 * (RA_NMAX + 1)];  // (2i+1) P_{2i+1} (re, im): the nearest rod's field
    double cg[2 * (RA_NMAX + 1)];  // -(2i+1) (2i+2) P_{2i+1}: its derivative
    double beta[2 * RA_KMAX];      // beta_{2i} (re, im): the other rods and h_bg
} rod_array_field;

// tau_j = 2 sum_{k > 4} k^{-j} for even j, 0 for odd j.
static void make_tau(double* tau)
{
    for (int j = 0; j <= RA_JMAX; j++) {
        tau[j] = 0;
        if (j < 2 || (j & 1)) continue;
        double s = 0;
        if (j == 2 || j == 4) {
            s = j == 2 ? RA_PI * RA_PI / 6.0 : pow(RA_PI, 4) / 90.0;
            for (int k = 1; k <= RA_DIRECT; k++) s -= pow(k, -j);
        } else {
            // direct sum to K plus the Euler-Maclaurin tail int_K^inf + f(K)/2 (K = 2000)
            const int K = 2000;
            for (int k = K; k > RA_DIRECT; k--) s += pow(k, -j); // small terms first
            s += pow(K, 1 - j) / (j - 1) - 0.5 * pow(K, -j);
        }
        tau[j] = 2.0 * s;
    }
}

// S_m(z) = sum_k (z - k d)^{-m} for m = 2 .. mhi of one row, near-field branch (|Im z| <= band).
// skip_self: leave out k = 0 (z must then be 0).
static void row_near(const rod_array_field* R, cplx z, int mhi, int skip_self, cplx* S)
{
    const double d = R->d;
    double k0 = skip_self ? 0.0 : round(creal(z) / d);
    cplx zs = z - k0 * d;
    for (int m = 2; m <= mhi; m++) S[m] = 0;
    for (int k = -RA_DIRECT; k <= RA_DIRECT; k++) {
        if (skip_self && k == 0) continue;
        cplx inv = 1.0 / (zs - k * d), p = inv * inv;
        for (int m = 2; m <= mhi; m++) {
            S[m] += p;
            p *= inv;
        }
    }
    // Taylor remainder: (-1)^m d^{-m} sum_i C(m+i-1, i) (zs/d)^i tau_{m+i}
    cplx u = zs / d;
    double au = cabs(u);
    double dm = 1.0 / (d * d); // d^{-m}
    for (int m = 2; m <= mhi; m++) {
        cplx acc = 0, ui = 1;
        double C = 1, bound = 1, rp = 1; // C(m+i-1, i), C rp, rp = (|u| / (RA_DIRECT + 1))^i
        for (int i = 0; i <= RA_TAYLOR_MAX && m + i <= RA_JMAX; i++) {
            if (!((m + i) & 1)) acc += C * ui * R->tau[m + i];
            // tau_j < 2.5 (RA_DIRECT + 1)^-j: the remaining terms fall geometrically below bound
            if (i > 0 && bound < 1e-18) break;
            C = C * (m + i) / (i + 1);
            rp *= au / (RA_DIRECT + 1.0);
            bound = C * rp;
            ui *= u;
        }
        S[m] += ((m & 1) ? -1.0 : 1.0) * dm * acc;
        dm /= d;
    }
}

// z^n for an integer n (repeated squaring; deterministic, unlike cpow).
static cplx cipow(cplx z, int n)
{
    if (n < 0) return 1.0 / cipow(z, -n);
    cplx r = 1;
    while (n) {
        if (n & 1) r *= z;
        z *= z;
        n >>= 1;
    }
    return r;
}

// Far-field sum over rows l with Im(z - l a2) on one side: Q = exp(-+2 pi i z/d) times the
// geometric factor over those rows, up = 1 for the rows above (Im(z - l a2) < 0, l >= lu),
// 0 for the rows below (l <= lu). Adds to S[2..mhi].
static void rows_far(const rod_array_field* R, cplx z, int l1, int up, int mhi, cplx* S)
{
    const double d = R->d;
    // rows above: q'_l = exp(-2 pi i (z - l a2)/d) = E rr^l, E = exp(-2 pi i z / d), rr = exp(2 pi i a2/d)
    // rows below: q_l  = exp(+2 pi i (z - l a2)/d) = E^-1 rr^-l, summed over l <= l1 as l' = -l >= -l1
    const double s = up ? 1.0 : -1.0;
    cplx E = cexp(-s * 2.0 * RA_PI * I * z / d);
    cplx rr = cexp(2.0 * RA_PI * I * R->a2 / d);
    int lstart = up ? l1 : -l1;
    // distance of the nearest summed row from the point, in units of d (> RA_BAND)
    double t = up ? (l1 * R->py - cimag(z)) / d : (cimag(z) - l1 * R->py) / d;
    double rate = 2.0 * RA_PI * (t - 1.0 / d);
    int jmax = rate > 0 ? (int)ceil(41.5 / rate) + 1 : 400;
    if (jmax > 400) jmax = 400;
    cplx Ej = 1, rj = 1;
    for (int j = 1; j <= jmax; j++) {
        Ej *= E;
        rj *= rr; // rr^j
        // sum_{l >= lstart} (rr^j)^l = rr^{j lstart} / (1 - rr^j); for rows below E^-1 rr^-l
        // with l = -l': (E^-1)^j rr^{j l'} -> same form with E^-1.
        cplx geo = R->rows ? 1.0 : cipow(rj, lstart) / (1.0 - rj); // a single row: l = 0 only
        cplx qj = Ej * geo;
        // S_m += (pi/d)(+-2i) (+-2 pi i j/d)^{m-1}/(m-1)! qj   (upper sign: rows above)
        cplx g = s * 2.0 * RA_PI * I * j / d; // the factor per order
        cplx term = (RA_PI / d) * (s * 2.0 * I) * g * qj; // m = 2: g^1/1!
        for (int m = 2; m <= mhi; m++) {
            S[m] += term;
            term *= g / m;
        }
    }
}

// Lattice sums S^L_m(z) = sum over all rods w of (z - w)^{-m}, m = 2..mhi (z in units of a).
// skip_self: z = 0 and the rod at the origin is left out.
static void lattice_sums(const rod_array_field* R, cplx z, int mhi, int skip_self, cplx* S)
{
    cplx tmp[RA_SMAX];
    for (int m = 0; m <= mhi; m++) S[m] = 0;
    if (R->rows) {
        double t = fabs(cimag(z)) / R->d;
        if (t <= RA_BAND) {
            row_near(R, z, mhi, skip_self, S);
        } else {
            rows_far(R, z, 0, cimag(z) < 0, mhi, S);
        }
        return;
    }
    const double band = RA_BAND * R->d;
    // near rows: |Im z - l py| <= band
    int llo = (int)ceil((cimag(z) - band) / R->py), lhi = (int)floor((cimag(z) + band) / R->py);
    for (int l = llo; l <= lhi; l++) {
        row_near(R, z - l * R->a2, mhi, skip_self && l == 0, tmp);
        for (int m = 2; m <= mhi; m++) S[m] += tmp[m];
    }
    rows_far(R, z, lhi + 1, 1, mhi, S);
    rows_far(R, z, llo - 1, 0, mhi, S);
}

static double binom(int n, int k)
{
    double c = 1;
    for (int i = 1; i <= k; i++) c = c * (n - k + i) / i;
    return c;
}

// Solve the n x n real system A x = b (row-major, overwritten; x returned in b) with GSL's LU
// (partial pivoting). A zero or non-finite pivot is refused here: gsl_linalg_LU_svx would call
// GSL's aborting error handler on a singular factor. 0 on success.
static int dense_solve(int n, double* A, double* b)
{
    size_t piv[2 * RA_NMAX];
    gsl_matrix_view Av = gsl_matrix_view_array(A, (size_t)n, (size_t)n);
    gsl_vector_view bv = gsl_vector_view_array(b, (size_t)n);
    gsl_permutation perm = {(size_t)n, piv};
    int signum = 0;
    if (gsl_linalg_LU_decomp(&Av.matrix, &perm, &signum) != 0) return -1;
    for (int k = 0; k < n; k++)
        if (!(fabs(A[k * n + k]) > 0)) return -1;
    return gsl_linalg_LU_svx(&Av.matrix, &perm, &bv.vector) != 0 ? -1 : 0;
}

// The background h_bg for coefficients P (the mean-field convention of the arrays).
static cplx background(const rod_array_field* R, const cplx* P)
{
    cplx h0 = R->H0[0] - I * R->H0[1];
    if (R->rows) return h0;
    return h0 - I * 2.0 * RA_PI * cimag(P[1]) / (R->d * R->py);
}

// alpha_k (k = 1..N) of coefficients P with lattice sums G[j] (G_j, j = 2..2N).
static void local_expansion(const rod_array_field* R, int N, const cplx* P, const cplx* G, cplx* alpha)
{
    for (int k = 1; k <= N; k++) {
        cplx s = 0;
        for (int m = 1; m <= N; m++) {
            if ((m + k) & 1) continue; // G_odd = 0 (the lattice is symmetric under w -> -w)
            s += P[m] * ((m & 1) ? -1.0 : 1.0) * binom(m + k - 1, k) * G[m + k];
        }
        alpha[k] = s;
    }
    alpha[1] -= background(R, P);
}

// Residual F_n = P_n + Kc conj(alpha_n(P)).
static void residual(const rod_array_field* R, int N, const cplx* P, const cplx* G, cplx* F)
{
    cplx alpha[RA_NMAX + 1];
    local_expansion(R, N, P, G, alpha);
    for (int n = 1; n <= N; n++) F[n] = P[n] + R->kc * conj(alpha[n]);
}

static ms_status solve_order(rod_array_field* R, int N, cplx* P)
{
    cplx S[RA_SMAX], G[RA_SMAX] = {0};
    lattice_sums(R, 0.0, 2 * N, 1, S);
    for (int j = 2; j <= 2 * N; j++) G[j] = ((j & 1) ? -1.0 : 1.0) * S[j]; // G_j = (-1)^j S'_j(0)
    const int n2 = 2 * N;
    double A[4 * RA_NMAX * RA_NMAX], b[2 * RA_NMAX];
    cplx Z[RA_NMAX + 1] = {0}, F0[RA_NMAX + 1], F[RA_NMAX + 1];
    for (int n = 0; n <= N; n++) Z[n] = 0;
    residual(R, N, Z, G, F0);
    for (int c = 0; c < n2; c++) {
        for (int n = 0; n <= N; n++) Z[n] = 0;
        Z[1 + c / 2] = (c & 1) ? I : 1.0;
        residual(R, N, Z, G, F);
        for (int r = 0; r < N; r++) {
            cplx col = F[r + 1] - F0[r + 1];
            A[(2 * r) * n2 + c] = creal(col);
            A[(2 * r + 1) * n2 + c] = cimag(col);
        }
    }
    for (int r = 0; r < N; r++) {
        b[2 * r] = -creal(F0[r + 1]);
        b[2 * r + 1] = -cimag(F0[r + 1]);
    }
    if (dense_solve(n2, A, b) != 0)
        return ms_error(MS_ERR_NOT_CONVERGED,
                        "rod_array: the multipole system at order %d is singular (a zero or non-finite pivot in its LU factorisation)", N);
    P[0] = 0;
    for (int n = 1; n <= N; n++) P[n] = b[2 * (n - 1)] + I * b[2 * (n - 1) + 1];
    local_expansion(R, N, P, G, R->alpha);
    return MS_OK;
}

// Nearest rod of point z (units of a): returns z relative to it.
static cplx nearest_rod(const rod_array_field* R, cplx z);

// The local expansion (header): the radius Rc of the nearest-rod cell, the coefficients
// beta_k of the other rods' field about a rod, and the order K. Leaves K = 0 (lattice sums
// everywhere) where the expansion does not converge fast enough over the cell.
static void local_setup(rod_array_field* R, double nn)
{
    R->K = 0;
    R->Rc = 0;
    R->local_err = NAN;
    if (R->rows) return; // the cell of a row is unbounded
    // Rc: the largest distance from a point of the primitive cell to its nearest rod, sampled,
    // plus the sample spacing (the cell's vertices lie within it of a sample)
    const cplx e1 = R->d, e2 = R->a2;
    const int M = RA_CELL_SAMPLES;
    double rmax = 0;
    for (int i = 0; i <= M; i++)
        for (int j = 0; j <= M; j++) rmax = fmax(rmax, cabs(nearest_rod(R, (e1 * i + e2 * j) / M)));
    const double Rc = rmax + (cabs(e1) + cabs(e2)) / M;
    if (!(Rc < nn)) return;
    const int N = R->N, J = N + RA_KMAX + 1;
    cplx S[RA_SMAX], G[RA_SMAX] = {0};
    lattice_sums(R, 0.0, J, 1, S);
    for (int j = 2; j <= J; j++) G[j] = ((j & 1) ? -1.0 : 1.0) * S[j];
    double scale = cabs(R->hbg);
    for (int n = 1; n <= N; n++) scale += n * cabs(R->P[n]);
    cplx beta[RA_KMAX];
    for (int k = 0; k < RA_KMAX; k++) {
        const int j = k + 1; // alpha_j, as local_expansion
        cplx s = 0;
        for (int m = 1; m <= N; m++) {
            if ((m + j) & 1) continue;
            s += R->P[m] * ((m & 1) ? -1.0 : 1.0) * binom(m + j - 1, j) * G[m + j];
        }
        if (j == 1) s -= R->hbg;
        beta[k] = -(double)j * s;
    }
    // K: after the last term above the truncation in value or derivative on |z| = Rc
    int K = 0;
    double tail = 0;
    for (int k = 0; k < RA_KMAX; k++) {
        double t = cabs(beta[k]) * pow(Rc, k), tg = k * cabs(beta[k]) * pow(Rc, k - 1);
        if (t > RA_LOCAL_EPS * scale || tg > RA_LOCAL_EPS * scale) K = k + 1;
    }
    for (int k = K; k < RA_KMAX; k++) tail += cabs(beta[k]) * pow(Rc, k);
    // the last 20 terms must be below the truncation (the tail has been seen to fall)
    if (!(K > 0 && K <= RA_KMAX - 20)) return;
    // local_eval sums odd P_n and even beta_k only: the others vanish by symmetry (round-off)
    double odd = 0;
    for (int n = 2; n <= N; n += 2) odd = fmax(odd, n * cabs(R->P[n]));
    for (int k = 1; k < K; k += 2) odd = fmax(odd, cabs(beta[k]) * pow(Rc, k));
    if (!(odd <= RA_LOCAL_EPS * scale)) return;
    R->K = K;
    R->Rc = Rc;
    R->local_err = tail / scale;
    R->nb = (K + 1) / 2;
    for (int i = 0; i < R->nb; i++) {
        R->beta[2 * i] = creal(beta[2 * i]);
        R->beta[2 * i + 1] = cimag(beta[2 * i]);
    }
    R->nc = (N + 1) / 2;
    for (int i = 0; i < R->nc; i++) {
        const int n = 2 * i + 1;
        R->cs[2 * i] = n * creal(R->P[n]);
        R->cs[2 * i + 1] = n * cimag(R->P[n]);
        R->cg[2 * i] = -n * (n + 1.0) * creal(R->P[n]);
        R->cg[2 * i + 1] = -n * (n + 1.0) * cimag(R->P[n]);
    }
}

// Nearest rod of point z (units of a): returns z relative to it.
static cplx nearest_rod(const rod_array_field* R, cplx z)
{
    if (R->rows) return z - R->d * round(creal(z) / R->d);
    int l0 = (int)round(cimag(z) / R->py);
    cplx best = z;
    double bd = INFINITY;
    for (int l = l0 - 1; l <= l0 + 1; l++) {
        cplx zl = z - l * R->a2;
        zl -= R->d * round(creal(zl) / R->d);
        double dd = creal(zl) * creal(zl) + cimag(zl) * cimag(zl);
        if (dd < bd) {
            bd = dd;
            best = zl;
        }
    }
    return best;
}

// Local expansion at zr (relative to the nearest rod, outside it, |zr| <= Rc): h and dh/dz.
// Only odd P_n and even beta_k are non-zero (the lattice is symmetric under z -> -z, so the
// re-expansion couples orders of equal parity and the uniform source drives n = 1 only):
//   h  = u^2 sum_i c_i v^i + sum_i b_i w^i,       c_i = (2i+1) P_{2i+1}, b_i = beta_{2i},
//   dh = u^3 sum_i e_i v^i + 2 z sum_i i b_i w^(i-1),   e_i = -(2i+1)(2i+2) P_{2i+1},
// u = 1/z, v = u^2, w = z^2. Real arithmetic (Horner): no complex division, no Annex G checks.
static void local_eval(const rod_array_field* R, double x, double y, double* h, double* dh)
{
    const double r2 = x * x + y * y;
    const double ux = x / r2, uy = -y / r2;                     // u = 1 / z
    const double vx = ux * ux - uy * uy, vy = 2 * ux * uy;      // v = u^2
    const double wx = x * x - y * y, wy = 2 * x * y;            // w = z^2
    double sr = 0, si = 0, gr = 0, gi = 0;
    for (int i = R->nc - 1; i >= 0; i--) {
        double t = sr * vx - si * vy;
        si = sr * vy + si * vx + R->cs[2 * i + 1];
        sr = t + R->cs[2 * i];
        t = gr * vx - gi * vy;
        gi = gr * vy + gi * vx + R->cg[2 * i + 1];
        gr = t + R->cg[2 * i];
    }
    const double* b = R->beta;
    const int nb = R->nb;
    double pr = b[2 * (nb - 1)], pi = b[2 * (nb - 1) + 1], qr = 0, qi = 0;
    for (int i = nb - 2; i >= 0; i--) {
        double t = qr * wx - qi * wy;
        qi = qr * wy + qi * wx + pi;
        qr = t + pr;
        t = pr * wx - pi * wy;
        pi = pr * wy + pi * wx + b[2 * i + 1];
        pr = t + b[2 * i];
    }
    const double u3x = vx * ux - vy * uy, u3y = vx * uy + vy * ux;
    h[0] = vx * sr - vy * si + pr;
    h[1] = vx * si + vy * sr + pi;
    dh[0] = u3x * gr - u3y * gi + 2 * (x * qr - y * qi);
    dh[1] = u3x * gi + u3y * gr + 2 * (x * qi + y * qr);
}

static int rod_array_eval1(const ms_field* f, const double x[3], double H[3], double G[9])
{
    const rod_array_field* R = (const rod_array_field*)f;
    const int N = R->N;
    cplx z = ((x[0] - R->c[0]) + I * (x[1] - R->c[1])) / R->a;
    cplx zr = nearest_rod(R, z);
    cplx h, dh;
    const double rz2 = creal(zr) * creal(zr) + cimag(zr) * cimag(zr);
    if (rz2 >= 1.0 && rz2 <= R->Rc * R->Rc) {
        double hh[2], dd[2];
        local_eval(R, creal(zr), cimag(zr), hh, dd);
        h = hh[0] + I * hh[1];
        dh = dd[0] + I * dd[1];
    } else if (rz2 < 1.0) {
        // inside: W_in = (1 - Kc) sum alpha_n z^n, h = -W_in'
        cplx s = 0, ds = 0, zp = 1, zq = 0;
        for (int n = 1; n <= N; n++) {
            s += n * R->alpha[n] * zp;
            if (n >= 2) ds += n * (n - 1) * R->alpha[n] * zq;
            zq = zp;
            zp *= zr;
        }
        h = -(1.0 - R->kc) * s;
        dh = -(1.0 - R->kc) * ds;
    } else {
        cplx S[RA_NMAX + 4];
        lattice_sums(R, zr, N + 2, 0, S);
        h = R->hbg;
        dh = 0;
        for (int n = 1; n <= N; n++) {
            h += n * R->P[n] * S[n + 1];
            dh -= n * (n + 1.0) * R->P[n] * S[n + 2];
        }
    }
    if (!R->total) h -= R->H0[0] - I * R->H0[1];
    H[0] = creal(h);
    H[1] = -cimag(h);
    H[2] = R->total ? R->H0[2] : 0.0;
    if (G) {
        // dh/dz = dHx/dx - i dHy/dx; curl-free and divergence-free
        double gxx = creal(dh) / R->a, gyx = -cimag(dh) / R->a;
        memset(G, 0, 9 * sizeof *G);
        G[0] = gxx;
        G[1] = gyx;
        G[3] = gyx;
        G[4] = -gxx;
    }
    return 0;
}

static void rod_array_destroy(ms_field* f) { ms_free(f, sizeof(rod_array_field)); }

static const field_ops rod_array_ops = {"rod_array", rod_array_eval1, rod_array_destroy};

ms_rod_array_def ms_rod_array_def_default(void)
{
    ms_rod_array_def d;
    memset(&d, 0, sizeof d);
    d.arrangement = MS_RODS_SQUARE;
    d.mu_r = 1000;
    d.tol = 1e-10;
    return d;
}

static ms_field* rod_array_make(const ms_rod_array_def* d, int total, const char* who)
{
    if (!d) {
        ms_error(MS_ERR_INPUT, "%s: definition is NULL", who);
        return NULL;
    }
    if (!field_check_body(who, d->radius, d->mu_r)) return NULL;
    if ((int)d->arrangement < MS_RODS_ROW || (int)d->arrangement > MS_RODS_STAGGERED) {
        ms_error(MS_ERR_INPUT, "%s: unknown arrangement %d", who, (int)d->arrangement);
        return NULL;
    }
    const int rows = d->arrangement == MS_RODS_ROW;
    const double a = d->radius;
    if (!(d->pitch[0] > 0) || !isfinite(d->pitch[0]) || (!rows && (!(d->pitch[1] > 0) || !isfinite(d->pitch[1])))) {
        ms_error(MS_ERR_INPUT, "%s: the pitch must be > 0 and finite (got [%g, %g] m)", who, d->pitch[0], d->pitch[1]);
        return NULL;
    }
    for (int c = 0; c < 3; c++)
        if (!isfinite(d->H0[c]) || !isfinite(d->center[c])) {
            ms_error(MS_ERR_INPUT, "%s: center and H0 must be finite", who);
            return NULL;
        }
    // nearest-neighbour distance: along a row p_x; square p_y; staggered sqrt((p_x/2)^2 + p_y^2)
    double nn = d->pitch[0];
    if (d->arrangement == MS_RODS_SQUARE) nn = fmin(nn, d->pitch[1]);
    if (d->arrangement == MS_RODS_STAGGERED) nn = fmin(nn, hypot(0.5 * d->pitch[0], d->pitch[1]));
    if (!(nn > 2.0 * a * (1.0 + 1e-6))) {
        ms_error(MS_ERR_INPUT, "%s: rods of radius %g m overlap or touch (nearest centres %g m apart, need > 2 a = %g m)", who, a,
                 nn, 2 * a);
        return NULL;
    }
    if (!(d->tol > 0 && d->tol < 1)) {
        ms_error(MS_ERR_INPUT, "%s: tol must be in (0, 1) (got %g)", who, d->tol);
        return NULL;
    }
    if (d->order < 0 || d->order > RA_NMAX) {
        ms_error(MS_ERR_INPUT, "%s: order must be 0 (automatic) .. %d (got %d)", who, RA_NMAX, d->order);
        return NULL;
    }
    rod_array_field* R = ms_calloc(1, sizeof *R);
    if (!R) {
        ms_error(MS_ERR_NOMEM, "%s: out of memory", who);
        return NULL;
    }
    field_init(&R->base, &rod_array_ops);
    R->c[0] = d->center[0];
    R->c[1] = d->center[1];
    R->a = a;
    R->d = d->pitch[0] / a;
    R->rows = rows;
    R->py = rows ? 0.0 : d->pitch[1] / a;
    R->a2 = d->arrangement == MS_RODS_STAGGERED ? 0.5 * R->d + I * R->py : I * R->py;
    R->kc = isinf(d->mu_r) ? 1.0 : (d->mu_r - 1.0) / (d->mu_r + 1.0);
    memcpy(R->H0, d->H0, sizeof R->H0);
    R->total = total;
    make_tau(R->tau);
    ms_status st = MS_OK;
    if (d->order > 0) {
        R->N = d->order;
        st = solve_order(R, R->N, R->P);
        R->change = NAN;
    } else {
        // grow N until the coefficients (weighted by their field at the rod surface, n |P_n|)
        // change by less than tol relative to |P_1| + |H0|
        cplx prev[RA_NMAX + 1] = {0};
        int Np = 0;
        double scale = hypot(d->H0[0], d->H0[1]);
        for (int N = 2; N <= RA_NMAX && st == MS_OK; N += 2) {
            cplx P[RA_NMAX + 1];
            st = solve_order(R, N, P);
            if (st != MS_OK) break;
            double ch = 0;
            for (int n = 1; n <= N; n++) ch = fmax(ch, n * cabs(P[n] - (n <= Np ? prev[n] : 0)));
            double ref = cabs(P[1]) + scale;
            memcpy(prev, P, sizeof P);
            Np = N;
            R->N = N;
            memcpy(R->P, P, sizeof P);
            R->change = ref > 0 ? ch / ref : 0;
            if (N >= 4 && R->change < d->tol) break;
        }
        if (st == MS_OK && !(R->change < d->tol))
            st = ms_error(MS_ERR_NOT_CONVERGED, "%s: the multipole expansion did not converge to tol = %g at order %d (change %g); "
                          "the rods nearly touch (gap %g m)", who, d->tol, RA_NMAX, R->change, nn - 2 * a);
    }
    if (st != MS_OK) {
        ms_free(R, sizeof *R);
        return NULL;
    }
    R->hbg = background(R, R->P);
    if (!d->exact) local_setup(R, nn / a);
    return &R->base;
}

ms_field* ms_field_rod_array(const ms_rod_array_def* d) { return rod_array_make(d, 1, "ms_field_rod_array"); }

ms_field* ms_field_rod_array_perturbation(const ms_rod_array_def* d)
{
    return rod_array_make(d, 0, "ms_field_rod_array_perturbation");
}

ms_status ms_field_rod_array_info(const ms_field* f, ms_rod_array_info* info)
{
    if (!f || !info || f->ops != &rod_array_ops) return ms_error(MS_ERR_INPUT, "ms_field_rod_array_info: not a rod_array field");
    const rod_array_field* R = (const rod_array_field*)f;
    memset(info, 0, sizeof *info);
    info->order = R->N;
    info->change = R->change;
    const double a2 = R->a * R->a;
    info->moment[0] = 2.0 * RA_PI * a2 * creal(R->P[1]);
    info->moment[1] = 2.0 * RA_PI * a2 * cimag(R->P[1]);
    info->background[0] = creal(R->hbg);
    info->background[1] = -cimag(R->hbg);
    info->local_terms = R->K;
    info->local_radius = R->K ? R->Rc * R->a : 0.0;
    info->local_error = R->K ? R->local_err : NAN;
    if (!R->rows) {
        double area = R->d * R->py * a2;
        for (int c = 0; c < 2; c++) info->mean_B[c] = R->H0[c] + info->moment[c] / area;
    }
    return MS_OK;
}
