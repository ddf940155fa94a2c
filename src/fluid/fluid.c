// The fluid object: defaults, creation (grid, boundary conditions, immersed solids, PETSc
// pressure solver), time stepping, sampling and statistics. The numerics are in
// projection.c (Navier-Stokes), poisson.c (pressure), ibm.c (solids), analytic.c (closed
// forms), turbulence.c (k-epsilon); docs/fluid.md describes them.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fluid/fluid_internal.h"

ms_fluid_def ms_fluid_def_default(void)
{
    ms_fluid_def d;
    memset(&d, 0, sizeof d);
    d.cookie = MS_FLUID_DEF_COOKIE;
    d.solver = MS_FLUID_NONE;
    d.density = 1000.0;
    d.viscosity = 1.0e-3;
    d.hi[0] = d.hi[1] = d.hi[2] = 1.0;
    d.cells[0] = d.cells[1] = d.cells[2] = 32;
    for (int k = 0; k < 6; k++) d.bc[k].type = MS_BC_WALL;
    d.cfl = 0.5;
    d.flow.type = MS_FLOW_UNIFORM;
    d.flow.axis[2] = 1.0;
    d.coupling.two_way = true;
    d.coupling.interval = 10;
    d.coupling.max_interval = 1000;
    d.coupling.max_drag_number = 1.0;
    d.coupling.sample_every = 1;
    d.coupling.drag_scheme = MS_DRAG_EXPLICIT; // semi-implicit moves regress_hgms past its tolerance (docs/fluid.md)
    d.coupling.drag = MS_DRAG_SCHILLER_NAUMANN;
    d.coupling.voidage = MS_VOIDAGE_NONE;
    d.coupling.smoothing = 0.0;
    d.coupling.min_void_fraction = 0.3;
    d.coupling.pressure_force = true;
    d.turbulence = MS_TURB_LAMINAR;
    d.turbulence_intensity = 0.05;
    d.immersed_walls = true;
    d.pressure_tol = 1e-8;
    d.pressure_max_iter = 500;
    d.output = true;
    return d;
}

static double norm3(const double* a) { return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

static ms_status check_def(const ms_fluid_def* d)
{
    if (d->cookie != MS_FLUID_DEF_COOKIE) return ms_error(MS_ERR_INPUT, "fluid def not initialised with ms_fluid_def_default()");
    if (d->solver < MS_FLUID_NONE || d->solver > MS_FLUID_NAVIER_STOKES) return ms_error(MS_ERR_INPUT, "fluid: unknown solver");
    if (!(d->viscosity > 0) || !isfinite(d->viscosity)) return ms_error(MS_ERR_INPUT, "fluid: the viscosity must be > 0 (got %g Pa s)", d->viscosity);
    if (!(d->density >= 0) || !isfinite(d->density)) return ms_error(MS_ERR_INPUT, "fluid: the density must be >= 0");
    if (d->solver == MS_FLUID_NAVIER_STOKES && !(d->density > 0))
        return ms_error(MS_ERR_INPUT, "fluid: the Navier-Stokes solver needs fluid.density > 0 (got %g kg/m^3)", d->density);
    if (!(d->cfl > 0 && d->cfl <= 1)) return ms_error(MS_ERR_INPUT, "fluid: cfl must be in (0, 1] (got %g)", d->cfl);
    if (!(d->dt_max >= 0)) return ms_error(MS_ERR_INPUT, "fluid: dt_max must be >= 0");
    if (d->coupling.interval < 0) return ms_error(MS_ERR_INPUT, "fluid.coupling.interval must be >= 1 (or 0: adaptive), got %d", d->coupling.interval);
    if (d->coupling.max_interval < 1) return ms_error(MS_ERR_INPUT, "fluid.coupling.max_interval must be >= 1, got %d", d->coupling.max_interval);
    if (!(d->coupling.max_drag_number > 0) || !isfinite(d->coupling.max_drag_number))
        return ms_error(MS_ERR_INPUT, "fluid.coupling.max_drag_number must be > 0, got %g", d->coupling.max_drag_number);
    if (d->coupling.drag_scheme != MS_DRAG_SEMI_IMPLICIT && d->coupling.drag_scheme != MS_DRAG_EXPLICIT)
        return ms_error(MS_ERR_INPUT, "fluid.coupling.drag_scheme: unknown scheme %d", (int)d->coupling.drag_scheme);
    if (!(d->coupling.min_void_fraction > 0 && d->coupling.min_void_fraction <= 1))
        return ms_error(MS_ERR_INPUT, "fluid.coupling.min_void_fraction must be in (0, 1]");
    if (!(d->coupling.smoothing >= 0)) return ms_error(MS_ERR_INPUT, "fluid.coupling.smoothing must be >= 0");
    if (!(d->pressure_tol > 0 && d->pressure_tol < 1)) return ms_error(MS_ERR_INPUT, "fluid: pressure_tol must be in (0, 1)");
    if (d->pressure_max_iter < 1) return ms_error(MS_ERR_INPUT, "fluid: pressure_max_iter must be >= 1");
    if (d->nwalls < 0 || (d->nwalls > 0 && !d->walls)) return ms_error(MS_ERR_INPUT, "fluid: bad wall list");
    if (d->ibm_method != MS_IBM_DIRECT_FORCING && d->ibm_method != MS_IBM_GHOST_CELL && d->ibm_method != MS_IBM_CUT_CELL)
        return ms_error(MS_ERR_INPUT, "fluid.ibm.method: unknown method %d (allowed: direct_forcing, ghost_cell, cut_cell)", (int)d->ibm_method);
    if (d->ibm_quadratic_links && d->ibm_method != MS_IBM_CUT_CELL)
        return ms_error(MS_ERR_INPUT, "fluid.ibm.quadratic_links: true needs fluid.ibm.method: cut_cell (method is %s)", ms_ibm_method_names[d->ibm_method]);
    if (d->ibm_merge_cells && d->ibm_method != MS_IBM_CUT_CELL)
        return ms_error(MS_ERR_INPUT, "fluid.ibm.merge_cells: true needs fluid.ibm.method: cut_cell (method is %s)", ms_ibm_method_names[d->ibm_method]);
    if (d->ibm_method != MS_IBM_DIRECT_FORCING && d->turbulence != MS_TURB_LAMINAR)
        return ms_error(MS_ERR_INPUT, "fluid.ibm.method: %s is implemented for laminar flow only (turbulence: laminar); use direct_forcing with k-epsilon",
                        d->ibm_method == MS_IBM_CUT_CELL ? "cut_cell" : "ghost_cell");
    static const char* face[6] = {"x_min", "x_max", "y_min", "y_max", "z_min", "z_max"};
    bool two_d = d->cells[2] == 1;
    for (int k = 0; k < 6; k++) {
        int ax = k / 2;
        if (ax == 2 && two_d) continue;
        const ms_fluid_bc* b = &d->bc[k];
        if (b->type == MS_BC_PERIODIC && !d->periodic[ax])
            return ms_error(MS_ERR_INPUT, "fluid.boundaries.%s: periodic faces come in pairs: make the axis periodic (domain.periodic)", face[k]);
        if (!(b->ramp_time >= 0)) return ms_error(MS_ERR_INPUT, "fluid.boundaries.%s: ramp_time must be >= 0", face[k]);
        for (int c = 0; c < 3; c++)
            if (!isfinite(b->velocity[c])) return ms_error(MS_ERR_INPUT, "fluid.boundaries.%s: velocity must be finite", face[k]);
        char where[64];
        snprintf(where, sizeof where, "fluid.boundaries.%s", face[k]);
        if (ms_pulsation_active(&b->pulsation) && b->type != MS_BC_INLET)
            return ms_error(MS_ERR_INPUT, "%s: a pulsation needs an inlet (the face is a %s)", where, ms_fluid_bc_type_name(b->type));
        MS_TRY(ms_pulsation_check(&b->pulsation, b->velocity, where));
    }
    if (d->solver == MS_FLUID_ANALYTIC) MS_TRY(ms_pulsation_check(&d->flow.pulsation, d->flow.velocity, "fluid.flow"));
    return MS_OK;
}

// ---------------------------------------------------------------------------------------------

// The FL_FREE nodes in index order, in the slab's index space: distributed, those of the
// layers the slab owns (0 .. n - 1 along the slab axis, and n on the last rank).
static bool owned_node(const ms_fluid* f, size_t q)
{
    if (!f->sl.on) return true;
    const fl_grid* G = &f->gl;
    const int ax = f->sl.ax;
    int layer = (int)(q / (size_t)G->st[ax]) - G->g[ax];
    return layer >= 0 && (layer < G->n[ax] || (layer == G->n[ax] && f->sl.rank == f->sl.size - 1));
}

static ms_status build_node_lists(ms_fluid* f)
{
    const size_t N = fl_sweep_size(f);
    for (int c = 0; c < f->g.dim; c++) {
        const uint8_t* mk = fl_vm(f, f->mask[c]);
        size_t n = 0;
        for (size_t q = 0; q < N; q++) n += mk[q] == FL_FREE && owned_node(f, q);
        f->nodes[c] = ms_alloc((n + 1) * sizeof(size_t));
        if (!f->nodes[c]) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
        f->nnodes[c] = 0;
        for (size_t q = 0; q < N; q++)
            if (mk[q] == FL_FREE && owned_node(f, q)) f->nodes[c][f->nnodes[c]++] = q;
    }
    return MS_OK;
}

// Make the initial velocity divergence-free (and consistent with the boundaries).
// (distributed: in the slab's index space, u gathered at the end)
static ms_status initial_projection(ms_fluid* f)
{
    const fl_grid* G = &f->gl;
    const size_t N = fl_sweep_size(f);
    double* uv[3];
    for (int c = 0; c < 3; c++) uv[c] = fl_v(f, f->u[c]);
    double* phiv = f->phi; // (per slab)
    fl_fill_all(f, 0.0);
    for (int c = 0; c < G->dim; c++)
        if (f->nibm[c]) {
            fl_slab_gather(f, f->u[c]);
            fl_ibm_apply(f, c, f->u[c]);
            fl_fill_velocity(f, c, uv[c], false, 0.0);
        }
    fl_divergence(f, (const double* const*)uv, f->div);
    double mx = 0;
    for (size_t q = 0; q < N; q++) if (fabs(f->div[q]) > mx) mx = fabs(f->div[q]);
    if (fl_slab_sum(f, mx) == 0) { // (a sum of maxima: zero on every rank or on none)
        for (int c = 0; c < G->dim; c++) fl_slab_gather(f, f->u[c]);
        return MS_OK;
    }
    int its;
    double res;
    memset(f->phi, 0, f->gl.size * sizeof(double));
    MS_TRY(fl_poisson_solve(f, f->div, phiv, &its, &res));
    fl_fill_cells_slab(f, phiv, true, 0.0);
    for (int c = 0; c < G->dim; c++) {
        double* u = uv[c];
        for (size_t q = 0; q < N; q++) {
            if (!owned_node(f, q)) continue; // (the halo comes from the neighbours)
            if (fl_projected(f, c, q)) u[q] -= (phiv[q] - phiv[q - G->st[c]]) / G->h[c];
        }
        fl_fill_velocity(f, c, u, false, 0.0);
        fl_slab_gather(f, f->u[c]);
    }
    memset(f->phi, 0, f->gl.size * sizeof(double));
    return MS_OK;
}

void ms_fluid_gather_state(ms_fluid* f)
{
    if (f) cp_impulse_to_rank0(f, false); // the other ranks' reactions, into the state rank 0 writes
}

static ms_status setup(ms_fluid* f)
{
    ms_fluid_def* d = &f->def;
    MS_TRY(fl_grid_init(&f->g, d));
    fl_grid* G = &f->g;
    f->rho = d->density;
    f->mu = d->viscosity;
    f->nu = d->density > 0 ? d->viscosity / d->density : d->viscosity;
    for (int ax = 0; ax < 3; ax++)
        if (G->per[ax]) d->bc[2 * ax].type = d->bc[2 * ax + 1].type = MS_BC_PERIODIC;
    f->u_ref = norm3(d->initial_velocity);
    for (int k = 0; k < 6; k++) {
        if (k / 2 >= G->dim || G->per[k / 2]) continue;
        const ms_fluid_bc* b = &d->bc[k];
        if (b->type == MS_BC_OUTLET) f->has_outlet = true;
        if (b->type == MS_BC_INLET) f->has_inlet = true;
        if (b->type == MS_BC_INLET || b->type == MS_BC_WALL) {
            double v = norm3(b->velocity);
            if (v > f->u_ref) f->u_ref = v;
        }
    }
    double bf = norm3(d->body_force);
    if (bf > 0) {
        double L = G->hi[0] - G->lo[0];
        for (int a = 1; a < G->dim; a++) if (G->hi[a] - G->lo[a] < L) L = G->hi[a] - G->lo[a];
        double ub = sqrt(bf * L);
        if (ub > f->u_ref) f->u_ref = ub;
    }
    if (d->solver == MS_FLUID_ANALYTIC && f->u_ref == 0) f->u_ref = norm3(d->flow.velocity);
    f->singular = !f->has_outlet;
    if (d->solver == MS_FLUID_NAVIER_STOKES && f->has_inlet && !f->has_outlet)
        return ms_error(MS_ERR_INPUT, "fluid.boundaries: an inlet needs an outlet (the liquid is incompressible)");
    if (d->solver == MS_FLUID_ANALYTIC) MS_TRY(fl_analytic_check(&d->flow, f->rho, f->mu));
    // immersed solids
    f->nwalls = d->nwalls;
    if (f->nwalls) {
        f->walls = ms_alloc(sizeof(ms_wall_def) * (size_t)f->nwalls);
        if (!f->walls) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
        memcpy(f->walls, d->walls, sizeof(ms_wall_def) * (size_t)f->nwalls);
    }
    d->walls = f->walls;
    MS_TRY(fl_slab_init(f)); // the rank's slab (numerics.distributed_fluid under MPI), else the whole grid
    // coupling fields (all solvers); the components along z only in 3-D (a 2-D flow has w = 0).
    // The deposits (eps, acc_vol, acc_imp, acc_beta, the cell deposit qdrag) cover the whole
    // grid; the face source src and the semi-implicit kdrag, given only the slab, which the
    // step reads (docs/parallel.md "The distributed fluid")
    const fl_grid* GL = &f->gl;
    if (!(f->eps = fl_alloc(G)) || !(f->acc_vol = fl_alloc(G)))
        return ms_error(MS_ERR_NOMEM, "fluid: out of memory (%lld cells)", (long long)G->ncells);
    for (int c = 0; c < G->dim; c++)
        if (!(f->src[c] = fl_alloc(GL)) || !(f->acc_imp[c] = fl_alloc(G))) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    for (size_t q = 0; q < G->size; q++) f->eps[q] = 1.0;
    // semi-implicit drag (two-way Navier-Stokes): coefficients and the impulse given
    if (d->solver == MS_FLUID_NAVIER_STOKES && d->coupling.two_way) {
        if (!(f->acc_beta = fl_alloc(G))) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
        for (int c = 0; c < G->dim && d->coupling.drag_scheme == MS_DRAG_SEMI_IMPLICIT; c++)
            if (!(f->kdrag[c] = fl_alloc(GL)) || !(f->qdrag[c] = fl_alloc(G)) || !(f->given[c] = fl_alloc(GL)) ||
                (c == 0 && !(f->dscratch = fl_alloc(G))))
                return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    }
    double hmin = G->h[0] < G->h[1] ? G->h[0] : G->h[1];
    if (G->dim == 3 && G->h[2] < hmin) hmin = G->h[2];
    // smoothing: binomial passes, each of variance h^2/2 per axis
    f->smooth_passes = d->coupling.smoothing > 0 ? (int)ceil(2.0 * d->coupling.smoothing * d->coupling.smoothing / (hmin * hmin)) : 0;
    if (f->smooth_passes > 200) f->smooth_passes = 200;
    if (f->smooth_passes && !(f->tmp = fl_alloc(G))) return ms_error(MS_ERR_NOMEM, "fluid: out of memory"); // (cp_smooth's scratch)
    if (d->solver == MS_FLUID_NAVIER_STOKES) {
        if (!ms_fluid_have_solver()) return fl_poisson_create(f); // the MS_ERR_UNSUPPORTED message
        MS_TRY(fl_ns_alloc(f));
        if (!f->walls || !f->nwalls) f->nwalls = 0;
        MS_TRY(fl_ibm_build(f));
        f->rot_pressure = true;
        MS_TRY(build_node_lists(f));
        MS_TRY(fl_wall_lists_build(f));
        for (int c = 0; c < G->dim; c++)
            for (size_t q = 0; q < G->size; q++)
                if (f->mask[c][q] == FL_FREE || f->mask[c][q] == FL_FORCED) f->u[c][q] = d->initial_velocity[c];
        MS_TRY(fl_poisson_create(f));
        if (d->turbulence == MS_TURB_K_EPSILON) MS_TRY(fl_turb_create(f));
        MS_TRY(initial_projection(f));
        fl_fill_cells(f, f->p, true, 0.0);
    } else if (d->turbulence == MS_TURB_K_EPSILON) {
        ms_log(MS_LOG_WARN, "fluid.turbulence: k-epsilon needs the Navier-Stokes solver; ignored");
    }
    f->next_output = -INFINITY;
    f->stats.cells = G->ncells;
    f->stats.min_void_fraction = 1.0;
    return MS_OK;
}

static ms_status standalone_add(ms_fluid* f);

ms_fluid* ms_fluid_create(const ms_fluid_def* def, ms_status* status)
{
    ms_status st = check_def(def);
    if (st != MS_OK) { if (status) *status = st; return NULL; }
    ms_fluid* f = ms_calloc(1, sizeof *f);
    if (!f) { if (status) *status = ms_error(MS_ERR_NOMEM, "out of memory"); return NULL; }
    f->def = *def;
    st = setup(f);
    if (st != MS_OK) {
        char msg[2048];
        snprintf(msg, sizeof msg, "%s", ms_last_error());
        fl_fluid_free(f);
        ms_error(st, "%s", msg);
        if (status) *status = st;
        return NULL;
    }
    if (standalone_add(f) != MS_OK) {
        fl_fluid_free(f);
        if (status) *status = MS_ERR_NOMEM;
        return NULL;
    }
    if (status) *status = MS_OK;
    return f;
}

void fl_output_destroy(ms_fluid* f); // output.c

// A fluid from ms_fluid_attach() is owned by its world (fl_fluid_free is the force term's
// destroy hook), one from ms_fluid_create() by the caller. ms_fluid_destroy() tells them apart
// by this list of stand-alone fluids without dereferencing the handle, so that a handle whose
// world has already freed the fluid is only cleared.
static ms_fluid** standalone;
static size_t nstandalone, capstandalone;
static int standalone_lock;

static void lock_standalone(void) { while (__atomic_exchange_n(&standalone_lock, 1, __ATOMIC_ACQUIRE)) {} }
static void unlock_standalone(void) { __atomic_store_n(&standalone_lock, 0, __ATOMIC_RELEASE); }

static ms_status standalone_add(ms_fluid* f)
{
    lock_standalone();
    if (nstandalone == capstandalone) {
        size_t nc = capstandalone ? 2 * capstandalone : 8;
        ms_fluid** q = ms_realloc(standalone, capstandalone * sizeof *q, nc * sizeof *q);
        if (!q) { unlock_standalone(); return ms_error(MS_ERR_NOMEM, "out of memory"); }
        standalone = q;
        capstandalone = nc;
    }
    standalone[nstandalone++] = f;
    unlock_standalone();
    return MS_OK;
}

// Remove f from the stand-alone list; true when it was there.
static bool standalone_take(const ms_fluid* f)
{
    bool found = false;
    lock_standalone();
    for (size_t k = 0; k < nstandalone; k++)
        if (standalone[k] == f) { standalone[k] = standalone[--nstandalone]; found = true; break; }
    if (nstandalone == 0 && standalone) { // the byte counter returns to its start once all are gone
        ms_free(standalone, capstandalone * sizeof *standalone);
        standalone = NULL;
        capstandalone = 0;
    }
    unlock_standalone();
    return found;
}

void fl_fluid_disown(ms_fluid* f) { standalone_take(f); }

void ms_fluid_destroy(ms_fluid** pf)
{
    if (!pf || !*pf) return;
    ms_fluid* f = *pf;
    *pf = NULL;
    if (standalone_take(f)) fl_fluid_free(f);
}

void fl_fluid_free(void* ctx)
{
    ms_fluid* f = ctx;
    if (!f) return;
    fl_poisson_destroy(&f->ps);
    fl_turb_destroy(&f->turb);
    for (int c = 0; c < 3; c++) {
        fl_free(&f->u[c]); fl_free(&f->nprev[c]); fl_free(&f->rhs[c]); fl_free(&f->du[c]);
        fl_free(&f->src[c]); fl_free(&f->acc_imp[c]);
        fl_free(&f->kdrag[c]); fl_free(&f->qdrag[c]); fl_free(&f->given[c]);
        if (f->mask[c]) ms_free(f->mask[c], 0);
        if (f->nodes[c]) ms_free(f->nodes[c], 0);
        if (f->ibm[c]) ms_free(f->ibm[c], 0);
        if (f->cut[c]) ms_free(f->cut[c], 0);
        if (c == 0 && f->pghost) ms_free(f->pghost, 0);
        fl_free(&f->cutdiag[c]);
        fl_free(&f->aper[c]);
        if (f->cc[c]) ms_free(f->cc[c], 0);
        if (f->cck[c]) ms_free(f->cck[c], 0);
        if (f->ccmark[c]) ms_free(f->ccmark[c], 0);
        if (f->wall[c]) ms_free(f->wall[c], 0);
        if (f->wnode[c]) ms_free(f->wnode[c], 0);
        if (f->wwgt[c]) ms_free(f->wwgt[c], 0);
        if (f->solid_nodes[c]) ms_free(f->solid_nodes[c], 0);
        if (f->solid_u[c]) ms_free(f->solid_u[c], 0);
        if (c == 0 && f->dead) ms_free(f->dead, 0);
        if (c == 0 && f->merge) ms_free(f->merge, 0);
        if (c == 0 && f->merge_to) ms_free(f->merge_to, 0);
        if (c == 0 && f->mface) ms_free(f->mface, 0);
    }
    fl_free(&f->p); fl_free(&f->phi); fl_free(&f->div);
    for (int k = 0; k < 4; k++) fl_free(&f->work[k]);
    if (f->dotbuf) ms_free(f->dotbuf, 0);
    if (f->solid_cell) ms_free(f->solid_cell, 0);
    if (f->cell_open) ms_free(f->cell_open, 0);
    fl_free(&f->eps); fl_free(&f->acc_vol); fl_free(&f->tmp); fl_free(&f->acc_beta); fl_free(&f->dscratch);
    fl_free(&f->nut); fl_free(&f->nueff);
    fl_output_destroy(f);
    fl_slab_free(f);
    if (f->walls) ms_free(f->walls, 0);
    if (f->shapes) ms_free(f->shapes, 0);
    if (f->pforce) ms_free(f->pforce, f->pforce_cap * sizeof(double));
    if (f->dep_idx) ms_free(f->dep_idx, f->dep_cap * FL_CIC_MAX * sizeof(size_t));
    if (f->dep_w) ms_free(f->dep_w, f->dep_cap * FL_CIC_MAX * sizeof(double));
    ms_free(f, sizeof *f);
}

// ---------------------------------------------------------------------------------------------

double ms_fluid_dt(const ms_fluid* f)
{
    if (f->def.solver != MS_FLUID_NAVIER_STOKES) return INFINITY;
    return fl_cfl_dt(f);
}

double ms_fluid_time(const ms_fluid* f) { return f->t; }

ms_status ms_fluid_init_velocity(ms_fluid* f, void (*fn)(const double x[3], double u[3], void* ctx), void* ctx)
{
    if (f->def.solver != MS_FLUID_NAVIER_STOKES) return ms_error(MS_ERR_INPUT, "fluid: only the Navier-Stokes solver has a velocity field to set");
    const fl_grid* G = &f->g;
    for (int c = 0; c < G->dim; c++) {
        int hi[3];
        for (int d = 0; d < 3; d++) hi[d] = (d == c && !G->per[d]) ? G->n[d] + 1 : G->n[d];
        for (int k = 0; k < hi[2]; k++)
            for (int j = 0; j < hi[1]; j++)
                for (int i = 0; i < hi[0]; i++) {
                    size_t m = fl_idx(G, i, j, k);
                    uint8_t t = f->mask[c][m];
                    if (t != FL_FREE && t != FL_FORCED) continue;
                    double x[3], u[3] = {0, 0, 0};
                    fl_node_pos(G, c, i, j, k, x);
                    fn(x, u, ctx);
                    f->u[c][m] = u[c];
                }
    }
    f->have_prev = false;
    return initial_projection(f);
}

ms_status ms_fluid_step(ms_fluid* f, double dt)
{
    if (!(dt > 0) || !isfinite(dt)) return ms_error(MS_ERR_INPUT, "fluid: the time step must be > 0 (got %g s)", dt);
    if (f->def.solver != MS_FLUID_NAVIER_STOKES) {
        f->t += dt;
        f->step++;
        f->stats.dt = dt;
        return MS_OK;
    }
    MS_TRY(fl_ns_step(f, dt));
    // a cheap blow-up check on the last step's Courant number
    double lim = fl_cfl_dt(f);
    f->stats.cfl = f->def.cfl * dt / lim;
    if (!isfinite(lim) || !(f->stats.cfl < 50)) {
        return ms_error(f->stats.cfl == f->stats.cfl ? MS_ERR_BLOWUP : MS_ERR_NAN,
                        "fluid: the flow blew up at t = %.6g s (Courant number %.3g after a step of %.3g s); lower fluid.cfl, "
                        "the coupling interval or the time step", f->t, f->stats.cfl, dt);
    }
    return MS_OK;
}

ms_status ms_fluid_advance(ms_fluid* f, double dt)
{
    if (!(dt > 0)) return MS_OK;
    double lim = ms_fluid_dt(f);
    int64_t n = isfinite(lim) ? (int64_t)ceil(dt / lim * (1 - 1e-12)) : 1;
    if (n < 1) n = 1;
    if (n > 100000) return ms_error(MS_ERR_BLOWUP, "fluid: advancing %.3g s needs %lld steps of the Courant limit %.3g s", dt, (long long)n, lim);
    double h = dt / (double)n;
    for (int64_t k = 0; k < n; k++) MS_TRY(ms_fluid_step(f, h));
    return MS_OK;
}

void ms_fluid_velocity(const ms_fluid* f, const double x[3], double u[3])
{
    u[0] = u[1] = u[2] = 0;
    if (f->def.solver == MS_FLUID_ANALYTIC) { fl_analytic_velocity(f, x, u); return; }
    if (f->def.solver != MS_FLUID_NAVIER_STOKES) return;
    for (int c = 0; c < f->g.dim; c++) u[c] = fl_interp(&f->g, f->u[c], c, x);
}

double ms_fluid_pressure(const ms_fluid* f, const double x[3])
{
    if (f->def.solver == MS_FLUID_ANALYTIC) return fl_analytic_pressure(f, x);
    if (f->def.solver != MS_FLUID_NAVIER_STOKES) return 0;
    return fl_interp(&f->g, f->p, 3, x);
}

void ms_fluid_pressure_gradient(const ms_fluid* f, const double x[3], double g[3])
{
    g[0] = g[1] = g[2] = 0;
    if (f->def.solver == MS_FLUID_ANALYTIC) { fl_analytic_pressure_gradient(f, x, g); return; }
    if (f->def.solver != MS_FLUID_NAVIER_STOKES) return;
    const fl_grid* G = &f->g;
    for (int c = 0; c < G->dim; c++) {
        size_t idx[8];
        double w[8];
        int n = fl_interp_stencil(G, c, x, idx, w);
        double s = 0;
        for (int q = 0; q < n; q++) s += w[q] * (f->p[idx[q]] - f->p[idx[q] - G->st[c]]);
        g[c] = s / G->h[c];
    }
}

double ms_fluid_void_fraction(const ms_fluid* f, const double x[3])
{
    if (f->def.solver == MS_FLUID_NONE || !f->eps) return 1.0;
    return fl_interp(&f->g, f->eps, 3, x);
}

// ---------------------------------------------------------------------------------------------

void ms_fluid_stats_get(const ms_fluid* f, ms_fluid_stats* s)
{
    *s = f->stats;
    s->steps = f->step;
    s->time = f->t;
    if (f->def.solver != MS_FLUID_NAVIER_STOKES) return;
    const fl_grid* G = &f->g;
    double umax = 0, ke = 0, dmax = 0, emin = 1;
    const double vol = G->h[0] * G->h[1] * G->h[2];
    for (int k = 0; k < G->n[2]; k++)
        for (int j = 0; j < G->n[1]; j++)
            for (int i = 0; i < G->n[0]; i++) {
                size_t m = fl_idx(G, i, j, k);
                double uc[3] = {0, 0, 0}, dv = 0;
                for (int c = 0; c < G->dim; c++) {
                    uc[c] = 0.5 * (f->u[c][m] + f->u[c][m + G->st[c]]);
                    dv += (f->u[c][m + G->st[c]] - f->u[c][m]) / G->h[c];
                }
                double u2 = uc[0] * uc[0] + uc[1] * uc[1] + uc[2] * uc[2];
                if (u2 > umax) umax = u2;
                ke += 0.5 * f->rho * u2 * vol;
                if (fabs(dv) > dmax) dmax = fabs(dv);
                if (f->eps[m] < emin) emin = f->eps[m];
            }
    // momentum from the face values: every face that is not a Dirichlet boundary face once
    // (exact bookkeeping in periodic directions)
    for (int c = 0; c < 3; c++) s->momentum[c] = 0;
    for (int c = 0; c < G->dim; c++) {
        int hi[3];
        for (int d = 0; d < 3; d++) hi[d] = (d == c && !G->per[d]) ? G->n[d] + 1 : G->n[d];
        double sum = 0;
        for (int k = 0; k < hi[2]; k++)
            for (int j = 0; j < hi[1]; j++)
                for (int i = 0; i < hi[0]; i++) {
                    size_t m = fl_idx(G, i, j, k);
                    if (f->mask[c][m] != FL_BOUND) sum += f->u[c][m];
                }
        s->momentum[c] = f->rho * vol * sum;
    }
    s->max_velocity = sqrt(umax);
    s->kinetic_energy = ke;
    s->max_divergence = dmax;
    s->min_void_fraction = emin;
}

const char* ms_fluid_stats_header(void)
{
    return ",fluid_steps,fluid_dt,fluid_cfl,pressure_iterations,pressure_residual,fluid_max_velocity,fluid_max_divergence,"
           "fluid_kinetic_energy,fluid_momentum_x,fluid_momentum_y,fluid_momentum_z,min_void_fraction,coupling_force_x,"
           "coupling_force_y,coupling_force_z";
}

int ms_fluid_stats_row(const ms_fluid* f, char* buf, size_t len)
{
    ms_fluid_stats s;
    ms_fluid_stats_get(f, &s);
    return snprintf(buf, len, ",%lld,%.6e,%.4f,%d,%.3e,%.6e,%.3e,%.6e,%.6e,%.6e,%.6e,%.5f,%.6e,%.6e,%.6e", (long long)s.steps, s.dt,
                    s.cfl, s.pressure_iterations, s.pressure_residual, s.max_velocity, s.max_divergence, s.kinetic_energy,
                    s.momentum[0], s.momentum[1], s.momentum[2], s.min_void_fraction, s.coupling_force[0], s.coupling_force[1],
                    s.coupling_force[2]);
}
