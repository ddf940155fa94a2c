// Unresolved CFD-DEM coupling: the fluid force on each particle and its reaction on the liquid
// (docs/fluid.md, "Coupling"; docs/models.md "Drag") [Zhou, Kuang, Chu & Yu, JFM 661 (2010) 482;
// Kloss et al., PCFD 12 (2012) 140]:
//   F_i = F_drag(u_f(x_i), v_i, eps(x_i)) - V_i grad p_dyn(x_i)
// u_f, eps and grad p interpolated (trilinear) at the particle. p_dyn excludes the hydrostatic
// pressure rho_f g.x: its buoyancy -rho_f V g is already in the DEM's apparent gravity
// (rho_p - rho_f) V g, so it is not counted twice. Two-way: the liquid receives -F_i as a
// momentum source s_p = -sum F_i w / V_cell, in the dilute form (the fluid equations take
// eps = 1; eps enters the drag), which keeps the total momentum of liquid and particles exact.
// Operator split with sub-steps (Box2D-style sub-stepping):
//   every `interval` DEM steps: eps from the particle positions, s_p from the impulse the
//   particles gave up over the previous interval, then the fluid advances interval x dt;
//   the DEM sub-steps follow with the fluid frozen.
// Semi-implicit drag (docs/fluid.md "Semi-implicit drag") [Xiao & Sun, Commun. Comput. Phys. 9
// (2011) 297; Kloss et al. 2012]: the liquid's drag source is Q - K u^(n+1), K = sum beta w / V_cell,
// Q = sum beta v w / V_cell from the particles at the interval's start; s_p carries only the
// reaction beyond what that term gave (momentum exact). Drag number S = dt_fluid max K / rho_f:
// the explicit scheme is unstable for S > 2 (held particles). interval 0 (auto): the interval
// follows the Courant limit and S <= max_drag_number ("The fluid clock").
#include <math.h>
#include <string.h>

#include "dem/world.h"
#include "magsep/parallel.h"
#include "fluid/fluid_internal.h"

bool cp_distributed(void); // under mpirun with more than one rank (interp.c)
void cp_sample(const ms_fluid* f, const double x[3], double u[3], double* eps_out, double g[3]);
double cp_drag_beta(ms_drag_law law, ms_voidage_model vm, double rho_f, double mu, double d, double eps, double wrel);

// One axis of fl_interp_stencil (src/fluid/grid.c) for a face (staggered) or a cell-centred
// quantity: the same arithmetic on the same scaled coordinate s = (x - lo)/h, so the same cell and
// fraction, bit for bit.
static inline void axis_stencil(const fl_grid* G, int d, double s, bool face, int* i0, double* fr)
{
    double xi = s - (face ? 0.0 : 0.5);
    const int n = G->n[d];
    if (G->per[d]) {
        xi = fmod(xi, (double)n);
        if (xi < 0) xi += n;
        int b = (int)floor(xi);
        if (b >= n) b = n - 1;
        *i0 = b;
        *fr = xi - b;
    } else {
        const double lo = face ? 0.0 : -1.0, hi = (double)n;
        if (xi < lo) xi = lo;
        if (xi > hi) xi = hi;
        int b = (int)floor(xi);
        if (b > (int)hi - 1) b = (int)hi - 1;
        *i0 = b;
        *fr = xi - b;
    }
}

// The liquid velocity, the void fraction (when eps_out) and the pressure gradient (when g) of a
// Navier-Stokes fluid at x: ms_fluid_velocity, ms_fluid_void_fraction and
// ms_fluid_pressure_gradient in one pass. Each axis's cell and fraction are found once for the
// faces and once for the cell centres (5 stencils and 10 divisions per particle before, 3 and 2
// now: bench/README.md "The coupled step at 1e5 particles and the parallel example"); every
// weight and sum is formed as in fl_interp_stencil and fl_interp, in the same order, so the
// values are bitwise theirs (test_fluid_coupling "sample_equals_interpolations").
void cp_sample(const ms_fluid* f, const double x[3], double u[3], double* eps_out, double g[3])
{
    const fl_grid* G = &f->g;
    const int nd = G->dim;
    int fi[3] = {0, 0, 0}, ci[3] = {0, 0, 0};
    double ff[3] = {0, 0, 0}, cf[3] = {0, 0, 0};
    for (int d = 0; d < nd; d++) {
        const double s = (x[d] - G->lo[d]) / G->h[d];
        axis_stencil(G, d, s, true, &fi[d], &ff[d]);
        axis_stencil(G, d, s, false, &ci[d], &cf[d]);
    }
    const int nk = nd == 3 ? 2 : 1;
    u[0] = u[1] = u[2] = 0;
    if (g) g[0] = g[1] = g[2] = 0;
    for (int comp = 0; comp <= 3; comp++) {
        if (comp == nd && comp < 3) comp = 3; // 2-D: components x, y, then the cell centres
        if (comp == 3 && !eps_out) break;
        int i0[3];
        double fr[3];
        for (int d = 0; d < 3; d++) {
            const bool face = d == comp;
            i0[d] = face ? fi[d] : ci[d];
            fr[d] = face ? ff[d] : cf[d];
        }
        if (nd < 3) { i0[2] = 0; fr[2] = 0; }
        const double* a = comp < 3 ? f->u[comp] : f->eps;
        const ptrdiff_t sc = comp < 3 ? G->st[comp] : 0;
        double s = 0, sg = 0;
        for (int c = 0; c < nk; c++)
            for (int b = 0; b < 2; b++)
                for (int q = 0; q < 2; q++) {
                    double wt = (q ? fr[0] : 1 - fr[0]) * (b ? fr[1] : 1 - fr[1]);
                    if (nd == 3) wt *= c ? fr[2] : 1 - fr[2];
                    const size_t m = fl_idx(G, i0[0] + q, i0[1] + b, i0[2] + c);
                    s += wt * a[m];
                    if (g && comp < 3) sg += wt * (f->p[m] - f->p[m - sc]);
                }
        if (comp < 3) {
            u[comp] = s;
            if (g) g[comp] = sg / G->h[comp];
        } else {
            *eps_out = s;
        }
    }
}

// The drag coefficient beta (F_drag = beta (u_f - v), kg/s) of a sphere of radius r at x moving
// at v, with u_f and eps interpolated there; uf = u_f, wv = u_f - v; with g, also the pressure
// gradient there (ms_fluid_pressure_gradient).
static inline double particle_sample(const ms_fluid* f, const double x[3], const double v[3], double r, double uf[3], double wv[3],
                                     double* g)
{
    const ms_coupling_def* cd = &f->def.coupling;
    double eps = 1.0;
    const bool want_eps = cd->voidage != MS_VOIDAGE_NONE;
    if (f->def.solver == MS_FLUID_NAVIER_STOKES) {
        cp_sample(f, x, uf, want_eps && f->eps ? &eps : NULL, g);
    } else {
        ms_fluid_velocity(f, x, uf);
        if (want_eps) eps = ms_fluid_void_fraction(f, x);
        if (g) ms_fluid_pressure_gradient(f, x, g);
    }
    if (want_eps) {
        if (eps < cd->min_void_fraction) eps = cd->min_void_fraction;
        if (eps > 1) eps = 1;
    }
    for (int c = 0; c < 3; c++) wv[c] = uf[c] - v[c];
    double wr = sqrt(wv[0] * wv[0] + wv[1] * wv[1] + wv[2] * wv[2]);
    return cp_drag_beta(cd->drag, cd->voidage, f->rho, f->mu, 2.0 * r, eps, wr);
}

static inline double particle_beta(const ms_fluid* f, const double x[3], const double v[3], double r, double wv[3], double* g)
{
    double uf[3];
    return particle_sample(f, x, v, r, uf, wv, g);
}

// The fluid force on particle i at this step. Every step (hold NULL): sampled. Held coupling
// (coupling.sample_every N > 1, docs/fluid.md "Held coupling"): u_f, beta and the pressure force
// -V grad p_dyn are sampled at the evaluations with due (the first after each fluid advance and
// every N steps after it) and for a particle never sampled (flag h[7] zero: inserted since), kept
// in the particle's column h = {u_f, beta, F_p, flag}, and between samples the force is
// beta (u_f - v) + F_p with the current v: the drag's response to the particle's own velocity
// stays implicit in every step, only its dependence on the position (u_f, eps) and on Re is held.
static inline void particle_force(const ms_fluid* f, const double x[3], const double v[3], double r, bool pforce, double* h,
                                  bool due, double Fi[3])
{
    if (h && !due && h[7] != 0.0) {
        const double b = h[3];
        for (int c = 0; c < 3; c++) Fi[c] = b * (h[c] - v[c]) + h[4 + c];
        return;
    }
    double uf[3], wv[3], g[3] = {0, 0, 0};
    double b = particle_sample(f, x, v, r, uf, wv, pforce ? g : NULL);
    Fi[0] = b * wv[0]; Fi[1] = b * wv[1]; Fi[2] = b * wv[2];
    double fp[3] = {0, 0, 0};
    if (pforce) {
        double V = (4.0 / 3.0) * M_PI * r * r * r;
        for (int c = 0; c < 3; c++) {
            fp[c] = -V * g[c];
            Fi[c] -= V * g[c];
        }
    }
    if (!h) return;
    h[0] = uf[0]; h[1] = uf[1]; h[2] = uf[2];
    h[3] = b;
    h[4] = fp[0]; h[5] = fp[1]; h[6] = fp[2];
    h[7] = 1.0;
}

static ms_status force_term(void* ctx, ms_world* w, double* F, double* T)
{
    (void)T;
    ms_fluid* f = ctx;
    const dem_particles* p = &w->p;
    const size_t n = p->n;
    f->t_flow = ms_world_time(w); // a pulsating analytic flow is evaluated at the particles' time
    if (n == 0 && !cp_distributed()) { // (under mpirun a rank without particles still joins the sums below)
        memset(f->stats.coupling_force, 0, sizeof f->stats.coupling_force);
        f->stats.coupled_particles = 0;
        return MS_OK;
    }
    if (f->pforce_cap < 3 * n) {
        size_t nc = 3 * n + 3 * n / 2 + 48;
        double* q = ms_realloc(f->pforce, f->pforce_cap * sizeof(double), nc * sizeof(double));
        if (!q) return ms_error(MS_ERR_NOMEM, "out of memory (coupling)");
        f->pforce = q;
        f->pforce_cap = nc;
    }
    const ms_coupling_def* cd = &f->def.coupling;
    const bool two = cd->two_way && f->def.solver == MS_FLUID_NAVIER_STOKES;
    if (two && f->dep_cap < n) { // the reaction's stencils, found on the team below
        size_t nc = n + n / 2 + 16;
        size_t* qi = ms_realloc(f->dep_idx, f->dep_cap * FL_CIC_MAX * sizeof(size_t), nc * FL_CIC_MAX * sizeof(size_t));
        if (!qi) return ms_error(MS_ERR_NOMEM, "out of memory (coupling)");
        f->dep_idx = qi;
        double* qw = ms_realloc(f->dep_w, f->dep_cap * FL_CIC_MAX * sizeof(double), nc * FL_CIC_MAX * sizeof(double));
        if (!qw) return ms_error(MS_ERR_NOMEM, "out of memory (coupling)");
        f->dep_w = qw;
        f->dep_cap = nc;
    }
    double* pf = f->pforce;
    size_t* didx = f->dep_idx;
    double* dw = f->dep_w;
    const bool pforce = cd->pressure_force;
    const double* x = p->x;
    const double* v = p->v;
    const double* rad = p->radius;
    double* hold = f->col_hold >= 0 ? dem_col(p, f->col_hold) : NULL;
    // the first evaluation after a fluid advance (world steps 1, N + 1, ...: N divides the interval)
    const int64_t N = cd->sample_every > 1 ? cd->sample_every : 1;
    const bool due = w->step < 1 || (w->step - 1) % N == 0;
    int dcnt = 0; // stencil size: the same for every particle (4 cells in 2-D, 8 in 3-D)
#pragma omp parallel for schedule(static) reduction(max : dcnt) if (DEM_PAR(w, n))
    for (size_t i = 0; i < n; i++) {
        MS_PAR_NOTE(FLUID_COUPLING, i == 0);
        double Fi[3];
        particle_force(f, &x[3 * i], &v[3 * i], rad[i], pforce, hold ? &hold[8 * i] : NULL, due, Fi);
        for (int c = 0; c < 3; c++) {
            F[3 * i + c] += Fi[c];
            pf[3 * i + c] = Fi[c];
        }
        if (two) {
            int cnt = cp_cic(&f->g, &x[3 * i], &didx[FL_CIC_MAX * i], &dw[FL_CIC_MAX * i]);
            dcnt = cnt > dcnt ? cnt : dcnt;
        }
    }
    // totals and (two-way) the reaction impulse, in particle order: only these sums stay serial,
    // so the cell sums are those of one thread whatever the team (the stencils are per particle)
    const double dt = w->def.dt;
    double tot[3] = {0, 0, 0};
    for (size_t i = 0; i < n; i++) {
        for (int c = 0; c < 3; c++) tot[c] += pf[3 * i + c];
        if (two) {
            double J[3] = {-pf[3 * i] * dt, -pf[3 * i + 1] * dt, -pf[3 * i + 2] * dt};
            cp_deposit_impulse_at(f, dcnt, &didx[FL_CIC_MAX * i], &dw[FL_CIC_MAX * i], J);
        }
    }
    if (two) f->acc_time += dt;
    double cnt = (double)n;
    if (cp_distributed()) { ms_parallel_reduce(tot, 3, 0); ms_parallel_reduce(&cnt, 1, 0); } // totals over the ranks
    for (int c = 0; c < 3; c++) f->stats.coupling_force[c] = tot[c];
    f->stats.coupled_particles = (size_t)cnt;
    return MS_OK;
}

static void resolve_flow_wall(ms_flow_def* fl, const ms_world* w, ms_status* st)
{
    if (!fl->wall[0] || (fl->type != MS_FLOW_CYLINDER_POTENTIAL && fl->type != MS_FLOW_CYLINDER_OSEEN)) return;
    for (int k = 0; k < w->nuser_walls; k++) {
        const ms_wall_def* wd = &w->user_walls[k];
        if (strcmp(wd->name, fl->wall) != 0) continue;
        if (wd->type != MS_WALL_CYLINDER) { *st = ms_error(MS_ERR_INPUT, "fluid.flow.wall: wall '%s' is not a cylinder", fl->wall); return; }
        memcpy(fl->center, wd->center, sizeof fl->center);
        memcpy(fl->axis, wd->axis, sizeof fl->axis);
        fl->radius = wd->radius;
        return;
    }
    *st = ms_error(MS_ERR_INPUT, "fluid.flow.wall: no wall named '%s'", fl->wall);
}

ms_status ms_fluid_attach(ms_world* w, const ms_fluid_def* def, ms_fluid** out)
{
    *out = NULL;
    if (def->cookie != MS_FLUID_DEF_COOKIE) return ms_error(MS_ERR_INPUT, "fluid def not initialised with ms_fluid_def_default()");
    if (def->solver == MS_FLUID_NONE) return MS_OK;
    ms_fluid_def d = *def;
    static const char* face[6] = {"x_min", "x_max", "y_min", "y_max", "z_min", "z_max"};
    for (int a = 0; a < 3; a++) {
        d.lo[a] = w->def.lo[a];
        d.hi[a] = w->def.hi[a];
        d.periodic[a] = w->def.periodic[a];
        if (d.periodic[a] && !(a == 2 && d.cells[2] == 1))
            for (int s = 0; s < 2; s++)
                if (def->bc_given[2 * a + s] && def->bc[2 * a + s].type != MS_BC_PERIODIC)
                    return ms_error(MS_ERR_INPUT, "fluid.boundaries.%s: the %c axis is periodic (domain.periodic): leave this face out",
                                    face[2 * a + s], "xyz"[a]);
    }
    if (d.cells[0] <= 0 && !(d.cell_size > 0)) { // no grid given (analytic flows): 32 cells along the longest side
        double L = 0;
        for (int a = 0; a < 3; a++) if (d.hi[a] - d.lo[a] > L) L = d.hi[a] - d.lo[a];
        d.cell_size = L / 32;
    }
    d.density = w->def.fluid_density;
    d.viscosity = w->def.fluid_viscosity;
    if (d.immersed_walls) {
        d.nwalls = w->nuser_walls;
        d.walls = w->user_walls;
    }
    ms_status st = MS_OK;
    resolve_flow_wall(&d.flow, w, &st);
    if (st != MS_OK) return st;
    if (d.solver == MS_FLUID_ANALYTIC && d.coupling.two_way)
        ms_log(MS_LOG_INFO, "fluid: an analytic flow is not changed by the particles (one-way coupling)");
    const int se = d.coupling.sample_every;
    if (se < 1 || (d.coupling.interval > 0 && d.coupling.interval % se != 0) || (d.coupling.interval == 0 && se != 1))
        return ms_error(MS_ERR_INPUT, "fluid.coupling.sample_every = %d DEM steps with interval %s%d: allowed: an integer >= 1 "
                        "that divides the interval (1 with interval: auto)", se, d.coupling.interval > 0 ? "" : "auto, ",
                        d.coupling.interval);
    ms_fluid* f = ms_fluid_create(&d, &st);
    if (!f) return st;
    f->world_dt = w->def.dt;
    f->attached = true;
    f->col_hold = -1;
    ms_force_term term = {"fluid", force_term, f, fl_fluid_free};
    st = ms_world_add_force_term(w, &term);
    if (st != MS_OK) { ms_fluid_destroy(&f); return st; }
    if (se > 1) { // the held values travel with the particle and are checkpointed (a restart continues bitwise)
        static const dem_column_def hold = {"fluid_hold", DEM_COL_F64, 8, true, DEM_COL_TRAVELS};
        st = dem_column_add(w, &hold, &f->col_hold);
        if (st != MS_OK) return st; // the world owns the fluid already (freed with it)
    }
    fl_fluid_disown(f); // the world owns the fluid from here: ms_fluid_destroy only clears handles
    *out = f;
    return MS_OK;
}

// The start of a coupling interval: eps from the particle positions; (two-way Navier-Stokes) the
// particles' drag coefficients summed per cell, and with the semi-implicit scheme the face
// coefficients K = sum beta w / V_cell and Q = sum beta v w / V_cell of the liquid's drag source
// Q - K u^(n+1) (docs/fluid.md "Semi-implicit drag"); the smallest particle relaxation time
// m_i / beta_i. Returns max over the cells of sum beta / (rho_f V_cell), 1/s (the drag number
// per second of fluid step). Particle order, one thread: independent of the thread count.
static double couple_prepare(ms_fluid* f, ms_world* w)
{
    const dem_particles* p = &w->p;
    const size_t n = p->n;
    cp_void_fraction(f, n, p->x, p->radius); // drag correction, output, statistics
    const bool dep = f->acc_beta && f->def.coupling.two_way;
    const size_t N = f->g.size;
    if (dep) {
        memset(f->acc_beta, 0, sizeof(double) * N);
        for (int c = 0; c < 3; c++) if (f->qdrag[c]) memset(f->qdrag[c], 0, sizeof(double) * N);
    }
    double tmin = INFINITY;
    for (size_t i = 0; i < n; i++) {
        double wv[3];
        double b = particle_beta(f, &p->x[3 * i], &p->v[3 * i], p->radius[i], wv, NULL);
        if (b > 0 && p->mass[i] < tmin * b) tmin = p->mass[i] / b;
        if (dep) cp_deposit_drag(f, &p->x[3 * i], b, &p->v[3 * i]);
    }
    if (cp_distributed()) ms_parallel_reduce(&tmin, 1, 2); // min over the ranks
    f->stats.min_relaxation_time = tmin;
    // velocity Verlet takes the drag explicitly: stable for dt < 2 tau, accurate for dt << tau
    const double dt = w->def.dt;
    if (isfinite(tmin) && dt > 0.2 * tmin && !f->warned_relax) {
        f->warned_relax = true;
        ms_log(MS_LOG_WARN, "coupling: the DEM time step %.3g s is %.2f times the smallest particle relaxation time m/beta = %.3g s "
               "(voidage-corrected drag at t = %.6g s): the DEM's explicit drag is %s (allowed: dt/tau <= 0.2; above 2 it is unstable); "
               "lower numerics.dt", dt, dt / tmin, tmin, ms_world_time(w), dt >= 2 * tmin ? "unstable" : "inaccurate");
    }
    return dep ? cp_drag_faces(f) / f->rho : 0.0;
}

// The rest of the interval's fluid half: the explicit source and the fluid advance over T.
static ms_status couple_finish(ms_fluid* f, ms_world* w, double T, double kmax)
{
    f->stats.drag_number = T * kmax;
    f->stats.interval = (int64_t)llround(T / w->def.dt);
    if (f->def.coupling.drag_scheme == MS_DRAG_EXPLICIT && f->stats.drag_number > 2 && !f->warned_drag) {
        f->warned_drag = true;
        ms_log(MS_LOG_WARN, "coupling: the drag number dt_fluid sum(beta)/(rho_f V_cell) reaches %.3g at t = %.6g s: the explicit "
               "drag is unstable above 2 (fluid.coupling.drag_scheme: semi-implicit, or a smaller interval)", f->stats.drag_number,
               ms_world_time(w));
    }
    cp_source_from_impulse(f, T);
    ms_status st = ms_fluid_advance(f, T);
    f->kdrag_valid = false; // the coefficients belong to this interval
    return st;
}

ms_status ms_fluid_couple_advance(ms_fluid* f, ms_world* w, double dt)
{
    double kmax = couple_prepare(f, w);
    return couple_finish(f, w, dt, kmax);
}

// The adaptive interval: as many DEM steps as keep one fluid step within its Courant limit and
// the drag number dt_fluid kmax within max_drag_number, at most max_interval, at least one.
static int64_t adaptive_interval(const ms_fluid* f, const ms_world* w, double kmax)
{
    const ms_coupling_def* cd = &f->def.coupling;
    const double dt = w->def.dt;
    double T = ms_fluid_dt(f); // Courant limit (INFINITY for analytic flows)
    if (kmax > 0 && cd->max_drag_number / kmax < T) T = cd->max_drag_number / kmax;
    double k = floor(T / dt * (1 + 1e-12));
    if (!(k < (double)cd->max_interval)) return cd->max_interval;
    return k < 1 ? 1 : (int64_t)k;
}

ms_status ms_fluid_world_step(ms_fluid* f, ms_world* w, int64_t nsteps)
{
    if (!f) return ms_world_step(w, nsteps);
    if (w->step < 0) MS_TRY(ms_world_step(w, 0)); // insertion and the first force evaluation
    const int64_t iv = f->def.coupling.interval;
    while (nsteps > 0) {
        int64_t now = ms_world_step_count(w), k;
        if (iv > 0) {
            int64_t since = now % iv;
            if (since == 0) MS_TRY(ms_fluid_couple_advance(f, w, (double)iv * w->def.dt));
            k = iv - since;
        } else {
            if (now >= f->next_couple) {
                double kmax = couple_prepare(f, w);
                int64_t m = adaptive_interval(f, w, kmax);
                MS_TRY(couple_finish(f, w, (double)m * w->def.dt, kmax));
                f->next_couple = now + m;
            }
            k = f->next_couple - now;
        }
        if (k > nsteps) k = nsteps;
        MS_TRY(ms_world_step(w, k));
        nsteps -= k;
    }
    return MS_OK;
}
