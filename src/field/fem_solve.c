// FEM magnetostatics driver: mesh (gmsh), assemble, solve with PETSc KSP, Picard/Newton loop.
//
// Nonlinear iteration (fem_assemble.c for the residual R and the matrices):
//   psi_0 = psi0 on the whole mesh (the applied potential -H0.x, Dirichlet data on the boundary)
//   repeat:  A_k dpsi = -R(psi_k)      A_k = secant matrix (Picard) or tangent (Newton)
//            psi_{k+1} = psi_k + alpha dpsi   (alpha = 1; Newton halves alpha until the convex
//                                              co-energy Phi (grad Phi = R) decreases enough:
//                                              Armijo backtracking, at most 12 halvings)
//   until |R(psi_k)| <= nl_rtol |R(psi_0)| (or below the round-off level of R's terms).
// A linear problem takes one step. Each linear solve: KSP (cg by default) with PC (gamg), rtol on
// the unpreconditioned residual for cg; a KSP that diverges or reaches its iteration limit is an
// error (MS_ERR_NOT_CONVERGED) with the reason and residuals in the message.
// PETSc is initialised lazily (PetscInitializeNoArguments, only if nobody did it before: the
// fluid module may have) and finalised at exit if this module initialised it.
#include "fem_internal.h"
#include "core/petsc_init.h"

#include <math.h>
#include <petscksp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

bool ms_fem_available(void) { return true; }

static ms_status petsc_init(void) { return core_petsc_init("fem"); }

// A PETSc call whose error code makes the step return MS_ERR_INTERNAL naming the call.
#define PTRY(call)                                                                                  \
    do {                                                                                            \
        PetscErrorCode e_ = (call);                                                                 \
        if (e_) return ms_error(MS_ERR_INTERNAL, "fem: PETSc call %s failed (error %d)", #call, (int)e_); \
    } while (0)

static void result_free_partial(ms_fem_result* r) { ms_fem_result_destroy(&r); }

// Remove the options named in an options string ("-name [value] ...") from PETSc's database.
static void clear_options(const char* s)
{
    char buf[sizeof ((ms_fem_solver_def*)0)->petsc_options];
    snprintf(buf, sizeof buf, "%s", s);
    for (char* t = strtok(buf, " \t\n"); t; t = strtok(NULL, " \t\n")) {
        if (t[0] != '-' || !t[1] || (t[1] >= '0' && t[1] <= '9') || t[1] == '.') continue; // a value
        PetscOptionsClearValue(NULL, t);
    }
}

static bool any_nonlinear(const fem_law* laws, int n)
{
    for (int i = 0; i < n; i++)
        if (laws[i].nonlinear) return true;
    return false;
}

// ---- the solve, step by step ------------------------------------------------------------------
// fem_solve_ex runs the steps below in order on one shared state (solver_free releases it).

typedef struct fem_solver {
    const ms_fem_def* d;
    ms_fem_result* r;
    ms_fem_stats* T;
    fem_system S;
    Mat A;
    KSP ksp;
    Vec vb, vx;                     // wrap Rv and dpsi (this rank's slices under mpirun)
    double *Rv, *dpsi, *psi_save;   // residual / right-hand side, update, psi before the update
    PetscInt *rp, *cp;              // CSR of this rank's rows, or a PetscInt copy of the whole
    int *counts, *displs;           // rows of every rank, for the gather of the update
    bool dist;                      // linear solves distributed over PETSC_COMM_WORLD
    MPI_Comm comm;
    int64_t n, row0, off;           // free nodes; first row and first CSR entry of this rank
    PetscInt nloc;                  // rows of this rank
    bool opts_inserted, set_ksp_levels, set_pc_levels;
    bool nonlin, newton;
    bool reuse_pc;                  // keep the preconditioner of an earlier matrix
    int kits_fresh;                 // Krylov iterations of the first solve with that preconditioner
    double r0, rn;                  // initial and current residual norms
} fem_solver;

// The result, with its own copy of the body list (the materials stay with the caller).
static ms_status solve_result_new(const ms_fem_def* d, ms_fem_result** out)
{
    ms_fem_result* r = ms_calloc(1, sizeof *r);
    if (!r) return ms_error(MS_ERR_NOMEM, "fem: out of memory");
    r->def = *d;
    r->def.materials = NULL;
    r->def.nmaterials = 0;
    r->def.bodies = NULL;
    if (d->nbodies > 0) {
        ms_fem_body* b = ms_alloc(sizeof(ms_fem_body) * (size_t)d->nbodies);
        if (!b) { result_free_partial(r); return ms_error(MS_ERR_NOMEM, "fem: out of memory"); }
        memcpy(b, d->bodies, sizeof(ms_fem_body) * (size_t)d->nbodies);
        r->def.bodies = b;
    }
    *out = r;
    return MS_OK;
}

// Primitives, material laws, mesh, the assembled system's structure and the current sources.
static ms_status solve_prepare(fem_solver* c, fem_bc_fn bc, void* bcctx)
{
    const ms_fem_def* d = c->d;
    ms_fem_result* r = c->r;
    ms_fem_stats* T = c->T;
    MS_TRY(fem_expand_bodies(d, &r->prims, &r->nprims));
    MS_TRY(fem_laws_make(d, &r->laws, &r->nregions));

    double t0 = ms_wtime();
    ms_status st = fem_mesh_build(d, r->prims, r->nprims, &r->mesh);
    T->t_mesh = ms_wtime() - t0;
    if (st != MS_OK) return st;
    T->nodes = r->mesh.nnodes;
    T->elements = r->mesh.nelem;

    t0 = ms_wtime();
    st = fem_system_build(d, &r->mesh, bc, bcctx, &c->S);
    T->t_assembly += ms_wtime() - t0;
    if (st != MS_OK) return st;
    // current sources (docs/fem.md 1b): 2D conductors -> vector potential; 3D coils -> reduced potential
    r->vecpot = c->S.vecpot;
    MS_TRY(fem_coils_make(d, &r->coils, &r->ncoils));
    c->S.coils = r->coils;
    c->S.ncoils = r->ncoils;
    T->dofs = c->S.n;
    T->nnz = c->S.nnz;
    if (c->S.n == 0) return ms_error(MS_ERR_INPUT, "fem: the mesh has no free nodes (mesh too coarse?)");
    return petsc_init();
}

// Work vectors and the rows of this rank. Under mpirun (PETSC_COMM_WORLD of several ranks) every
// rank meshes and assembles the same system (replicated, deterministic) and the linear solves are
// distributed: rank r owns the rows [n r / P, n (r + 1) / P) of an MPI AIJ matrix and the same
// slices of the vectors, and the update is gathered back to every rank after each solve.
static ms_status solve_layout(fem_solver* c)
{
    const fem_system* S = &c->S;
    const int64_t n = S->n;
    c->n = n;
    c->Rv = ms_alloc(sizeof(double) * (size_t)n);
    c->dpsi = ms_alloc(sizeof(double) * (size_t)n);
    c->psi_save = ms_alloc(sizeof(double) * (size_t)c->r->mesh.nnodes);
    if (!c->Rv || !c->dpsi || !c->psi_save) return ms_error(MS_ERR_NOMEM, "fem: out of memory");
    PetscMPIInt nranks = 1, rank = 0;
    MPI_Comm_size(PETSC_COMM_WORLD, &nranks);
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
    c->dist = nranks > 1;
    c->comm = c->dist ? PETSC_COMM_WORLD : PETSC_COMM_SELF;
    const int64_t row0 = c->dist ? n * rank / nranks : 0, row1 = c->dist ? n * (rank + 1) / nranks : n;
    const PetscInt nloc = (PetscInt)(row1 - row0);
    const int64_t off = S->rowptr[row0];
    c->row0 = row0;
    c->nloc = nloc;
    c->off = off;
    if (c->dist) {
        c->counts = ms_alloc(sizeof(int) * (size_t)nranks);
        c->displs = ms_alloc(sizeof(int) * (size_t)nranks);
        c->rp = ms_alloc(sizeof(PetscInt) * ((size_t)nloc + 1));
        c->cp = ms_alloc(sizeof(PetscInt) * (size_t)(S->rowptr[row1] - off + 1));
        if (!c->counts || !c->displs || !c->rp || !c->cp) return ms_error(MS_ERR_NOMEM, "fem: out of memory");
        for (int q = 0; q < nranks; q++) {
            c->displs[q] = (int)(n * q / nranks);
            c->counts[q] = (int)(n * (q + 1) / nranks) - c->displs[q];
        }
        for (PetscInt i = 0; i <= nloc; i++) c->rp[i] = (PetscInt)(S->rowptr[row0 + i] - off);
        for (int64_t i = off; i < S->rowptr[row1]; i++) c->cp[i - off] = S->col[i];
    } else if (sizeof(PetscInt) != sizeof(int32_t)) {
        c->rp = ms_alloc(sizeof(PetscInt) * ((size_t)n + 1));
        c->cp = ms_alloc(sizeof(PetscInt) * (size_t)S->nnz);
        if (!c->rp || !c->cp) return ms_error(MS_ERR_NOMEM, "fem: out of memory");
        for (int64_t i = 0; i <= n; i++) c->rp[i] = S->rowptr[i];
        for (int64_t i = 0; i < S->nnz; i++) c->cp[i] = S->col[i];
    }
    return MS_OK;
}

// The PETSc matrix and vectors, wrapped around our arrays (no copy).
static ms_status solve_make_matrix(fem_solver* c)
{
    const fem_system* S = &c->S;
    const int64_t n = c->n, off = c->off;
    const PetscInt nloc = c->nloc;
    PetscInt *rp = c->rp, *cp = c->cp;
    double *Rv = c->Rv, *dpsi = c->dpsi;
    const int64_t row0 = c->row0;
    MPI_Comm comm = c->comm;
    if (c->dist)
        PTRY(MatCreateMPIAIJWithArrays(comm, nloc, nloc, (PetscInt)n, (PetscInt)n, rp, cp, S->val + off, &c->A));
    else if (sizeof(PetscInt) == sizeof(int32_t))
        PTRY(MatCreateSeqAIJWithArrays(PETSC_COMM_SELF, (PetscInt)n, (PetscInt)n, (PetscInt*)S->rowptr, (PetscInt*)S->col, S->val, &c->A));
    else
        PTRY(MatCreateSeqAIJWithArrays(PETSC_COMM_SELF, (PetscInt)n, (PetscInt)n, rp, cp, S->val, &c->A));
    Mat A = c->A;
    PTRY(MatSetOption(A, MAT_SYMMETRIC, PETSC_TRUE));
    PTRY(MatSetOption(A, MAT_SPD, PETSC_TRUE));
    if (c->dist) {
        PTRY(VecCreateMPIWithArray(comm, 1, nloc, (PetscInt)n, Rv + row0, &c->vb));
        PTRY(VecCreateMPIWithArray(comm, 1, nloc, (PetscInt)n, dpsi + row0, &c->vx));
    } else {
        PTRY(VecCreateSeqWithArray(PETSC_COMM_SELF, 1, (PetscInt)n, Rv, &c->vb));
        PTRY(VecCreateSeqWithArray(PETSC_COMM_SELF, 1, (PetscInt)n, dpsi, &c->vx));
    }
    return MS_OK;
}

// The Krylov solver: type, preconditioner, tolerances, then the user's petsc_options.
static ms_status solve_make_ksp(fem_solver* c)
{
    const ms_fem_def* d = c->d;
    PTRY(KSPCreate(c->comm, &c->ksp));
    KSP ksp = c->ksp;
    PTRY(KSPSetOptionsPrefix(ksp, "fem_"));
    PTRY(KSPSetType(ksp, d->solver.ksp));
    {
        PC pc;
        PTRY(KSPGetPC(ksp, &pc));
        PTRY(PCSetType(pc, d->solver.pc));
    }
    if (!strcmp(d->solver.ksp, "cg")) PTRY(KSPSetNormType(ksp, KSP_NORM_UNPRECONDITIONED));
    PTRY(KSPSetTolerances(ksp, d->solver.rtol, 0.0, PETSC_DEFAULT, d->solver.max_iterations));
    if (d->solver.petsc_options[0]) {
        PetscErrorCode e = PetscOptionsInsertString(NULL, d->solver.petsc_options);
        c->opts_inserted = true;
        if (e) return ms_error(MS_ERR_INPUT, "fem: petsc_options '%s' could not be parsed", d->solver.petsc_options);
    }
    if (!strcmp(d->solver.pc, "gamg")) {
        // GAMG level smoothers: SOR (symmetric) instead of Chebyshev/Jacobi, whose eigenvalue
        // estimates fail on the anisotropic Newton tangent of saturated materials
        // (DIVERGED_INDEFINITE_PC); about as fast for the linear problems
        PetscBool set = PETSC_FALSE;
        PetscOptionsHasName(NULL, NULL, "-fem_mg_levels_ksp_type", &set);
        if (!set) { PetscOptionsSetValue(NULL, "-fem_mg_levels_ksp_type", "richardson"); c->set_ksp_levels = true; }
        PetscOptionsHasName(NULL, NULL, "-fem_mg_levels_pc_type", &set);
        if (!set) { PetscOptionsSetValue(NULL, "-fem_mg_levels_pc_type", "sor"); c->set_pc_levels = true; }
    }
    PTRY(KSPSetFromOptions(ksp));
    return MS_OK;
}

// The Mat and Vecs wrap our arrays: tell PETSc that their values changed (this also invalidates
// cached norms and makes the KSP rebuild its preconditioner).
static ms_status solve_mark_changed(const fem_solver* c)
{
    const int64_t n = c->n;
    const PetscInt nloc = c->nloc;
    PetscInt *rp = c->rp, *cp = c->cp;
    Mat A = c->A;
    Vec vb = c->vb, vx = c->vx;
    PetscScalar* pa;
    if (c->dist) PTRY(MatUpdateMPIAIJWithArrays(A, nloc, nloc, (PetscInt)n, (PetscInt)n, rp, cp, c->S.val + c->off));
    else {
        PTRY(MatSeqAIJGetArray(A, &pa));
        PTRY(MatSeqAIJRestoreArray(A, &pa));
    }
    PTRY(VecGetArray(vb, &pa));
    PTRY(VecRestoreArray(vb, &pa));
    PTRY(VecGetArray(vx, &pa));
    PTRY(VecRestoreArray(vx, &pa));
    return MS_OK;
}

// One linear solve A_k dpsi = Rv (Rv holds -R(psi_k)) for nonlinear iteration it. A failed solve
// is retried with a fresh preconditioner, then (Newton) with the secant matrix: *tangent says
// which matrix gave dpsi, *kits_out the Krylov iterations of the last try.
static ms_status solve_linear_step(fem_solver* c, int it, bool* tangent, PetscInt* kits_out)
{
    const ms_fem_def* d = c->d;
    ms_fem_result* r = c->r;
    ms_fem_stats* T = c->T;
    KSP ksp = c->ksp;
    Mat A = c->A;
    for (;;) {
        double t0 = ms_wtime();
        ms_status st = fem_assemble(d, &r->mesh, r->laws, &c->S, true, *tangent, NULL, NULL);
        T->t_assembly += ms_wtime() - t0;
        if (st != MS_OK) return st;
        MS_TRY(solve_mark_changed(c));
        PTRY(KSPSetOperators(ksp, A, A));
        // nonlinear iterations keep the preconditioner of an earlier matrix while the Krylov
        // iteration count stays within twice that of its first solve (rebuilt on failure)
        PTRY(KSPSetReusePreconditioner(ksp, c->reuse_pc ? PETSC_TRUE : PETSC_FALSE));
        t0 = ms_wtime();
        PetscErrorCode ke = KSPSetUp(ksp);
        double t1 = ms_wtime();
        if (!ke) ke = KSPSolve(ksp, c->vb, c->vx);
        T->t_solve += ms_wtime() - t0;
        T->t_pc_setup += t1 - t0;
        if (ke) return ms_error(MS_ERR_INTERNAL, "fem: KSPSolve failed (PETSc error %d)", (int)ke);
        KSPConvergedReason reason;
        PetscReal kres;
        PetscInt kits = 0;
        PTRY(KSPGetConvergedReason(ksp, &reason));
        PTRY(KSPGetIterationNumber(ksp, &kits));
        *kits_out = kits;
        PTRY(KSPGetResidualNorm(ksp, &kres));
        T->linear_iterations += (int)kits;
        T->linear_solves++;
        T->ksp_residual = kres;
        if (reason >= 0) {
            if (c->dist) // every rank needs the whole update
                MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_DATATYPE_NULL, c->dpsi, c->counts, c->displs, MPI_DOUBLE, c->comm);
            if (!c->reuse_pc) c->kits_fresh = (int)kits;
            c->reuse_pc = c->nonlin && (int)kits <= 2 * c->kits_fresh + 5;
            return MS_OK;
        }
        const char* rs = "unknown";
        KSPGetConvergedReasonString(ksp, &rs);
        if (c->reuse_pc) { c->reuse_pc = false; continue; } // retry with a fresh preconditioner
        if (*tangent) {
            // the tangent of a strongly saturated material is very anisotropic (mu_r I against
            // db/dh along H): when the preconditioner fails on it, take a secant step instead
            ms_log(MS_LOG_DEBUG, "fem: Newton step %d: %s (%s) after %d iterations: secant step instead", it, rs,
                   d->solver.pc, (int)kits);
            T->secant_steps++;
            *tangent = false;
            continue;
        }
        double bn = 0;
        for (int64_t i = 0; i < c->n; i++) bn += c->Rv[i] * c->Rv[i];
        return ms_error(MS_ERR_NOT_CONVERGED,
                        "fem: linear solve (%s + %s) did not converge: %s after %d iterations, residual %.3e of %.3e "
                        "(rtol %.1e)%s",
                        d->solver.ksp, d->solver.pc, rs, (int)kits, (double)kres, sqrt(bn), d->solver.rtol,
                        c->nonlin ? (c->newton ? " in a Newton step" : " in a Picard step") : "");
    }
}

// psi_{k+1} = psi_k + alpha dpsi on the free nodes, with R(psi_{k+1}) in Rv and its norm in rn.
// Newton (tangent step): Armijo backtracking on the convex functional Phi whose gradient is R (a
// residual-norm search stalls at the kinks of saturating laws); *alpha is the step taken.
static ms_status solve_line_search(fem_solver* c, bool tangent, double* alpha_out)
{
    const ms_fem_def* d = c->d;
    ms_fem_result* r = c->r;
    fem_system* S = &c->S;
    double *Rv = c->Rv, *dpsi = c->dpsi;
    for (int64_t i = 0; i < c->n; i++) Rv[i] = -Rv[i]; // back to R(psi_k) for the line search
    double slope = 0;
    for (int64_t i = 0; i < c->n; i++) slope += Rv[i] * dpsi[i];
    const double phi0 = S->energy, rold = c->rn;
    // near convergence the decrease of Phi drops below its round-off: then the residual norm
    // decides (Newton's region of quadratic convergence)
    const bool resolvable = -slope > 1e-11 * fabs(phi0);
    memcpy(c->psi_save, S->psi, sizeof(double) * (size_t)r->mesh.nnodes);
    double alpha = 1.0;
    for (int ls = 0;; ls++) {
        for (int64_t i = 0; i < r->mesh.nnodes; i++) {
            int32_t k = S->dof[i];
            S->psi[i] = k >= 0 ? c->psi_save[i] + alpha * dpsi[k] : c->psi_save[i];
        }
        double t0 = ms_wtime();
        ms_status st = fem_assemble(d, &r->mesh, r->laws, S, false, false, Rv, &c->rn);
        c->T->t_assembly += ms_wtime() - t0;
        if (st != MS_OK) return st;
        if (!tangent || !(slope < 0) || ls >= 12) break;
        if (resolvable ? S->energy <= phi0 + 1e-4 * alpha * slope : c->rn < rold) break;
        alpha *= 0.5;
    }
    *alpha_out = alpha;
    return MS_OK;
}

// The Picard/Newton loop of the file header; a linear problem takes one step.
static ms_status solve_iterate(fem_solver* c)
{
    const ms_fem_def* d = c->d;
    ms_fem_result* r = c->r;
    ms_fem_stats* T = c->T;
    c->nonlin = any_nonlinear(r->laws, r->nregions);
    c->newton = c->nonlin && d->solver.nonlinear == MS_FEM_NEWTON;
    double t0 = ms_wtime();
    ms_status st = fem_assemble(d, &r->mesh, r->laws, &c->S, false, false, c->Rv, &c->r0);
    T->t_assembly += ms_wtime() - t0;
    if (st != MS_OK) return st;
    const double r0 = c->r0;
    T->residual_initial = r0;
    c->rn = r0;
    bool converged = r0 == 0;
    int it = 0;
    const int maxit = c->nonlin ? d->solver.nl_max_iterations : 1;
    while (!converged && it < maxit) {
        it++;
        for (int64_t i = 0; i < c->n; i++) c->Rv[i] = -c->Rv[i]; // right-hand side -R(psi_k)
        bool tangent = c->newton;
        PetscInt kits = 0;
        MS_TRY(solve_linear_step(c, it, &tangent, &kits));
        double alpha = 1.0;
        MS_TRY(solve_line_search(c, tangent, &alpha));
        const double rn = c->rn;
        if (T->history_n < MS_FEM_HISTORY_MAX) T->history[T->history_n++] = r0 > 0 ? rn / r0 : 0;
        if (d->verbose && c->nonlin)
            ms_log(MS_LOG_INFO, "fem: %s iteration %d: residual %.3e (relative %.3e), %d linear iterations%s",
                   c->newton ? "Newton" : "Picard", it, rn, rn / r0, (int)kits, alpha < 1 ? " (line search)" : "");
        if (!c->nonlin || rn <= d->solver.nl_rtol * r0 || rn <= c->S.rfloor) converged = true;
    }
    T->nonlinear_iterations = c->nonlin ? it : 0;
    T->residual_final = c->rn;
    if (!converged)
        return ms_error(MS_ERR_NOT_CONVERGED, "fem: %s iterations did not converge: residual %.3e of %.3e (relative %.2e > nl_rtol %.1e) after %d iterations",
                        c->newton ? "Newton" : "Picard", c->rn, r0, c->rn / r0, d->solver.nl_rtol, it);
    return MS_OK;
}

// psi moves into the result; H and B recovered, the field map sampled when asked.
static ms_status solve_keep(fem_solver* c)
{
    const ms_fem_def* d = c->d;
    ms_fem_result* r = c->r;
    r->psi = c->S.psi;
    c->S.psi = NULL;
    double t0 = ms_wtime();
    ms_status st = fem_post_recover(r);
    if (st == MS_OK && (d->map.cells[0] || d->map.cells[1] || (d->dim == 3 && d->map.cells[2])))
        st = d->map.defer ? (fem_post_map_grid(r), MS_OK) : fem_post_sample_map(r); // deferred: ms_fem_result_field_local
    c->T->t_sampling = ms_wtime() - t0;
    return st;
}

static void solver_free(fem_solver* c)
{
    if (c->ksp) KSPDestroy(&c->ksp);
    // the options apply to this solve only
    if (c->set_ksp_levels) PetscOptionsClearValue(NULL, "-fem_mg_levels_ksp_type");
    if (c->set_pc_levels) PetscOptionsClearValue(NULL, "-fem_mg_levels_pc_type");
    if (c->opts_inserted) clear_options(c->d->solver.petsc_options);
    if (c->A) MatDestroy(&c->A);
    if (c->vb) VecDestroy(&c->vb);
    if (c->vx) VecDestroy(&c->vx);
    ms_free(c->rp, 0);
    ms_free(c->cp, 0);
    ms_free(c->counts, 0);
    ms_free(c->displs, 0);
    ms_free(c->Rv, sizeof(double) * (size_t)c->S.n);
    ms_free(c->dpsi, sizeof(double) * (size_t)c->S.n);
    ms_free(c->psi_save, sizeof(double) * (size_t)c->r->mesh.nnodes);
    fem_system_free(&c->S); // psi was moved into the result on success
}

ms_status fem_solve_ex(const ms_fem_def* d, fem_bc_fn bc, void* bcctx, ms_fem_result** out)
{
    if (!out) return ms_error(MS_ERR_INPUT, "fem: NULL output");
    *out = NULL;
    MS_TRY(fem_def_check(d));
    (void)fem_quad_cell(3, 1); // initialise the quadrature tables on this thread
    ms_fem_result* r = NULL;
    MS_TRY(solve_result_new(d, &r));
    fem_solver c = {.d = d, .r = r, .T = &r->stats};
    ms_status st = solve_prepare(&c, bc, bcctx);
    if (st == MS_OK) st = solve_layout(&c);
    if (st == MS_OK) st = solve_make_matrix(&c);
    if (st == MS_OK) st = solve_make_ksp(&c);
    if (st == MS_OK) st = solve_iterate(&c);
    if (st == MS_OK) st = solve_keep(&c);
    solver_free(&c);
    r->stats.peak_bytes = ms_bytes_peak();
    r->stats.peak_rss_bytes = fem_peak_rss();
    if (st != MS_OK) {
        ms_fem_result_destroy(&r);
        return st;
    }
    *out = r;
    return MS_OK;
}

ms_status ms_fem_solve(const ms_fem_def* def, ms_fem_result** out) { return fem_solve_ex(def, NULL, NULL, out); }
