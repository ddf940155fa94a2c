// Fluid module without the Navier-Stokes solver: the analytic flows against their equations
// (no penetration / no slip, divergence-free, Euler or Stokes momentum balance by finite
// differences), the drag laws against their closed forms, the case-file keys.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fluid/fluid_internal.h"
#include "case/case_fluid.h"
#include "magsep/fluid.h"
#include "test_util.h"

static ms_fluid* analytic(ms_flow_def fl, double rho, double mu)
{
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_ANALYTIC;
    d.density = rho;
    d.viscosity = mu;
    d.cells[0] = d.cells[1] = d.cells[2] = 4;
    for (int a = 0; a < 3; a++) { d.lo[a] = -1; d.hi[a] = 1; }
    d.flow = fl;
    ms_status st;
    ms_fluid* f = ms_fluid_create(&d, &st);
    if (!f) fail_msg("%s", ms_last_error());
    return f;
}

// div u, grad of each component and the Laplacian by central differences (step e).
static void fd(const ms_fluid* f, const double x[3], double e, double* div, double J[3][3], double lap[3])
{
    double u0[3];
    ms_fluid_velocity(f, x, u0);
    *div = 0;
    for (int c = 0; c < 3; c++) lap[c] = 0;
    for (int d = 0; d < 3; d++) {
        double xp[3] = {x[0], x[1], x[2]}, xm[3] = {x[0], x[1], x[2]};
        xp[d] += e;
        xm[d] -= e;
        double up[3], um[3];
        ms_fluid_velocity(f, xp, up);
        ms_fluid_velocity(f, xm, um);
        for (int c = 0; c < 3; c++) {
            J[c][d] = (up[c] - um[c]) / (2 * e);
            lap[c] += (up[c] - 2 * u0[c] + um[c]) / (e * e);
        }
        *div += J[d][d];
    }
}

static void grad_p_fd(const ms_fluid* f, const double x[3], double e, double g[3])
{
    for (int d = 0; d < 3; d++) {
        double xp[3] = {x[0], x[1], x[2]}, xm[3] = {x[0], x[1], x[2]};
        xp[d] += e;
        xm[d] -= e;
        g[d] = (ms_fluid_pressure(f, xp) - ms_fluid_pressure(f, xm)) / (2 * e);
    }
}

static void test_uniform(void** state)
{
    (void)state;
    ms_flow_def fl = {0};
    fl.type = MS_FLOW_UNIFORM;
    fl.velocity[0] = 0.1; fl.velocity[1] = -0.2; fl.velocity[2] = 0.3;
    ms_fluid* f = analytic(fl, 1000, 1e-3);
    double x[3] = {0.3, -0.4, 0.2}, u[3], g[3];
    ms_fluid_velocity(f, x, u);
    ms_fluid_pressure_gradient(f, x, g);
    for (int c = 0; c < 3; c++) { ASSERT_ABS(u[c], fl.velocity[c], 0); ASSERT_ABS(g[c], 0, 0); }
    assert_true(isinf(ms_fluid_dt(f)));
    ms_fluid_destroy(&f);
    assert_null(f);
}

// Potential flow around a cylinder along an oblique axis: no penetration, far field, div u = 0,
// irrotational, Euler: grad p = -rho (u.grad) u, and the axial velocity carried unchanged.
static void test_cylinder_potential(void** state)
{
    (void)state;
    ms_flow_def fl = {0};
    fl.type = MS_FLOW_CYLINDER_POTENTIAL;
    fl.center[0] = 0.1; fl.center[1] = -0.05; fl.center[2] = 0.0;
    fl.axis[0] = 0; fl.axis[1] = 1; fl.axis[2] = 1; // oblique
    fl.radius = 0.2;
    fl.velocity[0] = 0.5; fl.velocity[1] = 0.1; fl.velocity[2] = 0.1; // axial part 0.1 * sqrt(2)
    const double rho = 1000;
    ms_fluid* f = analytic(fl, rho, 1e-3);
    double ea[3] = {0, 1 / sqrt(2.0), 1 / sqrt(2.0)};
    for (int k = 0; k < 12; k++) {
        double t = 2 * M_PI * k / 12;
        // a point on the surface: radial direction in the plane normal to the axis
        double e1[3] = {1, 0, 0}, e2[3] = {0, 1 / sqrt(2.0), -1 / sqrt(2.0)};
        double rr[3], x[3], u[3];
        for (int c = 0; c < 3; c++) { rr[c] = cos(t) * e1[c] + sin(t) * e2[c]; x[c] = fl.center[c] + 1.0000001 * fl.radius * rr[c] + 0.3 * ea[c]; }
        ms_fluid_velocity(f, x, u);
        double un = u[0] * rr[0] + u[1] * rr[1] + u[2] * rr[2];
        ASSERT_ABS(un, 0, 1e-6);
        // away from the surface: div, curl, Euler
        for (int c = 0; c < 3; c++) x[c] = fl.center[c] + (1.7 + 0.1 * k) * fl.radius * rr[c] + 0.1 * ea[c];
        double dv, J[3][3], lap[3], g[3], gfd[3];
        fd(f, x, 1e-5, &dv, J, lap);
        ASSERT_ABS(dv, 0, 1e-6);
        ASSERT_ABS(J[2][1] - J[1][2], 0, 1e-6);
        ASSERT_ABS(J[0][2] - J[2][0], 0, 1e-6);
        ASSERT_ABS(J[1][0] - J[0][1], 0, 1e-6);
        ms_fluid_velocity(f, x, u);
        ms_fluid_pressure_gradient(f, x, g);
        grad_p_fd(f, x, 1e-5, gfd);
        for (int c = 0; c < 3; c++) {
            double conv = u[0] * J[c][0] + u[1] * J[c][1] + u[2] * J[c][2];
            ASSERT_ABS(g[c], -rho * conv, 1e-4);
            ASSERT_ABS(g[c], gfd[c], 1e-4);
        }
    }
    // far field and inside
    double xf[3] = {fl.center[0] + 2000 * fl.radius, fl.center[1], fl.center[2]}, u[3];
    ms_fluid_velocity(f, xf, u);
    for (int c = 0; c < 3; c++) ASSERT_ABS(u[c], fl.velocity[c], 1e-6);
    ms_fluid_velocity(f, fl.center, u);
    for (int c = 0; c < 3; c++) ASSERT_ABS(u[c], 0, 0);
    ms_fluid_destroy(&f);
}

// Lamb's Oseen solution: no slip on the surface, div u = 0 and the Stokes balance
// grad p = mu lap u (the inner solution solves Stokes' equations), drag 4 pi mu U / Delta.
static void test_cylinder_oseen(void** state)
{
    (void)state;
    ms_flow_def fl = {0};
    fl.type = MS_FLOW_CYLINDER_OSEEN;
    fl.axis[2] = 1;
    fl.radius = 1e-3;
    fl.velocity[0] = 1e-5; // Re = 1000 * 1e-5 * 2e-3 / 1e-3 = 0.02
    const double rho = 1000, mu = 1e-3;
    ms_fluid* f = analytic(fl, rho, mu);
    for (int k = 0; k < 8; k++) {
        double t = 2 * M_PI * (k + 0.3) / 8, u[3];
        double xs[3] = {fl.radius * cos(t), fl.radius * sin(t), 0.0};
        ms_fluid_velocity(f, xs, u);
        for (int c = 0; c < 3; c++) ASSERT_ABS(u[c], 0, 1e-12);
        double x[3] = {(2.0 + k) * fl.radius * cos(t), (2.0 + k) * fl.radius * sin(t), 1e-4};
        double dv, J[3][3], lap[3], g[3];
        double e = 1e-3 * fl.radius;
        fd(f, x, e, &dv, J, lap);
        ASSERT_ABS(dv * fl.radius / fl.velocity[0], 0, 1e-6);
        ms_fluid_pressure_gradient(f, x, g);
        for (int c = 0; c < 2; c++) ASSERT_ABS(g[c], mu * lap[c], 1e-4 * mu * fl.velocity[0] / (fl.radius * fl.radius));
    }
    // the velocity on the axis far downstream grows like (U / Delta) ln(r / a)
    double re = rho * fl.velocity[0] * 2 * fl.radius / mu;
    double D = 0.5 - 0.5772156649 - log(re / 8);
    double x[3] = {50 * fl.radius, 0, 0}, u[3];
    ms_fluid_velocity(f, x, u);
    ASSERT_REL(u[0], fl.velocity[0] / (2 * D) * (2 * log(50.0) - 1 + 1 / 2500.0), 1e-9);
    ms_fluid_destroy(&f);
    // too fast for the Oseen solution: refused
    fl.velocity[0] = 10;
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_ANALYTIC;
    d.cells[0] = d.cells[1] = d.cells[2] = 4;
    d.flow = fl;
    ms_status st;
    assert_null(ms_fluid_create(&d, &st));
    assert_int_equal(st, MS_ERR_INPUT);
}

static void test_poiseuille_analytic(void** state)
{
    (void)state;
    const double mu = 2e-3;
    for (int pipe = 0; pipe < 2; pipe++) {
        ms_flow_def fl = {0};
        fl.type = MS_FLOW_POISEUILLE;
        fl.pipe = pipe;
        fl.center[1] = 0.1;
        fl.radius = 0.5;
        if (pipe) { fl.axis[0] = 1; fl.velocity[0] = 0.2; }   // pipe along x
        else { fl.axis[1] = 1; fl.velocity[0] = 0.2; }        // walls normal to y
        ms_fluid* f = analytic(fl, 1000, mu);
        double x[3] = {0.3, 0.1 + 0.2, 0.1}, u[3], g[3], dv, J[3][3], lap[3];
        ms_fluid_velocity(f, fl.center, u);
        ASSERT_REL(u[0], 0.2, 1e-14);
        fd(f, x, 1e-4, &dv, J, lap);
        ms_fluid_pressure_gradient(f, x, g);
        ASSERT_ABS(dv, 0, 1e-10);
        ASSERT_REL(g[0], mu * lap[0], 1e-6);
        ASSERT_REL(g[0], (pipe ? -4 : -2) * mu * 0.2 / 0.25, 1e-12);
        double xw[3] = {0, 0.1 + 0.5, 0}, xo[3] = {0, 0.1 + 0.7, 0};
        ms_fluid_velocity(f, xw, u);
        ASSERT_ABS(u[0], 0, 1e-14);
        ms_fluid_velocity(f, xo, u);
        ASSERT_ABS(u[0], 0, 0);
        ms_fluid_destroy(&f);
    }
}

static void test_drag_laws(void** state)
{
    (void)state;
    const double rho = 1000, mu = 1e-3, d = 1e-4;
    double u[3] = {0.01, 0, 0}, v[3] = {0, 0, 0}, F[3];
    ms_fluid_drag_force(MS_DRAG_STOKES, MS_VOIDAGE_NONE, rho, mu, d, 0.5, u, v, F);
    ASSERT_REL(F[0], 3 * M_PI * mu * d * 0.01, 1e-14);
    ASSERT_ABS(F[1], 0, 0);
    // Schiller-Naumann at Re = 1000 * 0.1 * 1e-4 / 1e-3 = 10
    double u2[3] = {0, 0.1, 0};
    ms_fluid_drag_force(MS_DRAG_SCHILLER_NAUMANN, MS_VOIDAGE_NONE, rho, mu, d, 1.0, u2, v, F);
    ASSERT_REL(F[1], 3 * M_PI * mu * d * 0.1 * (1 + 0.15 * pow(10.0, 0.687)), 1e-14);
    // C_D = 24/Re (1 + 0.15 Re^0.687) as a drag coefficient: F = C_D rho pi d^2/8 w^2
    double re = 10, cd = 24 / re * (1 + 0.15 * pow(re, 0.687));
    ASSERT_REL(F[1], cd * rho * M_PI * d * d / 8 * 0.01, 1e-12);
    // Newton regime: C_D = 0.44
    double u3[3] = {0, 0, 20.0}; // Re = 2000
    ms_fluid_drag_force(MS_DRAG_SCHILLER_NAUMANN, MS_VOIDAGE_NONE, rho, mu, d, 1.0, u3, v, F);
    ASSERT_REL(F[2], 0.44 * rho * M_PI * d * d / 8 * 400, 1e-12);
    // Di Felice: eps = 1 is the single sphere; in the creeping limit F ~ eps^(1 - 3.7)
    double F1[3];
    ms_fluid_drag_force(MS_DRAG_SCHILLER_NAUMANN, MS_VOIDAGE_DI_FELICE, rho, mu, d, 1.0, u2, v, F1);
    ms_fluid_drag_force(MS_DRAG_SCHILLER_NAUMANN, MS_VOIDAGE_NONE, rho, mu, d, 1.0, u2, v, F);
    ASSERT_REL(F1[1], F[1], 1e-14);
    double us[3] = {1e-9, 0, 0};
    ms_fluid_drag_force(MS_DRAG_STOKES, MS_VOIDAGE_DI_FELICE, rho, mu, d, 0.6, us, v, F1);
    ASSERT_REL(F1[0], 3 * M_PI * mu * d * 1e-9 * pow(0.6, 1 - 3.7), 1e-6);
    // chi at Re_s = 10^1.5 is 3.7 - 0.65
    double w = pow(10.0, 1.5) / (0.5 * rho * d / mu);
    double uw[3] = {w, 0, 0};
    ms_fluid_drag_force(MS_DRAG_SCHILLER_NAUMANN, MS_VOIDAGE_DI_FELICE, rho, mu, d, 0.5, uw, v, F1);
    double res = pow(10.0, 1.5);
    ASSERT_REL(F1[0], 3 * M_PI * mu * d * w * (1 + 0.15 * pow(res, 0.687)) * pow(0.5, 1 - 3.05), 1e-12);
}

// ---- case-file keys --------------------------------------------------------------------------

static int parse(const char* text, ms_case_fluid* out, const char* expect)
{
    cfg_doc* d = NULL;
    assert_int_equal(cfg_load_string("case.yaml", text, &d), MS_OK);
    const cfg_node* fm = cfg_get_map(d, cfg_root(d), "fluid");
    case_parse_fluid(d, fm, ".", out);
    cfg_finish_map(d, fm);
    cfg_finish_map(d, cfg_root(d));
    int n = (int)cfg_error_count(d);
    if (expect) {
        bool found = false;
        for (int k = 0; k < n; k++)
            if (strstr(cfg_error_message(d, (size_t)k), expect)) found = true;
        if (!found) {
            cfg_print_errors(d, stderr);
            fail_msg("expected an error containing '%s'", expect);
        }
    } else if (n) {
        cfg_print_errors(d, stderr);
        fail_msg("unexpected errors");
    }
    cfg_free(&d);
    return n;
}

static void test_case_keys(void** state)
{
    (void)state;
    ms_case_fluid c;
    parse("fluid:\n  density: 1000\n  viscosity: 1e-3\n", &c, NULL);
    assert_int_equal(c.solver, MS_FLUID_NONE);
    parse("fluid:\n"
          "  density: 1000\n"
          "  solver: navier-stokes\n"
          "  grid: {cells: [40, 20, 1]}\n"
          "  boundaries:\n"
          "    x_min: {type: inlet, velocity: [0.01, 0, 0], profile: parabolic, ramp_time: 0.1}\n"
          "    x_max: outlet\n"
          "    y_max: {type: wall, velocity: [0.02, 0, 0]}\n"
          "  coupling: {two_way: false, interval: 20, drag: stokes, voidage: di-felice, smoothing: 1e-4, min_void_fraction: 0.4}\n"
          "  cfl: 0.4\n"
          "  body_force: [1, 0, 0]\n"
          "  petsc_options: \"-ms_p_pc_type gamg\"\n"
          "  output_interval: 0.01\n",
          &c, NULL);
    assert_int_equal(c.solver, MS_FLUID_NAVIER_STOKES);
    assert_int_equal(c.cells[0], 40);
    assert_int_equal(c.cells[2], 1);
    assert_int_equal(c.bc[MS_FACE_XMIN].type, MS_BC_INLET);
    assert_int_equal(c.bc[MS_FACE_XMIN].profile, MS_PROFILE_PARABOLIC);
    ASSERT_ABS(c.bc[MS_FACE_XMIN].velocity[0], 0.01, 0);
    ASSERT_ABS(c.bc[MS_FACE_XMIN].ramp_time, 0.1, 0);
    assert_int_equal(c.bc[MS_FACE_XMAX].type, MS_BC_OUTLET);
    assert_true(c.bc_given[MS_FACE_YMAX] && !c.bc_given[MS_FACE_YMIN]);
    ASSERT_ABS(c.bc[MS_FACE_YMAX].velocity[0], 0.02, 0);
    assert_false(c.coupling.two_way);
    assert_int_equal(c.coupling.interval, 20);
    assert_int_equal(c.coupling.drag, MS_DRAG_STOKES);
    assert_int_equal(c.coupling.voidage, MS_VOIDAGE_DI_FELICE);
    ASSERT_ABS(c.coupling.min_void_fraction, 0.4, 0);
    ASSERT_ABS(c.cfl, 0.4, 0);
    assert_string_equal(c.petsc_options, "-ms_p_pc_type gamg");
    parse("walls:\n  - {type: cylinder, name: wire, center: [0, 0, 0], axis: [0, 1, 0], radius: 1}\n"
          "fluid:\n  viscosity: 1e-3\n  solver: analytic\n  flow: {type: cylinder-potential, velocity: [0.01, 0, 0], wall: wire}\n", &c, NULL);
    assert_int_equal(c.flow.type, MS_FLOW_CYLINDER_POTENTIAL);
    assert_string_equal(c.flow.wall, "wire");
    parse("walls:\n  - {type: plane, name: wire, point: [0, 0, 0], normal: [0, 1, 0]}\n"
          "fluid:\n  solver: analytic\n  flow: {type: cylinder-potential, velocity: [0.01, 0, 0], wall: wire}\n", &c, "is not a cylinder");
    parse("fluid:\n  solver: analytic\n  flow: {type: cylinder-oseen, velocity: [0.01, 0, 0], wall: wyre}\n", &c, "no wall named 'wyre'");
    parse("domain: {periodic: [false, true, false]}\n"
          "fluid:\n  density: 1000\n  solver: navier-stokes\n  grid: {cells: [8, 8, 8]}\n  boundaries: {y_min: wall}\n", &c, "the y axis is periodic");
    parse("fluid:\n  solver: analytic\n  flow: {type: poiseuille, shape: pipe, velocity: [0, 0, 0.1], center: [0, 0, 0], axis: [0, 0, 1], radius: 0.01}\n", &c, NULL);
    assert_true(c.flow.pipe);
    // errors
    parse("fluid:\n  solver: navier-stokes\n  density: 0\n  grid: {cells: [8, 8, 8]}\n", &c, "density > 0");
    parse("fluid:\n  density: 1000\n  solver: navier-stokes\n", &c, "missing required key 'grid'");
    parse("fluid:\n  density: 1000\n  solver: navier-stokes\n  grid: {cells: [8, 8, 8]}\n  boundaries: {x_min: {type: inlet, velocity: [1, 0, 0]}}\n", &c, "needs an outlet");
    parse("fluid:\n  density: 1000\n  solver: navier-stokes\n  grid: {cells: [8, 8, 8]}\n  boundaries: {x_min: inlet, x_max: outlet}\n", &c, "needs a velocity");
    parse("fluid:\n  solver: analytic\n", &c, "missing required key 'flow'");
    parse("fluid:\n  solver: analytc\n", &c, "did you mean 'analytic'");
    parse("fluid:\n  solver: analytic\n  flow: {type: uniform, velocity: [1, 0, 0]}\n  coupling: {two_way: true}\n", &c, "two-way coupling needs");
    parse("fluid:\n  density: 1000\n  solver: navier-stokes\n  grid: {cells: [8, 8, 8], cell_size: 0.1}\n", &c, "exactly one of cells or cell_size");
    parse("fluid:\n  density: 1000\n  solver: navier-stokes\n  grid: {cells: [8, 8, 8]}\n  coupling: {interval: 0}\n", &c, "interval");
    parse("fluid:\n  density: 1000\n  solver: navier-stokes\n  grid: {cells: [8, 8, 8]}\n  boundaries: {x_mn: wall}\n", &c, "did you mean 'x_min'");
    parse("fluid:\n  solver: analytic\n  flow: {type: poiseuille, velocity: [0.1, 0, 0], center: [0, 0, 0], axis: [1, 0, 0], radius: 0.1}\n", &c, "perpendicular");
    parse("fluid:\n  grid: {cells: [8, 8, 8]}\n", &c, "no effect with solver: none");
    // the drag scheme and the adaptive fluid clock (docs/fluid.md "Semi-implicit drag", "The fluid clock")
    const char* ns = "fluid:\n  density: 1000\n  solver: navier-stokes\n  grid: {cells: [8, 8, 8]}\n";
    char buf[512];
    snprintf(buf, sizeof buf, "%s  coupling: {interval: 30}\n", ns);
    parse(buf, &c, NULL);
    assert_int_equal(c.coupling.drag_scheme, MS_DRAG_EXPLICIT);
    assert_int_equal(c.coupling.interval, 30);
    snprintf(buf, sizeof buf, "%s  coupling: {interval: auto, max_interval: 40, max_drag_number: 0.5, drag_scheme: semi-implicit}\n", ns);
    parse(buf, &c, NULL);
    assert_int_equal(c.coupling.drag_scheme, MS_DRAG_SEMI_IMPLICIT);
    assert_int_equal(c.coupling.interval, 0);
    assert_int_equal(c.coupling.max_interval, 40);
    ASSERT_ABS(c.coupling.max_drag_number, 0.5, 0);
    snprintf(buf, sizeof buf, "%s  coupling: {drag_scheme: implicit}\n", ns);
    parse(buf, &c, "semi-implicit");
    snprintf(buf, sizeof buf, "%s  coupling: {interval: fast}\n", ns);
    parse(buf, &c, "or auto");
    snprintf(buf, sizeof buf, "%s  coupling: {interval: 25, max_drag_number: 0.5}\n", ns);
    parse(buf, &c, "has no effect with a fixed interval");
    snprintf(buf, sizeof buf, "%s  coupling: {interval: auto, max_drag_number: 0}\n", ns);
    parse(buf, &c, "max_drag_number");
    snprintf(buf, sizeof buf, "%s  coupling: {interval: auto, max_interval: 0}\n", ns);
    parse(buf, &c, "max_interval");
    // fluid.ibm.method (docs/case-format.md)
    parse(ns, &c, NULL);
    assert_int_equal(c.ibm_method, MS_IBM_DIRECT_FORCING);
    snprintf(buf, sizeof buf, "%s  ibm: {method: ghost_cell}\n", ns);
    parse(buf, &c, NULL);
    assert_int_equal(c.ibm_method, MS_IBM_GHOST_CELL);
    snprintf(buf, sizeof buf, "%s  ibm: {method: cut_cell}\n", ns);
    parse(buf, &c, NULL);
    assert_int_equal(c.ibm_method, MS_IBM_CUT_CELL);
    assert_false(c.ibm_quadratic_links);
    snprintf(buf, sizeof buf, "%s  ibm: {method: cut_cell, quadratic_links: true}\n", ns);
    parse(buf, &c, NULL);
    assert_true(c.ibm_quadratic_links);
    snprintf(buf, sizeof buf, "%s  ibm: {method: ghost_cell, quadratic_links: true}\n", ns);
    parse(buf, &c, "needs method: cut_cell"); // the links are the cut cells' only
    assert_false(c.ibm_merge_cells);
    snprintf(buf, sizeof buf, "%s  ibm: {method: cut_cell, merge_cells: true}\n", ns);
    parse(buf, &c, NULL);
    assert_true(c.ibm_merge_cells);
    snprintf(buf, sizeof buf, "%s  ibm: {method: direct_forcing, merge_cells: true}\n", ns);
    parse(buf, &c, "merge_cells: true needs method: cut_cell"); // cut cells only
    snprintf(buf, sizeof buf, "%s  ibm: {method: body_fitted}\n", ns);
    parse(buf, &c, "cut_cell"); // the message lists the allowed methods
    snprintf(buf, sizeof buf, "%s  ibm: {metod: ghost_cell}\n", ns);
    parse(buf, &c, "metod");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_uniform),
        cmocka_unit_test(test_cylinder_potential),
        cmocka_unit_test(test_cylinder_oseen),
        cmocka_unit_test(test_poiseuille_analytic),
        cmocka_unit_test(test_drag_laws),
        cmocka_unit_test(test_case_keys),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
