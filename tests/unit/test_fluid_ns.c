// Navier-Stokes solver (MAC grid, projection, PETSc pressure): Poiseuille flow exact in 2-D and
// 3-D (periodic with a body force, inlet/outlet with its pressure drop), slip walls, the
// lid-driven cavity at 32^2 against Ghia et al. (1982), an immersed wall giving the narrower
// channel's Poiseuille profile, discrete divergence, restart and thread-count independence.
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#ifdef MS_HAVE_OPENMP
#include <omp.h>
#endif

#include "fluid/fluid_internal.h"
#include "magsep/fluid.h"
#include "magsep/verify.h"
#include "test_util.h"

#define GHOST_PLANE_TOL 5e-4   // measured 2.27e-4 at 80 cells (docs/fluid.md section 4)
#define GHOST_SURFACE_TOL 3e-3 // measured 1.2e-3, 3.3e-4 at 20, 40 cells
#define GHOST_COUETTE_TOL 8e-3 // measured 5.65e-3 at 48 cells
#define STILL_PIPE_TOL 1e-7    // cut-cell pressure: measured 8.7e-9 (ghost cells 1.9e-4)
#define CUT_COUETTE_SHEAR_TOL 5e-3 // centroid flux: measured 2.27e-3 at 48 cells (face-centre flux 1.54e-2)
#define CUT_COUETTE_U_TOL 4e-3     // measured 1.41e-3 at 48 cells (face-centre flux 2.38e-2)
#define CUT_COUETTE_P_TOL 0.08     // quadratic links: measured 0.067 of (Omega R1)^2 at 48 cells (linear links 0.093)
#define CUT_COUETTE_QU_TOL 1.3e-3  // quadratic links: measured 1.08e-3 of Omega R1 at 48 cells (linear links 1.41e-3)
#define CUT_MERGE_SMALL_P_TOL 1.0  // merged cells: measured 0.558 of (Omega R1)^2 at 48 cells (face-centre flux inside merged cells 1.73, unmerged 8.43)
#define CUT_MERGE_U_TOL 1.5e-3     // merged cells: measured 1.07e-3 of Omega R1 at 48 cells (face-centre flux inside merged cells 6.99e-3, unmerged 1.08e-3)
#define SURF_FIT_COUETTE_P_TOL 4e-4 // surface fit: mean surface pressure error, measured 1.5e-4 of rho (Omega R2)^2 at 48 cells (probes 2.35e-3)

#define NEED_SOLVER()                                                                   \
    do {                                                                                \
        if (!ms_fluid_have_solver()) { print_message("no PETSc in this build\n"); skip(); } \
    } while (0)

static ms_fluid* make(const ms_fluid_def* d)
{
    ms_status st;
    ms_fluid* f = ms_fluid_create(d, &st);
    if (!f) fail_msg("ms_fluid_create: %s", ms_last_error());
    return f;
}

static void run_to(ms_fluid* f, double t, double dt)
{
    while (ms_fluid_time(f) < t - 1e-12) {
        double h = dt > 0 ? dt : ms_fluid_dt(f);
        if (ms_fluid_step(f, h) != MS_OK) fail_msg("ms_fluid_step: %s", ms_last_error());
    }
}

// Plane Poiseuille flow between no-slip walls at y = 0 and y = H: u = G y (H - y) / (2 nu).
// The MAC discretisation with quadratic wall ghosts holds the parabola exactly.
static void test_poiseuille_exact(void** state)
{
    (void)state;
    NEED_SOLVER();
    const double H = 1.0, nu = 0.5, G = 2.0, Umax = G * H * H / (8 * nu);
    for (int mode = 0; mode < 3; mode++) { // 0: periodic + body force (2-D), 1: inlet/outlet, 2: 3-D periodic
        ms_fluid_def d = ms_fluid_def_default();
        d.solver = MS_FLUID_NAVIER_STOKES;
        d.density = 1.0;
        d.viscosity = nu;
        d.hi[0] = 2; d.hi[1] = H; d.hi[2] = 0.5;
        d.cells[0] = 8; d.cells[1] = 10; d.cells[2] = mode == 2 ? 2 : 1; // 2 periodic cells: a corner case
        if (mode != 1) {
            d.periodic[0] = true;
            d.body_force[0] = G;
            if (mode == 2) d.periodic[2] = true;
        } else {
            d.bc[MS_FACE_XMIN].type = MS_BC_INLET;
            d.bc[MS_FACE_XMIN].profile = MS_PROFILE_PARABOLIC;
            d.bc[MS_FACE_XMIN].velocity[0] = Umax;
            d.bc[MS_FACE_XMAX].type = MS_BC_OUTLET;
        }
        ms_fluid* f = make(&d);
        run_to(f, 10.0, 0.02); // 20 viscous times H^2/nu
        double emax = 0;
        for (int j = 0; j < 40; j++) {
            double y = (j + 0.5) / 40.0 * H;
            double x[3] = {1.13, y, 0.21}, u[3];
            ms_fluid_velocity(f, x, u);
            double ue = G * y * (H - y) / (2 * nu);
            // sampling interpolates linearly between nodes: compare at the nodes' own heights
            (void)ue;
        }
        const fl_grid* Gr = &f->g;
        for (int k = 0; k < Gr->n[2]; k++)
            for (int j = 0; j < Gr->n[1]; j++)
                for (int i = 0; i <= Gr->n[0] - (mode != 1); i++) {
                    double x[3];
                    fl_node_pos(Gr, 0, i, j, k, x);
                    double ue = G * x[1] * (H - x[1]) / (2 * nu);
                    double e = fabs(f->u[0][fl_idx(Gr, i, j, k)] - ue);
                    if (e > emax) emax = e;
                    double v = f->u[1][fl_idx(Gr, i, j, k)];
                    if (fabs(v) > emax) emax = fabs(v);
                }
        ASSERT_ABS(emax / Umax, 0, 1e-10);
        if (mode == 1) { // pressure drop -G per unit length
            double x1[3] = {0.375, 0.45, 0.25}, x2[3] = {1.625, 0.45, 0.25};
            ASSERT_REL(ms_fluid_pressure(f, x2) - ms_fluid_pressure(f, x1), -G * 1.25, 1e-9);
            double g[3];
            ms_fluid_pressure_gradient(f, x1, g);
            ASSERT_REL(g[0], -G, 1e-9);
        }
        ms_fluid_stats s;
        ms_fluid_stats_get(f, &s);
        ASSERT_ABS(s.max_divergence, 0, 1e-9);
        ms_fluid_destroy(&f);
    }
}

// Slip walls and a uniform inlet: the uniform stream is the exact solution.
static void test_slip_channel(void** state)
{
    (void)state;
    NEED_SOLVER();
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_NAVIER_STOKES;
    d.density = 1000.0;
    d.viscosity = 1e-3;
    d.hi[0] = 0.02; d.hi[1] = 0.01; d.hi[2] = 0.01;
    d.cells[0] = 12; d.cells[1] = 6; d.cells[2] = 6;
    d.bc[MS_FACE_XMIN].type = MS_BC_INLET;
    d.bc[MS_FACE_XMIN].velocity[0] = 0.01;
    d.bc[MS_FACE_XMAX].type = MS_BC_OUTLET;
    for (int k = 2; k < 6; k++) d.bc[k].type = MS_BC_SLIP;
    ms_fluid* f = make(&d);
    run_to(f, 1.0, 0);
    for (int q = 0; q < 10; q++) {
        double x[3] = {0.002 * q + 0.001, 0.001 * q + 0.0005, 0.0093}, u[3];
        ms_fluid_velocity(f, x, u);
        ASSERT_ABS(u[0], 0.01, 1e-12);
        ASSERT_ABS(u[1], 0, 1e-12);
        ASSERT_ABS(u[2], 0, 1e-12);
    }
    ms_fluid_destroy(&f);
}

// Lid-driven cavity, Re = 100, 32 x 32: within 0.015 of Ghia et al. at all 34 points.
static void test_cavity_coarse(void** state)
{
    (void)state;
    NEED_SOLVER();
    ms_cavity_result r;
    if (ms_fluid_cavity(100, 32, &r) != MS_OK) fail_msg("%s", ms_last_error());
    print_message("cavity Re 100, 32^2: max |error| vs Ghia %.4f after %lld steps (t = %.1f)\n", r.max_error, (long long)r.steps, r.time);
    assert_true(r.max_error < 0.015);
    assert_true(r.residual < 1e-5);
}

// An immersed plane at y = 0.8137 (not on a grid line) closes a channel from above: with a
// body force the profile is Poiseuille between y = 0 and the plane, to second order.
// Both immersed-boundary methods (fluid.ibm.method); err[] at 20, 40, 80 cells across.
static void immersed_plane(ms_ibm_method method, double err[3], double esurf[3])
{
    const double nu = 0.5, G = 2.0, Hs = 0.8137;
    for (int r = 0; r < 3; r++) {
        int ny = 20 << r;
        ms_wall_def w;
        memset(&w, 0, sizeof w);
        w.type = MS_WALL_PLANE;
        w.point[1] = Hs;
        w.normal[1] = -1; // liquid below
        ms_fluid_def d = ms_fluid_def_default();
        d.solver = MS_FLUID_NAVIER_STOKES;
        d.density = 1.0;
        d.viscosity = nu;
        d.hi[0] = 0.5; d.hi[1] = 1.0; d.hi[2] = 1.0;
        d.cells[0] = 4; d.cells[1] = ny; d.cells[2] = 1;
        d.periodic[0] = true;
        d.body_force[0] = G;
        d.nwalls = 1;
        d.walls = &w;
        d.ibm_method = method;
        ms_fluid* f = make(&d);
        ms_fluid_stats s;
        ms_fluid_stats_get(f, &s);
        assert_true(s.ibm_nodes > 0);
        run_to(f, 8.0, 0.01);
        double e = 0;
        for (int j = 0; j < 50; j++) {
            double y = (j + 0.5) / 50.0 * Hs;
            double x[3] = {0.2, y, 0.5}, u[3];
            ms_fluid_velocity(f, x, u);
            double ue = G * y * (Hs - y) / (2 * nu);
            if (fabs(u[0] - ue) > e) e = fabs(u[0] - ue);
        }
        err[r] = e / (G * Hs * Hs / (8 * nu));
        double xw[3] = {0.2, Hs, 0.5}, uw[3]; // on the surface: the interpolated field (ghost values included) vanishes
        ms_fluid_velocity(f, xw, uw);
        esurf[r] = fabs(uw[0]) / (G * Hs * Hs / (8 * nu));
        double xs[3] = {0.2, Hs + 3.0 / ny, 0.5}, u[3]; // three cells in: beyond the ghost layer
        ms_fluid_velocity(f, xs, u);
        ASSERT_ABS(u[0], 0, 1e-6); // inside the solid
        ms_fluid_destroy(&f);
    }
    print_message("immersed plane (%s): max relative error %.2e, %.2e, %.2e (20, 40, 80 cells), orders %.2f %.2f; "
                  "on the surface %.1e %.1e %.1e\n", ms_ibm_method_names[method], err[0], err[1], err[2], log2(err[0] / err[1]),
                  log2(err[1] / err[2]), esurf[0], esurf[1], esurf[2]);
}

static void test_immersed_plane(void** state)
{
    (void)state;
    NEED_SOLVER();
    double err[3], es[3];
    immersed_plane(MS_IBM_DIRECT_FORCING, err, es);
    assert_true(err[1] < 0.01);
    assert_true(err[0] / err[1] > 2.5); // at least ~1.3 order, second order expected
}

// The ghost-cell layer (docs/fluid.md section 4): linear extrapolation through the surface,
// second order in the Poiseuille profile.
static void test_immersed_plane_ghost(void** state)
{
    (void)state;
    NEED_SOLVER();
    double err[3], es[3];
    immersed_plane(MS_IBM_GHOST_CELL, err, es);
    assert_true(err[2] < GHOST_PLANE_TOL);
    assert_true(es[0] < GHOST_SURFACE_TOL && es[1] < GHOST_SURFACE_TOL); // the ghosts continue the profile through u = 0
    assert_true(log2(err[0] / err[2]) / 2 > 1.8); // observed order over 20 .. 80 cells
}

// Moving immersed walls: circular Couette flow between an inner cylinder (radius R1, turning at
// Omega about its own axis) and a fixed outer pipe (R2), 2-D, against the closed form
//   u_theta(r) = A r + B / r,  A = -Omega R1^2 / (R2^2 - R1^2),  B = Omega R1^2 R2^2 / (R2^2 - R1^2)
// (the steady Navier-Stokes solution). The wall's surface velocity enters the reconstruction.
// The circular Couette pressure u_theta = A r + B / r gives, without its constant:
// p = A^2 r^2 / 2 + 2 A B ln r - B^2 / (2 r^2) (density 1).
static double couette_p(double A, double B, double r) { return 0.5 * A * A * r * r + 2 * A * B * log(r) - 0.5 * B * B / (r * r); }

// Over the cells at least h from both walls (R1 < R2) of a solved Couette pressure: the mean of
// p - couette_p (the pressure's constant), and in *dev the largest |p - couette_p - off|.
static double couette_p_cells(const ms_fluid* f, double R1, double R2, double A, double B, double off, double* dev)
{
    const fl_grid* G = &f->g;
    const double h = G->h[0];
    double sum = 0, dmax = 0;
    int cnt = 0;
    for (int j = 0; j < G->n[1]; j++)
        for (int i = 0; i < G->n[0]; i++) {
            double x[3];
            fl_node_pos(G, 3, i, j, 0, x);
            double r = hypot(x[0], x[1]);
            if (r < R1 + h || r > R2 - h) continue;
            const double d = f->p[fl_idx(G, i, j, 0)] - couette_p(A, B, r);
            sum += d;
            dmax = fmax(dmax, fabs(d - off));
            cnt++;
        }
    *dev = dmax;
    return sum / cnt;
}

// The constant of a solved Couette pressure (couette_p_cells).
static double couette_p_offset(const ms_fluid* f, double R1, double R2, double A, double B)
{
    double dev;
    return couette_p_cells(f, R1, R2, A, B, 0.0, &dev);
}

// The unit Navier-Stokes box of the Couette and surface-fit tests: 2-D on [-0.55, 0.55]^2 with
// n^2 cells, density and viscosity 1.
static ms_fluid_def unit_box_def(int n)
{
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_NAVIER_STOKES;
    d.density = 1.0;
    d.viscosity = 1.0;
    d.lo[0] = d.lo[1] = -0.55; d.hi[0] = d.hi[1] = 0.55;
    d.lo[2] = -0.05; d.hi[2] = 0.05;
    d.cells[0] = d.cells[1] = n; d.cells[2] = 1;
    return d;
}

// The Couette set-up of the moving-wall and cut-cell tests: an inner cylinder (radius R1, turning
// at Om) and a fixed outer pipe (R2) in w[2], 2-D on [-0.55, 0.55]^2 with n^2 cells, density and
// viscosity 1, the given immersed-boundary method.
static ms_fluid_def couette_def(double R1, double R2, double Om, int n, ms_ibm_method method, ms_wall_def w[2])
{
    memset(w, 0, 2 * sizeof *w);
    w[0].type = MS_WALL_CYLINDER; w[0].axis[2] = 1; w[0].radius = R1; w[0].angular_velocity = Om;
    w[1].type = MS_WALL_CYLINDER; w[1].axis[2] = 1; w[1].radius = R2; w[1].inside = true;
    ms_fluid_def d = unit_box_def(n);
    d.nwalls = 2;
    d.walls = w;
    d.ibm_method = method;
    return d;
}

static void immersed_couette(ms_ibm_method method, double err[2])
{
    const double R1 = 0.25, R2 = 0.5, Om = 1.0;
    const double A = -Om * R1 * R1 / (R2 * R2 - R1 * R1), B = Om * R1 * R1 * R2 * R2 / (R2 * R2 - R1 * R1);
    for (int r = 0; r < 2; r++) {
        int n = r ? 48 : 24;
        ms_wall_def w[2];
        ms_fluid_def d = couette_def(R1, R2, Om, n, method, w);
        ms_fluid* f = make(&d);
        run_to(f, 0.5, 0.005); // 8 diffusion times (R2 - R1)^2 / nu
        double h = 1.1 / n, e = 0;
        for (int k = 0; k < 16; k++) {
            double th = 2 * M_PI * (k + 0.3) / 16;
            for (int q = 0; q <= 8; q++) {
                double rr = R1 + h + q * (R2 - R1 - 2 * h) / 8;
                double x[3] = {rr * cos(th), rr * sin(th), 0}, u[3];
                ms_fluid_velocity(f, x, u);
                double ut = (-x[1] * u[0] + x[0] * u[1]) / rr;
                double ue = A * rr + B / rr;
                if (fabs(ut - ue) > e) e = fabs(ut - ue);
            }
        }
        err[r] = e / (Om * R1);
        ms_fluid_destroy(&f);
    }
    print_message("rotating immersed cylinder (Couette, %s): max error / (Omega R1) %.2e (24 cells), %.2e (48 cells), "
                  "order %.2f\n", ms_ibm_method_names[method], err[0], err[1], log2(err[0] / err[1]));
}

static void test_immersed_couette(void** state)
{
    (void)state;
    NEED_SOLVER();
    double err[2];
    immersed_couette(MS_IBM_DIRECT_FORCING, err);
    assert_true(err[0] < 0.1);
    assert_true(err[1] < 0.04);
    assert_true(err[0] / err[1] > 1.5);
}

// The same with ghost nodes inside both walls (the turning cylinder's surface velocity in the
// ghosts' constant term).
static void test_immersed_couette_ghost(void** state)
{
    (void)state;
    NEED_SOLVER();
    double err[2];
    immersed_couette(MS_IBM_GHOST_CELL, err);
    assert_true(err[1] < GHOST_COUETTE_TOL);
    assert_true(err[0] / err[1] > 2.5); // second order expected
}

// Liquid at rest in an immersed pipe (2-D, radius 0.4 on a 32^2 grid, no outlet: the pressure is
// fixed up to a constant) under a body force b = (0, -g): the exact solution is u = 0,
// p = rho b.x + C. With the pressure solved through the solid (direct forcing, ghost cells) the
// liquid nodes next to the surface read a pressure the solid holds, and spurious currents stay;
// with the cut-cell pressure (zero normal gradient on the surface, docs/fluid.md section 4) rest
// is a discrete steady state.
static void still_pipe(ms_ibm_method method, double* umax, double* dperr)
{
    const double R = 0.4, g = 1.0, nu = 0.1;
    ms_wall_def w;
    memset(&w, 0, sizeof w);
    w.type = MS_WALL_CYLINDER; w.axis[2] = 1; w.radius = R; w.inside = true;
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_NAVIER_STOKES;
    d.density = 1.0;
    d.viscosity = nu;
    d.lo[0] = d.lo[1] = -0.5; d.hi[0] = d.hi[1] = 0.5;
    d.lo[2] = -0.05; d.hi[2] = 0.05;
    d.cells[0] = d.cells[1] = 32; d.cells[2] = 1;
    d.body_force[1] = -g;
    d.nwalls = 1;
    d.walls = &w;
    d.ibm_method = method;
    ms_fluid* f = make(&d);
    run_to(f, 3.0, 0.01); // 1.9 diffusion times R^2 / nu
    double e = 0;
    for (int k = 0; k < 16; k++)
        for (int q = 0; q <= 8; q++) {
            double th = 2 * M_PI * (k + 0.3) / 16, rr = q * (R - 1.5 / 32) / 8;
            double x[3] = {rr * cos(th), rr * sin(th), 0}, u[3];
            ms_fluid_velocity(f, x, u);
            double a = sqrt(u[0] * u[0] + u[1] * u[1]);
            if (a > e) e = a;
        }
    *umax = e / (g * R * R / nu); // relative to the velocity scale of the body force
    double xa[3] = {0, 0.3, 0}, xb[3] = {0, -0.3, 0};
    *dperr = fabs(ms_fluid_pressure(f, xa) - ms_fluid_pressure(f, xb) + 0.6 * g) / (0.6 * g);
    ms_fluid_destroy(&f);
    print_message("liquid at rest in an immersed pipe (%s): max |u| / (g R^2 / nu) %.2e, pressure difference error %.2e\n",
                  ms_ibm_method_names[method], *umax, *dperr);
}

static void test_still_pipe_cut(void** state)
{
    (void)state;
    NEED_SOLVER();
    double u, dp;
    still_pipe(MS_IBM_GHOST_CELL, &u, &dp); // the pressure through the solid: spurious currents (printed)
    still_pipe(MS_IBM_CUT_CELL, &u, &dp);
    assert_true(u < STILL_PIPE_TOL);
    assert_true(dp < 1e-6);
}

// The cut-cell projection makes the aperture-weighted divergence sum +-A u / h vanish in every
// open cell (docs/fluid.md section 4), recomputed here from the apertures and the velocity,
// for the rotating cylinder inside a pipe (Couette set-up above, 24^2 cells, 20 steps, no
// outlet: the null space over the open cells).
// The flux per unit area through face m of component a: A u at the face centre, or on a cut
// face A u at its liquid part's centroid (fl_cc_node's interpolation weights).
static double face_flux(const ms_fluid* f, int a, size_t m)
{
    double u = f->u[a][m];
    for (size_t q = 0; q < f->ncc[a]; q++)
        if (f->cc[a][q].m == m)
            for (int e = 0; e < f->cc[a][q].np; e++) u += f->cc[a][q].w[e] * (f->u[a][f->cc[a][q].p[e]] - f->u[a][m]);
    return f->aper[a][m] * u;
}

// The max over the open cells of |sum +-F / h| (face_flux), relative to Omega R1 / h; the
// number of open cells and of cut faces (0 < A < 1).
static double cut_divergence(const ms_fluid* f, double Om, double R1, int* nopen, int* ncut)
{
    const fl_grid* G = &f->g;
    double dmax = 0;
    *nopen = *ncut = 0;
    for (int k = 0; k < G->n[2]; k++)
        for (int j = 0; j < G->n[1]; j++)
            for (int i = 0; i < G->n[0]; i++) {
                size_t m = fl_idx(G, i, j, k);
                if (!f->cell_open[m]) continue;
                (*nopen)++;
                double s = 0;
                for (int a = 0; a < G->dim; a++) {
                    size_t p = m + (size_t)G->st[a];
                    s += (face_flux(f, a, p) - face_flux(f, a, m)) / G->h[a];
                    if (f->aper[a][m] > 0 && f->aper[a][m] < 1) (*ncut)++;
                }
                if (fabs(s) > dmax) dmax = fabs(s);
            }
    return dmax * G->h[0] / (Om * R1);
}

static void test_cut_cell_divergence(void** state)
{
    (void)state;
    NEED_SOLVER();
    const double R1 = 0.25, R2 = 0.5, Om = 1.0;
    ms_wall_def w[2];
    ms_fluid_def d = couette_def(R1, R2, Om, 24, MS_IBM_CUT_CELL, w);
    ms_fluid* f = make(&d);
    run_to(f, 0.1, 0.005);
    int nopen, cut;
    double dmax = cut_divergence(f, Om, R1, &nopen, &cut);
    print_message("cut cells, Couette 24^2: %d open cells, %d cut faces, max |weighted divergence| h / (Omega R1) %.1e\n", nopen, cut, dmax);
    assert_true(cut > 20);
    assert_true(dmax < 1e-6);
    ms_fluid_destroy(&f);
    // 3-D: the turning cylinder of finite length in a closed box of 20^3 cells, so that the faces
    // cut by the rims of its ends have centroids off the centre along both tangential axes (two
    // partners)
    d = couette_def(R1, R2, Om, 20, MS_IBM_CUT_CELL, w);
    d.lo[2] = -0.55; d.hi[2] = 0.55; d.cells[2] = 20;
    w[0].length = 0.6; // its flat ends and their rims inside the box
    d.nwalls = 1;      // the inner cylinder only, in the closed box
    f = make(&d);
    run_to(f, 0.02, 0.005);
    int two = 0; // cut faces interpolated along both tangential axes
    for (int c = 0; c < 3; c++)
        for (size_t q = 0; q < f->ncc[c]; q++) two += f->cc[c][q].np == 2;
    dmax = cut_divergence(f, Om, R1, &nopen, &cut);
    print_message("cut cells, finite turning cylinder 20^3: %d open cells, %d cut faces (%d with two partners), max |weighted divergence| h / (Omega R1) %.1e\n",
                  nopen, cut, two, dmax);
    assert_true(two > 20);
    assert_true(dmax < 1e-6);
    ms_fluid_destroy(&f);
}

// Circular Couette flow with the cut-cell pressure (couette_def: inner cylinder R1 turning at
// Omega inside a fixed pipe R2, nu = rho = 1), steady at t = 0.5 s (8 diffusion times), the time
// step proportional to h (nu dt / h^2 = 2.4 at 24^2), against the closed form
//   u_theta = A r + B / r,  wall shear on the inner cylinder r d(u_theta / r)/dr = -2 B / R1^2,
//   p = A^2 r^2 / 2 + 2 A B ln r - B^2 / (2 r^2) + C.
// Errors: eu the max over the liquid velocity nodes / (Omega R1); et the mean wall shear on the
// inner cylinder evaluated as the cylinder validation does (ms_fluid_cylinder: probes at h and
// 2 h along the normal, the one-sided parabola through the surface value), relative to 2 B / R1^2;
// ep the max pressure error over the cells at least h from the walls (the constant removed by
// the mean) / (Omega R1)^2.
static void cut_couette_m(int n, bool quadratic, bool merge, double* eu, double* et, double* ep, double* es)
{
    const double R1 = 0.25, R2 = 0.5, Om = 1.0;
    const double A = -Om * R1 * R1 / (R2 * R2 - R1 * R1), B = Om * R1 * R1 * R2 * R2 / (R2 * R2 - R1 * R1);
    ms_wall_def w[2];
    ms_fluid_def d = couette_def(R1, R2, Om, n, MS_IBM_CUT_CELL, w);
    d.ibm_quadratic_links = quadratic;
    d.ibm_merge_cells = merge;
    ms_fluid* f = make(&d);
    run_to(f, 0.5, 0.005 * 24.0 / n);
    const fl_grid* G = &f->g;
    const double h = G->h[0];
    double emax = 0;
    for (int c = 0; c < 2; c++)
        for (int j = 0; j <= G->n[1]; j++)
            for (int i = 0; i <= G->n[0]; i++) {
                size_t m = fl_idx(G, i, j, 0);
                if (f->mask[c][m] != FL_FREE) continue;
                double x[3];
                fl_node_pos(G, c, i, j, 0, x);
                double r = hypot(x[0], x[1]);
                if (r <= R1 || r >= R2) continue;
                double ut = A * r + B / r, ue = c == 0 ? -ut * x[1] / r : ut * x[0] / r;
                emax = fmax(emax, fabs(f->u[c][m] - ue));
            }
    const int nth = 4 * (int)ceil(2 * M_PI * R1 / h);
    double ts = 0;
    for (int k = 0; k < nth; k++) {
        double th = 2 * M_PI * (k + 0.5) / nth, nx = cos(th), ny = sin(th);
        double x1[3] = {(R1 + h) * nx, (R1 + h) * ny, 0}, x2[3] = {(R1 + 2 * h) * nx, (R1 + 2 * h) * ny, 0}, u1[3], u2[3];
        ms_fluid_velocity(f, x1, u1);
        ms_fluid_velocity(f, x2, u2);
        double t1 = -ny * u1[0] + nx * u1[1], t2 = -ny * u2[0] + nx * u2[1], us = Om * R1;
        ts += (4 * t1 - t2 - 3 * us) / (2 * h) - us / R1; // r d(u/r)/dr = du/dr - u/r
    }
    ts /= nth;
    const double off = couette_p_offset(f, R1, R2, A, B);
    double pm;
    couette_p_cells(f, R1, R2, A, B, off, &pm);
    // the open cut cells whose centre lies in a solid (inside the inner cylinder or beyond the pipe)
    double sm = 0;
    for (int j = 0; j < G->n[1]; j++)
        for (int i = 0; i < G->n[0]; i++) {
            size_t m = fl_idx(G, i, j, 0);
            if (!f->cell_open[m] || !f->solid_cell[m]) continue;
            double x[3];
            fl_node_pos(G, 3, i, j, 0, x);
            double r = hypot(x[0], x[1]);
            sm = fmax(sm, fabs(f->p[m] - couette_p(A, B, r) - off));
        }
    if (es) *es = sm / (Om * Om * R1 * R1);
    if (merge) { // every small cell merged, and the weighted divergence vanishes in every open cell (merged or not)
        double* dv = calloc(G->size, sizeof(double));
        assert_non_null(dv);
        fl_divergence(f, (const double* const*)f->u, dv);
        double dm = 0;
        for (size_t m = 0; m < G->size; m++)
            if (f->cell_open[m]) dm = fmax(dm, fabs(dv[m]) * h / (Om * R1));
        free(dv);
        print_message("  merged cells %zu (left unmerged %zu), max |weighted divergence| h / (Omega R1) %.1e\n", f->nmerge, f->nunmerged, dm);
        assert_true(f->nmerge > 0);
        assert_true(f->nunmerged == 0);
        assert_true(dm < 1e-8);
    }
    *eu = emax / (Om * R1);
    *et = fabs(ts + 2 * B / (R1 * R1)) / (2 * B / (R1 * R1));
    *ep = pm / (Om * Om * R1 * R1);
    ms_fluid_destroy(&f);
    print_message("cut cells (%s flux, %s links%s), Couette %d^2: velocity %.3e, wall shear %.3e, pressure %.3e, small cells %.3e\n",
                  fl_cut_face_centre_flux ? "face-centre" : "centroid", quadratic ? "quadratic" : "linear", merge ? ", merged" : "", n, *eu, *et,
                  *ep, sm / (Om * Om * R1 * R1));
}

static void cut_couette(int n, bool quadratic, double* eu, double* et, double* ep) { cut_couette_m(n, quadratic, false, eu, et, ep, NULL); }

// A cut-cell option (quadratic links, merging) set with ghost cells: refused with message msg.
static void refused_without_cut_cell(bool quadratic, bool merge, const char* msg)
{
    ms_wall_def w[2];
    ms_fluid_def d = couette_def(0.25, 0.5, 1.0, 24, MS_IBM_GHOST_CELL, w);
    d.ibm_quadratic_links = quadratic;
    d.ibm_merge_cells = merge;
    ms_status st;
    ms_fluid* f = ms_fluid_create(&d, &st);
    assert_null(f);
    assert_int_equal(st, MS_ERR_INPUT);
    assert_non_null(strstr(ms_last_error(), msg));
}

// The centroid-located cut-face flux (docs/fluid.md section 4) makes the wall shear second order
// (measured 1.28e-2, 2.27e-3, 4.75e-4 at 24, 48, 96 cells: order 2.5, 2.3; velocity 4.16e-3,
// 1.41e-3, 3.75e-4). With the face-centre flux (fl_cut_face_centre_flux) it is first order
// (2.71e-2, 1.54e-2, 9.00e-3: order 0.8; velocity 2.75e-2, 2.38e-2, 7.09e-3), and this test fails.
static void test_cut_cell_couette_order(void** state)
{
    (void)state;
    NEED_SOLVER();
    double eu[2], et[2], ep[2];
    cut_couette(24, false, &eu[0], &et[0], &ep[0]);
    cut_couette(48, false, &eu[1], &et[1], &ep[1]);
    print_message("  wall shear order %.2f, velocity order %.2f, pressure order %.2f\n", log2(et[0] / et[1]), log2(eu[0] / eu[1]),
                  log2(ep[0] / ep[1]));
    assert_true(et[1] < CUT_COUETTE_SHEAR_TOL);
    assert_true(eu[1] < CUT_COUETTE_U_TOL);
    assert_true(log2(et[0] / et[1]) > 1.6);
}

// The pressure of circular Couette flow with the cut cells' quadratic viscous links
// (fluid.ibm.quadratic_links, docs/fluid.md section 4): in the steady state the pressure gradient
// at the liquid nodes next to the surface balances their discrete viscous term, so that the O(1)
// truncation error of the linear links there enters the pressure (a layer of 3-4 cells, first
// order); the quadratic links' is O(h). Measured, the max pressure error a cell or more from the
// walls / (Omega R1)^2 at 24, 48, 96 cells: quadratic 0.201, 0.067, 0.031 (orders 1.58, 1.11),
// linear 0.195, 0.093, 0.070 (1.07, 0.41); velocity 3.25e-3, 1.08e-3, 2.63e-4 (linear 4.16e-3,
// 1.41e-3, 3.75e-4). With the linear links (quadratic = false below) both pressure assertions fail.
static void test_cut_cell_couette_pressure(void** state)
{
    (void)state;
    NEED_SOLVER();
    double eu[2], et[2], ep[2];
    cut_couette(24, true, &eu[0], &et[0], &ep[0]);
    cut_couette(48, true, &eu[1], &et[1], &ep[1]);
    print_message("  pressure order %.2f, velocity order %.2f\n", log2(ep[0] / ep[1]), log2(eu[0] / eu[1]));
    // the links are the cut cells' only: refused with another method
    refused_without_cut_cell(true, false, "quadratic_links: true needs fluid.ibm.method: cut_cell");
    assert_true(ep[1] < CUT_COUETTE_P_TOL);
    assert_true(log2(ep[0] / ep[1]) > 1.3);
    assert_true(eu[1] < CUT_COUETTE_QU_TOL);
}

// The exact fields of the surface-fit check: circular Couette flow between a fixed inner cylinder
// (centre SF_CX, SF_CY, radius SF_R1) and an outer one turning at Omega = 1 (radius 2 SF_R1),
// u_theta = A r + B / r, A = Omega R2^2 / (R2^2 - R1^2), B = -A R1^2 (zero on the inner
// surface), p = rho (A^2 r^2 / 2 + 2 A B ln r - B^2 / (2 r^2)) (Landau & Lifshitz, Fluid
// Mechanics, section 18), plus what varies along the surface: the divergence-free velocity of the
// stream function psi = EPS q^2 sin(X / R1 + 0.4), q = r - R1 (it vanishes with its normal
// derivative on the surface), and p' = P1 cos(2 X / R1 + 0.3) sin(Y / R1) (X, Y = x - centre).
// comp 0, 1: velocity components, 3: pressure; exact du/dn and p on the surface in sf_surface.
#define SF_CX 0.013
#define SF_CY -0.007
#define SF_R1 0.25
#define SF_EPS 2.0
#define SF_P1 0.05
static double sf_field(int comp, double x, double y)
{
    const double R1 = SF_R1, R2 = 2 * SF_R1, A = R2 * R2 / (R2 * R2 - R1 * R1), B = -A * R1 * R1;
    double X = x - SF_CX, Y = y - SF_CY, r = hypot(X, Y), q = r - R1, g = sin(X / R1 + 0.4);
    if (comp == 3) return couette_p(A, B, r) + SF_P1 * cos(2 * X / R1 + 0.3) * sin(Y / R1);
    double ut = A * r + B / r;
    double psx = SF_EPS * (2 * q * X / r * g + q * q * cos(X / R1 + 0.4) / R1), psy = SF_EPS * 2 * q * Y / r * g;
    return comp == 0 ? -ut * Y / r + psy : ut * X / r - psx;
}

static void sf_surface(double th, double* p, double dudn[2])
{
    const double R1 = SF_R1, R2 = 2 * SF_R1, A = R2 * R2 / (R2 * R2 - R1 * R1);
    double nx = cos(th), ny = sin(th), X = R1 * nx, Y = R1 * ny, g = sin(X / R1 + 0.4);
    *p = sf_field(3, SF_CX + X, SF_CY + Y);
    double dut = 2 * A; // d(A r + B / r)/dr at R1 with B = -A R1^2
    dudn[0] = -dut * ny + SF_EPS * 2 * ny * g;
    dudn[1] = dut * nx - SF_EPS * 2 * nx * g;
}

// Max errors of the surface pressure and of du/dn over the surface on n x n cells, by the probes
// (rf = 0) or the surface fit within rf = 3 h, relative to the max of the exact values.
static void sf_errors(int n, bool fit, double* ep, double* ed)
{
    ms_fluid_def d = unit_box_def(n);
    ms_fluid* f = make(&d);
    const fl_grid* G = &f->g;
    for (int comp = 0; comp < 4; comp++) {
        if (comp == 2) continue;
        double* a = comp == 3 ? f->p : f->u[comp];
        for (int j = -1; j <= G->n[1] + 1; j++)
            for (int i = -1; i <= G->n[0] + 1; i++) {
                double x[3];
                fl_node_pos(G, comp, i, j, 0, x);
                a[fl_idx(G, i, j, 0)] = sf_field(comp, x[0], x[1]);
            }
    }
    const double c[3] = {SF_CX, SF_CY, 0}, h = G->h[0];
    const int nth = 4 * (int)ceil(2 * M_PI * SF_R1 / h);
    double mp = 0, md = 0, xp = 0, xd = 0;
    for (int k = 0; k < nth; k++) {
        double th = 2 * M_PI * (k + 0.5) / nth, pe, de[2], pv, dv[2];
        sf_surface(th, &pe, de);
        if (fit) fl_surface_fit(f, c, SF_R1, th, 3 * h, &pv, dv);
        else fl_surface_probe(f, c, SF_R1, th, &pv, dv);
        mp = fmax(mp, fabs(pv - pe));
        md = fmax(md, hypot(dv[0] - de[0], dv[1] - de[1]));
        xp = fmax(xp, fabs(pe));
        xd = fmax(xd, hypot(de[0], de[1]));
    }
    ms_fluid_destroy(&f);
    *ep = mp / xp;
    *ed = md / xd;
}

// Circular Couette flow solved with cut cells (linear links, not merged), the inner cylinder
// fixed and the outer one turning: the errors of the mean over the inner surface of the pressure
// (relative to rho (Omega R2)^2, against the closed form with the constant of the cells >= h from
// the walls) and of the tangential du/dn (relative to 2 A), by the probes ([0], [1]) and the fit
// ([2], [3]).
static void sf_couette(int n, double err[4])
{
    const double R1 = 0.25, R2 = 0.5, Om = 1.0, A = Om * R2 * R2 / (R2 * R2 - R1 * R1), B = -A * R1 * R1;
    ms_wall_def w[2];
    ms_fluid_def d = couette_def(R1, R2, 0.0, n, MS_IBM_CUT_CELL, w);
    w[1].angular_velocity = Om;
    ms_fluid* f = make(&d);
    run_to(f, 0.5, 0.005 * 24.0 / n);
    const fl_grid* G = &f->g;
    const double h = G->h[0], c[3] = {0, 0, 0};
    const double pex = couette_p(A, B, R1) + couette_p_offset(f, R1, R2, A, B);
    const int nth = 4 * (int)ceil(2 * M_PI * R1 / h);
    double mp[2] = {0, 0}, mt[2] = {0, 0};
    for (int k = 0; k < nth; k++) {
        double th = 2 * M_PI * (k + 0.5) / nth, nx = cos(th), ny = sin(th), p[2], du[2][2];
        fl_surface_probe(f, c, R1, th, &p[0], du[0]);
        fl_surface_fit(f, c, R1, th, 3 * h, &p[1], du[1]);
        for (int e = 0; e < 2; e++) {
            mp[e] += p[e] / nth;
            mt[e] += (-ny * du[e][0] + nx * du[e][1]) / nth;
        }
    }
    for (int e = 0; e < 2; e++) {
        err[2 * e] = fabs(mp[e] - pex) / (Om * Om * R2 * R2);
        err[2 * e + 1] = fabs(mt[e] / (2 * A) - 1);
    }
    ms_fluid_destroy(&f);
}

// The surface fit's pressure (fl_surface_fit, docs/fluid.md section 9 "The surface fit"). On
// exact fields sampled at the nodes (sf_field), R1 = 5, 10, 20 h (the cylinder benchmark's 10,
// 20, 40 cells per diameter), measured: the fit's p errors 1.43e-2, 2.97e-3, 5.27e-4 (orders 2.27,
// 2.49), the probes' 2.18e-2, 4.81e-3, 1.04e-3 (2.18, 2.21); the fit's du/dn 2.02e-2, 3.46e-3,
// 4.26e-4 (order 3.0), the probes' 1.02e-1, 4.91e-2, 2.35e-2 (1.06). On the solved Couette flow
// (sf_couette) at 24 and 48 cells the mean surface pressure errors are 6.6e-4, 1.5e-4 (fit)
// against 1.34e-2, 2.35e-3 (probes), but the mean wall shear 1.65e-2, 7.2e-3 (fit, first order,
// too high) against 1.27e-2, 2.28e-3 (probes): so the forces take the fit's p and the probes'
// du/dn, and du/dn is printed here, not asserted. With the probes in place of the fit
// (fl_surface_fit -> fl_surface_probe in sf_errors and sf_couette) the p assertions fail.
static void test_surface_fit_pressure(void** state)
{
    (void)state;
    NEED_SOLVER();
    const int ns[3] = {22, 44, 88};
    double fp[3], fd[3], pp[3], pd[3];
    for (int q = 0; q < 3; q++) {
        sf_errors(ns[q], true, &fp[q], &fd[q]);
        sf_errors(ns[q], false, &pp[q], &pd[q]);
        print_message("  exact fields, R1 = %2d h: fit p %.2e du/dn %.2e | probes p %.2e du/dn %.2e\n", ns[q] / 22 * 5, fp[q], fd[q], pp[q], pd[q]);
    }
    double op = log2(fp[1] / fp[2]);
    print_message("  orders (10 -> 20 h): fit p %.2f du/dn %.2f, probes p %.2f du/dn %.2f\n", op, log2(fd[1] / fd[2]), log2(pp[1] / pp[2]),
                  log2(pd[1] / pd[2]));
    assert_true(op > 2.3);
    assert_true(fp[1] < 0.8 * pp[1] && fp[2] < 0.8 * pp[2]);
    double e24[4], e48[4];
    sf_couette(24, e24);
    sf_couette(48, e48);
    print_message("  solved Couette flow, 24 / 48 cells: mean p error probes %.2e / %.2e, fit %.2e / %.2e; mean wall shear error probes %.2e / %.2e, fit %.2e / %.2e\n",
                  e24[0], e48[0], e24[2], e48[2], e24[1], e48[1], e24[3], e48[3]);
    assert_true(e48[2] < SURF_FIT_COUETTE_P_TOL);
    assert_true(e48[2] < 0.25 * e48[0]);
    assert_true(log2(e24[2] / e48[2]) > 1.5);
}

// Cut-cell merging (fluid.ibm.merge_cells, docs/fluid.md section 4): the open cut cells whose
// centre lies in a solid share the pressure of a liquid neighbour. Without it their pressure is
// weakly determined (set by the momentum equation of their one or two liquid face nodes) and
// drifts: measured, the max pressure error over those cells / (Omega R1)^2 at 24, 48 cells with
// the quadratic links 4.60, 8.43 unmerged, 0.753, 0.558 merged (cut_couette_m: against the closed
// form, the constant of the cells >= h from the walls removed); the cells >= h from the walls
// 0.2015, 0.068 merged (unmerged 0.201, 0.067), the velocity 3.25e-3, 1.07e-3 (unmerged the
// same). With the face inside each merged cell at its face-centre flux (fl_merge_face_centre_flux,
// the flux before the centroid-located one) the small cells' pressure is 1.14, 1.73, the cells
// >= h 0.216, 0.181, the velocity at those faces 3.39e-3, 6.99e-3: the pressure, small-cell and
// velocity assertions fail, and the test checks that the hook still gives the larger errors.
// Without the merging (merge = false below) the small-cell assertion
// fails; without the face that takes up the merged cell's divergence (projection.c) the
// divergence assertion in cut_couette_m does.
static void test_cut_cell_merge(void** state)
{
    (void)state;
    NEED_SOLVER();
    double eu, et, ep, es;
    cut_couette_m(48, true, true, &eu, &et, &ep, &es);
    assert_true(es < CUT_MERGE_SMALL_P_TOL);
    assert_true(ep < CUT_COUETTE_P_TOL);
    assert_true(eu < CUT_MERGE_U_TOL);
    // the faces inside merged cells at their face centre (the flux before): measured 0.181 and
    // 1.73 (cells >= h, small cells), the velocity 6.99e-3
    double eu0, et0, ep0, es0;
    fl_merge_face_centre_flux = true;
    cut_couette_m(48, true, true, &eu0, &et0, &ep0, &es0);
    fl_merge_face_centre_flux = false;
    assert_true(ep0 > 2 * ep && es0 > 2 * es && eu0 > 2 * eu);
    // 3-D, closed box (the null space without the merged cells): test_cut_cell_divergence's
    // finite turning cylinder, merged; the weighted divergence vanishes in every open cell
    ms_wall_def w[2];
    ms_fluid_def d = couette_def(0.25, 0.5, 1.0, 20, MS_IBM_CUT_CELL, w);
    d.lo[2] = -0.55; d.hi[2] = 0.55; d.cells[2] = 20;
    w[0].length = 0.6;
    d.nwalls = 1;
    d.ibm_merge_cells = true;
    ms_fluid* f3 = make(&d);
    run_to(f3, 0.02, 0.005);
    int nopen, cut;
    double dmax = cut_divergence(f3, 1.0, 0.25, &nopen, &cut);
    print_message("merged cut cells, finite turning cylinder 20^3: %zu merged (%zu left), max |weighted divergence| h / (Omega R1) %.1e\n",
                  f3->nmerge, f3->nunmerged, dmax);
    assert_true(f3->nmerge > 0);
    assert_true(dmax < 1e-6);
    ms_fluid_destroy(&f3);
    // cut cells only: refused with another method
    refused_without_cut_cell(false, true, "merge_cells: true needs fluid.ibm.method: cut_cell");
}

// A drum shell one cell thick cannot hold a ghost layer (liquid on both sides of its ghost
// nodes): ghost_cell refuses it with a message; direct forcing takes it.
static void test_ghost_thin_refused(void** state)
{
    (void)state;
    NEED_SOLVER();
    ms_wall_def w;
    memset(&w, 0, sizeof w);
    w.type = MS_WALL_DRUM; w.axis[2] = 1; w.radius = 0.25; w.thickness = 0.05; w.angular_velocity = 1.0;
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_NAVIER_STOKES;
    d.density = 1.0;
    d.lo[0] = d.lo[1] = -0.55; d.hi[0] = d.hi[1] = 0.55;
    d.lo[2] = -0.05; d.hi[2] = 0.05;
    d.cells[0] = d.cells[1] = 24; d.cells[2] = 1;
    d.nwalls = 1;
    d.walls = &w;
    d.ibm_method = MS_IBM_GHOST_CELL;
    ms_status st;
    ms_fluid* f = ms_fluid_create(&d, &st);
    assert_null(f);
    assert_int_equal(st, MS_ERR_INPUT);
    assert_non_null(strstr(ms_last_error(), "too thin for fluid.ibm.method: ghost_cell"));
    d.ibm_method = MS_IBM_DIRECT_FORCING;
    f = make(&d);
    ms_fluid_destroy(&f);
    d.ibm_method = MS_IBM_GHOST_CELL; // and k-epsilon is refused with ghost cells
    d.nwalls = 0;
    d.turbulence = MS_TURB_K_EPSILON;
    f = ms_fluid_create(&d, &st);
    assert_null(f);
    assert_non_null(strstr(ms_last_error(), "laminar flow only"));
}

// Restart: save after 20 steps, go on for 10; a fresh fluid loaded from the file and stepped
// 10 steps gives the same field bit for bit. Snapshots are written.
static void test_restart_and_output(void** state)
{
    (void)state;
    NEED_SOLVER();
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_NAVIER_STOKES;
    d.density = 1.0;
    d.viscosity = 0.01;
    d.cells[0] = d.cells[1] = 16; d.cells[2] = 1;
    d.bc[MS_FACE_YMAX].velocity[0] = 1.0;
    ms_fluid* a = make(&d);
    for (int k = 0; k < 20; k++) assert_int_equal(ms_fluid_step(a, 0.01), MS_OK);
    char dir[] = "/tmp/ms_fluid_test_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char path[256];
    snprintf(path, sizeof path, "%s/fluid.bin", dir);
    assert_int_equal(ms_fluid_save(a, path), MS_OK);
    for (int k = 0; k < 10; k++) assert_int_equal(ms_fluid_step(a, 0.01), MS_OK);
    ms_fluid* b = make(&d);
    assert_int_equal(ms_fluid_load(b, path), MS_OK);
    ASSERT_ABS(ms_fluid_time(b), 0.2, 1e-12);
    for (int k = 0; k < 10; k++) assert_int_equal(ms_fluid_step(b, 0.01), MS_OK);
    for (int c = 0; c < 2; c++) assert_memory_equal(a->u[c], b->u[c], sizeof(double) * a->g.size);
    assert_memory_equal(a->p, b->p, sizeof(double) * a->g.size);
    assert_int_equal(ms_fluid_write(a, dir, ms_fluid_time(a), true), MS_OK);
    assert_int_equal(ms_fluid_write(a, dir, ms_fluid_time(a) + 0.1, false), MS_OK);
    snprintf(path, sizeof path, "%s/fluid/fluid_000001.vti", dir);
    assert_int_equal(access(path, R_OK), 0);
    snprintf(path, sizeof path, "%s/fluid.pvd", dir);
    assert_int_equal(access(path, R_OK), 0);
    // another grid is refused
    d.cells[0] = 8;
    ms_fluid* c = make(&d);
    snprintf(path, sizeof path, "%s/fluid.bin", dir);
    assert_int_equal(ms_fluid_load(c, path), MS_ERR_INPUT);
    ms_fluid_destroy(&a); ms_fluid_destroy(&b); ms_fluid_destroy(&c);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    assert_int_equal(system(cmd), 0);
}

// A 3-D flow large enough for the threaded loops gives the same bits on 1 and 2 threads.
static void test_threads(void** state)
{
    (void)state;
    NEED_SOLVER();
#ifdef MS_HAVE_OPENMP
    ms_wall_def w;
    memset(&w, 0, sizeof w);
    w.type = MS_WALL_CYLINDER;
    w.center[0] = 0.3; w.center[1] = 0.5; w.axis[2] = 1; w.radius = 0.1;
    double* ref = NULL;
    size_t nb = 0;
    for (int th = 1; th <= 2; th++) {
        omp_set_num_threads(th);
        ms_fluid_def d = ms_fluid_def_default();
        d.solver = MS_FLUID_NAVIER_STOKES;
        d.density = 1.0;
        d.viscosity = 0.01;
        d.cells[0] = 48; d.cells[1] = 40; d.cells[2] = 40;
        d.bc[MS_FACE_XMIN].type = MS_BC_INLET;
        d.bc[MS_FACE_XMIN].velocity[0] = 1.0;
        d.bc[MS_FACE_XMAX].type = MS_BC_OUTLET;
        d.nwalls = 1;
        d.walls = &w;
        ms_fluid* f = make(&d);
        for (int k = 0; k < 3; k++) assert_int_equal(ms_fluid_step(f, 0.005), MS_OK);
        nb = sizeof(double) * f->g.size;
        if (!ref) {
            ref = malloc(3 * nb);
            for (int c = 0; c < 3; c++) memcpy((char*)ref + c * nb, f->u[c], nb);
        } else {
            for (int c = 0; c < 3; c++) assert_memory_equal((char*)ref + c * nb, f->u[c], nb);
        }
        ms_fluid_destroy(&f);
    }
    free(ref);
    omp_set_num_threads(2);
#else
    skip();
#endif
}

// k-epsilon 1: homogeneous decay without mean flow, dk/dt = -eps, deps/dt = -C2 eps^2/k:
//   k = k0 (1 + t/t0)^(-n), n = 1/(C2 - 1), t0 = n k0/eps0.
// k-epsilon 2: fully developed turbulent channel (periodic, walls at y = 0 and 2h, body force
// G = u_tau^2 / h, Re_tau = 1000) with wall functions: the centreline velocity against the log
// law (1/kappa) ln Re_tau + 5.2 (+ a small wake) and the bulk velocity against Dean's
// correlation u_tau/U_b = 0.175 Re_b^(-1/8) (U_b/u_tau = 21.7).
static void test_k_epsilon(void** state)
{
    (void)state;
    NEED_SOLVER();
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_NAVIER_STOKES;
    d.density = 1.0;
    d.viscosity = 1e-3;
    d.cells[0] = d.cells[1] = 8; d.cells[2] = 1;
    d.periodic[0] = d.periodic[1] = true;
    d.turbulence = MS_TURB_K_EPSILON;
    ms_fluid* f = make(&d);
    double *k = fl_turb_k(f), *e = fl_turb_eps(f);
    for (size_t q = 0; q < f->g.size; q++) { k[q] = 1.0; e[q] = 2.0; }
    run_to(f, 1.0, 1e-3);
    double n = 1 / (1.92 - 1), t0 = n * 1.0 / 2.0;
    size_t m = fl_idx(&f->g, 3, 4, 0);
    print_message("decay: k(1) = %.5f (exact %.5f)\n", k[m], pow(1 + 1 / t0, -n));
    ASSERT_REL(k[m], pow(1 + 1 / t0, -n), 5e-3);
    ASSERT_REL(e[m], 2.0 * pow(1 + 1 / t0, -n - 1), 1e-2);
    ms_fluid_destroy(&f);

    d = ms_fluid_def_default();
    d.solver = MS_FLUID_NAVIER_STOKES;
    d.density = 1.0;
    d.viscosity = 1e-3;
    d.hi[0] = 1; d.hi[1] = 2; d.hi[2] = 1;
    d.cells[0] = 4; d.cells[1] = 10; d.cells[2] = 1;
    d.periodic[0] = true;
    d.body_force[0] = 1.0; // u_tau = 1
    d.initial_velocity[0] = 15;
    d.turbulence = MS_TURB_K_EPSILON;
    d.turbulence_intensity = 0.1;
    f = make(&d);
    run_to(f, 60.0, 0);
    double ub = 0;
    for (int j = 0; j < 10; j++) ub += f->u[0][fl_idx(&f->g, 0, j, 0)] / 10;
    double x[3] = {0.5, 1.0, 0.5}, u[3];
    ms_fluid_velocity(f, x, u);
    double loglaw = log(1000.0) / 0.41 + 5.2;
    print_message("channel Re_tau 1000: U_b/u_tau = %.2f (Dean 21.7), U_c/u_tau = %.2f (log law %.2f + wake)\n", ub, u[0], loglaw);
    ASSERT_REL(ub, 21.7, 0.08);
    ASSERT_REL(u[0], loglaw, 0.05);
    ms_fluid_destroy(&f);
}

static void test_bad_defs(void** state)
{
    (void)state;
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_NAVIER_STOKES;
    d.density = 0;
    ms_status st;
    assert_null(ms_fluid_create(&d, &st));
    assert_int_equal(st, MS_ERR_INPUT);
    d = ms_fluid_def_default();
    d.solver = MS_FLUID_NAVIER_STOKES;
    d.bc[MS_FACE_XMIN].type = MS_BC_INLET;
    d.bc[MS_FACE_XMIN].velocity[0] = 1;
    assert_null(ms_fluid_create(&d, &st));
    assert_true(st == MS_ERR_INPUT || st == MS_ERR_UNSUPPORTED);
    d = ms_fluid_def_default();
    d.cookie = 0;
    assert_null(ms_fluid_create(&d, &st));
    if (!ms_fluid_have_solver()) {
        d = ms_fluid_def_default();
        d.solver = MS_FLUID_NAVIER_STOKES;
        assert_null(ms_fluid_create(&d, &st));
        assert_int_equal(st, MS_ERR_UNSUPPORTED);
    }
}

int main(void)
{
    if (getenv("MS_TEST_FILTER")) cmocka_set_test_filter(getenv("MS_TEST_FILTER"));
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_defs),
        cmocka_unit_test(test_poiseuille_exact),
        cmocka_unit_test(test_slip_channel),
        cmocka_unit_test(test_immersed_plane),
        cmocka_unit_test(test_immersed_couette),
        cmocka_unit_test(test_immersed_plane_ghost),
        cmocka_unit_test(test_immersed_couette_ghost),
        cmocka_unit_test(test_ghost_thin_refused),
        cmocka_unit_test(test_still_pipe_cut),
        cmocka_unit_test(test_cut_cell_divergence),
        cmocka_unit_test(test_cut_cell_couette_order),
        cmocka_unit_test(test_cut_cell_couette_pressure),
        cmocka_unit_test(test_cut_cell_merge),
        cmocka_unit_test(test_surface_fit_pressure),
        cmocka_unit_test(test_cavity_coarse),
        cmocka_unit_test(test_restart_and_output),
        cmocka_unit_test(test_threads),
        cmocka_unit_test(test_k_epsilon),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
