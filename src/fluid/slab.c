// The distributed fluid (docs/parallel.md "The distributed fluid"): slabs of cells along the
// last axis (y in 2-D, z in 3-D), the ownership ranges of the pressure DMDA (poisson.c), with
// one halo layer below and two above, as the serial grid's ghost layers (fluid_internal.h).
//
// Rank r of P owns the n_r = N / P (+1 for r < N mod P) cell layers off_r .. off_r + n_r - 1
// and the faces normal to the axis with the same indices (the last rank also the face N). A
// halo exchange gives layer -1 the lower neighbour's layer n - 1 and layers n, n + 1 the upper
// neighbour's layers 0, 1: the values the serial periodic wrap or the neighbouring interior
// cells hold, so the step's stencils read the serial values. Sums over ranks are taken in rank
// order (one value per rank gathered), so a run is deterministic for a given rank count.
#include <stdlib.h>
#include <string.h>

#include "fluid/fluid_internal.h"

#ifdef MS_HAVE_PETSC
#include <petscsys.h>

static MPI_Comm comm(void) { return PETSC_COMM_WORLD; }

ms_status fl_slab_init(ms_fluid* f)
{
    f->gl = f->g;
    memset(&f->sl, 0, sizeof f->sl);
    f->sl.lo_nb = f->sl.hi_nb = -1;
    if (!f->def.distributed || f->def.solver != MS_FLUID_NAVIER_STOKES) return MS_OK;
    MS_TRY(fl_petsc_init());
    int size = 1, rank = 0;
    MPI_Comm_size(comm(), &size);
    MPI_Comm_rank(comm(), &rank);
    if (size < 2) return MS_OK;
    const fl_grid* G = &f->g;
    const int ax = G->dim - 1;
    const int N = G->n[ax];
    if (f->def.turbulence != MS_TURB_LAMINAR)
        return ms_error(MS_ERR_UNSUPPORTED, "numerics.distributed_fluid: the k-epsilon model is not distributed yet (turbulence: laminar, "
                                            "or numerics.distributed_fluid: false)");
    if ((f->def.ibm_method == MS_IBM_GHOST_CELL || f->def.ibm_method == MS_IBM_CUT_CELL) && f->nwalls > 0)
        return ms_error(MS_ERR_UNSUPPORTED, "numerics.distributed_fluid: the %s immersed boundary is not distributed yet "
                                            "(fluid.ibm.method: direct_forcing, or numerics.distributed_fluid: false)",
                        f->def.ibm_method == MS_IBM_CUT_CELL ? "cut-cell" : "ghost-cell");
    if (N < 2 * size)
        return ms_error(MS_ERR_INPUT, "numerics.distributed_fluid: %d ranks need at least %d cells along %c (the grid has %d): "
                                      "use fewer ranks or a finer grid", size, 2 * size, "xyz"[ax], N);
    fl_slab* S = &f->sl;
    S->on = true;
    S->ax = ax;
    S->rank = rank;
    S->size = size;
    const bool per = G->per[ax];
    S->lo_nb = rank > 0 ? rank - 1 : (per ? size - 1 : -1);
    S->hi_nb = rank < size - 1 ? rank + 1 : (per ? 0 : -1);
    S->cnt = ms_alloc(sizeof(int) * (size_t)size);
    S->dsp = ms_alloc(sizeof(int) * (size_t)size);
    S->buf = ms_alloc(sizeof(double) * (size_t)size);
    if (!S->cnt || !S->dsp || !S->buf) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    const ptrdiff_t st = G->st[ax];
    const int g = G->g[ax];
    int off = 0;
    for (int r = 0; r < size; r++) {
        int nr = N / size + (r < N % size);
        // the layers rank r contributes to a gather: its own, and the ghost layers of the faces it holds
        int l0 = r == 0 ? -g : off, l1 = r == size - 1 ? N + 1 + g : off + nr;
        S->cnt[r] = (int)((l1 - l0) * st);
        S->dsp[r] = (int)((l0 + g) * st);
        if (r == rank) {
            fl_grid* L = &f->gl;
            L->n[ax] = nr;
            L->o[ax] = off;
        }
        off += nr;
    }
    fl_grid* L = &f->gl;
    L->sx = L->n[0] + 1 + 2 * L->g[0];
    L->sy = L->n[1] + 1 + 2 * L->g[1];
    L->sz = L->n[2] + 1 + 2 * L->g[2];
    L->size = (size_t)L->sx * (size_t)L->sy * (size_t)L->sz;
    L->st[0] = 1;
    L->st[1] = L->sx;
    L->st[2] = (ptrdiff_t)L->sx * L->sy;
    L->ncells = (int64_t)L->n[0] * L->n[1] * L->n[2];
    S->shift = (ptrdiff_t)L->o[ax] * st;
    S->plane = (size_t)st;
    return MS_OK;
}

void fl_slab_free(ms_fluid* f)
{
    fl_slab* S = &f->sl;
    if (S->cnt) ms_free(S->cnt, 0);
    if (S->dsp) ms_free(S->dsp, 0);
    if (S->buf) ms_free(S->buf, 0);
    S->cnt = S->dsp = NULL;
    S->buf = NULL;
}

void fl_slab_exchange(const ms_fluid* f, double* a)
{
    const fl_slab* S = &f->sl;
    if (!S->on) return;
    const fl_grid* G = &f->gl;
    const int n = G->n[S->ax], g = G->g[S->ax];
    const ptrdiff_t st = G->st[S->ax];
#define LAYER(l) (a + ((ptrdiff_t)(l) + g) * st)
    const int lo = S->lo_nb >= 0 ? S->lo_nb : MPI_PROC_NULL, hi = S->hi_nb >= 0 ? S->hi_nb : MPI_PROC_NULL;
    const int P = (int)S->plane;
    // layers 0, 1 down (the lower neighbour's n, n + 1), layer n - 1 up (the upper one's -1)
    MPI_Sendrecv(LAYER(0), 2 * P, MPI_DOUBLE, lo, 71, LAYER(n), 2 * P, MPI_DOUBLE, hi, 71, comm(), MPI_STATUS_IGNORE);
    MPI_Sendrecv(LAYER(n - 1), P, MPI_DOUBLE, hi, 72, LAYER(-1), P, MPI_DOUBLE, lo, 72, comm(), MPI_STATUS_IGNORE);
#undef LAYER
}

void fl_slab_gather(const ms_fluid* f, double* a)
{
    const fl_slab* S = &f->sl;
    if (!S->on || !a) return;
    MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_DATATYPE_NULL, a, S->cnt, S->dsp, MPI_DOUBLE, comm());
}

void fl_slab_gather_root(const ms_fluid* f, const double* a, double* whole)
{
    const fl_slab* S = &f->sl;
    if (!S->on) return;
    const int g = f->gl.g[S->ax];
    const ptrdiff_t st = f->gl.st[S->ax];
    // the layers this rank contributes (fl_slab_init), in its own index space: from -g on rank 0
    // (the ghost layer below the first face), else from its first layer 0
    const double* send = a + (ptrdiff_t)((S->rank == 0 ? 0 : g)) * st;
    MPI_Gatherv(send, S->cnt[S->rank], MPI_DOUBLE, whole, S->cnt, S->dsp, MPI_DOUBLE, 0, comm());
}

ms_status fl_slab_gather_cells_root(const ms_fluid* f, const double* own, int ncomp, double* whole)
{
    const fl_slab* S = &f->sl;
    if (!S->on) return MS_OK;
    const fl_grid* G = &f->g;
    const int N = G->n[S->ax];
    const int per_layer = ncomp * (S->ax == 2 ? G->n[0] * G->n[1] : G->n[0]);
    int* cnt = ms_alloc(2 * sizeof(int) * (size_t)S->size);
    if (!cnt) return ms_error(MS_ERR_NOMEM, "fluid: out of memory (output)");
    int* dsp = cnt + S->size;
    for (int r = 0, off = 0; r < S->size; r++) {
        const int nr = N / S->size + (r < N % S->size);
        cnt[r] = nr * per_layer;
        dsp[r] = off * per_layer;
        off += nr;
    }
    MPI_Gatherv(own, cnt[S->rank], MPI_DOUBLE, whole, cnt, dsp, MPI_DOUBLE, 0, comm());
    ms_free(cnt, 0);
    return MS_OK;
}

double fl_slab_sum(const ms_fluid* f, double x)
{
    const fl_slab* S = &f->sl;
    if (!S->on) return x;
    MPI_Allgather(&x, 1, MPI_DOUBLE, S->buf, 1, MPI_DOUBLE, comm());
    double s = 0;
    for (int r = 0; r < S->size; r++) s += S->buf[r];
    return s;
}

#else

ms_status fl_slab_init(ms_fluid* f)
{
    f->gl = f->g;
    memset(&f->sl, 0, sizeof f->sl);
    f->sl.lo_nb = f->sl.hi_nb = -1;
    return MS_OK;
}
void fl_slab_free(ms_fluid* f) { (void)f; }
void fl_slab_exchange(const ms_fluid* f, double* a) { (void)f; (void)a; }
void fl_slab_gather(const ms_fluid* f, double* a) { (void)f; (void)a; }
double fl_slab_sum(const ms_fluid* f, double x) { (void)f; return x; }
void fl_slab_gather_root(const ms_fluid* f, const double* a, double* whole) { (void)f; (void)a; (void)whole; }
ms_status fl_slab_gather_cells_root(const ms_fluid* f, const double* own, int ncomp, double* whole)
{
    (void)f; (void)own; (void)ncomp; (void)whole;
    return MS_OK;
}

#endif

