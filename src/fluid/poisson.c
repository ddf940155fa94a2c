// Pressure Poisson equation of the projection step, solved with PETSc [Balay et al., PETSc
// users manual]:
//   -L phi = -b   over all cells (those inside immersed solids included, see ibm.c),
// or, with the cut-cell pressure (fluid.ibm.method: cut_cell), each link weighted by the
// aperture A of the face it crosses (its liquid fraction, ibm.c): A = 0 drops the link (zero
// normal gradient on the immersed surface), cells without an open link get phi = 0, and the
// flux across a cut face is taken at its liquid part's centroid (fl_cc_node: the terms K of the
// faces involved, a symmetric operator that couples diagonal neighbours next to the surface);
// L the 5/7-point Laplacian of the MAC grid, zero normal gradient at walls/slip walls/inlets,
// phi = 0 on outlet faces (ghost = -phi), periodic axes wrapped by the DMDA. Without an outlet
// the operator is singular: its null space (constants) is attached and removed from b.
// Matrix (DMDA AIJ), KSP (CG, unpreconditioned residual norm) and preconditioner (BoomerAMG in
// 2-D, GAMG in 3-D by default) are built once and reused for every solve; options with prefix ms_p_ (case key
// fluid.petsc_options) change them, e.g. "-ms_p_pc_type hypre" or "-ms_p_pc_type mg".
// PETSc is initialised on first use without arguments (no mpirun needed: MPI starts as a
// singleton), with its signal handler off, and finalised at exit. Under mpirun the solve is
// distributed over PETSC_COMM_WORLD (the fluid's other arrays stay replicated: docs/parallel.md);
// with the distributed fluid (fluid_internal.h fl_slab) the DMDA's ownership is the ranks' slabs
// along the last axis, and b and phi are read and written in the slab's index space, without a
// gather.
#include <stdlib.h>
#include <string.h>

#include "core/petsc_init.h"
#include "fluid/fluid_internal.h"

#ifdef MS_HAVE_PETSC
#include <petscdmda.h>
#include <petscksp.h>

struct fl_poisson {
    DM da;
    Mat A;
    Vec x, b;
    KSP ksp;
    MatNullSpace ns;
    bool warned;
    // Under mpirun (PETSC_COMM_WORLD of more than one rank) the fluid's arrays are replicated on
    // every rank but the pressure solve is distributed: each rank fills and assembles the cells
    // it owns in the DMDA, and the solution is gathered back to every rank (natural ordering).
    bool dist;
    bool slab;                       // the distributed fluid: the DMDA's ownership is f->gl's slab, no gather
    PetscInt xs, ys, zs, xm, ym, zm; // the cells this rank owns
    Vec nat, all;                    // natural-ordered solution and its copy on every rank
    VecScatter to_all;
};

bool ms_fluid_have_solver(void) { return true; }

ms_status fl_petsc_init(void) { return core_petsc_init("fluid"); }

#define PCHK(call)                                                                                    \
    do {                                                                                              \
        PetscErrorCode e_ = (call);                                                                   \
        if (e_) return ms_error(MS_ERR_INTERNAL, "fluid: PETSc call %s failed (error %d)", #call, (int)e_); \
    } while (0)

// The cell or face indices (i, j, k) of linear index m (fl_idx inverted).
static void node_ids(const fl_grid* G, size_t m, int id[3])
{
    id[0] = (int)(m % (size_t)G->sx) - G->g[0];
    id[1] = (int)((m / (size_t)G->sx) % (size_t)G->sy) - G->g[1];
    id[2] = (int)(m / ((size_t)G->sx * (size_t)G->sy)) - G->g[2];
}

bool fl_poisson_direct(const ms_fluid* f, int nranks)
{
    // the LU factors of the 5-point operator in nested-dissection order hold O(n log n) entries
    // in 2-D (37 per cell at 128 x 80: 7.5 times the operator; 36 MB at 256 x 256 by that
    // growth); 3-D grids fill far more and keep the AMG
    return nranks == 1 && f->g.dim == 2 && f->g.ncells <= FL_DIRECT_MAX_CELLS && !f->singular;
}

// Cut-cell merging (fl_merge): the entries of a merged cell's row go to its partner's row and
// those of its column to its partner's column (P^T A P, P the prolongation that gives both cells
// the partner's unknown: still symmetric); the merged cell's own row is the identity (b = 0).
static void merged_stencil(const ms_fluid* f, MatStencil* s)
{
    if (!f->merge_to) return;
    const fl_grid* G = &f->g;
    int w[3] = {(int)s->i, (int)s->j, (int)s->k}; // a neighbour across a periodic seam: its cell
    for (int d = 0; d < G->dim; d++)
        if (G->per[d]) w[d] = (w[d] + G->n[d]) % G->n[d];
    const size_t m = fl_idx(G, w[0], w[1], w[2]), t = f->merge_to[m];
    if (t == m) return;
    int id[3];
    node_ids(G, t, id);
    s->i = id[0];
    s->j = id[1];
    s->k = id[2];
}

static PetscErrorCode set_values(const ms_fluid* f, Mat A, MatStencil row, int nc, MatStencil* col, const PetscScalar* val)
{
    merged_stencil(f, &row);
    for (int q = 0; q < nc; q++) merged_stencil(f, &col[q]);
    return MatSetValuesStencil(A, 1, &row, nc, col, val, ADD_VALUES);
}

static ms_status assemble(ms_fluid* f, fl_poisson* P)
{
    const fl_grid* G = &f->g;
    const int dim = G->dim;
    double* const* ap = f->aper; // cut cell: the face apertures weight the links (NULL: all 1)
    double ih2[3];
    for (int d = 0; d < 3; d++) ih2[d] = 1.0 / (G->h[d] * G->h[d]);
    for (int k = (int)P->zs; k < (int)(P->zs + P->zm); k++)
        for (int j = (int)P->ys; j < (int)(P->ys + P->ym); j++)
            for (int i = (int)P->xs; i < (int)(P->xs + P->xm); i++) {
                MatStencil row = {.k = k, .j = j, .i = i, .c = 0};
                MatStencil col[7];
                PetscScalar val[7];
                int nc = 1;
                double diag = 0;
                bool open = false;
                int id[3] = {i, j, k};
                const size_t m = fl_idx(G, i, j, k);
                for (int d = 0; d < dim; d++)
                    for (int s = -1; s <= 1; s += 2) {
                        int q = id[d] + s;
                        bool inside = G->per[d] || (q >= 0 && q < G->n[d]);
                        // the face between this cell and the neighbour: m (s < 0) or m + st (s > 0)
                        const double w = ap[0] ? ap[d][m + (size_t)(s > 0 ? G->st[d] : 0)] : 1.0;
                        if (w == 0) continue; // closed by a solid: zero normal gradient
                        open = true;
                        // cut cell: an involved face of the centroid-located flux (its terms below)
                        if (f->ccmark[d] && f->ccmark[d][m + (size_t)(s > 0 ? G->st[d] : 0)]) continue;
                        if (inside) {
                            int nid[3] = {i, j, k};
                            nid[d] = q;
                            col[nc] = (MatStencil){.k = nid[2], .j = nid[1], .i = nid[0], .c = 0};
                            val[nc] = -w * ih2[d];
                            nc++;
                            diag += w * ih2[d];
                        } else if (f->def.bc[2 * d + (s > 0)].type == MS_BC_OUTLET) {
                            diag += 2.0 * w * ih2[d];
                        }
                    }
                if (!open) diag = 1; // a cell closed off by solids (cut cell): phi = 0, its b is 0
                col[0] = row;
                val[0] = diag;
                // ADD: on a periodic axis of 2 cells both neighbours are the same cell
                PCHK(set_values(f, P->A, row, nc, col, val));
            }
    // cut cell: the centroid-located flux across the involved faces f (ibm.c centroids_build),
    // sum_g K_fg (phi(g) - phi(g - st)) / h^2, added to the rows of the two cells of f:
    // -L: row hi(f) = f gets +K at hi(g), -K at lo(g); row lo(f) = f - st the opposite
    for (int c = 0; c < dim; c++)
        for (size_t q = 0; q < f->ncck[c]; q++) {
            const fl_cc_link* L = &f->cck[c][q];
            int fid[3], gid[3];
            node_ids(G, L->f, fid);
            node_ids(G, L->g, gid);
            for (int side = 0; side < 2; side++) { // 0: the cell above f (hi), 1: below (lo)
                int rid[3] = {fid[0], fid[1], fid[2]};
                if (side) rid[c]--;
                if (rid[0] < P->xs || rid[0] >= P->xs + P->xm || rid[1] < P->ys || rid[1] >= P->ys + P->ym ||
                    rid[2] < P->zs || rid[2] >= P->zs + P->zm) continue;
                const double sg = side ? -1.0 : 1.0;
                MatStencil row = {.k = rid[2], .j = rid[1], .i = rid[0], .c = 0}, col[2];
                col[0] = (MatStencil){.k = gid[2], .j = gid[1], .i = gid[0], .c = 0};
                gid[c]--;
                col[1] = (MatStencil){.k = gid[2], .j = gid[1], .i = gid[0], .c = 0};
                gid[c]++;
                PetscScalar val[2] = {sg * L->k * ih2[c], -sg * L->k * ih2[c]};
                PCHK(set_values(f, P->A, row, 2, col, val));
            }
        }
    for (size_t q = 0; q < f->nmerge; q++) { // the merged cells' own rows: phi = 0 (set to the partner's after the solve)
        int id[3];
        node_ids(G, f->merge[q].s, id);
        MatStencil row = {.k = id[2], .j = id[1], .i = id[0], .c = 0};
        PetscScalar one = 1.0;
        PCHK(MatSetValuesStencil(P->A, 1, &row, 1, &row, &one, ADD_VALUES));
    }
    PCHK(MatAssemblyBegin(P->A, MAT_FINAL_ASSEMBLY));
    PCHK(MatAssemblyEnd(P->A, MAT_FINAL_ASSEMBLY));
    return MS_OK;
}

ms_status fl_poisson_create(ms_fluid* f)
{
    MS_TRY(fl_petsc_init());
    const fl_grid* G = &f->g;
    fl_poisson* P = ms_calloc(1, sizeof *P);
    if (!P) return ms_error(MS_ERR_NOMEM, "out of memory");
    f->ps = P;
    if (f->def.petsc_options[0]) PCHK(PetscOptionsInsertString(NULL, f->def.petsc_options));
    DMBoundaryType bt[3];
    for (int d = 0; d < 3; d++) bt[d] = G->per[d] && G->n[d] > 1 ? DM_BOUNDARY_PERIODIC : DM_BOUNDARY_NONE;
    PetscMPIInt nranks = 1;
    MPI_Comm_size(PETSC_COMM_WORLD, &nranks);
    P->dist = nranks > 1;
    P->slab = f->sl.on;
    MPI_Comm comm = P->dist ? PETSC_COMM_WORLD : PETSC_COMM_SELF;
    // the distributed fluid: one rank across the other axes, the slabs' sizes along the last
    PetscInt* own = NULL;
    if (P->slab) {
        own = ms_alloc(sizeof(PetscInt) * (size_t)nranks);
        if (!own) return ms_error(MS_ERR_NOMEM, "out of memory");
        const int N = G->n[f->sl.ax];
        for (int r = 0; r < nranks; r++) own[r] = N / nranks + (r < N % nranks);
    }
    const PetscInt one = P->slab ? 1 : PETSC_DECIDE, all = P->slab ? nranks : PETSC_DECIDE;
    if (f->merge_to && (P->dist || P->slab))
        return ms_error(MS_ERR_INPUT, "fluid.ibm.merge_cells: true runs on one rank only (a merged cell's matrix entries reach two cells, "
                        "beyond the distributed pressure solve's stencil); run without mpirun or set fluid.ibm.merge_cells: false");
    PetscErrorCode e;
    // the centroid-located cut-cell flux couples cells diagonally next to the surface (ibm.c):
    // on one rank those entries are added to the star stencil's matrix at its assembly (once;
    // the box pattern's zeros cost the AMG); distributed, the box stencil (its ghost corners)
    bool box = false;
    for (int c = 0; c < 3; c++) box = box || f->ncck[c] > 0;
    const DMDAStencilType stype = box && P->dist ? DMDA_STENCIL_BOX : DMDA_STENCIL_STAR;
    if (G->dim == 2)
        e = DMDACreate2d(comm, bt[0], bt[1], stype, G->n[0], G->n[1], one, all, 1, 1, NULL, own, &P->da);
    else
        e = DMDACreate3d(comm, bt[0], bt[1], bt[2], stype, G->n[0], G->n[1], G->n[2], one, one, all, 1, 1, NULL, NULL,
                         own, &P->da);
    if (own) ms_free(own, 0);
    PCHK(e);
    PCHK(DMSetUp(P->da));
    PCHK(DMDAGetCorners(P->da, &P->xs, &P->ys, &P->zs, &P->xm, &P->ym, &P->zm));
    if (G->dim == 2) { P->zs = 0; P->zm = 1; }
    if (P->slab) {
        const PetscInt s0 = G->dim == 2 ? P->ys : P->zs, sm = G->dim == 2 ? P->ym : P->zm;
        if (s0 != f->gl.o[f->sl.ax] || sm != f->gl.n[f->sl.ax] || P->xm != G->n[0] || (G->dim == 3 && P->ym != G->n[1]))
            return ms_error(MS_ERR_INTERNAL, "fluid: the pressure grid's ownership is not the rank's slab");
    }
    PCHK(DMCreateMatrix(P->da, &P->A));
    if ((box || f->merge_to) && !P->dist) PCHK(MatSetOption(P->A, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE));
    MS_TRY(assemble(f, P));
    if (P->dist && !P->slab) {
        PCHK(DMDACreateNaturalVector(P->da, &P->nat));
        PCHK(VecScatterCreateToAll(P->nat, &P->to_all, &P->all));
    }
    PCHK(DMCreateGlobalVector(P->da, &P->x));
    PCHK(VecDuplicate(P->x, &P->b));
    if (f->singular && f->cell_open) {
        // cut cell: the null space is the constant over the open cells (closed cells are decoupled)
        Vec z;
        PetscScalar* zz;
        PetscReal zn;
        PCHK(VecDuplicate(P->x, &z));
        PCHK(VecGetArray(z, &zz));
        size_t q = 0;
        for (int k = (int)P->zs; k < (int)(P->zs + P->zm); k++)
            for (int j = (int)P->ys; j < (int)(P->ys + P->ym); j++)
                for (int i = (int)P->xs; i < (int)(P->xs + P->xm); i++, q++) {
                    const size_t m = fl_idx(G, i, j, k);
                    zz[q] = f->cell_open[m] && (!f->merge_to || f->merge_to[m] == m) ? 1.0 : 0.0; // (merged cells: decoupled)
                }
        PCHK(VecRestoreArray(z, &zz));
        PCHK(VecNormalize(z, &zn));
        PCHK(MatNullSpaceCreate(comm, PETSC_FALSE, 1, &z, &P->ns));
        PCHK(VecDestroy(&z));
        PCHK(MatSetNullSpace(P->A, P->ns));
    } else if (f->singular) {
        PCHK(MatNullSpaceCreate(comm, PETSC_TRUE, 0, NULL, &P->ns));
        PCHK(MatSetNullSpace(P->A, P->ns));
    }
    PCHK(KSPCreate(comm, &P->ksp));
    PCHK(KSPSetOptionsPrefix(P->ksp, "ms_p_"));
    PCHK(KSPSetOperators(P->ksp, P->A, P->A));
    PCHK(KSPSetType(P->ksp, KSPCG));
    PCHK(KSPSetNormType(P->ksp, KSP_NORM_UNPRECONDITIONED));
    PC pc;
    PCHK(KSPGetPC(P->ksp, &pc));
    // default preconditioner, measured on these grids (bench/README.md, "fluid"): hypre BoomerAMG
    // in 2-D (about half the time of GAMG), PETSc's GAMG in 3-D (about a third of BoomerAMG's
    // time with default settings); GAMG when PETSc was built without hypre. A 2-D grid of at
    // most FL_DIRECT_MAX_CELLS cells on one rank with an outlet (a regular operator) gets a
    // sparse LU factorisation instead (PETSc's own, nested-dissection ordering), computed once
    // here since the operator never changes: every solve is then a forward and a backward
    // substitution, and CG stops after one iteration at round-off (docs/fluid.md "Pressure
    // solver"; bench/README.md "Small cases on both cores (branch smallcase)": 3-8x less time
    // in the pressure solve of the default case and of the 128 x 80 grid).
    PetscBool hypre = PETSC_FALSE;
    PCHK(PetscHasExternalPackage("hypre", &hypre));
    if (fl_poisson_direct(f, nranks)) {
        PCHK(PCSetType(pc, PCLU));
        PCHK(PCFactorSetMatOrderingType(pc, MATORDERINGND));
        PCHK(PCFactorSetFill(pc, 8.0)); // the fill measured at 128 x 80 (7.5): one allocation
    } else if (hypre && G->dim == 2) {
        PCHK(PCSetType(pc, PCHYPRE));
        PCHK(PCHYPRESetType(pc, "boomeramg"));
    } else {
        PCHK(PCSetType(pc, PCGAMG));
    }
    PCHK(KSPSetTolerances(P->ksp, f->def.pressure_tol, 1e-300, 1e10, f->def.pressure_max_iter));
    PCHK(KSPSetInitialGuessNonzero(P->ksp, PETSC_TRUE));
    PCHK(KSPSetFromOptions(P->ksp));
    PCHK(KSPSetUp(P->ksp));
    return MS_OK;
}

ms_status fl_poisson_solve(ms_fluid* f, const double* b, double* phi, int* its, double* res)
{
    fl_poisson* P = f->ps;
    const fl_grid* G = &f->gl; // b and phi: the slab's index space (the whole grid unless distributed)
    PetscScalar *xb, *xx;
    PCHK(VecGetArray(P->b, &xb));
    PCHK(VecGetArray(P->x, &xx));
    size_t q = 0; // the owned cells (all of them on one rank), x fastest, as the DMDA stores them
    for (int k = (int)P->zs; k < (int)(P->zs + P->zm); k++)
        for (int j = (int)P->ys; j < (int)(P->ys + P->ym); j++) {
            size_t m = fl_idx(G, 0, j - G->o[1], k - G->o[2]);
            for (int i = (int)P->xs; i < (int)(P->xs + P->xm); i++, q++) {
                xb[q] = -b[m + (size_t)i];
                xx[q] = phi[m + (size_t)i];
            }
        }
    // cut-cell merging (one rank: q = the cell's natural index): the merged cell's b goes to its partner's row
    for (size_t e = 0; e < f->nmerge; e++) {
        int is[3], im[3];
        node_ids(G, f->merge[e].s, is);
        node_ids(G, f->merge[e].m, im);
        const size_t qs = (size_t)is[0] + (size_t)G->n[0] * ((size_t)is[1] + (size_t)G->n[1] * (size_t)is[2]);
        const size_t qm = (size_t)im[0] + (size_t)G->n[0] * ((size_t)im[1] + (size_t)G->n[1] * (size_t)im[2]);
        xb[qm] += xb[qs];
        xb[qs] = 0;
    }
    PCHK(VecRestoreArray(P->b, &xb));
    PCHK(VecRestoreArray(P->x, &xx));
    PetscReal bn = 0;
    PCHK(VecNorm(P->b, NORM_2, &bn));
    if (P->ns) PCHK(MatNullSpaceRemove(P->ns, P->b));
    if (bn == 0) { // nothing to correct
        memset(phi, 0, sizeof(double) * fl_sweep_size(f));
        *its = 0;
        *res = 0;
        return MS_OK;
    }
    PCHK(KSPSolve(P->ksp, P->b, P->x));
    KSPConvergedReason reason;
    PetscInt it;
    PetscReal rn, b2;
    PCHK(KSPGetConvergedReason(P->ksp, &reason));
    PCHK(KSPGetIterationNumber(P->ksp, &it));
    PCHK(KSPGetResidualNorm(P->ksp, &rn));
    PCHK(VecNorm(P->b, NORM_2, &b2));
    *its = (int)it;
    *res = b2 > 0 ? rn / b2 : 0;
    if (reason < 0) {
        if (*res < 1e3 * f->def.pressure_tol && reason == KSP_DIVERGED_ITS) {
            if (!P->warned) ms_log(MS_LOG_WARN, "fluid: the pressure solve stopped at %d iterations with relative residual %.2e "
                                                "(tolerance %.1e); going on (warned once)", (int)it, *res, f->def.pressure_tol);
            P->warned = true;
        } else {
            return ms_error(MS_ERR_NOT_CONVERGED, "fluid: the pressure solve failed at t = %.6g s (PETSc reason %d, %d iterations, "
                            "relative residual %.2e)", f->t, (int)reason, (int)it, *res);
        }
    }
    if (P->slab) { // the slab's own cells
        PCHK(VecGetArray(P->x, &xx));
        q = 0;
        for (int k = (int)P->zs; k < (int)(P->zs + P->zm); k++)
            for (int j = (int)P->ys; j < (int)(P->ys + P->ym); j++) {
                size_t m = fl_idx(G, 0, j - G->o[1], k - G->o[2]);
                for (int i = (int)P->xs; i < (int)(P->xs + P->xm); i++, q++) phi[m + (size_t)i] = xx[q];
            }
        PCHK(VecRestoreArray(P->x, &xx));
        return MS_OK;
    }
    Vec full = P->x; // one rank: all cells; several: gathered in natural order (x fastest)
    if (P->dist) {
        PCHK(DMDAGlobalToNaturalBegin(P->da, P->x, INSERT_VALUES, P->nat));
        PCHK(DMDAGlobalToNaturalEnd(P->da, P->x, INSERT_VALUES, P->nat));
        PCHK(VecScatterBegin(P->to_all, P->nat, P->all, INSERT_VALUES, SCATTER_FORWARD));
        PCHK(VecScatterEnd(P->to_all, P->nat, P->all, INSERT_VALUES, SCATTER_FORWARD));
        full = P->all;
    }
    PCHK(VecGetArray(full, &xx));
    q = 0;
    for (int k = 0; k < G->n[2]; k++)
        for (int j = 0; j < G->n[1]; j++) {
            size_t m = fl_idx(G, 0, j, k);
            for (int i = 0; i < G->n[0]; i++, q++) phi[m + (size_t)i] = xx[q];
        }
    PCHK(VecRestoreArray(full, &xx));
    for (size_t e = 0; e < f->nmerge; e++) phi[f->merge[e].s] = phi[f->merge[e].m];
    return MS_OK;
}

void fl_poisson_destroy(fl_poisson** pp)
{
    fl_poisson* P = *pp;
    if (!P) return;
    PetscBool fin = PETSC_FALSE;
    PetscFinalized(&fin);
    if (!fin) {
        KSPDestroy(&P->ksp);
        if (P->ns) MatNullSpaceDestroy(&P->ns);
        VecDestroy(&P->x);
        VecDestroy(&P->b);
        if (P->dist && !P->slab) { VecScatterDestroy(&P->to_all); VecDestroy(&P->all); VecDestroy(&P->nat); }
        MatDestroy(&P->A);
        DMDestroy(&P->da);
    }
    ms_free(P, sizeof *P);
    *pp = NULL;
}

#else // no PETSc: analytic flows and the coupling only

bool ms_fluid_have_solver(void) { return false; }
bool fl_poisson_direct(const ms_fluid* f, int nranks)
{
    (void)f; (void)nranks;
    return false;
}
ms_status fl_petsc_init(void) { return MS_ERR_UNSUPPORTED; }
ms_status fl_poisson_create(ms_fluid* f)
{
    (void)f;
    return ms_error(MS_ERR_UNSUPPORTED, "fluid: this build of magsep has no Navier-Stokes solver (PETSc was not found at "
                                        "configure time); use fluid.solver: analytic, or install petsc-dev and rebuild");
}
ms_status fl_poisson_solve(ms_fluid* f, const double* b, double* phi, int* its, double* res)
{
    (void)f; (void)b; (void)phi; (void)its; (void)res;
    return MS_ERR_UNSUPPORTED;
}
void fl_poisson_destroy(fl_poisson** pp) { *pp = NULL; }
#endif
