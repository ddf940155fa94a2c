// Particle <-> grid transfer of the unresolved coupling (docs/fluid.md, "Coupling").
// Particle volume V_p and reaction impulse -F dt are spread over the 8 (2-D: 4) cells around
// the particle with trilinear (cloud-in-cell) weights, then optionally smoothed by binomial
// passes (each a [1/4 1/2 1/4] filter per axis, variance h^2/2; n passes approximate a Gaussian
// of standard deviation sqrt(n/2) h), which keeps the totals exactly (walls reflect, periodic
// axes wrap). Cell weights outside a non-periodic box are folded onto the boundary cell.
//   eps = 1 - sum V_p w / V_cell   (clipped at 0; the drag clips at min_void_fraction)
//   face source s = average of the two adjacent cells' (impulse / (V_cell T)), T the next fluid
//   advance: the liquid receives exactly the impulse the particles gave up
// The deposits run in particle order on one thread: the result is independent of the thread
// count.
#include <math.h>
#include <string.h>

#include "magsep/parallel.h"
#include "fluid/fluid_internal.h"

int cp_cic(const fl_grid* G, const double x[3], size_t idx[FL_CIC_MAX], double w[FL_CIC_MAX])
{
    int i0[3] = {0, 0, 0}, i1[3] = {0, 0, 0};
    double fr[3] = {0, 0, 0};
    for (int d = 0; d < G->dim; d++) {
        double xi = (x[d] - G->lo[d]) / G->h[d] - 0.5;
        int b = (int)floor(xi);
        fr[d] = xi - b;
        int n = G->n[d];
        int a0 = b, a1 = b + 1;
        if (G->per[d]) {
            a0 = ((a0 % n) + n) % n;
            a1 = ((a1 % n) + n) % n;
        } else {
            if (a0 < 0) a0 = 0;
            if (a0 > n - 1) a0 = n - 1;
            if (a1 < 0) a1 = 0;
            if (a1 > n - 1) a1 = n - 1;
        }
        i0[d] = a0;
        i1[d] = a1;
    }
    int cnt = 0;
    const int nk = G->dim == 3 ? 2 : 1;
    for (int c = 0; c < nk; c++)
        for (int b = 0; b < 2; b++)
            for (int a = 0; a < 2; a++) {
                double wt = (a ? fr[0] : 1 - fr[0]) * (b ? fr[1] : 1 - fr[1]);
                if (G->dim == 3) wt *= c ? fr[2] : 1 - fr[2];
                idx[cnt] = fl_idx(G, a ? i1[0] : i0[0], b ? i1[1] : i0[1], G->dim == 3 ? (c ? i1[2] : i0[2]) : 0);
                w[cnt] = wt;
                cnt++;
            }
    return cnt;
}

void cp_smooth(ms_fluid* f, double* a, int passes)
{
    const fl_grid* G = &f->g;
    double* t = f->tmp;
    for (int p = 0; p < passes; p++)
        for (int d = 0; d < G->dim; d++) {
            fl_fill_cells(f, a, false, 0.0); // reflecting walls, periodic wrap
            const ptrdiff_t s = G->st[d];
            for (int k = 0; k < G->n[2]; k++)
                for (int j = 0; j < G->n[1]; j++) {
                    size_t m = fl_idx(G, 0, j, k);
                    for (int i = 0; i < G->n[0]; i++, m++) t[m] = 0.25 * a[m - s] + 0.5 * a[m] + 0.25 * a[m + s];
                }
            for (int k = 0; k < G->n[2]; k++)
                for (int j = 0; j < G->n[1]; j++) {
                    size_t m = fl_idx(G, 0, j, k);
                    memcpy(&a[m], &t[m], sizeof(double) * (size_t)G->n[0]);
                }
        }
}

bool cp_distributed(void) { return ms_parallel_active() && ms_parallel_size() > 1; }

void cp_void_fraction(ms_fluid* f, size_t n, const double* x, const double* radius)
{
    const fl_grid* G = &f->g;
    double* acc = f->acc_vol;
    memset(acc, 0, sizeof(double) * G->size);
    for (size_t p = 0; p < n; p++) {
        size_t idx[8];
        double w[8];
        int cnt = cp_cic(G, &x[3 * p], idx, w);
        double r = radius[p];
        double V = (4.0 / 3.0) * M_PI * r * r * r;
        for (int q = 0; q < cnt; q++) acc[idx[q]] += w[q] * V;
    }
    // under mpirun the fluid is replicated on every rank and each rank holds a part of the
    // particles: sum the parts (every rank gets the same sums, so the fluids stay identical)
    if (cp_distributed()) ms_parallel_reduce(acc, (int)G->size, 0);
    if (f->smooth_passes) cp_smooth(f, acc, f->smooth_passes);
    const double ivol = 1.0 / (G->h[0] * G->h[1] * G->h[2]);
    double emin = 1.0;
    for (int k = 0; k < G->n[2]; k++)
        for (int j = 0; j < G->n[1]; j++) {
            size_t m = fl_idx(G, 0, j, k);
            for (int i = 0; i < G->n[0]; i++, m++) {
                double e = 1.0 - acc[m] * ivol;
                if (e < 0) e = 0;
                f->eps[m] = e;
                if (e < emin) emin = e;
            }
        }
    fl_fill_cells(f, f->eps, false, 0.0);
    f->stats.min_void_fraction = emin;
    f->eps_valid = true;
}

void cp_deposit_impulse_at(ms_fluid* f, int cnt, const size_t* idx, const double* w, const double J[3])
{
    for (int c = 0; c < f->g.dim; c++) {
        double* a = f->acc_imp[c];
        for (int q = 0; q < cnt; q++) a[idx[q]] += w[q] * J[c];
    }
}

void cp_impulse_to_rank0(ms_fluid* f, bool loaded)
{
    if (!cp_distributed()) return;
    const size_t N = f->g.size;
    for (int c = 0; c < f->g.dim; c++) {
        double* a = f->acc_imp[c];
        if (!loaded) ms_parallel_reduce(a, (int)N, 0);
        if (ms_parallel_rank() != 0) memset(a, 0, sizeof(double) * N);
    }
}

void cp_source_from_impulse(ms_fluid* f, double T)
{
    const fl_grid* G = &f->g;
    const size_t N = G->size;
    // src and given are kept on the rank's slab (the whole grid unless distributed): local
    // index q is the whole grid's q + shift (fluid_internal.h fl_slab)
    const size_t NL = fl_sweep_size(f);
    const ptrdiff_t sh = f->sl.shift;
    if (f->def.solver != MS_FLUID_NAVIER_STOKES) return;
    if (!(T > 0) || (!(f->acc_time > 0) && !f->given[0])) {
        for (int c = 0; c < G->dim; c++) memset(f->src[c], 0, sizeof(double) * NL);
        return;
    }
    // the impulse collected over the last interval is handed over during the next fluid time T;
    // semi-implicit: less the part the implicit drag already gave (the explicit remainder)
    const double s = 1.0 / (G->h[0] * G->h[1] * G->h[2] * T), iT = 1.0 / T;
    for (int c = 0; c < G->dim; c++) {
        double* a = f->acc_imp[c];
        if (cp_distributed()) ms_parallel_reduce(a, (int)N, 0); // the reactions of every rank's particles
        if (f->smooth_passes) cp_smooth(f, a, f->smooth_passes);
        fl_fill_cells(f, a, false, 0.0); // periodic wrap ...
        fl_zero_ghosts(f, a);            // ... and nothing from beyond the other faces
        double* src = f->src[c];
        const uint8_t* mk = f->mask[c];
        const ptrdiff_t sc = G->st[c];
        for (size_t q = 0; q < NL; q++) {
            const size_t m = (size_t)((ptrdiff_t)q + sh);
            uint8_t t = mk[m];
            src[q] = (t == FL_FREE || t == FL_FORCED) ? 0.5 * (a[m - sc] + a[m]) * s : 0.0;
        }
        if (f->given[c]) {
            double* gv = f->given[c];
            for (size_t q = 0; q < NL; q++) src[q] -= gv[q] * iT;
            memset(gv, 0, sizeof(double) * NL);
        }
        memset(a, 0, sizeof(double) * N);
    }
    f->acc_time = 0;
}

void cp_deposit_drag(ms_fluid* f, const double x[3], double beta, const double v[3])
{
    size_t idx[8];
    double w[8];
    int cnt = cp_cic(&f->g, x, idx, w);
    for (int q = 0; q < cnt; q++) f->acc_beta[idx[q]] += w[q] * beta;
    if (!f->qdrag[0]) return;
    for (int c = 0; c < f->g.dim; c++) {
        double* a = f->qdrag[c];
        const double bv = beta * v[c];
        for (int q = 0; q < cnt; q++) a[idx[q]] += w[q] * bv;
    }
}

// The same spreading as the reaction impulse (smoothing, periodic wrap, nothing from beyond the
// other faces, face = mean of the two cells): K and Q act where the particles' reaction goes.
// out: the whole grid's (slab false) or the rank's slab's (slab true, fluid_internal.h fl_slab).
static void faces_of(const ms_fluid* f, const double* a, int c, double ivol, double* out, bool slab)
{
    const fl_grid* G = &f->g;
    const size_t n = slab ? fl_sweep_size(f) : G->size;
    const ptrdiff_t sh = slab ? f->sl.shift : 0;
    const uint8_t* mk = f->mask[c];
    const ptrdiff_t sc = G->st[c];
    for (size_t q = 0; q < n; q++) {
        const size_t m = (size_t)((ptrdiff_t)q + sh);
        out[q] = mk[m] == FL_FREE ? 0.5 * (a[m - sc] + a[m]) * ivol : 0.0;
    }
}

static void cells_to_faces(ms_fluid* f, double* a, int c, double ivol, double* out, bool slab)
{
    const fl_grid* G = &f->g;
    if (cp_distributed()) ms_parallel_reduce(a, (int)G->size, 0);
    if (f->smooth_passes) cp_smooth(f, a, f->smooth_passes);
    fl_fill_cells(f, a, false, 0.0);
    fl_zero_ghosts(f, a);
    faces_of(f, a, c, ivol, out, slab);
}

double cp_drag_faces(ms_fluid* f)
{
    const fl_grid* G = &f->g;
    const double ivol = 1.0 / (G->h[0] * G->h[1] * G->h[2]);
    double* kb = f->acc_beta;
    if (f->kdrag[0]) {
        for (int c = 0; c < G->dim; c++) {
            memcpy(f->dscratch, f->qdrag[c], sizeof(double) * G->size); // the cell deposit
            cells_to_faces(f, f->dscratch, c, ivol, f->qdrag[c], false); // (qdrag: the whole grid, the deposit's)
        }
        // beta last: reduced and smoothed once, then averaged to the faces of each component (kdrag per slab)
        for (int c = 0; c < G->dim; c++) {
            if (c == 0) cells_to_faces(f, kb, c, ivol, f->kdrag[c], true);
            else faces_of(f, kb, c, ivol, f->kdrag[c], true);
        }
        f->kdrag_valid = true;
    } else {
        if (cp_distributed()) ms_parallel_reduce(kb, (int)G->size, 0);
        if (f->smooth_passes) cp_smooth(f, kb, f->smooth_passes);
    }
    double mx = 0;
    for (int k = 0; k < G->n[2]; k++)
        for (int j = 0; j < G->n[1]; j++) {
            size_t m = fl_idx(G, 0, j, k);
            for (int i = 0; i < G->n[0]; i++, m++)
                if (kb[m] * ivol > mx) mx = kb[m] * ivol;
        }
    return mx;
}
