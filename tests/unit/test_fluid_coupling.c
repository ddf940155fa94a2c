// CFD-DEM coupling through the DEM code path: a sphere settling to its Stokes terminal velocity
// (analytic still liquid and the Navier-Stokes liquid, one-way), a sphere picked up by a uniform
// stream with the relaxation time tau = rho_p d^2 / (18 mu), the total momentum of liquid and
// particles under two-way coupling, a wire's potential flow taken from the DEM wall, and the
// checks of ms_fluid_attach.
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fluid/fluid_internal.h"
#include "magsep/fluid.h"
#include "test_util.h"

static ms_material_def glass(void)
{
    ms_material_def m;
    memset(&m, 0, sizeof m);
    snprintf(m.name, sizeof m.name, "glass");
    m.density = 2500; m.youngs_modulus = 1e7; m.poisson_ratio = 0.25; m.restitution = 0.5; m.friction = 0.5;
    return m;
}

static ms_world* world_new(const ms_material_def* mat, double L, bool periodic, double gz, double dt)
{
    ms_world_def def = ms_world_def_default();
    for (int c = 0; c < 3; c++) {
        def.lo[c] = 0; def.hi[c] = L;
        def.periodic[c] = periodic;
        def.gravity[c] = 0;
    }
    def.gravity[2] = gz;
    def.fluid_density = 1000;
    def.fluid_viscosity = 1e-3;
    def.dt = dt;
    def.nmaterials = 1;
    def.materials = mat;
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    if (!w) fail_msg("%s", ms_last_error());
    return w;
}

static ms_fluid_def still_liquid(void)
{
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_ANALYTIC;
    d.flow.type = MS_FLOW_UNIFORM;
    d.coupling.drag = MS_DRAG_STOKES;
    d.coupling.two_way = false;
    d.coupling.interval = 10;
    d.cells[0] = d.cells[1] = d.cells[2] = 4;
    return d;
}

// (rho_p - rho_f) V g = 3 pi mu d v_t: v_t = (rho_p - rho_f) g d^2 / (18 mu).
static void settle(bool navier_stokes)
{
    ms_material_def m = glass();
    const double d = 50e-6, tau = 2500 * d * d / (18 * 1e-3);
    const double vt = (2500 - 1000) * 9.81 * d * d / (18 * 1e-3);
    ms_world* w = world_new(&m, 0.01, false, -9.81, tau / 200);
    double x[3] = {0.005, 0.005, 0.008};
    assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, 0.5 * d, 0, 0, NULL), MS_OK);
    ms_fluid_def fd = still_liquid();
    if (navier_stokes) {
        fd.solver = MS_FLUID_NAVIER_STOKES;
        fd.cells[0] = fd.cells[1] = fd.cells[2] = 8;
    }
    ms_fluid* f = NULL;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_OK);
    assert_non_null(f);
    // at t = tau: v = -v_t (1 - 1/e) (the half-step velocity in the drag: error ~ dt / tau)
    assert_int_equal(ms_fluid_world_step(f, w, 200), MS_OK);
    ms_particle_view v = ms_world_particles(w);
    ASSERT_REL(v.v[2], -vt * (1 - exp(-1.0)), 5e-3);
    assert_int_equal(ms_fluid_world_step(f, w, 200 * 14), MS_OK);
    v = ms_world_particles(w);
    ASSERT_REL(v.v[2], -vt, 1e-6);
    ASSERT_ABS(v.v[0], 0, 1e-15);
    ms_fluid_stats s;
    ms_fluid_stats_get(f, &s);
    ASSERT_REL(s.coupling_force[2], (2500 - 1000) * 9.81 * M_PI / 6 * d * d * d, 1e-6); // drag holds the weight
    ASSERT_REL(ms_fluid_time(f), ms_world_time(w), 1e-9); // the fluid leads by less than one interval
    if (navier_stokes) ASSERT_ABS(s.max_velocity, 0, 1e-14); // one-way: the liquid stays at rest
    ms_world_destroy(&w);
    ms_fluid_destroy(&f);
}

static void test_settling_analytic(void** state)
{
    (void)state;
    settle(false);
}

static void test_settling_navier_stokes(void** state)
{
    (void)state;
    if (!ms_fluid_have_solver()) skip();
    settle(true);
}

// Uniform stream U, sphere at rest, no gravity: v = U (1 - exp(-t/tau)).
static void test_stream_relaxation(void** state)
{
    (void)state;
    ms_material_def m = glass();
    const double d = 40e-6, tau = 2500 * d * d / (18 * 1e-3), U = 0.02;
    ms_world* w = world_new(&m, 0.05, true, 0.0, tau / 2000);
    double x[3] = {0.01, 0.02, 0.03};
    assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, 0.5 * d, 0, 0, NULL), MS_OK);
    ms_fluid_def fd = still_liquid();
    fd.flow.velocity[0] = U;
    fd.coupling.pressure_force = true; // zero pressure gradient in a uniform stream
    ms_fluid* f = NULL;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_OK);
    for (int k = 1; k <= 3; k++) {
        assert_int_equal(ms_fluid_world_step(f, w, 2000), MS_OK);
        ms_particle_view v = ms_world_particles(w);
        double t = ms_world_time(w);
        double tau_fit = -t / log(1 - v.v[0] / U);
        print_message("t = %.1f tau: v/U = %.6f, fitted tau / tau = %.5f\n", t / tau, v.v[0] / U, tau_fit / tau);
        ASSERT_REL(tau_fit, tau, 1e-3);
        ASSERT_ABS(v.v[1], 0, 1e-15);
    }
    ms_world_destroy(&w);
    ms_fluid_destroy(&f);
}

// Two-way coupling in a periodic box without gravity: the liquid's momentum, the particles'
// momentum and the impulse still pending (collected since the last fluid step) add up to the
// initial momentum (to the 1e-9 tolerance of the implicit viscous solve). Velocity Verlet applies each force evaluation over dt except the first and
// the last (half each): that half-kick difference is accounted for.
static void momentum_two_way(ms_drag_scheme scheme)
{
    ms_material_def m = glass();
    const double L = 2e-3, d = 100e-6, dt = 1e-5;
    ms_world* w = world_new(&m, L, true, 0.0, dt);
    const double pos[4][3] = {{0.5e-3, 0.5e-3, 0.5e-3}, {1.5e-3, 0.6e-3, 1.1e-3}, {0.7e-3, 1.4e-3, 1.6e-3}, {1.3e-3, 1.5e-3, 0.4e-3}};
    const double vel[4][3] = {{0.01, 0, 0}, {0, 0.008, -0.004}, {-0.005, 0.003, 0.01}, {0.006, -0.007, 0.002}};
    for (int k = 0; k < 4; k++) assert_int_equal(ms_world_add_particle(w, pos[k], vel[k], NULL, 0.5 * d, 0, 0, NULL), MS_OK);
    ms_fluid_def fd = ms_fluid_def_default();
    fd.solver = MS_FLUID_NAVIER_STOKES;
    fd.cells[0] = fd.cells[1] = fd.cells[2] = 8;
    fd.coupling.interval = 10;
    fd.coupling.smoothing = 1.5e-4;
    fd.coupling.drag_scheme = scheme;
    ms_fluid* f = NULL;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_OK);
    double P0[3] = {0, 0, 0};
    ms_particle_view v = ms_world_particles(w);
    for (size_t i = 0; i < v.n; i++)
        for (int c = 0; c < 3; c++) P0[c] += v.mass[i] * v.v[3 * i + c];
    assert_int_equal(ms_world_step(w, 0), MS_OK); // first force evaluation
    ms_fluid_stats s;
    ms_fluid_stats_get(f, &s);
    double F0[3] = {s.coupling_force[0], s.coupling_force[1], s.coupling_force[2]};
    assert_int_equal(ms_fluid_world_step(f, w, 405), MS_OK);
    ms_fluid_stats_get(f, &s);
    v = ms_world_particles(w);
    double Pp[3] = {0, 0, 0}, Pq[3] = {0, 0, 0};
    for (size_t i = 0; i < v.n; i++)
        for (int c = 0; c < 3; c++) Pp[c] += v.mass[i] * v.v[3 * i + c];
    const fl_grid* G = &f->g;
    for (int k = 0; k < G->n[2]; k++)
        for (int j = 0; j < G->n[1]; j++)
            for (int i = 0; i < G->n[0]; i++)
                for (int c = 0; c < G->dim; c++) { // (a 2-D flow keeps no z arrays)
                    size_t q = fl_idx(G, i, j, k);
                    Pq[c] += f->acc_imp[c][q];
                    // semi-implicit drag: less what the implicit part gave (docs/fluid.md; periodic: all faces free)
                    if (f->given[c]) Pq[c] -= G->h[0] * G->h[1] * G->h[2] * f->given[c][q];
                }
    double pn = sqrt(P0[0] * P0[0] + P0[1] * P0[1] + P0[2] * P0[2]);
    for (int c = 0; c < 3; c++) {
        double tot = s.momentum[c] + Pq[c] + Pp[c] + 0.5 * dt * (F0[c] + s.coupling_force[c]);
        print_message("%c: liquid %.6e  particles %.6e  pending %.3e  total - initial %.2e\n", "xyz"[c], s.momentum[c], Pp[c], Pq[c], tot - P0[c]);
        ASSERT_ABS(tot - P0[c], 0, 1e-9 * pn); // the implicit viscous solve is converged to 1e-9
        assert_true(fabs(s.momentum[c]) > 1e-3 * fabs(P0[c])); // momentum did go to the liquid
    }
    assert_true(s.max_velocity > 0);
    assert_true(s.min_void_fraction < 1.0);
    ms_world_destroy(&w);
    ms_fluid_destroy(&f);
}

static void test_momentum_two_way(void** state)
{
    (void)state;
    if (!ms_fluid_have_solver()) skip();
    momentum_two_way(MS_DRAG_EXPLICIT);
    momentum_two_way(MS_DRAG_SEMI_IMPLICIT); // (the pending impulse less what the implicit drag gave)
}

// A wire as a DEM wall; the potential flow around it takes the wall's geometry: a particle at
// rest far upstream on the stagnation line feels a drag along the stream only, and the pressure
// gradient force pushes it towards the wire.
static void test_wire_flow_from_wall(void** state)
{
    (void)state;
    ms_material_def m = glass();
    ms_world_def def = ms_world_def_default();
    for (int c = 0; c < 3; c++) { def.lo[c] = 0; def.hi[c] = 0.01; def.gravity[c] = 0; }
    def.fluid_density = 1000;
    def.fluid_viscosity = 1e-3;
    def.dt = 1e-6;
    ms_wall_def wire;
    memset(&wire, 0, sizeof wire);
    snprintf(wire.name, sizeof wire.name, "wire");
    wire.type = MS_WALL_CYLINDER;
    wire.center[0] = 0.005; wire.center[1] = 0.005; wire.center[2] = 0.005;
    wire.axis[1] = 1;
    wire.radius = 1e-3;
    def.nwalls = 1; def.walls = &wire;
    def.nmaterials = 1; def.materials = &m;
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    assert_non_null(w);
    double x[3] = {0.002, 0.005, 0.005};
    assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, 20e-6, 0, 0, NULL), MS_OK);
    ms_fluid_def fd = ms_fluid_def_default();
    fd.solver = MS_FLUID_ANALYTIC;
    fd.flow.type = MS_FLOW_CYLINDER_POTENTIAL;
    fd.flow.velocity[0] = 0.01;
    snprintf(fd.flow.wall, sizeof fd.flow.wall, "wire");
    fd.coupling.two_way = false;
    fd.coupling.drag = MS_DRAG_STOKES;
    fd.cells[0] = 0;
    ms_fluid* f = NULL;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_OK);
    assert_int_equal(ms_world_step(w, 0), MS_OK); // the force at t = 0 (particle at rest)
    ms_fluid_stats s;
    ms_fluid_stats_get(f, &s);
    // u at x: on the stagnation line u = U (1 - a^2 / r^2), r = 3 mm
    double ux = 0.01 * (1 - 1.0 / 9.0);
    double drag = 3 * M_PI * 1e-3 * 40e-6 * ux;
    double V = 4.0 / 3.0 * M_PI * 20e-6 * 20e-6 * 20e-6;
    // Bernoulli: p = rho/2 (U^2 - u^2) rises towards the stagnation point: dp/dx = -rho u du/dx,
    // du/dx = -2 U a^2 / r^3 upstream; the force -V dp/dx points upstream
    double dudx = -0.01 * 2 * 1e-6 / 27e-9;
    double fp = V * 1000 * ux * dudx;
    ASSERT_REL(s.coupling_force[0], drag + fp, 1e-12);
    assert_int_equal(ms_fluid_world_step(f, w, 20), MS_OK);
    ASSERT_ABS(s.coupling_force[1], 0, 1e-20);
    ASSERT_ABS(s.coupling_force[2], 0, 1e-20);
    ms_world_destroy(&w);
    ms_fluid_destroy(&f);
    // unknown wall name, a face on a periodic axis, solver none
    def.periodic[2] = true;
    w = ms_world_create(&def, &st);
    snprintf(fd.flow.wall, sizeof fd.flow.wall, "wyre");
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_ERR_INPUT);
    assert_non_null(strstr(ms_last_error(), "wyre"));
    fd.flow.wall[0] = 0;
    fd.flow.type = MS_FLOW_UNIFORM;
    fd.bc_given[MS_FACE_ZMIN] = true;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_ERR_INPUT);
    fd.bc_given[MS_FACE_ZMIN] = false;
    fd.solver = MS_FLUID_NONE;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_OK);
    assert_null(f);
    assert_int_equal(ms_fluid_world_step(NULL, w, 2), MS_OK);
    ms_world_destroy(&w);
}

void cp_sample(const ms_fluid* f, const double x[3], double u[3], double* eps_out, double g[3]); // couple.c

// The coupling's one-pass sample of the liquid velocity, void fraction and pressure gradient
// (cp_sample, src/coupling/couple.c) against the three interpolations it replaces
// (ms_fluid_velocity, ms_fluid_void_fraction, ms_fluid_pressure_gradient): bitwise equal, since
// it must not change a result, on 3-D periodic and 2-D walled grids, at points inside, on cell
// and face planes, in the ghost layers and beyond the box (clamped or wrapped). The fields are
// random over the whole padded arrays, so a wrong cell, fraction, stride or order shows.
static void sample_case(bool three_d)
{
    ms_material_def m = glass();
    ms_world_def def = ms_world_def_default();
    const double L[3] = {2e-3, 1.5e-3, three_d ? 1e-3 : 2e-4};
    for (int c = 0; c < 3; c++) { def.lo[c] = 0; def.hi[c] = L[c]; def.gravity[c] = 0; }
    def.periodic[0] = three_d; def.periodic[1] = false; def.periodic[2] = true;
    def.fluid_density = 1000; def.fluid_viscosity = 1e-3; def.dt = 1e-5;
    def.nmaterials = 1; def.materials = &m;
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    assert_non_null(w);
    ms_fluid_def fd = ms_fluid_def_default();
    fd.solver = MS_FLUID_NAVIER_STOKES;
    fd.cells[0] = 8; fd.cells[1] = 6; fd.cells[2] = three_d ? 5 : 1;
    ms_fluid* f = NULL;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_OK);
    const fl_grid* G = &f->g;
    assert_int_equal(G->dim, three_d ? 3 : 2);
    uint64_t r = 88172645463325252ull;
#define RND() (r ^= r << 13, r ^= r >> 7, r ^= r << 17, (double)(r >> 11) * 0x1.0p-53)
    for (size_t q = 0; q < G->size; q++) {
        for (int c = 0; c < 3; c++) if (f->u[c]) f->u[c][q] = RND() - 0.5;
        f->p[q] = 100.0 * RND();
        f->eps[q] = 0.5 + 0.5 * RND();
    }
    int checked = 0;
    for (int k = 0; k < 4000; k++) {
        double x[3];
        for (int c = 0; c < 3; c++) {
            double t = RND();
            if (k % 4 == 1) t = floor(t * 2 * G->n[c]) / (2.0 * G->n[c]); // on a face or a cell-centre plane
            if (k % 4 == 2) t = -0.2 + 1.4 * t;                            // near and beyond the box
            x[c] = def.lo[c] + t * L[c];
        }
        double u0[3], g0[3], u1[3], g1[3], e1 = -1, e0 = ms_fluid_void_fraction(f, x);
        ms_fluid_velocity(f, x, u0);
        ms_fluid_pressure_gradient(f, x, g0);
        cp_sample(f, x, u1, &e1, g1);
        assert_memory_equal(u0, u1, sizeof u0);
        assert_memory_equal(g0, g1, sizeof g0);
        assert_memory_equal(&e0, &e1, sizeof e0);
        double u2[3];
        cp_sample(f, x, u2, NULL, NULL); // velocity only
        assert_memory_equal(u0, u2, sizeof u0);
        checked++;
    }
#undef RND
    print_message("%s: %d points bitwise equal\n", three_d ? "3-D periodic" : "2-D walled", checked);
    ms_world_destroy(&w);
    ms_fluid_destroy(&f);
}

static void test_sample_equals_interpolations(void** state)
{
    (void)state;
    if (!ms_fluid_have_solver()) skip();
    sample_case(true);
    sample_case(false);
}

// Held coupling (coupling.sample_every, docs/fluid.md "Held coupling"). In a uniform stream with
// Stokes drag u_f and beta do not depend on where the particle is or how fast it moves, so the
// held force beta (u_f - v), taken with the current v, is the every-step force bit for bit: the
// trajectories of sample_every 5 and 1 must be bitwise equal. Six spheres of different radii
// (different beta), placed against the cell order and re-sorted at every list build (their
// held values must travel with them), one inserted mid-run (never sampled: it must be sampled
// at once), and against the closed form v = U (1 - exp(-t/tau)).
static void held_run(int sample_every, double out_v[7][3], int64_t ids[7], bool* permuted)
{
    ms_material_def m = glass();
    const double U = 0.02, d0 = 20e-6, tau0 = 2500 * d0 * d0 / (18 * 1e-3);
    ms_world_def def = ms_world_def_default();
    for (int c = 0; c < 3; c++) { def.lo[c] = 0; def.hi[c] = 2e-3; def.periodic[c] = true; def.gravity[c] = 0; }
    def.fluid_density = 1000; def.fluid_viscosity = 1e-3; def.dt = tau0 / 400;
    def.nmaterials = 1; def.materials = &m; def.sort_every = 1; def.particle_contacts = false;
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    assert_non_null(w);
    for (int k = 0; k < 6; k++) { // the largest x first: the sort moves them
        double x[3] = {1.9e-3 - 3e-4 * k, 1e-3 + 1e-4 * (k % 2), 1e-3};
        double v0[3] = {0.0, 0.004 * (k % 3) - 0.004, 0.0};
        assert_int_equal(ms_world_add_particle(w, x, v0, NULL, 0.5 * d0 * (1.0 + 0.3 * k), 0, 0, NULL), MS_OK);
    }
    ms_fluid_def fd = still_liquid();
    fd.flow.velocity[0] = U;
    fd.coupling.interval = 10;
    fd.coupling.sample_every = sample_every;
    ms_fluid* f = NULL;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_OK);
    assert_int_equal(ms_fluid_world_step(f, w, 37), MS_OK);
    double x[3] = {1e-3, 1e-3, 1.5e-3};
    assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, 0.5 * d0, 0, 0, NULL), MS_OK);
    assert_int_equal(ms_fluid_world_step(f, w, 1963), MS_OK);
    ms_particle_view v = ms_world_particles(w);
    assert_int_equal((int)v.n, 7);
    *permuted = false;
    for (size_t i = 0; i < v.n; i++) {
        ids[i] = v.id[i];
        if (v.id[i] != (int64_t)i) *permuted = true;
        for (int c = 0; c < 3; c++) out_v[i][c] = v.v[3 * i + c];
        const double r = v.radius[i], tau = 2500 * 4 * r * r / (18 * 1e-3);
        const double t = v.id[i] == 6 ? ms_world_time(w) - 37 * def.dt : ms_world_time(w);
        ASSERT_REL(v.v[3 * i], U * (1 - exp(-t / tau)), 3e-3); // velocity Verlet: error ~ dt / tau
    }
    ms_world_destroy(&w);
    ms_fluid_destroy(&f);
}

static void test_held_coupling(void** state)
{
    (void)state;
    double v1[7][3], v5[7][3];
    int64_t id1[7], id5[7];
    bool p1, p5;
    held_run(1, v1, id1, &p1);
    held_run(5, v5, id5, &p5);
    assert_true(p1 && p5); // the sort did reorder the particles
    for (int i = 0; i < 7; i++) {
        assert_int_equal(id1[i], id5[i]);
        for (int c = 0; c < 3; c++) assert_memory_equal(&v1[i][c], &v5[i][c], sizeof(double));
    }
    // sample_every must divide a fixed interval, and be 1 with interval: auto
    ms_material_def m = glass();
    ms_world* w = world_new(&m, 0.01, true, 0.0, 1e-6);
    ms_fluid_def fd = still_liquid();
    fd.coupling.sample_every = 3;
    ms_fluid* f = NULL;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_ERR_INPUT);
    assert_non_null(strstr(ms_last_error(), "sample_every"));
    fd.coupling.interval = 0;
    fd.coupling.sample_every = 2;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_ERR_INPUT);
    assert_null(f);
    ms_world_destroy(&w);
}

// Held coupling in a non-uniform flow (the potential flow past a cylinder): the fluid force on
// a moving sphere at each step, against the every-step formula F = beta (u_f(x) - v) at the
// position and half-step velocity the force term saw (recorded by the `moved` hook). At the
// sampling steps (world steps 1, 6, 11, ... with sample_every 5) the two agree to round-off; in
// between the held u_f lags the particle, so they differ, by about |grad u| |v| dt / |u_f - v|
// per step since the sample (here ~1e-5), not more than 1e-3.
typedef struct { double x[3], v[3]; } held_seen;
static ms_status held_moved(void* ctx, ms_world* w, size_t* nrem)
{
    (void)nrem;
    held_seen* s = ctx;
    ms_particle_view v = ms_world_particles(w);
    memcpy(s->x, v.x, sizeof s->x);
    memcpy(s->v, v.v, sizeof s->v);
    return MS_OK;
}

static void test_held_coupling_samples(void** state)
{
    (void)state;
    ms_material_def m = glass();
    const double d = 20e-6, tau = 2500 * d * d / (18 * 1e-3), U = 0.02;
    ms_world* w = world_new(&m, 0.01, false, 0.0, tau / 400);
    double x[3] = {0.0035, 0.0052, 0.005}, v0[3] = {0.02, 0.01, 0.0};
    assert_int_equal(ms_world_add_particle(w, x, v0, NULL, 0.5 * d, 0, 0, NULL), MS_OK);
    ms_fluid_def fd = still_liquid();
    fd.flow.type = MS_FLOW_CYLINDER_POTENTIAL;
    fd.flow.velocity[0] = U;
    fd.flow.center[0] = 0.005; fd.flow.center[1] = 0.005; fd.flow.center[2] = 0.005;
    fd.flow.axis[2] = 1.0;
    fd.flow.radius = 1e-3;
    fd.coupling.pressure_force = false;
    fd.coupling.interval = 10;
    fd.coupling.sample_every = 5;
    ms_fluid* f = NULL;
    assert_int_equal(ms_fluid_attach(w, &fd, &f), MS_OK);
    held_seen seen;
    ms_world_hooks hk = {NULL, NULL, held_moved, &seen};
    ms_world_set_hooks(w, &hk);
    assert_int_equal(ms_fluid_world_step(f, w, 1), MS_OK); // the first evaluations are samples
    double dmax = 0, dsample = 0;
    for (int s = 2; s <= 60; s++) {
        assert_int_equal(ms_fluid_world_step(f, w, 1), MS_OK);
        assert_int_equal((int)ms_world_step_count(w), s);
        double u[3], F[3];
        ms_fluid_velocity(f, seen.x, u);
        ms_fluid_drag_force(MS_DRAG_STOKES, MS_VOIDAGE_NONE, 1000, 1e-3, d, 1.0, u, seen.v, F);
        ms_fluid_stats st;
        ms_fluid_stats_get(f, &st);
        double e = 0, nF = 0;
        for (int c = 0; c < 3; c++) { e += pow(st.coupling_force[c] - F[c], 2); nF += F[c] * F[c]; }
        e = sqrt(e / nF);
        if ((s - 1) % 5 == 0) dsample = e > dsample ? e : dsample;
        else {
            assert_true(e > 1e-9); // held: not the every-step value
            dmax = e > dmax ? e : dmax;
        }
    }
    print_message("held coupling: relative force difference %.2e at the samples, up to %.2e between\n", dsample, dmax);
    ASSERT_ABS(dsample, 0, 1e-13);
    ASSERT_ABS(dmax, 0, 1e-3);
    ms_world_destroy(&w);
    ms_fluid_destroy(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_settling_analytic),
        cmocka_unit_test(test_settling_navier_stokes),
        cmocka_unit_test(test_stream_relaxation),
        cmocka_unit_test(test_momentum_two_way),
        cmocka_unit_test(test_wire_flow_from_wall),
        cmocka_unit_test(test_sample_equals_interpolations),
        cmocka_unit_test(test_held_coupling),
        cmocka_unit_test(test_held_coupling_samples),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
