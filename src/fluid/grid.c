// The Cartesian MAC grid: sizes, padded storage, node positions, trilinear interpolation and a
// deterministic reduction. See fluid_internal.h for the layout.
#include <math.h>
#include <string.h>

#include "fluid/fluid_internal.h"

ms_status fl_grid_init(fl_grid* G, const ms_fluid_def* d)
{
    memset(G, 0, sizeof *G);
    for (int a = 0; a < 3; a++) {
        G->lo[a] = d->lo[a];
        G->hi[a] = d->hi[a];
        double L = d->hi[a] - d->lo[a];
        if (!(L > 0) || !isfinite(L))
            return ms_error(MS_ERR_INPUT, "fluid: the box must have max > min along %c", "xyz"[a]);
        int n = d->cells[a];
        if (n <= 0 && d->cell_size > 0) n = (int)fmax(1.0, floor(L / d->cell_size + 0.5));
        if (n <= 0) return ms_error(MS_ERR_INPUT, "fluid: grid.cells (or grid.cell_size) must be given and > 0");
        if (n > 100000) return ms_error(MS_ERR_INPUT, "fluid: %d cells along %c is too many", n, "xyz"[a]);
        G->n[a] = n;
        G->h[a] = L / n;
        G->per[a] = d->periodic[a];
    }
    G->dim = G->n[2] == 1 ? 2 : 3;
    if (G->dim == 2) G->per[2] = true;
    if (G->n[0] < 2 || G->n[1] < 2) return ms_error(MS_ERR_INPUT, "fluid: at least 2 cells are needed along x and y");
    G->g[0] = G->g[1] = 1;
    G->g[2] = G->dim == 3 ? 1 : 0;
    G->sx = G->n[0] + 1 + 2 * G->g[0];
    G->sy = G->n[1] + 1 + 2 * G->g[1];
    G->sz = G->n[2] + 1 + 2 * G->g[2];
    G->size = (size_t)G->sx * (size_t)G->sy * (size_t)G->sz;
    G->st[0] = 1;
    G->st[1] = G->sx;
    G->st[2] = (ptrdiff_t)G->sx * G->sy;
    G->ncells = (int64_t)G->n[0] * G->n[1] * G->n[2];
    if (G->size > (size_t)1 << 31) return ms_error(MS_ERR_INPUT, "fluid: the grid (%lld cells) is too large", (long long)G->ncells);
    return MS_OK;
}

double* fl_alloc(const fl_grid* G) { return ms_calloc(G->size, sizeof(double)); }

size_t fl_sweep_size(const ms_fluid* f)
{
    // a 2-D slab's views of the replicated arrays hold only the k = 0 block (k = 1 is padding
    // that no stencil reads)
    return f->sl.on && f->gl.dim == 2 ? (size_t)f->gl.st[2] : f->gl.size;
}

void fl_free(double** a)
{
    if (*a) ms_free(*a, 0);
    *a = NULL;
}

void fl_node_pos(const fl_grid* G, int comp, int i, int j, int k, double x[3])
{
    int id[3] = {i, j, k};
    for (int d = 0; d < 3; d++) x[d] = G->lo[d] + (id[d] + G->o[d] + (comp == d ? 0.0 : 0.5)) * G->h[d];
    if (G->dim == 2) x[2] = G->lo[2] + 0.5 * G->h[2];
}

int fl_interp_stencil(const fl_grid* G, int comp, const double x[3], size_t idx[8], double w[8])
{
    int i0[3] = {0, 0, 0};
    double fr[3] = {0, 0, 0};
    const int nd = G->dim;
    for (int d = 0; d < nd; d++) {
        double xi = (x[d] - G->lo[d]) / G->h[d] - (comp == d ? 0.0 : 0.5);
        int n = G->n[d];
        if (G->per[d]) {
            xi = fmod(xi, (double)n);
            if (xi < 0) xi += n;
            int b = (int)floor(xi);
            if (b >= n) b = n - 1;
            i0[d] = b;
            fr[d] = xi - b;
        } else {
            // faces: nodes 0..n; cells: -1 (ghost) .. n (ghost)
            double lo = comp == d ? 0.0 : -1.0, hi = comp == d ? (double)n : (double)n;
            if (xi < lo) xi = lo;
            if (xi > hi) xi = hi;
            int b = (int)floor(xi);
            if (b > (int)hi - 1) b = (int)hi - 1;
            i0[d] = b;
            fr[d] = xi - b;
        }
    }
    int cnt = 0;
    const int nk = nd == 3 ? 2 : 1;
    for (int c = 0; c < nk; c++)
        for (int b = 0; b < 2; b++)
            for (int a = 0; a < 2; a++) {
                double wt = (a ? fr[0] : 1 - fr[0]) * (b ? fr[1] : 1 - fr[1]);
                if (nd == 3) wt *= c ? fr[2] : 1 - fr[2];
                idx[cnt] = fl_idx(G, i0[0] + a, i0[1] + b, i0[2] + c);
                w[cnt] = wt;
                cnt++;
            }
    return cnt;
}

double fl_interp(const fl_grid* G, const double* a, int comp, const double x[3])
{
    size_t idx[8];
    double w[8];
    int n = fl_interp_stencil(G, comp, x, idx, w);
    double s = 0;
    for (int q = 0; q < n; q++) s += w[q] * a[idx[q]];
    return s;
}

double fl_dot_list(const size_t* list, size_t n, const double* a, const double* b, double* part)
{
    size_t nb = (n + FL_BLOCK - 1) / FL_BLOCK;
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
    for (size_t B = 0; B < nb; B++) {
        size_t e = (B + 1) * FL_BLOCK < n ? (B + 1) * FL_BLOCK : n;
        double s = 0;
        for (size_t q = B * FL_BLOCK; q < e; q++) s += a[list[q]] * b[list[q]];
        part[B] = s;
    }
    double s = 0;
    for (size_t B = 0; B < nb; B++) s += part[B];
    return s;
}
