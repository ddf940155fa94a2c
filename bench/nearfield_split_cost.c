// A lower bound on what the split-by-degree study models (docs/magnetics.md section 6a,
// "split-p", "split-p-3b", "The remainder of the capped pairs") would cost per pair in a DEM
// magnetic step, against the point dipoles' own sweeps timed in the same program
// (docs/validation.md, "Touching clusters: more clusters at chi = 10, the alternation, and the cost").
//
// n random non-overlapping spheres (d = 1) in a periodic cube at volume fraction phi; pairs within
// the cut-off rc (diameters), close pairs (centre distance below lc diameters) and close triplets
// (two close pairs sharing a sphere). Timed, as processor time, each the best of R repetitions:
//   dip-geom   per pair: distance, unit vector, 1/r^3 (the record of the dipole cycle)   ~25 flops
//   dip-cycle  per pair: the dipole field both ways from the record                   36 flops
//   dip-force  per pair: the dipole-dipole force, +F/-F                                44 flops
//   blk-p      per pair: a stored U1 x U1 block applied both ways (U1 = p (p + 2)
//              unknowns per sphere), y_i += B x_j, y_j += P B^T P x_i               4 U1^2 flops
//   tri-p      per close triplet: a stored U1 x 2 U1 block, y_k += C [x_t; x_u]     4 U1^2 flops
//   dS-p       per close pair: y . (dS/dr_c) x for c = x, y, z, S the 2 U1 x 2 U1
//              reduced pair block                                                 24 U1^2 flops
// The blocks hold random numbers (the timing does not depend on the values; they are scaled so
// that the iteration stays bounded and no denormals arise). Left out, so that the model's figure
// is a lower bound: building the blocks (the pair's reduced block from tables over L rotated into
// the pair's frame, about U1^2 p flops per pair and step, and the three-body block, about
// 1.4e5 flops per close triplet for p = 3 at each list build), and the exact pairs' remainder
// (one table look-up per touching pair, as `magnetic.near_field: pair`).
// Not part of the build:
//   gcc -O3 -ffp-contract=off bench/nearfield_split_cost.c -lm -o /tmp/nf_split_cost
//   /tmp/nf_split_cost [n] [phi] [rc] [lc] [reps] [cycles]   (defaults 5000 0.1 4 1.25 3 4)
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static uint64_t rng = 88172645463325252ull;
static double urand(void)
{
    rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17;
    return (double)(rng >> 11) * 0x1.0p-53;
}

static double cpu_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void* xalloc(size_t bytes)
{
    void* p = calloc(1, bytes ? bytes : 1);
    if (!p) { fprintf(stderr, "nearfield_split_cost: out of memory (%zu bytes)\n", bytes); exit(1); }
    return p;
}

static double minimg(double d, double box) { return d - box * nearbyint(d / box); }

typedef struct { int i, j; } pair_t;
typedef struct { int k, t, u; } tri_t;

static int n, npair, nclose, ntri;
static double box, *x;
static pair_t *pairs, *close_p;
static tri_t* tris;

static void place(double phi, double rc, double lc)
{
    box = cbrt(n * (M_PI / 6.0) / phi);
    x = xalloc(sizeof(double) * 3 * (size_t)n);
    for (int i = 0; i < n;) { // random sequential addition, no overlap (O(n^2) checks; n is small)
        double p[3] = {urand() * box, urand() * box, urand() * box};
        int ok = 1;
        for (int j = 0; j < i && ok; j++) {
            double r2 = 0.0;
            for (int c = 0; c < 3; c++) { double d = minimg(p[c] - x[3 * j + c], box); r2 += d * d; }
            ok = r2 >= 1.0;
        }
        if (ok) { memcpy(&x[3 * i], p, sizeof p); i++; }
    }
    size_t cap = 1024, ccap = 1024;
    pairs = xalloc(cap * sizeof *pairs);
    close_p = xalloc(ccap * sizeof *close_p);
    int* deg = xalloc(sizeof(int) * (size_t)n);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < i; j++) {
            double r2 = 0.0;
            for (int c = 0; c < 3; c++) { double d = minimg(x[3 * i + c] - x[3 * j + c], box); r2 += d * d; }
            if (r2 >= rc * rc) continue;
            if ((size_t)npair == cap) { cap *= 2; pairs = realloc(pairs, cap * sizeof *pairs); if (!pairs) exit(1); }
            pairs[npair++] = (pair_t){i, j};
            if (r2 < lc * lc) {
                if ((size_t)nclose == ccap) { ccap *= 2; close_p = realloc(close_p, ccap * sizeof *close_p); if (!close_p) exit(1); }
                close_p[nclose++] = (pair_t){i, j};
                deg[i]++; deg[j]++;
            }
        }
    // close triplets: every close pair (t, u) with every other close neighbour k of t or of u
    size_t tc = 0;
    for (int i = 0; i < n; i++) tc += (size_t)deg[i] * (size_t)(deg[i] > 0 ? deg[i] - 1 : 0);
    tris = xalloc((tc + 1) * sizeof *tris);
    for (int q = 0; q < nclose; q++)
        for (int s = 0; s < nclose; s++) {
            if (s == q) continue;
            const pair_t a = close_p[q], b = close_p[s];
            if (b.i == a.i || b.j == a.i) tris[ntri++] = (tri_t){b.i == a.i ? b.j : b.i, a.i, a.j};
            else if (b.i == a.j || b.j == a.j) tris[ntri++] = (tri_t){b.i == a.j ? b.j : b.i, a.j, a.i};
        }
    free(deg);
}

// ---- the point dipoles' three sweeps -------------------------------------------------------------
typedef struct { double n[3], c; } rec_t;

static void dip_geom(rec_t* r)
{
    for (int q = 0; q < npair; q++) {
        const int i = pairs[q].i, j = pairs[q].j;
        double d[3];
        for (int c = 0; c < 3; c++) d[c] = minimg(x[3 * i + c] - x[3 * j + c], box);
        const double r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2], inv = 1.0 / sqrt(r2);
        for (int c = 0; c < 3; c++) r[q].n[c] = d[c] * inv;
        r[q].c = inv * inv * inv;
    }
}

static void dip_cycle(const rec_t* restrict r, const double* restrict m, double* restrict h)
{
    for (int q = 0; q < npair; q++) {
        const int i = pairs[q].i, j = pairs[q].j;
        const double* nn = r[q].n;
        const double* mi = &m[3 * i];
        const double* mj = &m[3 * j];
        const double nmj = nn[0] * mj[0] + nn[1] * mj[1] + nn[2] * mj[2];
        const double nmi = nn[0] * mi[0] + nn[1] * mi[1] + nn[2] * mi[2];
        for (int c = 0; c < 3; c++) {
            h[3 * i + c] += r[q].c * (3.0 * nmj * nn[c] - mj[c]);
            h[3 * j + c] += r[q].c * (3.0 * nmi * nn[c] - mi[c]);
        }
    }
}

static void dip_force(const rec_t* restrict r, const double* restrict m, double* restrict f)
{
    for (int q = 0; q < npair; q++) {
        const int i = pairs[q].i, j = pairs[q].j;
        const double* nn = r[q].n;
        const double* mi = &m[3 * i];
        const double* mj = &m[3 * j];
        const double a = nn[0] * mi[0] + nn[1] * mi[1] + nn[2] * mi[2];
        const double b = nn[0] * mj[0] + nn[1] * mj[1] + nn[2] * mj[2];
        const double mm = mi[0] * mj[0] + mi[1] * mj[1] + mi[2] * mj[2];
        const double s = 3.0 * r[q].c * r[q].c; // stands for 3/r^4 (same flop count)
        for (int c = 0; c < 3; c++) {
            const double fc = s * ((mm - 5.0 * a * b) * nn[c] + a * mj[c] + b * mi[c]);
            f[3 * i + c] += fc;
            f[3 * j + c] -= fc;
        }
    }
}

// ---- the split models' block products ------------------------------------------------------------
static void blk_cycle(int U, const double* restrict B, const double* restrict sg, const double* restrict xv,
                      double* restrict y)
{
    for (int q = 0; q < npair; q++) {
        const int i = pairs[q].i, j = pairs[q].j;
        const double* b = &B[(size_t)q * U * U];
        const double* xi = &xv[(size_t)i * U];
        const double* xj = &xv[(size_t)j * U];
        double* yi = &y[(size_t)i * U];
        double* yj = &y[(size_t)j * U];
        double t[24] = {0};
        for (int r = 0; r < U; r++) {
            double s = 0.0;
            const double xir = sg[r] * xi[r];
            for (int c = 0; c < U; c++) {
                s += b[r * U + c] * xj[c];
                t[c] += b[r * U + c] * xir;
            }
            yi[r] += s;
        }
        for (int c = 0; c < U; c++) yj[c] += sg[c] * t[c]; // P B^T P x_i (parity signs)
    }
}

static void tri_cycle(int U, const double* restrict C, const double* restrict xv, double* restrict y)
{
    for (int q = 0; q < ntri; q++) {
        const double* c0 = &C[(size_t)q * 2 * U * U];
        const double* xt = &xv[(size_t)tris[q].t * U];
        const double* xu = &xv[(size_t)tris[q].u * U];
        double* yk = &y[(size_t)tris[q].k * U];
        for (int r = 0; r < U; r++) {
            double s = 0.0;
            for (int c = 0; c < U; c++) s += c0[r * 2 * U + c] * xt[c] + c0[r * 2 * U + U + c] * xu[c];
            yk[r] += s;
        }
    }
}

static void ds_sweep(int U, const double* restrict D, const double* restrict xv, const double* restrict yv,
                     double* restrict f)
{
    const int W = 2 * U;
    double xs[2 * 24], ys[2 * 24];
    for (int q = 0; q < nclose; q++) {
        const int i = close_p[q].i, j = close_p[q].j;
        memcpy(xs, &xv[(size_t)i * U], sizeof(double) * U);
        memcpy(xs + U, &xv[(size_t)j * U], sizeof(double) * U);
        memcpy(ys, &yv[(size_t)i * U], sizeof(double) * U);
        memcpy(ys + U, &yv[(size_t)j * U], sizeof(double) * U);
        for (int c = 0; c < 3; c++) {
            const double* d = &D[((size_t)q * 3 + c) * W * W];
            double s = 0.0;
            for (int r = 0; r < W; r++) {
                double t = 0.0;
                for (int k = 0; k < W; k++) t += d[r * W + k] * xs[k];
                s += ys[r] * t;
            }
            f[3 * i + c] += s;
            f[3 * j + c] -= s;
        }
    }
}

static double* rand_block(size_t count, double scale)
{
    double* b = xalloc(count * sizeof(double));
    for (size_t k = 0; k < count; k++) b[k] = scale * (2.0 * urand() - 1.0);
    return b;
}

// keeps the iterate bounded and away from denormals: x = b + y/2, y = 0
static void relax(size_t len, double* xv, double* y)
{
    for (size_t k = 0; k < len; k++) { xv[k] = 1.0 + 0.5 * y[k]; y[k] = 0.0; }
}

int main(int argc, char** argv)
{
    n = argc > 1 ? atoi(argv[1]) : 5000;
    const double phi = argc > 2 ? atof(argv[2]) : 0.1;
    const double rc = argc > 3 ? atof(argv[3]) : 4.0;
    const double lc = argc > 4 ? atof(argv[4]) : 1.25;
    const int reps = argc > 5 ? atoi(argv[5]) : 3;
    const int C = argc > 6 ? atoi(argv[6]) : 4;
    double tm[4][3] = {{0}}, dns[3];
    if (n < 2 || n > 200000 || !(phi > 0.0 && phi < 0.5) || !(rc >= 1.0) || !(lc >= 1.0 && lc <= rc) || reps < 1 || C < 1) {
        fprintf(stderr, "nearfield_split_cost: n %d (2..200000), phi %g (0..0.5), rc %g (>= 1), lc %g (1..rc), reps %d (>= 1), cycles %d (>= 1)\n",
                n, phi, rc, lc, reps, C);
        return 1;
    }
    place(phi, rc, lc);
    printf("n %d phi %g rc %g lc %g: %.2f pairs, %.3f close pairs, %.3f close triplets per sphere\n", n, phi, rc, lc,
           (double)npair / n, (double)nclose / n, (double)ntri / n);
    printf("%-10s %6s %12s %12s %10s\n", "kernel", "U1", "ns/item", "flops/item", "Gflop/s");
    const int sweeps = 5;
    rec_t* rec = xalloc(sizeof(rec_t) * (size_t)npair);
    double* m = rand_block(3 * (size_t)n, 1.0);
    double* h = xalloc(sizeof(double) * 3 * (size_t)n);
    double best[3] = {1e30, 1e30, 1e30};
    for (int r = 0; r < reps; r++) {
        double t0 = cpu_s();
        for (int s = 0; s < sweeps; s++) dip_geom(rec);
        double t1 = cpu_s();
        for (int s = 0; s < sweeps; s++) { dip_cycle(rec, m, h); relax(3 * (size_t)n, m, h); }
        double t2 = cpu_s();
        for (int s = 0; s < sweeps; s++) dip_force(rec, m, h);
        double t3 = cpu_s();
        best[0] = fmin(best[0], t1 - t0); best[1] = fmin(best[1], t2 - t1); best[2] = fmin(best[2], t3 - t2);
    }
    const char* dn[3] = {"dip-geom", "dip-cycle", "dip-force"};
    const double df[3] = {25, 36, 44};
    for (int k = 0; k < 3; k++) {
        const double ns = 1e9 * best[k] / sweeps / npair;
        dns[k] = ns;
        printf("%-10s %6d %12.2f %12.0f %10.2f\n", dn[k], 3, ns, df[k], df[k] / ns);
    }
    for (int p = 1; p <= 3; p++) {
        const int U = p * (p + 2), W = 2 * U;
        double sg[24];
        for (int r = 0, deg = 1; deg <= p; deg++)
            for (int k = 0; k < 2 * deg + 1; k++) sg[r++] = (deg & 1) ? -1.0 : 1.0;
        const double sc = 0.05 / (U * ((double)npair / n + 1.0));
        double* B = rand_block((size_t)npair * U * U, sc);
        double* C = rand_block((size_t)(ntri + 1) * 2 * U * U, sc);
        double* D = rand_block((size_t)(nclose + 1) * 3 * W * W, sc);
        double* xv = rand_block((size_t)n * U, 1.0);
        double* yv = xalloc(sizeof(double) * (size_t)n * U);
        double* f = xalloc(sizeof(double) * 3 * (size_t)n);
        double bb[3] = {1e30, 1e30, 1e30};
        for (int r = 0; r < reps; r++) {
            double t0 = cpu_s();
            for (int s = 0; s < sweeps; s++) { blk_cycle(U, B, sg, xv, yv); relax((size_t)n * U, xv, yv); }
            double t1 = cpu_s();
            for (int s = 0; s < sweeps; s++) { tri_cycle(U, C, xv, yv); relax((size_t)n * U, xv, yv); }
            double t2 = cpu_s();
            for (int s = 0; s < sweeps; s++) ds_sweep(U, D, xv, xv, f);
            double t3 = cpu_s();
            bb[0] = fmin(bb[0], t1 - t0); bb[1] = fmin(bb[1], t2 - t1); bb[2] = fmin(bb[2], t3 - t2);
        }
        const double items[3] = {(double)npair, (double)ntri, (double)nclose};
        const double fl[3] = {4.0 * U * U, 4.0 * U * U, 24.0 * U * U};
        const char* nm[3] = {"blk", "tri", "dS"};
        for (int k = 0; k < 3; k++) tm[p][k] = items[k] > 0 ? 1e9 * bb[k] / sweeps / items[k] : 0.0;
        for (int k = 0; k < 3; k++) {
            if (items[k] == 0) continue;
            const double ns = 1e9 * bb[k] / sweeps / items[k];
            printf("%s-%d%*s %6d %12.2f %12.0f %10.2f\n", nm[k], p, (int)(8 - strlen(nm[k])), "", U, ns, fl[k], fl[k] / ns);
        }
        free(B); free(C); free(D); free(xv); free(yv); free(f);
    }
    // A step per pair: the dipoles' geometry + C cycles + force; a split-p-3b model at least 2 C
    // cycles (the moments and the adjoint of its forces) of the pair and triplet blocks plus one
    // dS sweep over the close pairs (the dipoles' geometry and force sweeps not even counted).
    // "near" keeps the order-p blocks on the close pairs only and the dipole cycle on the rest (the
    // study models couple degrees 1..p between every pair: "all"). For p = 1 the pair blocks are
    // the dipole cycle itself (the generic blk-1 kernel is timed only as a check of the loops).
    const double dstep = dns[0] + C * dns[1] + dns[2];
    const double tp = (double)ntri / npair, cp = (double)nclose / npair;
    printf("per pair and step, %d cycles: dipoles %.1f ns\n", C, dstep);
    double sum23 = 0.0, near23 = 0.0;
    for (int p = 1; p <= 3; p++) {
        const double blk = p == 1 ? dns[1] : tm[p][0]; // p = 1: the pair blocks are the dipoles' own
        const double all = 2.0 * C * (blk + tp * tm[p][1]) + cp * tm[p][2];
        const double near = 2.0 * C * (cp * blk + (1.0 - cp) * dns[1] + tp * tm[p][1]) + cp * tm[p][2];
        if (p >= 2) { sum23 += all; near23 += near; }
        printf("split-%d-3b: %.1f ns (%.1f x the dipoles); near only: %.1f ns (%.1f x)\n", p, all, all / dstep, near,
               near / dstep);
    }
    printf("split-23-3b-rem (p = 2 and 3): %.1f ns (%.1f x); near only: %.1f ns (%.1f x); target 1.3 x\n", sum23,
           sum23 / dstep, near23, near23 / dstep);
    double chk = 0.0;
    for (int k = 0; k < 3 * n; k++) chk += m[k] + h[k];
    printf("checksum %.6e\n", chk); // keeps the sweeps from being optimised away
    return 0;
}
