// Field maps: H sampled on a regular grid (read from CSV / COMSOL exports, or given as arrays),
// interpolated so that H is C2 and grad H is C1.
//
// Interpolant: tensor-product cubic B-spline on the sample grid, interpolating the samples,
// with not-a-knot end conditions along every axis (de Boor, A Practical Guide to Splines, ch. IV):
//   H(x) = sum_{ijk} c_ijk B(s_x - i) B(s_y - j) B(s_z - k),   s = (x - x0)/h,
// B the uniform cubic B-spline. Along one axis with samples f_0..f_{N-1} the spline's second
// derivatives M_i (in units of 1/h^2) solve
//   M_{i-1} + 4 M_i + M_{i+1} = 6 (f_{i+1} - 2 f_i + f_{i-1}),   i = 1..N-2,
// and not-a-knot (third derivative continuous at x_1 and x_{N-2}) means M_0 = 2 M_1 - M_2, which
// turns the first row into 6 M_1 = 6 (f_2 - 2 f_1 + f_0) (likewise at the other end): the rest is
// a diagonally dominant tridiagonal system (Thomas algorithm, stable without pivoting). Then the
// B-spline coefficients are c_i = f_i - M_i/6 for i = 0..N-1 and the two ghosts follow from
// f_0 = (c_{-1} + 4 c_0 + c_1)/6 and f_{N-1} = (c_{N-2} + 4 c_{N-1} + c_N)/6. The 3D coefficients
// come from applying this 1D filter along x, then y, then z (the operators act on different
// indices and commute). Cubic polynomials are reproduced exactly; for smooth fields the error is
// O(h^4) in H and O(h^3) in grad H everywhere, boundary cells included. grad H is the analytic
// derivative of the interpolant (one 4x4x4 stencil gives H and all nine derivatives).
//
// The tridiagonal solves are global along each line (a coefficient depends on every sample of
// its line), so a block of coefficients (a distributed run's part, docs/parallel.md "The field
// map under MPI") needs every sample; map_build filters whole lines and keeps the block's part,
// in one array, in place, with the arithmetic of the whole map: the same bits.
//
// Units: coordinates in m, H in A/m; B maps are converted with H = B / mu_f.
// A file's NaN points and its points inside bodies are replaced by the slurry field continued
// from outside before the prefilter (fieldmap_fill.c, docs/magnetics.md section 5.1).
#include "field.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "magsep/internal/fileio.h"

// A point counts as inside when within this fraction of a cell of the extent (round-off of
// x = x0 + i h at the last node).
#define MAP_EXTENT_TOL 1e-9

typedef struct map_field {
    ms_field base;
    int dims;                    // 2 or 3
    ms_fieldmap_outside policy;
    size_t n[3];                 // samples per axis (n[2] = 1 for 2D)
    size_t m[3];                 // coefficients per axis, n + 2 (m[2] = 1 for 2D)
    double lo[3], hi[3], h[3], inv_h[3];
    // The coefficients kept: the block [a, b) of coefficient indices along each axis (all of
    // them, [0, m), unless a distributed run keeps only its rank's part, docs/parallel.md "The
    // field map under MPI"); 3 (b0 - a0)(b1 - a1)(b2 - a2) doubles,
    // [3 ((i - a0) + w0 ((j - a1) + w1 (k - a2))) + component], w = b - a.
    size_t a[3], b[3];
    double* coef;
    size_t coef_bytes;
    // a map of field_map_defer before its block is built: the samples, read then (field.h)
    bool deferred;
    field_map_rows rows;
    ms_fieldmap_info info;       // what it holds (ms_field_map_info)
} map_field;

// ---- evaluation --------------------------------------------------------------------------------

// Uniform cubic B-spline weights of the 4 coefficients of a cell at local coordinate t in [0,1],
// and their derivatives d/dt.
static void bspline_weights(double t, double b[4], double db[4])
{
    double t2 = t * t, t3 = t2 * t, u = 1.0 - t;
    b[0] = u * u * u / 6.0;
    b[1] = (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0;
    b[2] = (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0;
    b[3] = t3 / 6.0;
    db[0] = -0.5 * u * u;
    db[1] = 0.5 * (3.0 * t2 - 4.0 * t);
    db[2] = 0.5 * (-3.0 * t2 + 2.0 * t + 1.0);
    db[3] = 0.5 * t2;
}

static int map_eval1(const ms_field* f, const double x[3], double H[3], double G[9])
{
    const map_field* mp = (const map_field*)f;
    size_t cell[3] = {0, 0, 0};
    double w[3][4], dw[3][4];
    int clamped[3] = {0, 0, 0};
    int out = 0;
    for (int d = 0; d < mp->dims; d++) {
        double s = (x[d] - mp->lo[d]) * mp->inv_h[d];
        double smax = (double)(mp->n[d] - 1);
        if (!(s >= -MAP_EXTENT_TOL && s <= smax + MAP_EXTENT_TOL)) {  // NaN counts as outside
            out = FIELD_OUT_EXTENT;
            if (mp->policy != MS_FIELDMAP_CLAMP || isnan(s)) break;
            clamped[d] = 1;
        }
        s = fmin(fmax(s, 0.0), smax);
        double fl = floor(s);
        size_t i = (size_t)fl;
        if (i > mp->n[d] - 2) i = mp->n[d] - 2;
        cell[d] = i;
        bspline_weights(s - (double)i, w[d], dw[d]);
    }
    if (out && (mp->policy != MS_FIELDMAP_CLAMP || isnan(x[0]) || isnan(x[1]) || isnan(x[2]))) {
        memset(H, 0, 3 * sizeof *H);
        if (G) memset(G, 0, 9 * sizeof *G);
        return out | (mp->policy == MS_FIELDMAP_FLAG ? FIELD_OUT_FLAG : 0);
    }
    int nk = 4;
    if (mp->dims == 2) {  // extruded: one layer, weight 1, no z derivative
        nk = 1;
        w[2][0] = 1.0;
        dw[2][0] = 0.0;
    }
    // the 4 x 4 (x 4) coefficients cell .. cell + 3 must be in the block this rank keeps
    for (int d = 0; d < mp->dims; d++)
        if (cell[d] < mp->a[d] || cell[d] + 4 > mp->b[d]) {
            memset(H, 0, 3 * sizeof *H);
            if (G) memset(G, 0, 9 * sizeof *G);
            return out | FIELD_OUT_LOCAL;
        }
    const size_t m0 = mp->b[0] - mp->a[0], m1 = mp->b[1] - mp->a[1];
    const double* c0 = mp->coef + 3 * ((cell[0] - mp->a[0]) + m0 * ((cell[1] - mp->a[1]) + m1 * (cell[2] - mp->a[2])));
    double v[3] = {0, 0, 0}, gx[3] = {0, 0, 0}, gy[3] = {0, 0, 0}, gz[3] = {0, 0, 0};
    for (int kk = 0; kk < nk; kk++) {
        double vy[3] = {0, 0, 0}, vyx[3] = {0, 0, 0}, vyy[3] = {0, 0, 0};
        for (int jj = 0; jj < 4; jj++) {
            const double* c = c0 + 3 * m0 * ((size_t)jj + m1 * (size_t)kk);
            double sx[3] = {0, 0, 0}, sdx[3] = {0, 0, 0};
            for (int ii = 0; ii < 4; ii++)
                for (int q = 0; q < 3; q++) {
                    sx[q] += w[0][ii] * c[3 * ii + q];
                    sdx[q] += dw[0][ii] * c[3 * ii + q];
                }
            for (int q = 0; q < 3; q++) {
                vy[q] += w[1][jj] * sx[q];
                vyx[q] += w[1][jj] * sdx[q];
                vyy[q] += dw[1][jj] * sx[q];
            }
        }
        for (int q = 0; q < 3; q++) {
            v[q] += w[2][kk] * vy[q];
            gx[q] += w[2][kk] * vyx[q];
            gy[q] += w[2][kk] * vyy[q];
            gz[q] += dw[2][kk] * vy[q];
        }
    }
    for (int q = 0; q < 3; q++) H[q] = v[q];
    if (G) {
        for (int q = 0; q < 3; q++) {
            G[3 * q + 0] = clamped[0] ? 0.0 : gx[q] * mp->inv_h[0];
            G[3 * q + 1] = clamped[1] ? 0.0 : gy[q] * mp->inv_h[1];
            G[3 * q + 2] = (clamped[2] || mp->dims == 2) ? 0.0 : gz[q] * mp->inv_h[2];
        }
    }
    return out;
}

static void map_release_rows(map_field* mp);

static void map_destroy(ms_field* f)
{
    map_field* mp = (map_field*)f;
    map_release_rows(mp);
    ms_free(mp->coef, mp->coef_bytes);
    ms_free(mp, sizeof *mp);
}

static const field_ops map_ops = {"map", map_eval1, map_destroy};

ms_status ms_field_map_extent(const ms_field* f, double lo[3], double hi[3])
{
    if (!f || f->ops != &map_ops) return ms_error(MS_ERR_INPUT, "ms_field_map_extent: not a field map");
    const map_field* mp = (const map_field*)f;
    for (int d = 0; d < 3; d++) {
        lo[d] = mp->lo[d];
        hi[d] = mp->hi[d];
    }
    return MS_OK;
}

ms_status ms_field_map_info(const ms_field* f, ms_fieldmap_info* info)
{
    if (!f || f->ops != &map_ops || !info) return ms_error(MS_ERR_INPUT, "ms_field_map_info: not a field map");
    *info = ((const map_field*)f)->info;
    return MS_OK;
}

// ---- the block of coefficients a rank keeps (field.h) --------------------------------------------

bool field_is_map(const ms_field* f) { return f && f->ops == &map_ops; }

// The cell of coordinate x along axis d, as map_eval1 finds it (clamped into the grid, so that
// the clamp policy's points outside the extent read the boundary cells). Monotone in x.
static size_t map_cell(const map_field* mp, int d, double x)
{
    double s = (x - mp->lo[d]) * mp->inv_h[d];
    double smax = (double)(mp->n[d] - 1);
    s = fmin(fmax(s, 0.0), smax);
    size_t i = (size_t)floor(s);
    return i > mp->n[d] - 2 ? mp->n[d] - 2 : i;
}

void field_map_range(const ms_field* f, const double lo[3], const double hi[3], size_t a[3], size_t b[3])
{
    const map_field* mp = (const map_field*)f;
    for (int d = 0; d < 3; d++) {
        a[d] = 0;
        b[d] = mp->m[d];
        if (d >= mp->dims || isnan(lo[d]) || isnan(hi[d])) continue;
        a[d] = map_cell(mp, d, lo[d]);
        b[d] = map_cell(mp, d, hi[d]) + 4; // the 4 coefficients of the cell: cell .. cell + 3
        if (b[d] < a[d] + 4) b[d] = a[d] + 4;
    }
}

const double* field_map_block(const ms_field* f, size_t a[3], size_t b[3], size_t m[3])
{
    const map_field* mp = (const map_field*)f;
    for (int d = 0; d < 3; d++) {
        a[d] = mp->a[d];
        b[d] = mp->b[d];
        if (m) m[d] = mp->m[d];
    }
    return mp->coef;
}

void field_map_set_block(ms_field* f, const size_t a[3], const size_t b[3], double* coef, size_t bytes)
{
    map_field* mp = (map_field*)f;
    ms_free(mp->coef, mp->coef_bytes);
    for (int d = 0; d < 3; d++) {
        mp->a[d] = a[d];
        mp->b[d] = b[d];
    }
    mp->coef = coef;
    mp->coef_bytes = bytes;
}

ms_status field_map_shrink_block(ms_field* f, const size_t a[3], const size_t b[3])
{
    map_field* mp = (map_field*)f;
    size_t w[3];
    for (int d = 0; d < 3; d++) {
        if (a[d] < mp->a[d] || b[d] > mp->b[d] || b[d] <= a[d])
            return ms_error(MS_ERR_INTERNAL, "field map: the block [%zu, %zu) along %c is not inside the one kept [%zu, %zu)", a[d], b[d],
                            "xyz"[d], mp->a[d], mp->b[d]);
        w[d] = b[d] - a[d];
    }
    const size_t ow0 = mp->b[0] - mp->a[0], ow1 = mp->b[1] - mp->a[1], row = 3 * w[0];
    // row (j, l) of the new block moves from 3 ((a0 - A0) + W0 ((j - A1) + W1 (l - A2))) to
    // 3 w0 ((j - a1) + w1 (l - a2)), never forward (w <= W, a >= A): in increasing order each
    // row is read before any row written after it reaches it (memmove for the overlap of one row)
    double* c = mp->coef;
    size_t to = 0;
    for (size_t l = a[2]; l < b[2]; l++)
        for (size_t j = a[1]; j < b[1]; j++, to += row) {
            size_t from = 3 * ((a[0] - mp->a[0]) + ow0 * ((j - mp->a[1]) + ow1 * (l - mp->a[2])));
            if (from != to) memmove(c + to, c + from, row * sizeof(double));
        }
    const size_t bytes = (3 * w[0] * w[1] * w[2] + 1) * sizeof(double);
    double* q = ms_realloc(c, mp->coef_bytes, bytes); // shrinks: in place, or the old block stays valid
    if (q) {
        mp->coef = q;
        mp->coef_bytes = bytes;
    }
    for (int d = 0; d < 3; d++) {
        mp->a[d] = a[d];
        mp->b[d] = b[d];
    }
    return MS_OK;
}

size_t field_map_bytes(const ms_field* f)
{
    size_t s = 0;
    for (int k = 0; f && k < ms_field_part_count(f); k++) {
        const ms_field* q = ms_field_part(f, k);
        if (q && q->ops == &map_ops) s += ((const map_field*)q)->coef_bytes;
    }
    return s;
}

// ---- construction: the spline prefilter --------------------------------------------------------

// One line: samples f[0..N-1] (N >= 4) -> coefficients c[0..N+1] (c[k] multiplies B(s - k + 1)).
// M and cp are work arrays of N doubles.
static void spline_line(const double* f, size_t N, double* c, double* M, double* cp)
{
    M[1] = f[2] - 2.0 * f[1] + f[0];
    M[N - 2] = f[N - 1] - 2.0 * f[N - 2] + f[N - 3];
    // Rows r = 2..N-3: M_{r-1} + 4 M_r + M_{r+1} = 6 D_r, with M_1, M_{N-2} known.
    if (N > 4) {
        for (size_t r = 2; r <= N - 3; r++) {
            double rhs = 6.0 * (f[r + 1] - 2.0 * f[r] + f[r - 1]);
            if (r == 2) rhs -= M[1];
            if (r == N - 3) rhs -= M[N - 2];
            double prev_cp = r > 2 ? cp[r - 1] : 0.0, prev_d = r > 2 ? M[r - 1] : 0.0;
            double den = 4.0 - prev_cp;
            cp[r] = 1.0 / den;
            M[r] = (rhs - prev_d) / den;
        }
        for (size_t r = N - 4; r >= 2; r--) M[r] -= cp[r] * M[r + 1];
    }
    M[0] = 2.0 * M[1] - M[2];
    M[N - 1] = 2.0 * M[N - 2] - M[N - 3];
    for (size_t i = 0; i < N; i++) c[i + 1] = f[i] - M[i] / 6.0;
    c[0] = 6.0 * f[0] - 4.0 * c[1] - c[2];
    c[N + 1] = 6.0 * f[N - 1] - 4.0 * c[N] - c[N - 1];
}

// Filter lines along one axis and keep the coefficients [lo, hi) of each (the whole line:
// [0, N + 2)). Line (p, q), p < np, q < nq, reads its N samples from src + 3 (p ip + q iq) at
// stride 3 is (with rows: the x line (p, q) of the grid, checked finite) and writes its kept
// coefficients to dst + 3 (p op + q oq) at stride 3 os. src and dst may be one array, in place,
// when every line writes only where it alone reads: a line is read whole before it is written.
// A block's coefficients are those of the whole map's lines: the same arithmetic on the same
// values (docs/parallel.md "The field map under MPI").
static ms_status spline_lines(const double* src, size_t N, size_t np, size_t nq, size_t ip, size_t iq, size_t is,
                              double* dst, size_t op, size_t oq, size_t os, size_t lo, size_t hi, const field_map_rows* rows)
{
    const size_t nlines = np * nq;
    int fail = 0;
    char why[512] = "";
#ifdef MS_HAVE_OPENMP
#pragma omp parallel if (nlines * N > 20000)
#endif
    {
        size_t wbytes = ((rows ? 9 : 6) * N + 2) * sizeof(double);
        double* wk = ms_alloc(wbytes);
        double* fl[3] = {NULL, NULL, NULL};
        double *cl = NULL, *M = NULL, *cp = NULL, *row = NULL;
        if (wk) {
            fl[0] = wk, fl[1] = wk + N, fl[2] = wk + 2 * N;
            M = wk + 3 * N, cp = wk + 4 * N, cl = wk + 5 * N;  // cl has N + 2
            row = wk + 6 * N + 2;                              // 3 N: an x line of rows
        }
#ifdef MS_HAVE_OPENMP
#pragma omp for schedule(static)
#endif
        for (size_t L = 0; L < nlines; L++) {
            int bad = wk ? 0 : MS_ERR_NOMEM;
            const size_t p = L % np, q = L / np;
            const double* s = src ? src + 3 * (p * ip + q * iq) : NULL;
            size_t step = is;
            if (!bad && rows) {
                ms_status rs = rows->row(rows->ctx, p, q, row);
                for (size_t i = 0; rs == MS_OK && i < 3 * N; i++)
                    if (!isfinite(row[i]))
                        rs = ms_error(MS_ERR_NAN, "field map: sample (%zu, %zu, %zu) component %c is %g", i / 3, p, q, "xyz"[i % 3], row[i]);
                if (rs != MS_OK) bad = (int)rs;
                s = row;
                step = 1;
            }
            if (bad) {
#ifdef MS_HAVE_OPENMP
#pragma omp critical
#endif
                if (!fail) {
                    fail = bad;
                    if (bad != MS_ERR_NOMEM) snprintf(why, sizeof why, "%s", ms_last_error()); // (per thread)
                }
                continue;
            }
            for (size_t i = 0; i < N; i++)
                for (int k = 0; k < 3; k++) fl[k][i] = s[3 * i * step + (size_t)k];
            double* d = dst + 3 * (p * op + q * oq);
            for (int k = 0; k < 3; k++) {
                spline_line(fl[k], N, cl, M, cp);
                for (size_t i = lo; i < hi; i++) d[3 * (i - lo) * os + (size_t)k] = cl[i];
            }
        }
        ms_free(wk, wbytes);
    }
    if (fail == MS_ERR_NOMEM) return ms_error(MS_ERR_NOMEM, "field map: out of memory in the spline prefilter");
    if (fail) return ms_error((ms_status)fail, "%s", why); // the row's message, from the thread that read it
    return MS_OK;
}

// The map of a grid (checked), without coefficients: a = b = 0, nothing kept.
static ms_status map_new(int dims, const size_t n[3], const double origin[3], const double spacing[3],
                         ms_fieldmap_outside outside, map_field** out)
{
    *out = NULL;
    if (dims != 2 && dims != 3)
        return ms_error(MS_ERR_INPUT, "ms_field_map_from_grid: dims must be 2 or 3 (got %d)", dims);
    if (!n || !origin || !spacing)
        return ms_error(MS_ERR_INPUT, "ms_field_map_from_grid: NULL argument");
    if (outside != MS_FIELDMAP_ZERO && outside != MS_FIELDMAP_CLAMP && outside != MS_FIELDMAP_FLAG)
        return ms_error(MS_ERR_INPUT, "ms_field_map_from_grid: bad outside policy %d", (int)outside);
    static const char axn[] = "xyz";
    size_t nn[3] = {1, 1, 1}, mm[3] = {1, 1, 1};
    size_t total = 1, mtotal = 3;
    for (int d = 0; d < dims; d++) {
        if (n[d] < 4)
            return ms_error(MS_ERR_INPUT,
                            "field map: %zu points along %c; the cubic spline needs at least 4%s",
                            n[d], axn[d], d == 2 ? " (use dims = 2 for a planar map)" : "");
        if (!(spacing[d] > 0) || !isfinite(spacing[d]) || !isfinite(origin[d]))
            return ms_error(MS_ERR_INPUT, "field map: bad grid along %c (origin %g m, spacing %g m)",
                            axn[d], origin[d], spacing[d]);
        nn[d] = n[d];
        mm[d] = n[d] + 2;
        if (total > SIZE_MAX / 64 / nn[d] || mtotal > SIZE_MAX / 64 / mm[d])
            return ms_error(MS_ERR_RANGE, "field map: grid too large");
        total *= nn[d];
        mtotal *= mm[d];
    }
    map_field* mp = ms_calloc(1, sizeof *mp);
    if (!mp) return ms_error(MS_ERR_NOMEM, "field map: out of memory");
    field_init(&mp->base, &map_ops);
    mp->dims = dims;
    mp->policy = outside;
    for (int d = 0; d < 3; d++) {
        mp->n[d] = nn[d];
        mp->m[d] = mm[d];
        if (d < dims) {
            mp->lo[d] = origin[d];
            mp->h[d] = spacing[d];
            mp->inv_h[d] = 1.0 / spacing[d];
            mp->hi[d] = origin[d] + (double)(nn[d] - 1) * spacing[d];
        } else {
            mp->lo[d] = -INFINITY;
            mp->hi[d] = INFINITY;
        }
    }
    ms_fieldmap_info* in = &mp->info;
    in->dims = dims;
    in->quantity = MS_FIELDMAP_H;
    snprintf(in->unit, sizeof in->unit, "A/m");
    in->length_scale = 1.0;
    in->outside = outside;
    for (int d = 0; d < 3; d++) {
        in->n[d] = nn[d];
        in->lo[d] = mp->lo[d];
        in->hi[d] = mp->hi[d];
        in->h[d] = d < dims ? mp->h[d] : 0.0;
    }
    *out = mp;
    return MS_OK;
}

// The coefficients of the block [a, b) (inside [0, m)) from the samples H (the whole grid) or
// rows, in one array and no scratch: the x pass filters every x line of the samples and keeps
// the block's w0 = b0 - a0 columns, [3 ((i - a0) + w0 (j + P1 k))] with P1 = max(n1, w1); the y
// pass then filters each column (i, k) in place (it reads its n1 values, then writes its w1);
// in 3-D the z pass each (i, j) along k likewise (P2 = max(n2, w2) planes); the rows are then
// compacted to the block's layout and the storage shrunk. So a block needs every sample (every
// x line) but holds only its w0 columns: the whole map (a = 0, b = m) holds exactly its
// coefficients, and a block its own plus, where w1 < n1, its columns' other rows.
static ms_status map_build(map_field* mp, const double* H, const field_map_rows* rows, const size_t a[3], const size_t b[3])
{
    const size_t* n = mp->n;
    size_t w[3];
    for (int d = 0; d < 3; d++) {
        if (b[d] <= a[d] || b[d] > mp->m[d])
            return ms_error(MS_ERR_INTERNAL, "field map: the block [%zu, %zu) along %c is not inside [0, %zu)", a[d], b[d], "xyz"[d], mp->m[d]);
        w[d] = b[d] - a[d];
    }
    const size_t P1 = n[1] > w[1] ? n[1] : w[1], P2 = n[2] > w[2] ? n[2] : w[2];
    const size_t bytes = 3 * w[0] * P1 * P2 * sizeof(double), kept = 3 * w[0] * w[1] * w[2] * sizeof(double);
    double* c = ms_alloc(bytes);
    const bool xpass = rows && rows->xpass;
    if (!c && !xpass) return ms_error(MS_ERR_NOMEM, "field map: out of memory (%zu bytes of coefficients)", bytes);
    const size_t pl = w[0] * P1; // a plane k, in points
    // x: lines (j, k) of the grid -> columns a0 .. b0 - 1 (or from the parts' x pass, collective:
    // called also without c)
    ms_status st = xpass ? rows->xpass(rows->ctx, c, a[0], b[0])
                         : spline_lines(H, n[0], n[1], n[2], n[0], n[0] * n[1], 1, c, w[0], pl, 1, a[0], b[0], rows);
    if (!c) return st != MS_OK ? st : ms_error(MS_ERR_INTERNAL, "field map: the x pass went on without the block");
    // xpass writes line L = j + n1 k at 3 w0 L: to 3 w0 (j + P1 k), never backward (P1 >= n1),
    // so in decreasing order each line is read before an earlier one overwrites it
    const size_t row0 = 3 * w[0];
    for (size_t L = n[1] * n[2]; xpass && st == MS_OK && P1 != n[1] && L-- > 0;)
        memmove(c + row0 * (L % n[1] + P1 * (L / n[1])), c + row0 * L, row0 * sizeof(double));
    // y: columns (i, k), in place
    if (st == MS_OK) st = spline_lines(c, n[1], w[0], n[2], 1, pl, w[0], c, 1, pl, w[0], a[1], b[1], NULL);
    // z: columns (i, j), in place
    if (st == MS_OK && mp->dims == 3) st = spline_lines(c, n[2], w[0], w[1], 1, w[0], pl, c, 1, w[0], pl, a[2], b[2], NULL);
    if (st != MS_OK) {
        ms_free(c, bytes);
        return st;
    }
    // rows (j, k) from 3 w0 (j + P1 k) to 3 w0 (j + w1 k): never forward (w1 <= P1), so in
    // increasing order each row is read before a later one overwrites it
    const size_t row = 3 * w[0];
    for (size_t k = 0; P1 != w[1] && k < w[2]; k++)
        for (size_t j = 0; j < w[1]; j++) memmove(c + row * (j + w[1] * k), c + row * (j + P1 * k), row * sizeof(double));
    size_t cb = bytes;
    if (kept < bytes) {
        double* q = ms_realloc(c, bytes, kept); // shrinks: in place, or the old storage stays valid
        if (q) {
            c = q;
            cb = kept;
        }
    }
    field_map_set_block(&mp->base, a, b, c, cb);
    return MS_OK;
}

static void map_release_rows(map_field* mp)
{
    if (mp->deferred && mp->rows.release) mp->rows.release(mp->rows.ctx);
    mp->deferred = false;
    memset(&mp->rows, 0, sizeof mp->rows);
}

ms_status ms_field_map_from_grid(int dims, const size_t n[3], const double origin[3],
                                 const double spacing[3], const double* H,
                                 ms_fieldmap_outside outside, ms_field** out)
{
    if (!out) return ms_error(MS_ERR_INPUT, "ms_field_map_from_grid: out is NULL");
    *out = NULL;
    if (!H) return ms_error(MS_ERR_INPUT, "ms_field_map_from_grid: NULL argument");
    map_field* mp = NULL;
    MS_TRY(map_new(dims, n, origin, spacing, outside, &mp));
    const size_t total = mp->n[0] * mp->n[1] * mp->n[2];
    for (size_t p = 0; p < total; p++)
        for (int k = 0; k < 3; k++)
            if (!isfinite(H[3 * p + (size_t)k])) {
                size_t i = p % mp->n[0], j = (p / mp->n[0]) % mp->n[1], l = p / (mp->n[0] * mp->n[1]);
                map_destroy(&mp->base);
                return ms_error(MS_ERR_NAN, "field map: sample (%zu, %zu, %zu) component %c is %g",
                                i, j, l, "xyz"[k], H[3 * p + (size_t)k]);
            }
    const size_t a[3] = {0, 0, 0};
    ms_status st = map_build(mp, H, NULL, a, mp->m);
    if (st != MS_OK) {
        map_destroy(&mp->base);
        return st;
    }
    *out = &mp->base;
    return MS_OK;
}

ms_status field_map_defer(int dims, const size_t n[3], const double origin[3], const double spacing[3],
                          ms_fieldmap_outside outside, const field_map_rows* rows, ms_field** out)
{
    *out = NULL;
    map_field* mp = NULL;
    ms_status st = rows && (rows->row || rows->xpass) ? map_new(dims, n, origin, spacing, outside, &mp)
                                     : ms_error(MS_ERR_INPUT, "field_map_defer: no rows");
    if (st != MS_OK) {
        if (rows && rows->release) rows->release(rows->ctx);
        return st;
    }
    mp->rows = *rows;
    mp->deferred = true;
    *out = &mp->base;
    return MS_OK;
}

ms_status field_map_xfilter_lines(size_t n0, size_t nlines, double* lines)
{
    // each line is copied out before its coefficients are written over it (spline_lines)
    return spline_lines(lines, n0, nlines, 1, n0 + 2, 0, 1, lines, n0 + 2, 0, 1, 0, n0 + 2, NULL);
}

bool field_map_deferred(const ms_field* f) { return field_is_map(f) && ((const map_field*)f)->deferred; }

ms_status field_maps_build_whole(ms_field* f)
{
    for (int k = 0; f && k < ms_field_part_count(f); k++) {
        ms_field* q = (ms_field*)ms_field_part(f, k); // (the parts belong to f)
        const size_t a[3] = {0, 0, 0};
        if (field_map_deferred(q)) MS_TRY(field_map_build_block(q, a, ((const map_field*)q)->m));
    }
    return MS_OK;
}

ms_status field_map_build_block(ms_field* f, const size_t a[3], const size_t b[3])
{
    if (!field_map_deferred(f)) return ms_error(MS_ERR_INTERNAL, "field_map_build_block: not a deferred map");
    map_field* mp = (map_field*)f;
    ms_status st = map_build(mp, NULL, &mp->rows, a, b);
    map_release_rows(mp); // built or failed: the samples are not read again
    return st;
}

// ---- file reading ------------------------------------------------------------------------------
//
// Accepted layout (CSV or COMSOL spreadsheet export):
//   [comment lines starting with '%' or '#'; "% Length unit: mm" sets the coordinate unit]
//   [a column header: the last comment line, or a first non-comment line, that begins with x]
//   data lines: numbers separated by commas (if the first data line has one) or by blanks.

ms_fieldmap_def ms_fieldmap_def_default(void)
{
    ms_fieldmap_def d;
    memset(&d, 0, sizeof d);
    return d;
}

enum { COL_IGNORE = 0, COL_X, COL_Y, COL_Z, COL_FX, COL_FY, COL_FZ, COL_NROLES };
#define MAP_MAX_COLS 64

typedef struct map_col {
    char name[64];  // as written, prefix included ("mf.Hx")
    char unit[32];  // "" if none
    int role;
    int quantity;   // field columns: MS_FIELDMAP_H or MS_FIELDMAP_B from the name
    double scale;   // unit factor to m, A/m or T; 0 for a coordinate without a unit
} map_col;

typedef struct map_point {
    double x[3];
    double F[3];
    uint32_t line;
} map_point;

typedef struct unit_def {
    const char* name;
    double scale;
} unit_def;

static const unit_def length_units[] = {{"m", 1.0},        {"dm", 0.1},         {"cm", 1e-2},
                                        {"mm", 1e-3},      {"um", 1e-6},        {"\xc2\xb5m", 1e-6},
                                        {"micron", 1e-6},  {"nm", 1e-9},        {"in", 0.0254},
                                        {NULL, 0}};
static const unit_def h_units[] = {{"A/m", 1.0},
                                   {"kA/m", 1e3},
                                   {"MA/m", 1e6},
                                   {"Oe", 1e3 / (4.0 * 3.14159265358979323846)},
                                   {NULL, 0}};
static const unit_def b_units[] = {{"T", 1.0},  {"mT", 1e-3}, {"uT", 1e-6}, {"\xc2\xb5T", 1e-6},
                                   {"G", 1e-4}, {"Gs", 1e-4}, {NULL, 0}};

static const unit_def* unit_find(const unit_def* tab, const char* u)
{
    for (; tab->name; tab++)
        if (strcmp(tab->name, u) == 0) return tab;
    return NULL;
}

typedef struct tok {
    const char* s;
    size_t len;
} tok;

static int is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

static void trim(const char** s, size_t* len)
{
    while (*len && is_blank(**s)) (*s)++, (*len)--;
    while (*len && is_blank((*s)[*len - 1])) (*len)--;
}

// Split [line, line + len) at commas (comma = 1; empty fields are kept so that "1,,3" is caught)
// or at runs of blanks. Returns the count, or -1 if there are more than max.
static int split(const char* line, size_t len, int comma, tok* t, int max)
{
    int n = 0;
    size_t i = 0;
    trim(&line, &len);
    if (len == 0) return 0;
    if (comma) {
        for (;;) {
            size_t j = i;
            while (j < len && line[j] != ',') j++;
            if (n == max) return -1;
            t[n].s = line + i;
            t[n].len = j - i;
            trim(&t[n].s, &t[n].len);
            n++;
            if (j >= len) break;
            i = j + 1;
        }
        return n;
    }
    while (i < len) {
        while (i < len && is_blank(line[i])) i++;
        if (i >= len) break;
        size_t j = i;
        while (j < len && !is_blank(line[j])) j++;
        if (n == max) return -1;
        t[n].s = line + i;
        t[n].len = j - i;
        n++;
        i = j;
    }
    return n;
}

static void strip_comment_marks(const char** s, size_t* len)
{
    trim(s, len);
    while (*len && (**s == '%' || **s == '#')) (*s)++, (*len)--;
    trim(s, len);
}

// Does the text begin with the word x (a coordinate column header)?
static int starts_with_x(const char* s, size_t len)
{
    strip_comment_marks(&s, &len);
    if (len && (*s == '"' || *s == '\'')) s++, len--;
    if (!len || (*s != 'x' && *s != 'X')) return 0;
    return len == 1 || !isalnum((unsigned char)s[1]);
}

// Does the line begin like a number (data rather than a header)?
static int looks_numeric(const char* s, size_t len)
{
    trim(&s, &len);
    if (!len) return 0;
    char c = s[0];
    if (isdigit((unsigned char)c) || c == '+' || c == '-' || c == '.') return 1;
    return len >= 3 && (strncasecmp(s, "nan", 3) == 0 || strncasecmp(s, "inf", 3) == 0);
}

// Role of a column from its name, COMSOL prefix ("mf.") ignored.
static int col_role(const char* name, int* quantity)
{
    const char* dot = strrchr(name, '.');
    const char* s = dot ? dot + 1 : name;
    *quantity = 0;
    if (strlen(s) == 1) {
        switch (tolower((unsigned char)s[0])) {
        case 'x': return COL_X;
        case 'y': return COL_Y;
        case 'z': return COL_Z;
        }
        return COL_IGNORE;
    }
    if (strlen(s) != 2) return COL_IGNORE;
    char q = (char)tolower((unsigned char)s[0]), c = (char)tolower((unsigned char)s[1]);
    if (q != 'h' && q != 'b') return COL_IGNORE;
    *quantity = q == 'h' ? MS_FIELDMAP_H : MS_FIELDMAP_B;
    switch (c) {
    case 'x': return COL_FX;
    case 'y': return COL_FY;
    case 'z': return COL_FZ;
    }
    *quantity = 0;
    return COL_IGNORE;
}

// Parse a column header line into cols. In a blank-separated header a "(unit)" or "[unit]" token
// and a parametric "@ t=0" belong to the column before it ("mf.Hx (A/m) @ t=0"). Returns the
// count, or -1 (too many columns).
static int parse_header(const char* line, size_t len, int comma, map_col* cols)
{
    tok t[MAP_MAX_COLS * 3];
    strip_comment_marks(&line, &len);
    if (comma && !memchr(line, ',', len)) comma = 0;
    int nt = split(line, len, comma, t, MAP_MAX_COLS * 3);
    if (nt < 0) return -1;
    char text[MAP_MAX_COLS][160];
    int nc = 0, open = 0;
    for (int k = 0; k < nt; k++) {
        const char* s = t[k].s;
        size_t l = t[k].len;
        if (l >= 2 && (s[0] == '"' || s[0] == '\'') && s[l - 1] == s[0]) s++, l -= 2;
        int unit_tok = !comma && nc > 0 && l > 0 && (s[0] == '(' || s[0] == '[');
        if (!comma && nc > 0 && l == 1 && s[0] == '@' && k + 1 < nt) {
            // COMSOL parametric suffix "mf.Bx (T) @ t=0": belongs to the column before.
            size_t have = strlen(text[nc - 1]);
            snprintf(text[nc - 1] + have, sizeof text[0] - have, " @ %.*s", (int)t[k + 1].len,
                     t[k + 1].s);
            k++;
            continue;
        }
        if (open || unit_tok) {
            size_t have = strlen(text[nc - 1]);
            snprintf(text[nc - 1] + have, sizeof text[0] - have, " %.*s", (int)l, s);
            open = !memchr(s, ')', l) && !memchr(s, ']', l);
            continue;
        }
        if (nc == MAP_MAX_COLS) return -1;
        snprintf(text[nc++], sizeof text[0], "%.*s", (int)l, s);
    }
    for (int c = 0; c < nc; c++) {
        map_col* col = &cols[c];
        memset(col, 0, sizeof *col);
        const char* s = text[c];
        const char* br = strpbrk(s, "([");
        const char* at = strchr(s, '@');
        size_t nl = br ? (size_t)(br - s) : strlen(s);
        if (at && (size_t)(at - s) < nl) nl = (size_t)(at - s);
        trim(&s, &nl);
        snprintf(col->name, sizeof col->name, "%.*s", (int)nl, s);
        if (br) {
            // Unit: inside the brackets, blanks removed ("A / m" -> "A/m").
            size_t u = 0;
            for (const char* p = br + 1; *p && *p != ')' && *p != ']'; p++)
                if (!is_blank(*p) && u + 1 < sizeof col->unit) col->unit[u++] = *p;
            col->unit[u] = '\0';
        }
        col->role = col_role(col->name, &col->quantity);
    }
    return nc;
}

static int cmp_double(const void* a, const void* b)
{
    double x = *(const double*)a, y = *(const double*)b;
    return (x > y) - (x < y);
}

// Grid along one axis from the points' coordinates (work: np doubles). The distinct values
// (merged within 1e-7 of the range) must lie on a uniform lattice within 1e-6 of the spacing.
static ms_status grid_axis(const char* path, const map_point* p, size_t np, int d, double* work,
                           size_t* n, double* lo, double* h)
{
    static const char axn[] = "xyz";
    for (size_t i = 0; i < np; i++) work[i] = p[i].x[d];
    qsort(work, np, sizeof *work, cmp_double);
    double vmin = work[0], vmax = work[np - 1];
    double tol = 1e-7 * (vmax - vmin);
    size_t k = 1;
    double last = vmin;
    for (size_t i = 1; i < np; i++)
        if (work[i] - last > tol) {
            k++;
            last = work[i];
        }
    *n = k;
    *lo = vmin;
    *h = k > 1 ? (vmax - vmin) / (double)(k - 1) : 0.0;
    if (k == 1) return MS_OK;
    for (size_t i = 0; i < np; i++) {
        double r = (p[i].x[d] - vmin) / *h;
        if (fabs(r - nearbyint(r)) > 1e-6)
            return ms_error(MS_ERR_INPUT,
                            "%s:%u: %c = %.10g m is not on a regular grid (%zu distinct %c values "
                            "from %.10g to %.10g m would have spacing %.10g m; a field map must be "
                            "a regular grid with uniform spacing)",
                            path, p[i].line, axn[d], p[i].x[d], k, axn[d], vmin, vmax, *h);
    }
    return MS_OK;
}

static int next_line(const char** cur, const char* end, const char** s, size_t* len)
{
    if (*cur >= end) return 0;
    const char* nl = memchr(*cur, '\n', (size_t)(end - *cur));
    *s = *cur;
    *len = (size_t)((nl ? nl : end) - *cur);
    *cur = nl ? nl + 1 : end;
    return 1;
}

static const char* role_name(int role)
{
    static const char* names[COL_NROLES] = {"-", "x", "y", "z", "Fx", "Fy", "Fz"};
    return names[role];
}

// ---- the reader, step by step -----------------------------------------------------------------
// map_read runs the steps below in order on one shared state; each returns a status, and map_read
// frees the work arrays whatever the outcome. Errors carry "path:line:".

typedef struct map_reader {
    const ms_fieldmap_def* d;
    const char* path;
    const char* end;             // end of the text
    const char *hdr, *data0;     // the column header (NULL: none) and the first data line
    size_t hdr_len;
    uint32_t data0_ln;           // number of the line before the first data line
    double header_length;        // scale of "% Length unit:" (m; 0: not given)
    int comma;                   // fields separated by commas, else by blanks
    map_col cols[MAP_MAX_COLS];
    int nc;
    int idx[COL_NROLES];         // column of each role, -1 where absent
    int file_q, q;               // H or B by the column names (0: not said), and in the end
    double scale[COL_NROLES];    // factor to SI for each role
    map_point* pts;
    size_t np, pbytes;
    int has_z, dims;
    size_t n[3];                 // grid points along each axis
    double lo[3], h[3];          // grid origin and spacing (m)
    double* work;
    size_t wbytes, total;        // total: points of the grid
    uint32_t* owner;             // line of the point at each grid node (0: none yet)
    double* Hs;                  // field at the grid nodes (A/m)
} map_reader;

// A comment line of the header (t, tl characters, line ln): "% Length unit:" or a COMSOL column
// header ("% x  y  mf.Hx ...").
static ms_status map_header_comment(map_reader* m, const char* t, size_t tl, uint32_t ln)
{
    const char* c = t;
    size_t cl = tl;
    strip_comment_marks(&c, &cl);
    static const char key[] = "Length unit:";
    const size_t kl = sizeof key - 1;
    if (cl >= kl && strncasecmp(c, key, kl) == 0) {
        const char* u = c + kl;
        size_t ul = cl - kl;
        trim(&u, &ul);
        char ub[32];
        snprintf(ub, sizeof ub, "%.*s", (int)ul, u);
        const unit_def* ud = unit_find(length_units, ub);
        if (!ud)
            return ms_error(MS_ERR_INPUT,
                            "%s:%u: unknown length unit '%s' (known: m, dm, cm, mm, um, nm, in)",
                            m->path, ln, ub);
        m->header_length = ud->scale;
    } else if (starts_with_x(c, cl)) {
        m->hdr = t, m->hdr_len = tl;
    }
    return MS_OK;
}

// 1. Header: comments, "% Length unit:", the column header; stop at the first data line.
static ms_status map_read_header(map_reader* m, const char* buf, size_t len)
{
    const char* cur = buf;
    m->end = buf + len;
    if (len >= 3 && memcmp(buf, "\xEF\xBB\xBF", 3) == 0) cur += 3;  // UTF-8 byte order mark
    const char* s;
    size_t l;
    uint32_t ln = 0;
    while (next_line(&cur, m->end, &s, &l)) {
        ln++;
        const char* t = s;
        size_t tl = l;
        trim(&t, &tl);
        if (!tl) continue;
        if (*t == '%' || *t == '#') {
            MS_TRY(map_header_comment(m, t, tl, ln));
            continue;
        }
        if (looks_numeric(t, tl)) {
            m->data0 = s;
            m->data0_ln = ln - 1;
            break;
        }
        if (starts_with_x(t, tl)) {  // CSV header line
            m->hdr = t, m->hdr_len = tl;
            continue;
        }
        return ms_error(MS_ERR_INPUT,
                        "%s:%u: expected a column header (x, y, [z], Hx, Hy, [Hz] or Bx, ...) or "
                        "numbers, found '%.40s'",
                        m->path, ln, t);
    }
    if (!m->data0) return ms_error(MS_ERR_INPUT, "%s: no data lines", m->path);
    return MS_OK;
}

// 2. Columns: the separator, then the roles from the header or, without one, by position from
// the number of fields on the first data line.
static ms_status map_read_columns(map_reader* m)
{
    const ms_fieldmap_def* d = m->d;
    const char* data0 = m->data0;
    const char* e0 = memchr(data0, '\n', (size_t)(m->end - data0));
    if (!e0) e0 = m->end;
    m->comma = d->format == MS_FIELDMAP_FORMAT_CSV      ? 1
               : d->format == MS_FIELDMAP_FORMAT_COMSOL ? 0
                                                        : memchr(data0, ',', (size_t)(e0 - data0)) != NULL;
    map_col* cols = m->cols;
    if (m->hdr) {
        m->nc = parse_header(m->hdr, m->hdr_len, m->comma, cols);
        if (m->nc < 0) return ms_error(MS_ERR_INPUT, "%s: more than %d columns", m->path, MAP_MAX_COLS);
        return MS_OK;
    }
    tok tt[MAP_MAX_COLS];
    const int nc = split(data0, (size_t)(e0 - data0), m->comma, tt, MAP_MAX_COLS);
    m->nc = nc;
    static const int pos4[] = {COL_X, COL_Y, COL_FX, COL_FY};
    static const int pos5[] = {COL_X, COL_Y, COL_FX, COL_FY, COL_FZ};
    static const int pos6[] = {COL_X, COL_Y, COL_Z, COL_FX, COL_FY, COL_FZ};
    const int* pos = nc == 4 ? pos4 : nc == 5 ? pos5 : nc == 6 ? pos6 : NULL;
    if (!pos)
        return ms_error(MS_ERR_INPUT,
                        "%s:%u: %d columns and no header naming them: expected 4 (x y Fx Fy), "
                        "5 (x y Fx Fy Fz) or 6 (x y z Fx Fy Fz)",
                        m->path, m->data0_ln + 1, nc);
    for (int c = 0; c < nc; c++) {
        memset(&cols[c], 0, sizeof cols[c]);
        cols[c].role = pos[c];
        snprintf(cols[c].name, sizeof cols[c].name, "%s", role_name(pos[c]));
    }
    return MS_OK;
}

// Column c: its role taken once, its unit known (a length for coordinates, a unit of H or B that
// agrees with the column's name for the field) and its factor to SI.
static ms_status map_column_unit(map_reader* m, int c)
{
    const char* path = m->path;
    map_col* col = &m->cols[c];
    int* idx = m->idx;
    if (col->role == COL_IGNORE) return MS_OK;
    if (idx[col->role] >= 0)
        return ms_error(MS_ERR_INPUT, "%s: columns %d ('%s') and %d ('%s') both give %s", path,
                        idx[col->role] + 1, m->cols[idx[col->role]].name, c + 1, col->name,
                        role_name(col->role));
    idx[col->role] = c;
    if (col->role <= COL_Z) {
        if (col->unit[0]) {
            const unit_def* u = unit_find(length_units, col->unit);
            if (!u)
                return ms_error(MS_ERR_INPUT, "%s: column '%s': unknown length unit '%s'", path,
                                col->name, col->unit);
            col->scale = u->scale;
        }
        return MS_OK;
    }
    if (col->quantity) {
        if (m->file_q && m->file_q != col->quantity)
            return ms_error(MS_ERR_INPUT, "%s: the field columns mix H and B ('%s')", path,
                            col->name);
        m->file_q = col->quantity;
    }
    col->scale = 1.0;
    if (col->unit[0]) {
        const unit_def* uh = unit_find(h_units, col->unit);
        const unit_def* ub = unit_find(b_units, col->unit);
        if (!uh && !ub)
            return ms_error(MS_ERR_INPUT,
                            "%s: column '%s': unknown unit '%s' (known: A/m, kA/m, MA/m, Oe, T, "
                            "mT, uT, G)",
                            path, col->name, col->unit);
        if ((uh && col->quantity == MS_FIELDMAP_B) || (ub && col->quantity == MS_FIELDMAP_H))
            return ms_error(MS_ERR_INPUT, "%s: column '%s' has unit '%s', which is not a unit of %s",
                            path, col->name, col->unit,
                            col->quantity == MS_FIELDMAP_B ? "B" : "H");
        col->scale = uh ? uh->scale : ub->scale;
    }
    return MS_OK;
}

// Every role needed present, H or B decided (the definition, else the file, else H), and the
// factor to SI for each role.
static ms_status map_check_columns(map_reader* m)
{
    const ms_fieldmap_def* d = m->d;
    const char* path = m->path;
    int* idx = m->idx;
    for (int r = 0; r < COL_NROLES; r++) idx[r] = -1;
    for (int c = 0; c < m->nc; c++) MS_TRY(map_column_unit(m, c));
    if (idx[COL_X] < 0 || idx[COL_Y] < 0 || idx[COL_FX] < 0 || idx[COL_FY] < 0)
        return ms_error(MS_ERR_INPUT,
                        "%s: the header must name the columns x, y, [z] and Hx, Hy, [Hz] (or Bx, By, "
                        "[Bz]); missing: %s",
                        path,
                        idx[COL_X] < 0 ? "x" : idx[COL_Y] < 0 ? "y" : idx[COL_FX] < 0 ? "Hx/Bx" : "Hy/By");
    if (idx[COL_Z] >= 0 && idx[COL_FZ] < 0)
        return ms_error(MS_ERR_INPUT, "%s: the file has a z column but no Hz/Bz column", path);
    const int file_q = m->file_q;
    const int q = d->quantity != MS_FIELDMAP_AUTO ? (int)d->quantity : file_q ? file_q : MS_FIELDMAP_H;
    m->q = q;
    if (file_q && q != file_q)
        return ms_error(MS_ERR_INPUT, "%s: the file's columns hold %s but the definition asks for %s",
                        path, file_q == MS_FIELDMAP_B ? "B" : "H", q == MS_FIELDMAP_B ? "B" : "H");
    const double mu_f = d->mu_f > 0 ? d->mu_f : MS_MU0;
    const double fs = d->field_scale != 0 ? d->field_scale : 1.0;
    for (int r = COL_X; r <= COL_Z; r++)
        if (idx[r] >= 0) {
            double cs = m->cols[idx[r]].scale;
            m->scale[r] = d->length_scale > 0 ? d->length_scale : cs > 0 ? cs : m->header_length > 0 ? m->header_length : 1.0;
        }
    for (int r = COL_FX; r <= COL_FZ; r++)
        if (idx[r] >= 0) m->scale[r] = m->cols[idx[r]].scale * fs / (q == MS_FIELDMAP_B ? mu_f : 1.0);
    return MS_OK;
}

// One data line (t, tl characters, line ln) into point pt, in SI units.
static ms_status map_read_point(const map_reader* m, const char* t, size_t tl, uint32_t ln, map_point* pt)
{
    const char* path = m->path;
    const map_col* cols = m->cols;
    const int nc = m->nc;
    tok tt[MAP_MAX_COLS + 1];
    int k = split(t, tl, m->comma, tt, MAP_MAX_COLS + 1);
    if (k != nc)
        return ms_error(MS_ERR_INPUT, "%s:%u: expected %d columns%s, found %s%d", path, ln, nc,
                        m->hdr ? " (as in the header)" : " (as on the first data line)",
                        k < 0 ? "more than " : "", k < 0 ? MAP_MAX_COLS : k);
    memset(pt, 0, sizeof *pt);
    pt->line = ln;
    for (int r = COL_X; r < COL_NROLES; r++) {
        int c = m->idx[r];
        if (c < 0) continue;
        char* e = NULL;
        double v = tt[c].len ? strtod(tt[c].s, &e) : 0.0;
        if (!tt[c].len || e != tt[c].s + tt[c].len)
            return ms_error(MS_ERR_INPUT, "%s:%u: column %d ('%s'): cannot read '%.*s' as a number",
                            path, ln, c + 1, cols[c].name, (int)tt[c].len, tt[c].s);
        // NaN field values (COMSOL's mark for points outside the exported domains) are
        // filled by fieldmap_fill; NaN coordinates and infinities are errors.
        if (!isfinite(v) && (r <= COL_Z || !isnan(v)))
            return ms_error(MS_ERR_INPUT,
                            "%s:%u: column %d ('%s') is %s; %s", path, ln, c + 1, cols[c].name,
                            isnan(v) ? "NaN" : "infinite",
                            r <= COL_Z ? "grid coordinates must be finite"
                                       : "field values must be finite, or NaN where the map does not describe "
                                         "the slurry (filled, docs/magnetics.md)");
        v *= m->scale[r];
        if (r <= COL_Z)
            pt->x[r - COL_X] = v;
        else
            pt->F[r - COL_FX] = v;
    }
    return MS_OK;
}

// 3. Data lines: counted, then read into points.
static ms_status map_read_data(map_reader* m)
{
    const char *cur = m->data0, *s;
    size_t l, cap = 0;
    while (next_line(&cur, m->end, &s, &l)) {
        trim(&s, &l);
        if (l && *s != '%' && *s != '#') cap++;
    }
    if (cap > UINT32_MAX) return ms_error(MS_ERR_RANGE, "%s: too many lines", m->path);
    m->pbytes = cap * sizeof(map_point);
    m->pts = ms_alloc(m->pbytes);
    if (!m->pts) return ms_error(MS_ERR_NOMEM, "%s: out of memory (%zu points)", m->path, cap);
    cur = m->data0;
    uint32_t ln = m->data0_ln;
    while (next_line(&cur, m->end, &s, &l)) {
        ln++;
        const char* t = s;
        size_t tl = l;
        trim(&t, &tl);
        if (!tl || *t == '%' || *t == '#') continue;
        MS_TRY(map_read_point(m, t, tl, ln, &m->pts[m->np++]));
    }
    return MS_OK;
}

// 4. Grid: the number of dimensions, the regular spacing along each axis, and the grid's size.
static ms_status map_detect_grid(map_reader* m)
{
    const char* path = m->path;
    const size_t np = m->np;
    size_t* n = m->n;
    m->has_z = m->idx[COL_Z] >= 0;
    m->dims = m->d->dims ? m->d->dims : m->has_z ? 3 : 2;
    const int has_z = m->has_z, dims = m->dims;
    m->wbytes = np * sizeof(double);
    if (dims == 3 && !has_z) return ms_error(MS_ERR_INPUT, "%s: dims = 3 but the file has no z column", path);
    if (np == 0) return ms_error(MS_ERR_INPUT, "%s: no data lines", path);
    m->work = ms_alloc(m->wbytes);
    if (!m->work) return ms_error(MS_ERR_NOMEM, "%s: out of memory", path);
    static const char axn[] = "xyz";
    for (int a = 0; a < (has_z ? 3 : 2); a++) {
        MS_TRY(grid_axis(path, m->pts, np, a, m->work, &n[a], &m->lo[a], &m->h[a]));
        if (a == 2 && dims == 2) {
            if (n[2] != 1)
                return ms_error(MS_ERR_INPUT,
                                "%s: dims = 2 asks for a planar map, but the file has %zu distinct z "
                                "values",
                                path, n[2]);
            n[2] = 1;
        } else if (n[a] < 4) {
            return ms_error(MS_ERR_INPUT,
                            "%s: only %zu distinct %c value%s; the cubic spline needs at least 4 points "
                            "along each axis%s",
                            path, n[a], axn[a], n[a] == 1 ? "" : "s",
                            a == 2 ? " (for a planar map use dims = 2)" : "");
        }
    }
    // The grid's size from the distinct coordinate values: the product and the byte counts are
    // checked for overflow (2^21 x 2^21 x 2^22 distinct values wrap size_t to 0 and the reader
    // wrote past a 1-byte buffer, issue 17), and a grid far larger than the file's lines (each
    // point has one line) is refused before it is allocated.
    int wrap = n[1] > SIZE_MAX / n[0] || n[2] > SIZE_MAX / (n[0] * n[1]) ||
                n[0] * n[1] * n[2] > SIZE_MAX / (3 * sizeof *m->Hs);
    size_t total = wrap ? 0 : n[0] * n[1] * n[2];
    if (wrap || total / 8 > np) {
        char pts_txt[32];
        if (wrap) snprintf(pts_txt, sizeof pts_txt, "more than %zu", SIZE_MAX / (3 * sizeof *m->Hs));
        else snprintf(pts_txt, sizeof pts_txt, "%zu", total);
        return ms_error(MS_ERR_INPUT,
                        "%s: the distinct coordinate values make a %zu x %zu x %zu grid of %s points, but "
                        "the file has %zu data lines (a field map is a regular grid, one line per point)",
                        path, n[0], n[1], n[2], pts_txt, np);
    }
    m->total = total;
    return MS_OK;
}

// Every point onto its grid node; a node given twice or not at all is an error.
static ms_status map_fill_grid(map_reader* m)
{
    const char* path = m->path;
    const map_point* pts = m->pts;
    const size_t np = m->np, total = m->total, *n = m->n;
    const double *lo = m->lo, *h = m->h;
    const int dims = m->dims;
    m->owner = ms_calloc(total, sizeof *m->owner);
    m->Hs = ms_alloc(3 * total * sizeof *m->Hs);
    if (!m->owner || !m->Hs) return ms_error(MS_ERR_NOMEM, "%s: out of memory", path);
    uint32_t* owner = m->owner;
    for (size_t p = 0; p < np; p++) {
        size_t id[3] = {0, 0, 0};
        for (int a = 0; a < dims; a++) id[a] = (size_t)llround((pts[p].x[a] - lo[a]) / h[a]);
        size_t g = id[0] + n[0] * (id[1] + n[1] * id[2]);
        if (owner[g])
            return ms_error(MS_ERR_INPUT, "%s:%u: duplicate grid point (%.10g, %.10g, %.10g) m, also on line %u",
                            path, pts[p].line, pts[p].x[0], pts[p].x[1], pts[p].x[2], owner[g]);
        owner[g] = pts[p].line;
        for (int c = 0; c < 3; c++) m->Hs[3 * g + (size_t)c] = pts[p].F[c];
    }
    for (size_t g = 0; g < total; g++)
        if (!owner[g]) {
            size_t i = g % n[0], j = (g / n[0]) % n[1], k = g / (n[0] * n[1]);
            return ms_error(MS_ERR_INPUT,
                            "%s: grid point (%.10g, %.10g, %.10g) m is missing: the %zu x %zu x %zu grid "
                            "has %zu points, the file %zu data lines",
                            path, lo[0] + (double)i * h[0], lo[1] + (double)j * h[1],
                            dims == 3 ? lo[2] + (double)k * h[2] : (m->has_z ? lo[2] : 0.0), n[0], n[1],
                            n[2], total, np);
        }
    return MS_OK;
}

// NaN nodes filled (fieldmap_fill), the spline map built, and what was read kept in its info.
static ms_status map_finish(const map_reader* m, ms_field** out)
{
    const ms_fieldmap_def* d = m->d;
    const char* path = m->path;
    const size_t* n = m->n;
    const int q = m->q;
    size_t n_nan = 0, n_filled = 0;
    int n_bodies = 0;
    MS_TRY(fieldmap_fill(path, d, m->dims, n, m->lo, m->h, m->Hs, &n_nan, &n_filled, &n_bodies));
    MS_TRY(ms_field_map_from_grid(m->dims, n, m->lo, m->h, m->Hs, d->outside, out));
    ms_fieldmap_info* in = &((map_field*)*out)->info;
    snprintf(in->path, sizeof in->path, "%s", path);
    in->quantity = q == MS_FIELDMAP_B ? MS_FIELDMAP_B : MS_FIELDMAP_H;
    const char* fu = m->idx[COL_FX] >= 0 ? m->cols[m->idx[COL_FX]].unit : "";
    snprintf(in->unit, sizeof in->unit, "%s", fu[0] ? fu : q == MS_FIELDMAP_B ? "T" : "A/m");
    in->length_scale = m->scale[COL_X];
    in->nan_points = n_nan;
    in->filled_points = n_filled;
    in->bodies_filled = n_bodies;
    ms_log(MS_LOG_DEBUG, "field map %s: %zu x %zu x %zu points, %s, spacing %g x %g x %g m, %zu NaN, %zu filled",
           path, n[0], n[1], n[2], q == MS_FIELDMAP_B ? "B" : "H", m->h[0], m->h[1], m->h[2], n_nan, n_filled);
    return MS_OK;
}

// Parse the file's text and build the map.
static ms_status map_read(const ms_fieldmap_def* d, const char* path, const char* buf, size_t len,
                          ms_field** out)
{
    map_reader m = {.d = d, .path = path, .n = {1, 1, 1}};
    ms_status st = map_read_header(&m, buf, len);
    if (st == MS_OK) st = map_read_columns(&m);
    if (st == MS_OK) st = map_check_columns(&m);
    if (st == MS_OK) st = map_read_data(&m);
    if (st == MS_OK) st = map_detect_grid(&m);
    if (st == MS_OK) st = map_fill_grid(&m);
    if (st == MS_OK) st = map_finish(&m, out);
    ms_free(m.Hs, 3 * m.total * sizeof *m.Hs);
    ms_free(m.owner, m.total * sizeof *m.owner);
    ms_free(m.work, m.wbytes);
    ms_free(m.pts, m.pbytes);
    return st;
}

ms_status ms_field_map_load(const ms_fieldmap_def* d, ms_field** out)
{
    if (!out) return ms_error(MS_ERR_INPUT, "ms_field_map_load: out is NULL");
    *out = NULL;
    if (!d || !d->path) return ms_error(MS_ERR_INPUT, "ms_field_map_load: no file given");
    const char* path = d->path;
    if (d->format < 0 || d->format > 2)
        return ms_error(MS_ERR_INPUT, "%s: unknown format %d (0 auto, 1 CSV, 2 COMSOL)", path, d->format);
    if (d->quantity != MS_FIELDMAP_AUTO && d->quantity != MS_FIELDMAP_H && d->quantity != MS_FIELDMAP_B)
        return ms_error(MS_ERR_INPUT, "%s: bad quantity %d", path, (int)d->quantity);
    if (!(d->length_scale >= 0) || !isfinite(d->length_scale))
        return ms_error(MS_ERR_INPUT, "%s: length_scale must be >= 0 (0 = from the header)", path);
    if (!isfinite(d->field_scale) || !(d->mu_f >= 0) || !isfinite(d->mu_f))
        return ms_error(MS_ERR_INPUT, "%s: field_scale must be finite and mu_f >= 0", path);
    if (d->outside != MS_FIELDMAP_ZERO && d->outside != MS_FIELDMAP_CLAMP && d->outside != MS_FIELDMAP_FLAG)
        return ms_error(MS_ERR_INPUT, "%s: bad outside policy %d", path, (int)d->outside);
    if (d->dims != 0 && d->dims != 2 && d->dims != 3)
        return ms_error(MS_ERR_INPUT, "%s: dims must be 0 (auto), 2 or 3 (got %d)", path, d->dims);
    if (d->inside != MS_FIELDMAP_INSIDE_SLURRY && d->inside != MS_FIELDMAP_INSIDE_BODY)
        return ms_error(MS_ERR_INPUT, "%s: bad inside policy %d", path, (int)d->inside);
    if (d->nbodies < 0 || (d->nbodies > 0 && !d->bodies))
        return ms_error(MS_ERR_INPUT, "%s: %d bodies but no body list", path, d->nbodies);
    char* buf = NULL;
    size_t len = 0;
    MS_TRY(core_read_file_limit(path, CORE_MAP_MAX_BYTES, &buf, &len));
    ms_status st = map_read(d, path, buf, len, out);
    ms_free(buf, len + 1);
    return st;
}
