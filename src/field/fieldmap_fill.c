// Field maps: the slurry field continued into bodies and NaN regions of an imported map
// (docs/magnetics.md, "Field maps from COMSOL").
//
// A map exported from a model that includes the wire holds the wire's own field inside it (or
// NaN, from a fluid-only export). The field jumps at the surface (H_n by mu_r), and a spline
// through the jump rings: grad H, hence the force, is wrong within a few cells of the surface.
// The particles live in the slurry only, so the map only has to be right there; inside a body
// we put the slurry field continued from outside, which is smooth across the surface, and the
// spline is then as accurate at the surface as anywhere else.
//
// The continuation: the slurry field near a body is curl-free and divergence-free, so in the
// plane normal to a cylinder's axis (coordinates u, v from the axis, zeta = (u + i v)/s, s a
// length scale) the transverse part is an analytic function in the annulus between the body
// and the next source, a Laurent series (the exterior multipole expansion plus the expansion of
// the other sources' field):
//   H_u - i H_v = sum_{k=-K..K} c_k zeta^k          (c_k complex),
// and the axial part H_w, harmonic in the plane for a field that does not vary along the axis,
//   H_w = a + b ln|zeta| + sum_{k=+-1..+-K} (p_k Re zeta^k + q_k Im zeta^k).
// The coefficients are fitted by linear least squares (Householder QR, Golub & Van Loan,
// Matrix Computations, 5.3) to the map's own samples on a ring of grid points just outside the
// body (radius R < r <= R + W), one slab of grid spacing thickness along the axis at a time,
// and the series is evaluated at the grid points inside. A uniform field plus a wire's dipole
// (the exact exterior field of a wire in a uniform field, linear or saturated) is the k = 0
// and k = -2 terms, so for an isolated wire the continuation is exact.
// The negative powers grow towards the axis, so the series is used down to r = R/2 and
// continued below by its value and radial derivative there (C1): the spline's prefilter then
// sees a smooth field for R/2 cells inside the surface, and what is deeper has no effect
// above the surface (the influence of a sample on the spline decays by 2 - sqrt(3) per cell).
//
// NaN regions that no named body covers are found as connected sets of grid points; each is
// taken as a cylinder along its principal axis (the z axis for a 2-D map) through its centroid,
// with the largest distance of its points from that axis as radius, and continued the same way.
//
// Assumptions: bodies are circular cylinders (rods, wires); the field varies slowly along the
// axis over one slab (exact for 2-D fields and for a 3-D export of a long wire); near the caps
// of a finite cylinder the continuation is approximate.
#include "field.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define FILL_KMAX 6           // Laurent terms k = -K..K
#define FILL_RING_CELLS 4.0   // fit ring width W >= this many grid spacings ...
#define FILL_RING_REL 0.3     // ... and >= this fraction of the radius
#define FILL_RHO_MIN 0.5      // the series is evaluated down to this fraction of the radius
#define FILL_SURF_TOL 1e-6    // grid points within R (1 + this) of the axis count as inside
#define FILL_MAX_FIT 3000     // at most this many fit points per slab (even stride)
#define FILL_REGULAR_CELLS 2.0 // regions of a smaller radius (in grid spacings) get no negative powers

typedef struct fill_body {
    double c[3], e1[3], e2[3], e3[3]; // centre and orthonormal frame (e3 the axis)
    double R;                         // radius, m
    double half;                      // half length, m (INFINITY: infinite)
    double s;                         // length scale of zeta, m
    double hmin;                      // smallest grid spacing, m
} fill_body;

typedef struct fill_pt {
    double u, v, w;   // body frame, m
    size_t g;         // grid index
} fill_pt;

static double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void grid_x(int dims, const size_t n[3], const double lo[3], const double h[3], size_t g, double x[3])
{
    size_t i = g % n[0], j = (g / n[0]) % n[1], k = g / (n[0] * n[1]);
    x[0] = lo[0] + (double)i * h[0];
    x[1] = lo[1] + (double)j * h[1];
    x[2] = dims == 3 ? lo[2] + (double)k * h[2] : 0.0;
}

static void frame(fill_body* b, const double axis[3])
{
    double L = sqrt(dot3(axis, axis));
    for (int a = 0; a < 3; a++) b->e3[a] = axis[a] / L;
    // e1: the coordinate axis least aligned with e3, made orthogonal to it
    int m = 0;
    for (int a = 1; a < 3; a++)
        if (fabs(b->e3[a]) < fabs(b->e3[m])) m = a;
    double t[3] = {0, 0, 0};
    t[m] = 1.0;
    double p = dot3(t, b->e3);
    for (int a = 0; a < 3; a++) t[a] -= p * b->e3[a];
    double tn = sqrt(dot3(t, t));
    for (int a = 0; a < 3; a++) b->e1[a] = t[a] / tn;
    b->e2[0] = b->e3[1] * b->e1[2] - b->e3[2] * b->e1[1];
    b->e2[1] = b->e3[2] * b->e1[0] - b->e3[0] * b->e1[2];
    b->e2[2] = b->e3[0] * b->e1[1] - b->e3[1] * b->e1[0];
}

static void to_body(const fill_body* b, const double x[3], double* u, double* v, double* w)
{
    double d[3] = {x[0] - b->c[0], x[1] - b->c[1], x[2] - b->c[2]};
    *u = dot3(d, b->e1);
    *v = dot3(d, b->e2);
    *w = dot3(d, b->e3);
}

// Powers zeta^k, k = -K..K, at index k + K.
static void powers(double zr, double zi, int K, double* pr, double* pi)
{
    pr[K] = 1.0, pi[K] = 0.0;
    double r2 = zr * zr + zi * zi, ir = zr / r2, ii = -zi / r2; // 1/zeta
    for (int k = 1; k <= K; k++) {
        pr[K + k] = pr[K + k - 1] * zr - pi[K + k - 1] * zi;
        pi[K + k] = pr[K + k - 1] * zi + pi[K + k - 1] * zr;
        pr[K - k] = pr[K - k + 1] * ir - pi[K - k + 1] * ii;
        pi[K - k] = pr[K - k + 1] * ii + pi[K - k + 1] * ir;
    }
}

// Rows of the two fits at zeta: the transverse (2 rows of 2 (2K+1) columns: Re, Im of
// sum c_k zeta^k) and the axial (1 row of 4K+2 columns). With drho, the radial derivatives
// d/d|zeta| instead (zeta^k is homogeneous of degree k, ln|zeta| has derivative 1/|zeta|).
static void basis(double zr, double zi, int K, int drho, double* tre, double* tim, double* ax)
{
    double pr[2 * FILL_KMAX + 1], pi[2 * FILL_KMAX + 1];
    powers(zr, zi, K, pr, pi);
    double rho = sqrt(zr * zr + zi * zi);
    for (int k = -K; k <= K; k++) {
        double f = drho ? (double)k / rho : 1.0;
        double p = f * pr[K + k], q = f * pi[K + k];
        int c = 2 * (k + K);
        tre[c] = p, tim[c] = q;           // alpha_k
        tre[c + 1] = -q, tim[c + 1] = p;  // beta_k
    }
    ax[0] = drho ? 0.0 : 1.0;
    ax[1] = drho ? 1.0 / rho : log(rho);
    int c = 2;
    for (int k = -K; k <= K; k++) {
        if (!k) continue;
        double f = drho ? (double)k / rho : 1.0;
        ax[c++] = f * pr[K + k];
        ax[c++] = f * pi[K + k];
    }
}

// Least squares min |A x - b| by Householder QR; A (m x n, column-major, m >= n) and b are
// overwritten. Columns whose pivot falls below 1e-13 of the largest are dropped (x = 0).
static void lsq(double* A, size_t m, size_t n, double* b, double* x)
{
    double rd[4 * FILL_KMAX + 2];
    for (size_t k = 0; k < n; k++) {
        double* v = A + k * m + k;
        size_t L = m - k;
        double nrm = 0.0;
        for (size_t i = 0; i < L; i++) nrm += v[i] * v[i];
        nrm = sqrt(nrm);
        if (nrm == 0.0) { rd[k] = 0.0; continue; }
        double alpha = v[0] > 0 ? -nrm : nrm;
        v[0] -= alpha;
        double vn2 = 0.0;
        for (size_t i = 0; i < L; i++) vn2 += v[i] * v[i];
        for (size_t j = k + 1; j <= n; j++) {
            double* col = j < n ? A + j * m + k : b + k;
            double s = 0.0;
            for (size_t i = 0; i < L; i++) s += v[i] * col[i];
            double f = 2.0 * s / vn2;
            for (size_t i = 0; i < L; i++) col[i] -= f * v[i];
        }
        rd[k] = alpha;
    }
    double rmax = 0.0;
    for (size_t k = 0; k < n; k++) rmax = fmax(rmax, fabs(rd[k]));
    for (size_t k = n; k-- > 0;) {
        if (fabs(rd[k]) <= 1e-13 * rmax) { x[k] = 0.0; continue; }
        double s = b[k];
        for (size_t j = k + 1; j < n; j++) s -= A[j * m + k] * x[j];
        x[k] = s / rd[k];
    }
}

// Fit the series to the ring points fit[0..nf) (H at their grid indices) and write it at the
// fill points. Returns the number of Laurent orders used (0: too few points).
static int fit_and_fill(const fill_body* b, const fill_pt* fit, size_t nf, const fill_pt* fill, size_t nfill,
                        double* H, double* work)
{
    int K = FILL_KMAX;
    while (K >= 1 && nf < (size_t)(2 * (4 * K + 2))) K--;
    if (K < 1) return 0;
    const size_t nt = (size_t)(2 * (2 * K + 1)), na = (size_t)(4 * K + 2);
    size_t stride = nf > FILL_MAX_FIT ? (nf + FILL_MAX_FIT - 1) / FILL_MAX_FIT : 1;
    size_t m = (nf + stride - 1) / stride;
    double* At = work;              // 2 m x nt
    double* bt = At + 2 * m * nt;   // 2 m
    double* Aa = bt + 2 * m;        // m x na
    double* ba = Aa + m * na;       // m
    double tre[2 * (2 * FILL_KMAX + 1)], tim[2 * (2 * FILL_KMAX + 1)], ax[4 * FILL_KMAX + 2];
    for (size_t r = 0; r < m; r++) {
        const fill_pt* p = &fit[r * stride];
        basis(p->u / b->s, p->v / b->s, K, 0, tre, tim, ax);
        for (size_t c = 0; c < nt; c++) {
            At[c * 2 * m + 2 * r] = tre[c];
            At[c * 2 * m + 2 * r + 1] = tim[c];
        }
        for (size_t c = 0; c < na; c++) Aa[c * m + r] = ax[c];
        const double* Hp = H + 3 * p->g;
        bt[2 * r] = dot3(Hp, b->e1);
        bt[2 * r + 1] = -dot3(Hp, b->e2);
        ba[r] = dot3(Hp, b->e3);
    }
    if (b->R < FILL_REGULAR_CELLS * b->hmin) {
        // a region of a cell or two is no resolved body: its multipoles cannot be told from the
        // samples' noise, so fit the regular part only (zero columns are dropped by lsq)
        for (int k = -K; k < 0; k++) {
            memset(At + (size_t)(2 * (k + K)) * 2 * m, 0, 2 * 2 * m * sizeof *At);
            memset(Aa + (size_t)(2 + 2 * (k + K)) * m, 0, 2 * m * sizeof *Aa);
        }
        memset(Aa + m, 0, m * sizeof *Aa); // ln |zeta|
    }
    double ct[2 * (2 * FILL_KMAX + 1)], ca[4 * FILL_KMAX + 2];
    lsq(At, 2 * m, nt, bt, ct);
    lsq(Aa, m, na, ba, ca);
    const double rho0 = FILL_RHO_MIN * fmax(b->R, 0.5 * b->s) / b->s; // > 0 also for a one-point region
    for (size_t q = 0; q < nfill; q++) {
        const fill_pt* p = &fill[q];
        double zr = p->u / b->s, zi = p->v / b->s, rho = sqrt(zr * zr + zi * zi);
        double dr = 0.0;
        if (rho < rho0) { // C1 radial continuation below rho0
            if (rho > 0) zr *= rho0 / rho, zi *= rho0 / rho;
            else zr = rho0, zi = 0.0;
            dr = rho - rho0;
        }
        double val[3] = {0, 0, 0};
        for (int pass = 0; pass < (dr != 0.0 ? 2 : 1); pass++) {
            basis(zr, zi, K, pass, tre, tim, ax);
            double f = pass ? dr : 1.0, re = 0.0, im = 0.0, hw = 0.0;
            for (size_t c = 0; c < nt; c++) re += tre[c] * ct[c], im += tim[c] * ct[c];
            for (size_t c = 0; c < na; c++) hw += ax[c] * ca[c];
            val[0] += f * re, val[1] -= f * im, val[2] += f * hw;
        }
        double* Hp = H + 3 * p->g;
        for (int a = 0; a < 3; a++) Hp[a] = val[0] * b->e1[a] + val[1] * b->e2[a] + val[2] * b->e3[a];
    }
    return K;
}

// Continue the field into the points fill[0..nfill) of body b (their mask is 1), slab by slab.
static ms_status fill_body_points(const char* path, const fill_body* b, int dims, const size_t n[3], const double lo[3],
                                  const double h[3], const uint8_t* mask, double* H, fill_pt* fill, size_t nfill,
                                  double* work)
{
    const size_t total = n[0] * n[1] * n[2];
    double hmin = fmin(h[0], h[1]);
    if (dims == 3) hmin = fmin(hmin, h[2]);
    const double W = fmax(FILL_RING_CELLS * hmin, FILL_RING_REL * b->R);
    const double r_in = b->R * (1.0 + FILL_SURF_TOL), r_out = b->R + W;
    // slab thickness: the grid spacing along the axis
    double hb = 0.0;
    for (int a = 0; a < dims; a++) hb += (b->e3[a] / h[a]) * (b->e3[a] / h[a]);
    hb = dims == 2 ? INFINITY : 1.0 / sqrt(hb);
    double wmin = INFINITY, wmax = -INFINITY;
    for (size_t q = 0; q < nfill; q++) wmin = fmin(wmin, fill[q].w), wmax = fmax(wmax, fill[q].w);
    // the ring: valid grid points (mask 0) at r_in < r <= r_out within the slabs' range
    // (counted, then stored)
    size_t nf = 0, cap = 0;
    fill_pt* fit = NULL;
    for (int pass = 0; pass < 2; pass++) {
        if (pass) {
            cap = nf ? nf : 1;
            nf = 0;
            fit = ms_alloc(cap * sizeof *fit);
            if (!fit) return ms_error(MS_ERR_NOMEM, "%s: out of memory filling the map's bodies", path);
        }
        for (size_t g = 0; g < total; g++) {
            if (mask[g]) continue;
            double x[3], u, v, w;
            grid_x(dims, n, lo, h, g, x);
            to_body(b, x, &u, &v, &w);
            double r = sqrt(u * u + v * v);
            if (r <= r_in || r > r_out) continue;
            if (dims == 3 && (w < wmin - 3.0 * hb || w > wmax + 3.0 * hb)) continue;
            if (pass) fit[nf] = (fill_pt){u, v, w, g};
            nf++;
        }
    }
    size_t nslab = dims == 2 ? 1 : (size_t)llround((wmax - wmin) / hb) + 1;
    size_t done = 0;
    for (size_t sl = 0; sl < nslab; sl++) {
        double wc = dims == 2 ? 0.0 : wmin + (double)sl * hb;
        // this slab's fill points to the front of fill[done..)
        size_t k0 = done;
        for (size_t q = done; q < nfill; q++)
            if (dims == 2 || fabs(fill[q].w - wc) <= 0.5 * hb * (1.0 + 1e-9) || sl == nslab - 1) {
                fill_pt t = fill[k0];
                fill[k0++] = fill[q];
                fill[q] = t;
            }
        if (k0 == done) continue;
        // its ring points (widening the slab if they are too few) to the front of fit[]
        int K = 0;
        size_t m = 0;
        for (double half = 0.5; half <= 3.5 && !K; half += 1.0) {
            m = 0;
            for (size_t q = 0; q < nf; q++)
                if (dims == 2 || fabs(fit[q].w - wc) <= half * hb * (1.0 + 1e-9)) {
                    fill_pt t = fit[m];
                    fit[m++] = fit[q];
                    fit[q] = t;
                }
            K = fit_and_fill(b, fit, m, fill + done, k0 - done, H, work);
        }
        if (!K) {
            ms_free(fit, cap * sizeof *fit);
            return ms_error(MS_ERR_INPUT,
                            "%s: cannot continue the slurry field into the body at (%g, %g, %g) m (radius %g m, "
                            "axis (%g, %g, %g)): only %zu valid grid points lie within %g m outside its surface "
                            "(at least %d needed); refine the export grid or enlarge it around the body",
                            path, b->c[0], b->c[1], b->c[2], b->R, b->e3[0], b->e3[1], b->e3[2], m, W, 12);
        }
        done = k0;
    }
    ms_free(fit, cap * sizeof *fit);
    return MS_OK;
}

// A NaN region as a cylinder: centroid, principal axis (z for 2-D), largest distance from it.
static void region_body(int dims, const size_t n[3], const double lo[3], const double h[3], const size_t* pts,
                        size_t np, fill_body* b)
{
    double c[3] = {0, 0, 0}, C[9] = {0};
    for (size_t q = 0; q < np; q++) {
        double x[3];
        grid_x(dims, n, lo, h, pts[q], x);
        for (int a = 0; a < 3; a++) c[a] += x[a];
    }
    for (int a = 0; a < 3; a++) c[a] /= (double)np;
    double axis[3] = {0, 0, 1};
    if (dims == 3) {
        for (size_t q = 0; q < np; q++) {
            double x[3];
            grid_x(dims, n, lo, h, pts[q], x);
            for (int a = 0; a < 3; a++)
                for (int e = 0; e < 3; e++) C[3 * a + e] += (x[a] - c[a]) * (x[e] - c[e]);
        }
        // A region that runs through the grid along exactly one coordinate axis (a wire across
        // the export box) is a cylinder along it, however short the box; otherwise the principal
        // axis: power iteration from the coordinate axis of largest variance (deterministic).
        size_t imin[3] = {SIZE_MAX, SIZE_MAX, SIZE_MAX}, imax[3] = {0, 0, 0};
        for (size_t q = 0; q < np; q++) {
            size_t g = pts[q], id[3] = {g % n[0], (g / n[0]) % n[1], g / (n[0] * n[1])};
            for (int a = 0; a < 3; a++) imin[a] = id[a] < imin[a] ? id[a] : imin[a], imax[a] = id[a] > imax[a] ? id[a] : imax[a];
        }
        int through = -1, nthrough = 0;
        for (int a = 0; a < 3; a++)
            if (imin[a] == 0 && imax[a] == n[a] - 1) through = a, nthrough++;
        int m = 0;
        for (int a = 1; a < 3; a++)
            if (C[4 * a] > C[4 * m]) m = a;
        axis[0] = axis[1] = axis[2] = 0.0;
        axis[nthrough == 1 ? through : m] = 1.0;
        for (int it = 0; it < 200 && nthrough != 1; it++) {
            double y[3];
            for (int a = 0; a < 3; a++) y[a] = C[3 * a] * axis[0] + C[3 * a + 1] * axis[1] + C[3 * a + 2] * axis[2];
            double yn = sqrt(dot3(y, y));
            if (!(yn > 0)) break;
            for (int a = 0; a < 3; a++) axis[a] = y[a] / yn;
        }
    }
    memcpy(b->c, c, sizeof c);
    frame(b, axis);
    double R = 0.0;
    for (size_t q = 0; q < np; q++) {
        double x[3], u, v, w;
        grid_x(dims, n, lo, h, pts[q], x);
        to_body(b, x, &u, &v, &w);
        R = fmax(R, sqrt(u * u + v * v));
    }
    b->R = R;
    b->half = INFINITY;
}

ms_status fieldmap_fill(const char* path, const ms_fieldmap_def* d, int dims, const size_t n[3], const double lo[3],
                        const double h[3], double* H, size_t* nan_points, size_t* filled_points, int* bodies_filled)
{
    *nan_points = *filled_points = 0;
    *bodies_filled = 0;
    const size_t total = n[0] * n[1] * n[2];
    size_t nnan = 0, first_nan = 0;
    for (size_t g = 0; g < total; g++)
        if (isnan(H[3 * g]) || isnan(H[3 * g + 1]) || isnan(H[3 * g + 2])) {
            if (!nnan) first_nan = g;
            nnan++;
        }
    *nan_points = nnan;
    const bool slurry = d->inside == MS_FIELDMAP_INSIDE_SLURRY;
    if (nnan && !slurry) {
        double x[3];
        grid_x(dims, n, lo, h, first_nan, x);
        return ms_error(MS_ERR_INPUT,
                        "%s: %zu grid points hold NaN (the first at (%.6g, %.6g, %.6g) m): COMSOL writes NaN where "
                        "the export grid lies outside the exported domains, e.g. inside the wire of a fluid-only "
                        "export; with inside: slurry (the default) the slurry field is continued into them",
                        path, nnan, x[0], x[1], x[2]);
    }
    if (!slurry || (!nnan && d->nbodies == 0)) return MS_OK;
    // mask: 0 valid, 1 to fill; owner: the body (named: its index + 1) or 0
    uint8_t* mask = ms_calloc(total, 1);
    int32_t* owner = ms_calloc(total, sizeof *owner);
    size_t* queue = NULL; // nmask entries each, once the bodies are marked
    fill_pt* fill = NULL;
    size_t nmask = 0;
    const size_t wbytes = (size_t)(3 * FILL_MAX_FIT + 3) * (size_t)(2 * (2 * FILL_KMAX + 1) + 4 * FILL_KMAX + 4) * sizeof(double);
    double* work = ms_alloc(wbytes);
    fill_body* bodies = ms_alloc(((size_t)d->nbodies + 1) * sizeof *bodies);
    ms_status st = MS_OK;
    if (!mask || !owner || !work || !bodies)
        st = ms_error(MS_ERR_NOMEM, "%s: out of memory filling the map's bodies", path);
    for (size_t g = 0; g < total && st == MS_OK; g++)
        if (isnan(H[3 * g]) || isnan(H[3 * g + 1]) || isnan(H[3 * g + 2])) mask[g] = 1;
    // named bodies
    for (int k = 0; k < d->nbodies && st == MS_OK; k++) {
        const ms_fieldmap_body* nb = &d->bodies[k];
        double an = sqrt(dot3(nb->axis, nb->axis));
        if (!(nb->radius > 0) || !isfinite(nb->radius) || !(an > 0) || !isfinite(an) || !(nb->length >= 0)) {
            st = ms_error(MS_ERR_INPUT, "%s: body %d: needs radius > 0, a non-zero axis and length >= 0", path, k + 1);
            break;
        }
        fill_body* b = &bodies[k];
        memcpy(b->c, nb->center, sizeof b->c);
        frame(b, nb->axis);
        b->R = nb->radius;
        b->half = nb->length > 0 ? 0.5 * nb->length : INFINITY;
        if (dims == 2 && fabs(b->e3[2]) < 1.0 - 1e-9) {
            st = ms_error(MS_ERR_INPUT,
                          "%s: body %d: a planar (2-D) map is extruded along z, so its bodies must be along z "
                          "(axis (%g, %g, %g))",
                          path, k + 1, nb->axis[0], nb->axis[1], nb->axis[2]);
            break;
        }
        if (dims == 2) b->c[2] = 0.0;
        for (size_t g = 0; g < total; g++) {
            double x[3], u, v, w;
            grid_x(dims, n, lo, h, g, x);
            to_body(b, x, &u, &v, &w);
            if (sqrt(u * u + v * v) <= b->R * (1.0 + FILL_SURF_TOL) && (dims == 2 || fabs(w) <= b->half)) {
                mask[g] = 1;
                if (!owner[g]) owner[g] = k + 1;
            }
        }
    }
    for (size_t g = 0; g < total && st == MS_OK; g++) nmask += mask[g];
    if (st == MS_OK && nmask) {
        queue = ms_alloc(nmask * sizeof *queue);
        fill = ms_alloc(nmask * sizeof *fill);
        if (!queue || !fill) st = ms_error(MS_ERR_NOMEM, "%s: out of memory filling the map's bodies", path);
    }
    // named bodies first, then the NaN regions outside them, one connected region at a time
    for (int k = 0; k < d->nbodies && st == MS_OK; k++) {
        fill_body* b = &bodies[k];
        b->hmin = dims == 3 ? fmin(fmin(h[0], h[1]), h[2]) : fmin(h[0], h[1]);
        b->s = fmax(b->R, b->hmin);
        size_t nfill = 0;
        for (size_t g = 0; g < total; g++)
            if (owner[g] == k + 1) {
                double x[3];
                grid_x(dims, n, lo, h, g, x);
                fill_pt* p = &fill[nfill++];
                to_body(b, x, &p->u, &p->v, &p->w);
                p->g = g;
            }
        if (!nfill) continue; // the body misses the map
        st = fill_body_points(path, b, dims, n, lo, h, mask, H, fill, nfill, work);
        *filled_points += nfill;
        (*bodies_filled)++;
    }
    for (size_t g0 = 0; g0 < total && st == MS_OK; g0++) {
        if (!mask[g0] || owner[g0]) continue;
        // breadth-first search over face neighbours
        size_t head = 0, tail = 0;
        queue[tail++] = g0;
        owner[g0] = -1;
        while (head < tail) {
            size_t g = queue[head++];
            size_t id[3] = {g % n[0], (g / n[0]) % n[1], g / (n[0] * n[1])};
            const size_t str[3] = {1, n[0], n[0] * n[1]};
            for (int a = 0; a < dims; a++)
                for (int s = -1; s <= 1; s += 2) {
                    if ((s < 0 && id[a] == 0) || (s > 0 && id[a] + 1 >= n[a])) continue;
                    size_t q = s < 0 ? g - str[a] : g + str[a];
                    if (mask[q] && !owner[q]) {
                        owner[q] = -1;
                        queue[tail++] = q;
                    }
                }
        }
        fill_body b;
        region_body(dims, n, lo, h, queue, tail, &b);
        b.hmin = dims == 3 ? fmin(fmin(h[0], h[1]), h[2]) : fmin(h[0], h[1]);
        b.s = fmax(b.R, b.hmin);
        for (size_t q = 0; q < tail; q++) {
            double x[3];
            grid_x(dims, n, lo, h, queue[q], x);
            fill_pt* p = &fill[q];
            to_body(&b, x, &p->u, &p->v, &p->w);
            p->g = queue[q];
        }
        st = fill_body_points(path, &b, dims, n, lo, h, mask, H, fill, tail, work);
        *filled_points += tail;
        (*bodies_filled)++;
    }
    ms_free(mask, total);
    ms_free(owner, total * sizeof *owner);
    ms_free(queue, nmask * sizeof *queue);
    ms_free(fill, nmask * sizeof *fill);
    ms_free(work, wbytes);
    ms_free(bodies, ((size_t)d->nbodies + 1) * sizeof *bodies);
    return st;
}
