// Case-file keys of the fluid (docs/fluid.md, "Case-file keys"): solver, analytic flow, grid,
// boundaries, coupling, turbulence, numerics and output. Every key typed and range-checked;
// unknown keys reported by cfg_finish_map() with a did-you-mean.
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "case/case_fluid.h"

static double norm3(const double* a) { return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

static void parse_flow(cfg_doc* d, const cfg_node* m, ms_flow_def* fl)
{
    static const char* shapes[] = {"channel", "pipe", NULL};
    int type = 0;
    bool ok = cfg_require(d, m, "type") && cfg_enum(d, m, "type", ms_flow_type_names, 0, &type);
    fl->type = (ms_flow_type)type;
    cfg_require(d, m, "velocity");
    double z[3] = {0, 0, 0};
    cfg_vec(d, m, "velocity", 3, z, CFG_ANY, "m/s", fl->velocity);
    case_parse_pulsation(d, m, &fl->pulsation);
    if (!ok) { cfg_finish_map(d, m); return; }
    if (type == MS_FLOW_CYLINDER_POTENTIAL || type == MS_FLOW_CYLINDER_OSEEN) {
        const char* wall = NULL;
        if (cfg_string(d, m, "wall", NULL, &wall) && wall) snprintf(fl->wall, sizeof fl->wall, "%s", wall);
        if (!fl->wall[0]) {
            cfg_require(d, m, "center");
            cfg_require(d, m, "axis");
            cfg_require(d, m, "radius");
        } else if (cfg_has(d, m, "center") || cfg_has(d, m, "axis") || cfg_has(d, m, "radius")) {
            cfg_errorf_key(d, m, "wall", "give either wall or center/axis/radius, not both");
        }
    } else if (type == MS_FLOW_POISEUILLE) {
        int sh = 0;
        cfg_enum(d, m, "shape", shapes, 0, &sh);
        fl->pipe = sh == 1;
        cfg_require(d, m, "center");
        cfg_require(d, m, "axis");
        cfg_require(d, m, "radius");
    }
    if (type != MS_FLOW_UNIFORM) {
        cfg_vec(d, m, "center", 3, NULL, CFG_ANY, "m", fl->center);
        if (cfg_vec(d, m, "axis", 3, NULL, CFG_ANY, "", fl->axis) && norm3(fl->axis) == 0)
            cfg_errorf_key(d, m, "axis", "the axis must not be zero");
        cfg_double(d, m, "radius", 0.0, CFG_POSITIVE, "m", &fl->radius);
        if (type == MS_FLOW_POISEUILLE && norm3(fl->axis) > 0 && norm3(fl->velocity) > 0) {
            double e[3] = {fl->axis[0] / norm3(fl->axis), fl->axis[1] / norm3(fl->axis), fl->axis[2] / norm3(fl->axis)};
            double s = fl->velocity[0] * e[0] + fl->velocity[1] * e[1] + fl->velocity[2] * e[2];
            double U = norm3(fl->velocity);
            if (!fl->pipe && fabs(s) > 1e-9 * U)
                cfg_errorf_key(d, m, "velocity", "a channel flow runs parallel to the walls: velocity must be perpendicular to axis (the wall normal)");
            if (fl->pipe && fabs(fabs(s) - U) > 1e-9 * U)
                cfg_errorf_key(d, m, "velocity", "a pipe flow runs along the pipe: velocity must be parallel to axis");
        }
    }
    cfg_finish_map(d, m);
}

static void parse_face(cfg_doc* d, const cfg_node* bm, const char* key, ms_fluid_bc* b, bool* given)
{
    const char* const* types = ms_fluid_bc_type_names; // wall, slip, inlet, outlet
    const cfg_node* n = cfg_get(d, bm, key);
    if (!n) return;
    *given = true;
    int type = 0;
    if (cfg_is_scalar(n)) {
        cfg_node_enum(d, n, types, 0, &type);
        b->type = (ms_fluid_bc_type)type;
        if (type == MS_BC_INLET) cfg_errorf(d, n, "an inlet needs a velocity: write {type: inlet, velocity: [u, v, w]}");
        return;
    }
    if (!cfg_is_map(n)) { cfg_errorf(d, n, "expected a boundary type (wall, slip, inlet, outlet) or a mapping"); return; }
    bool ok = cfg_require(d, n, "type") && cfg_enum(d, n, "type", types, 0, &type);
    b->type = (ms_fluid_bc_type)type;
    if (ok && type == MS_BC_INLET) cfg_require(d, n, "velocity");
    double z[3] = {0, 0, 0};
    if (ok && (type == MS_BC_INLET || type == MS_BC_WALL)) {
        cfg_vec(d, n, "velocity", 3, z, CFG_ANY, "m/s", b->velocity);
        cfg_double(d, n, "ramp_time", 0.0, CFG_NONNEG, "s", &b->ramp_time);
    }
    if (ok && type == MS_BC_INLET) {
        int p = 0;
        cfg_enum(d, n, "profile", ms_inlet_profile_names, 0, &p);
        b->profile = (ms_inlet_profile)p;
        case_parse_pulsation(d, n, &b->pulsation);
    }
    if (ok) cfg_finish_map(d, n);
}

ms_status case_parse_fluid(cfg_doc* d, const cfg_node* fm, const char* case_dir, ms_case_fluid* out)
{
    (void)case_dir;
    *out = ms_fluid_def_default();
    if (!fm) return MS_OK;
    static const char* faces[6] = {"x_min", "x_max", "y_min", "y_max", "z_min", "z_max"};
    double rho = 0, mu = 1e-3;
    cfg_double(d, fm, "density", 0.0, CFG_NONNEG, "kg/m^3", &rho);
    cfg_double(d, fm, "viscosity", 1.0e-3, CFG_NONNEG, "Pa s", &mu);
    out->density = rho;
    out->viscosity = mu;
    int solver = 0;
    bool solver_ok = cfg_enum(d, fm, "solver", ms_fluid_solver_names, 0, &solver) || !cfg_has(d, fm, "solver");
    out->solver = (ms_fluid_solver)solver;
    if (solver != MS_FLUID_NONE && !(mu > 0)) cfg_errorf_key(d, fm, "viscosity", "the fluid models need a viscosity > 0");
    if (solver == MS_FLUID_NAVIER_STOKES && !(rho > 0))
        cfg_errorf_key(d, fm, "density", "the Navier-Stokes solver needs a density > 0 (got %g kg/m^3)", rho);

    // analytic flow
    const cfg_node* flow = solver == MS_FLUID_ANALYTIC ? cfg_require_map(d, fm, "flow") : cfg_get_map(d, fm, "flow");
    if (flow && solver != MS_FLUID_ANALYTIC && solver_ok) cfg_errorf_key(d, fm, "flow", "flow is read only with solver: analytic");
    if (flow) parse_flow(d, flow, &out->flow);
    if (flow && out->flow.wall[0]) { // the wall must be a cylinder of the case
        const cfg_node* ws = cfg_get(d, cfg_root(d), "walls");
        bool found = false, cyl = false;
        for (size_t k = 0; cfg_is_seq(ws) && k < cfg_seq_len(d, ws); k++) {
            const cfg_node* wm = cfg_seq_item(d, ws, k);
            const cfg_node* nm = cfg_is_map(wm) ? cfg_get(d, wm, "name") : NULL;
            const cfg_node* ty = cfg_is_map(wm) ? cfg_get(d, wm, "type") : NULL;
            if (nm && cfg_scalar(nm) && strcmp(cfg_scalar(nm), out->flow.wall) == 0) {
                found = true;
                cyl = ty && cfg_scalar(ty) && strcmp(cfg_scalar(ty), "cylinder") == 0;
            }
        }
        if (!found) cfg_errorf_key(d, flow, "wall", "no wall named '%s' in walls", out->flow.wall);
        else if (!cyl) cfg_errorf_key(d, flow, "wall", "wall '%s' is not a cylinder", out->flow.wall);
    }

    // grid
    const cfg_node* grid = cfg_get_map(d, fm, "grid");
    if (solver == MS_FLUID_NAVIER_STOKES && !grid) cfg_require(d, fm, "grid");
    if (grid) {
        bool hc = cfg_has(d, grid, "cells"), hs = cfg_has(d, grid, "cell_size");
        if (hc == hs) cfg_errorf(d, grid, "give exactly one of cells or cell_size");
        const cfg_node* cs = cfg_get_seq(d, grid, "cells");
        if (cs) {
            if (cfg_seq_len(d, cs) != 3) cfg_errorf(d, cs, "expected a list of 3 cell counts [nx, ny, nz] (nz = 1: a 2-D flow), got %zu", cfg_seq_len(d, cs));
            else
                for (size_t k = 0; k < 3; k++) {
                    long v = 0;
                    cfg_node_int(d, cfg_seq_item(d, cs, k), 0, k < 2 ? 2 : 1, 100000, &v);
                    out->cells[k] = (int)v;
                }
        }
        if (hs) {
            out->cells[0] = out->cells[1] = out->cells[2] = 0;
            cfg_double(d, grid, "cell_size", 0.0, CFG_POSITIVE, "m", &out->cell_size);
        }
        if (cs && out->cells[0] > 0 && (double)out->cells[0] * out->cells[1] * out->cells[2] > 2.0e8)
            cfg_errorf(d, cs, "%g cells is more than this build handles (2e8)", (double)out->cells[0] * out->cells[1] * out->cells[2]);
        cfg_finish_map(d, grid);
    }

    // boundaries
    const cfg_node* bm = cfg_get_map(d, fm, "boundaries");
    if (bm && solver != MS_FLUID_NAVIER_STOKES && solver_ok) cfg_errorf_key(d, fm, "boundaries", "boundaries are read only with solver: navier-stokes");
    for (int k = 0; k < 6; k++) parse_face(d, bm, faces[k], &out->bc[k], &out->bc_given[k]);
    if (bm) cfg_finish_map(d, bm);
    // faces on periodic axes (domain.periodic, read here too for line-numbered errors)
    {
        const cfg_node* dom = cfg_get(d, cfg_root(d), "domain");
        bool per[3] = {false, false, false};
        if (cfg_is_map(dom)) cfg_bools(d, dom, "periodic", 3, per, per);
        for (int k = 0; k < 6; k++)
            if (out->bc_given[k] && per[k / 2] && !(k / 2 == 2 && out->cells[2] == 1))
                cfg_errorf_key(d, bm, faces[k], "the %c axis is periodic (domain.periodic): its faces are periodic, leave this one out", "xyz"[k / 2]);
    }
    {
        bool inlet = false, outlet = false;
        for (int k = 0; k < 6; k++) {
            if (out->bc[k].type == MS_BC_INLET) inlet = true;
            if (out->bc[k].type == MS_BC_OUTLET) outlet = true;
        }
        if (inlet && !outlet && bm) cfg_errorf(d, bm, "an inlet needs an outlet (the liquid is incompressible)");
    }

    double z[3] = {0, 0, 0};
    cfg_vec(d, fm, "initial_velocity", 3, z, CFG_ANY, "m/s", out->initial_velocity);
    cfg_vec(d, fm, "body_force", 3, z, CFG_ANY, "m/s^2", out->body_force);
    cfg_double(d, fm, "cfl", 0.5, cfg_interval(0.0, true, 1.0, false), "", &out->cfl);
    cfg_double(d, fm, "dt_max", 0.0, CFG_NONNEG, "s", &out->dt_max);

    // coupling
    const cfg_node* cp = cfg_get_map(d, fm, "coupling");
    if (cp) {
        ms_coupling_def* c = &out->coupling;
        cfg_bool(d, cp, "two_way", true, &c->two_way);
        long iv = 10;
        const cfg_node* ivn = cfg_get(d, cp, "interval");
        const char* ivs = cfg_scalar(ivn);
        if (ivs && strcmp(ivs, "auto") == 0) iv = 0; // adaptive (docs/fluid.md "The fluid clock")
        else if (ivn && !cfg_node_int(d, ivn, 10, 1, 1000000, &iv))
            cfg_errorf_key(d, cp, "interval", "allowed: an integer 1 .. 1000000 (DEM steps per fluid step) or auto");
        c->interval = (int)iv;
        long miv = 1000;
        cfg_int(d, cp, "max_interval", 1000, 1, 1000000, &miv);
        c->max_interval = (int)miv;
        cfg_double(d, cp, "max_drag_number", 1.0, CFG_POSITIVE, "", &c->max_drag_number);
        long se = 1; // held coupling (docs/fluid.md "Held coupling")
        cfg_int(d, cp, "sample_every", 1, 1, 1000000, &se);
        c->sample_every = (int)se;
        if (se > 1 && (iv == 0 || iv % se != 0))
            cfg_errorf_key(d, cp, "sample_every", "%ld DEM steps: allowed: a divisor of coupling.interval (%s)", se,
                           iv == 0 ? "1 with interval: auto" : "the fluid advances every interval steps");
        if (iv != 0 && (cfg_has(d, cp, "max_interval") || cfg_has(d, cp, "max_drag_number")))
            cfg_errorf_key(d, cp, cfg_has(d, cp, "max_interval") ? "max_interval" : "max_drag_number",
                           "has no effect with a fixed interval (allowed with interval: auto)");
        int ds = MS_DRAG_EXPLICIT;
        cfg_enum(d, cp, "drag_scheme", ms_drag_scheme_names, MS_DRAG_EXPLICIT, &ds);
        c->drag_scheme = (ms_drag_scheme)ds;
        int dr = 1, vo = 0;
        cfg_enum(d, cp, "drag", ms_drag_law_names, 1, &dr);
        cfg_enum(d, cp, "voidage", ms_voidage_model_names, 0, &vo);
        c->drag = (ms_drag_law)dr;
        c->voidage = (ms_voidage_model)vo;
        cfg_double(d, cp, "smoothing", 0.0, CFG_NONNEG, "m", &c->smoothing);
        cfg_double(d, cp, "min_void_fraction", 0.3, cfg_interval(0.0, true, 1.0, false), "", &c->min_void_fraction);
        cfg_bool(d, cp, "pressure_force", true, &c->pressure_force);
        if (c->two_way && solver == MS_FLUID_ANALYTIC && cfg_has(d, cp, "two_way"))
            cfg_errorf_key(d, cp, "two_way", "an analytic flow cannot feel the particles: two-way coupling needs solver: navier-stokes");
        cfg_finish_map(d, cp);
    }

    // turbulence
    int tb = 0;
    cfg_enum(d, fm, "turbulence", ms_turbulence_model_names, 0, &tb);
    out->turbulence = (ms_turbulence_model)tb;
    if (tb == MS_TURB_K_EPSILON && solver != MS_FLUID_NAVIER_STOKES && solver_ok)
        cfg_errorf_key(d, fm, "turbulence", "k-epsilon needs solver: navier-stokes");
    cfg_double(d, fm, "turbulence_intensity", 0.05, cfg_interval(0.0, true, 1.0, false), "", &out->turbulence_intensity);
    cfg_double(d, fm, "turbulence_length", 0.0, CFG_NONNEG, "m", &out->turbulence_length);

    // numerics and output
    cfg_bool(d, fm, "immersed_walls", true, &out->immersed_walls);
    const cfg_node* ibm = cfg_get_map(d, fm, "ibm");
    if (ibm) {
        int im = MS_IBM_DIRECT_FORCING;
        cfg_enum(d, ibm, "method", ms_ibm_method_names, MS_IBM_DIRECT_FORCING, &im);
        out->ibm_method = (ms_ibm_method)im;
        cfg_bool(d, ibm, "quadratic_links", false, &out->ibm_quadratic_links);
        if (out->ibm_quadratic_links && im != MS_IBM_CUT_CELL)
            cfg_errorf_key(d, ibm, "quadratic_links", "quadratic_links: true needs method: cut_cell (method is %s)", ms_ibm_method_names[im]);
        cfg_bool(d, ibm, "merge_cells", false, &out->ibm_merge_cells);
        if (out->ibm_merge_cells && im != MS_IBM_CUT_CELL)
            cfg_errorf_key(d, ibm, "merge_cells", "merge_cells: true needs method: cut_cell (method is %s)", ms_ibm_method_names[im]);
        cfg_finish_map(d, ibm);
    }
    cfg_double(d, fm, "pressure_tol", 1e-8, cfg_interval(0.0, true, 1.0, true), "", &out->pressure_tol);
    long pit = 500;
    cfg_int(d, fm, "pressure_max_iter", 500, 1, 100000, &pit);
    out->pressure_max_iter = (int)pit;
    const char* po = NULL;
    if (cfg_string(d, fm, "petsc_options", "", &po) && po) {
        if (strlen(po) >= sizeof out->petsc_options) cfg_errorf_key(d, fm, "petsc_options", "too long (at most %zu characters)", sizeof out->petsc_options - 1);
        else snprintf(out->petsc_options, sizeof out->petsc_options, "%s", po);
    }
    cfg_bool(d, fm, "output", true, &out->output);
    cfg_double(d, fm, "output_interval", 0.0, CFG_NONNEG, "s", &out->output_interval);
    if (solver == MS_FLUID_NONE && solver_ok) {
        // keys that would have no effect
        static const char* need[] = {"grid", "coupling", "turbulence", "initial_velocity", "body_force", "ibm", NULL};
        for (int k = 0; need[k]; k++)
            if (cfg_has(d, fm, need[k])) cfg_errorf_key(d, fm, need[k], "has no effect with solver: none (allowed: solver: analytic or navier-stokes)");
    }
    if (solver == MS_FLUID_ANALYTIC && !grid) { // voidage and output grid: about 32 cells along the longest side
        out->cells[0] = out->cells[1] = out->cells[2] = 0;
        out->cell_size = 0; // attach: derived from the domain (see ms_fluid_attach)
    }
    return MS_OK;
}
