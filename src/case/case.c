// Case files: YAML -> ms_case, with every key typed, range-checked and documented in
// docs/case-format.md. Unknown keys, wrong types, bad ranges and inconsistent values are all
// reported as "FILE:LINE:COL: key 'a.b': message (allowed: ...)" before anything runs.
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "magsep/internal/alloc.h"
#include "magsep/internal/fileio.h"
#include "dem/world.h"
#include "case/case_fem.h"
#include "case/case_analysis.h"
#include "case/case_fluid.h"
#include "case/case_magnetic.h"
#include "case/case_rods.h"
#include "case/case_mesh.h"
#include "format/cfg.h"
#include "magsep/io.h"
#include "shape/shape.h"

// The largest step count a case may ask for (end_time / dt): the step counter is an int64 and a
// run of 1e12 steps is years of computing (docs/case-format.md, numerics).
#define MS_CASE_MAX_STEPS 1e12

static const char* DEFAULT_CASE =
    "# magsep built-in default case: a small single-wire HGMS cell in the longitudinal (\"parallel\")\n"
    "# configuration. Water flows along x past a saturating stainless-steel wire (axis z) in a 0.3 T\n"
    "# field along x; magnetite-like particles fed at the inlet are captured on the wire's field-facing\n"
    "# upstream face, where the deposit builds up in chains along the field. FEM field (2-D\n"
    "# cross-section), Navier-Stokes water (2-D grid, two-way drag), Hertz-Mindlin contacts and cyclic\n"
    "# dipole interactions. About 1200 particles; 1 to 2 minutes on 2 cores. Then: magsep report DIR.\n"
    "# Print it with `magsep run --print-default`, edit, and run with `magsep run FILE`.\n"
    "name: single-wire-parallel-small\n"
    "seed: 42\n"
    "domain:\n"
    "  min: [0.0, 0.0, 0.0]            # m\n"
    "  max: [4.0e-3, 3.0e-3, 4.0e-4]   # m: 8 x 6 wire radii, 10 particle diameters thick\n"
    "  periodic: [false, false, true]  # periodic along the wire\n"
    "gravity: [0.0, -9.81, 0.0]        # m/s^2 (the channel is horizontal, the wire too)\n"
    "fluid:\n"
    "  density: 1000.0                 # kg/m^3 (water)\n"
    "  viscosity: 1.0e-3               # Pa s\n"
    "  solver: navier-stokes\n"
    "  grid: {cells: [64, 48, 1]}      # nz = 1: 2-D flow in x-y\n"
    "  boundaries:\n"
    "    x_min: {type: inlet, velocity: [0.1, 0.0, 0.0]}    # m/s\n"
    "    x_max: outlet\n"
    "    y_min: slip\n"
    "    y_max: slip\n"
    "  coupling: {interval: 50}        # DEM steps per fluid step\n"
    "materials:\n"
    "  - name: steel                   # the wire: AISI 430 stainless steel\n"
    "    preset: stainless-steel\n"
    "  - name: magnetite               # strongly magnetic, saturating (chi 3, Ms 4.8e5 A/m)\n"
    "    preset: magnetite\n"
    "    youngs_modulus: 1.0e7         # Pa (softened from 1.75e11: see docs/models.md)\n"
    "    restitution: 0.3\n"
    "walls:\n"
    "  - type: cylinder                # the wire, across the channel along z\n"
    "    name: wire\n"
    "    material: steel\n"
    "    center: [1.5e-3, 1.5e-3, 2.0e-4]\n"
    "    axis: [0.0, 0.0, 1.0]\n"
    "    radius: 5.0e-4\n"
    "    magnetic: true                # the collector (capture statistics)\n"
    "particles:\n"
    "  - name: feed\n"
    "    material: magnetite\n"
    "    size:\n"
    "      distribution: lognormal\n"
    "      diameter: 4.0e-5            # m (median)\n"
    "      sigma: 0.1\n"
    "      min: 3.4e-5\n"
    "      max: 5.0e-5\n"
    "    insert:\n"
    "      region:\n"
    "        type: box\n"
    "        min: [3.0e-5, 3.0e-4, 0.0]\n"
    "        max: [3.0e-4, 2.7e-3, 4.0e-4]\n"
    "      rate: 4.0e4                 # particles per second\n"
    "      velocity: [0.1, 0.0, 0.0]   # m/s\n"
    "fem:\n"
    "  dimension: 2                    # the wire's cross-section (x-y)\n"
    "  order: 2\n"
    "  domain: {min: [-6.0e-3, -5.0e-3], max: [1.0e-2, 7.5e-3], boundary: dirichlet}\n"
    "  B0: [0.3, 0.0, 0.0]             # T, the applied field along the flow\n"
    "  materials:\n"
    "    - {name: steel, mu_r: 1000, Ms: 1.35e6}   # saturating stainless steel, Ms in A/m\n"
    "  bodies:\n"
    "    - {type: cylinder, name: wire, material: steel, center: [1.5e-3, 1.5e-3], radius: 5.0e-4}\n"
    "  mesh: {h_max: 1.0e-3, h_body: 5.0e-5}\n"
    "  map: {origin: [0.0, 0.0], spacing: [2.5e-5, 2.5e-5], cells: [160, 120], outside: clamp}\n"
    "magnetic:\n"
    "  model: cyclic\n"
    "  cutoff: 2.5                     # particle diameters\n"
    "  taper: 0.5                      # interactions fade over the last half diameter\n"
    "numerics:\n"
    "  dt: 4.0e-7                      # s (below 20% of the Rayleigh time)\n"
    "  end_time: 0.03                  # s\n"
    "  skin_steps: 20                  # adaptive list skin: a list build about every 20 steps\n"
    "output:\n"
    "  interval: 0.002                 # s between particle snapshots\n"
    "  stats_interval: 0.0005           # s between time-series rows\n"
    "  checkpoint_every: 50000         # steps\n";

const char* ms_case_default_text(void) { return DEFAULT_CASE; }

// Copy a name read from KEY of mapping M; a name that does not fit is an error, not cut.
static void copy_name(cfg_doc* d, const cfg_node* m, const char* key, char* dst, const char* src)
{
    if (src && strlen(src) >= MS_NAME_MAX)
        cfg_errorf_key(d, m, key, "'%.20s...' has %zu characters: a name has at most %d", src, strlen(src), MS_NAME_MAX - 1);
    snprintf(dst, MS_NAME_MAX, "%s", src ? src : "");
}

// Material names as a NULL-terminated choices list for cfg_node_enum (did-you-mean for free).
// `bad`: the material list itself has an error, so a name missing from it is a consequence of
// that error and not reported again (one fault, one message).
typedef struct name_list { const char* v[257]; int idx[257]; int n; bool bad; } name_list;

static int material_ref(cfg_doc* d, const cfg_node* map, const char* key, const name_list* mats, bool required)
{
    const cfg_node* node = required ? cfg_require(d, map, key) : cfg_get(d, map, key);
    if (!node) return required ? -1 : 0;
    int idx = -1;
    if (mats->bad) {
        const char* s = NULL;
        if (!cfg_node_string(d, node, "", &s)) return -1;
        for (int q = 0; q < mats->n; q++) if (!strcmp(mats->v[q], s)) return mats->idx[q];
        return -1;
    }
    cfg_node_enum(d, node, mats->v, -1, &idx);
    return idx < 0 ? -1 : mats->idx[idx];
}

// `name` (default PREFIX<k>) and the required `material` reference of a wall or particle set.
// Returns the material index, or -1 after an error (which is recorded).
static int read_name_and_material(cfg_doc* d, const cfg_node* m, const char* prefix, size_t k, const name_list* mats,
                                  char* name_out)
{
    const char* name = NULL;
    char defname[32];
    snprintf(defname, sizeof defname, "%s%zu", prefix, k);
    cfg_string(d, m, "name", defname, &name);
    copy_name(d, m, "name", name_out, name);
    return material_ref(d, m, "material", mats, true);
}

// Material presets: typical bulk properties (docs/case-format.md gives the sources). A material
// with `preset: NAME` starts from these; every key given next to it overrides the preset's value.
// The Young's moduli are the real ones: DEM runs usually soften them (override youngs_modulus)
// to afford the time step.
typedef struct material_preset {
    const char* name;
    double density, youngs_modulus, poisson_ratio, restitution, friction, chi, Ms;
    int law;
} material_preset;
static const material_preset PRESETS[] = {
    // magnetite Fe3O4: strongly magnetic, saturates at 4.8e5 A/m (480 kA/m, 92 A m^2/kg)
    {"magnetite", 5175.0, 1.75e11, 0.30, 0.5, 0.3, 3.0, 4.8e5, 1},
    // hematite Fe2O3: weakly magnetic (paramagnetic-like, linear in separator fields)
    {"hematite", 5260.0, 2.10e11, 0.20, 0.5, 0.3, 3.0e-3, 0.0, 0},
    // quartz SiO2: the gangue (diamagnetic, chi = -1.5e-5, taken as non-magnetic)
    {"quartz", 2650.0, 9.50e10, 0.08, 0.5, 0.3, 0.0, 0.0, 0},
    // glass beads (soda-lime)
    {"glass", 2500.0, 6.30e10, 0.23, 0.5, 0.4, 0.0, 0.0, 0},
    // ferritic stainless steel (AISI 430), the usual HGMS wire; as a wall only its elasticity counts
    {"stainless-steel", 7740.0, 2.00e11, 0.28, 0.5, 0.3, 0.0, 0.0, 0},
};
enum { NPRESETS = (int)(sizeof PRESETS / sizeof PRESETS[0]) };

static void parse_materials(cfg_doc* d, const cfg_node* root, ms_case* c, name_list* names)
{
    const size_t errors_before = cfg_error_count(d);
    const cfg_node* seq = cfg_require_seq(d, root, "materials");
    size_t n = cfg_seq_len(d, seq);
    if (seq && n == 0) cfg_errorf_key(d, root, "materials", "at least one material is needed");
    if (n > 256) { cfg_errorf_key(d, root, "materials", "at most 256 materials are allowed, got %zu", n); n = 256; }
    c->materials = ms_calloc(n + 1, sizeof(ms_material_def));
    names->n = 0;
    for (size_t k = 0; k < n; k++) {
        const cfg_node* m = cfg_seq_item(d, seq, k);
        ms_material_def* md = &c->materials[k];
        const char* name = NULL;
        if (cfg_require(d, m, "name")) cfg_string(d, m, "name", "", &name);
        copy_name(d, m, "name", md->name, name);
        bool dup = false;
        for (int q = 0; q < names->n; q++)
            if (name && strcmp(names->v[q], name) == 0) dup = true;
        if (dup) cfg_errorf_key(d, m, "name", "material '%s' is defined twice", name);
        else if (md->name[0]) { names->idx[names->n] = (int)k; names->v[names->n++] = md->name; }
        static const char* preset_names[NPRESETS + 2] = {"none"};
        if (!preset_names[1])
            for (int q = 0; q < NPRESETS; q++) preset_names[q + 1] = PRESETS[q].name;
        int pi = 0;
        cfg_enum(d, m, "preset", preset_names, 0, &pi);
        const material_preset* pr = pi > 0 ? &PRESETS[pi - 1] : NULL;
        cfg_bool(d, m, "rigid", false, &md->rigid);
        cfg_double(d, m, "density", pr ? pr->density : md->rigid ? 0.0 : NAN, CFG_POSITIVE, "kg/m^3", &md->density);
        const bool need = !cfg_has(d, m, "preset") && !md->rigid; // (a bad preset is its own error)
        if (need && !cfg_has(d, m, "density")) cfg_require(d, m, "density");
        if (need) cfg_require(d, m, "youngs_modulus");
        cfg_double(d, m, "youngs_modulus", pr ? pr->youngs_modulus : 0.0, CFG_POSITIVE, "Pa", &md->youngs_modulus);
        cfg_double(d, m, "poisson_ratio", pr ? pr->poisson_ratio : 0.25, cfg_interval(-1.0, true, 0.5, true), "", &md->poisson_ratio);
        cfg_double(d, m, "restitution", pr ? pr->restitution : 0.5, cfg_interval(0.0, true, 1.0, false), "", &md->restitution);
        cfg_double(d, m, "friction", pr ? pr->friction : 0.5, CFG_NONNEG, "", &md->friction);
        if (pr) { md->chi = pr->chi; md->Ms = pr->Ms; md->magnetisation_law = pr->law; } // defaults of the magnetic keys
        cfg_double(d, m, "rolling_friction", 0.0, CFG_NONNEG, "", &md->rolling_friction);
        case_parse_material_magnetic(d, m, md);
        cfg_finish_map(d, m);
    }
    names->v[names->n] = NULL;
    names->bad = cfg_error_count(d) > errors_before;
    c->world.nmaterials = (int)n;
    c->world.materials = c->materials;
}

static void parse_pairs(cfg_doc* d, const cfg_node* root, ms_case* c, const name_list* mats)
{
    const cfg_node* seq = cfg_get_seq(d, root, "contact_pairs");
    size_t n = cfg_seq_len(d, seq);
    c->pairs = ms_calloc(n + 1, sizeof(ms_pair_def));
    for (size_t k = 0; k < n; k++) {
        const cfg_node* m = cfg_seq_item(d, seq, k);
        ms_pair_def* p = &c->pairs[k];
        const cfg_node* ms = cfg_require_seq(d, m, "materials");
        if (ms && cfg_seq_len(d, ms) != 2) cfg_errorf(d, ms, "expected a list of 2 material names, got %zu", cfg_seq_len(d, ms));
        int a = -1, b = -1;
        if (ms && cfg_seq_len(d, ms) == 2) {
            cfg_node_enum(d, cfg_seq_item(d, ms, 0), mats->v, -1, &a);
            cfg_node_enum(d, cfg_seq_item(d, ms, 1), mats->v, -1, &b);
            if (a >= 0) a = mats->idx[a];
            if (b >= 0) b = mats->idx[b];
        }
        p->material_a = a < 0 ? 0 : a;
        p->material_b = b < 0 ? 0 : b;
        double ea = 0.5, mu = 0.5, mr = 0.0;
        if (a >= 0 && b >= 0) {
            const ms_material_def* A = &c->materials[a];
            const ms_material_def* B = &c->materials[b];
            ea = sqrt(A->restitution * B->restitution);
            mu = 0.5 * (A->friction + B->friction);
            mr = 0.5 * (A->rolling_friction + B->rolling_friction);
        }
        cfg_double(d, m, "restitution", ea, cfg_interval(0.0, true, 1.0, false), "", &p->restitution);
        cfg_double(d, m, "friction", mu, CFG_NONNEG, "", &p->friction);
        cfg_double(d, m, "rolling_friction", mr, CFG_NONNEG, "", &p->rolling_friction);
        int law = MS_CONTACT_HERTZ_MINDLIN; // the contact law and its keys (docs/models.md section 2b)
        cfg_enum(d, m, "model", ms_contact_law_names, MS_CONTACT_HERTZ_MINDLIN, &law);
        p->law = (ms_contact_law)law;
        if (p->law == MS_CONTACT_HOOKE) {
            cfg_require(d, m, "k_n");
            cfg_double(d, m, "k_n", 1.0, CFG_POSITIVE, "N/m", &p->k_n);
            cfg_double(d, m, "k_t", p->k_n, CFG_NONNEG, "N/m", &p->k_t);
        }
        cfg_finish_map(d, m);
    }
    c->world.npairs = (int)n;
    c->world.pairs = c->pairs;
}

static double norm3(const double* a) { return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

// A box given by required `min` and `max` corners (m), max > min in every component.
static void read_box(cfg_doc* d, const cfg_node* m, double lo[3], double hi[3])
{
    cfg_require(d, m, "min");
    cfg_require(d, m, "max");
    cfg_vec(d, m, "min", 3, NULL, CFG_ANY, "m", lo);
    if (cfg_vec(d, m, "max", 3, NULL, CFG_ANY, "m", hi))
        for (int q = 0; q < 3; q++)
            if (!(hi[q] > lo[q])) {
                cfg_errorf_key(d, m, "max", "max must exceed min in every component (%c: %g <= %g)", "xyz"[q], hi[q], lo[q]);
                break;
            }
}

// A cylinder: required `center` (m), `axis` (not zero) and `radius` (m); `length` (m) is
// required for regions, optional (0 = infinite) for walls.
static void read_cylinder(cfg_doc* d, const cfg_node* m, bool length_required, double center[3], double axis[3],
                          double* radius, double* length)
{
    cfg_require(d, m, "center");
    cfg_require(d, m, "axis");
    cfg_require(d, m, "radius");
    if (length_required) cfg_require(d, m, "length");
    cfg_vec(d, m, "center", 3, NULL, CFG_ANY, "m", center);
    if (cfg_vec(d, m, "axis", 3, NULL, CFG_ANY, "", axis) && norm3(axis) == 0)
        cfg_errorf_key(d, m, "axis", "the axis must not be zero");
    cfg_double(d, m, "radius", 0.0, CFG_POSITIVE, "m", radius);
    cfg_double(d, m, "length", 0.0, length_required ? CFG_POSITIVE : CFG_NONNEG, "m", length);
}

// A wall's motion table (docs/case-format.md, "Wall motion"): `key: [[t, r...], ...]`, rows of
// a time (s) and ncomp rates (unit), 2 .. MS_WALL_TABLE_MAX of them, times strictly increasing;
// `constant` is the key of the constant rate the table replaces. Returns the number of rows read.
static int read_motion_table(cfg_doc* d, const cfg_node* m, const char* key, const char* constant, int ncomp,
                             const char* unit, double* t, double* r)
{
    if (!cfg_has(d, m, key)) return 0;
    if (cfg_has(d, m, constant))
        cfg_errorf_key(d, m, key, "give %s (a constant rate) or %s (rates against time), not both", constant, key);
    const cfg_node* seq = cfg_get_seq(d, m, key);
    if (!seq) return 0;
    const char* row_form = ncomp == 1 ? "[t, omega] (s, rad/s)" : "[t, vx, vy, vz] (s, m/s)";
    size_t len = cfg_seq_len(d, seq);
    if (len < 2 || len > MS_WALL_TABLE_MAX) {
        cfg_errorf_key(d, m, key, "expected 2 .. %d rows %s, got %zu", MS_WALL_TABLE_MAX, row_form, len);
        return 0;
    }
    for (size_t k = 0; k < len; k++) {
        const cfg_node* row = cfg_seq_item(d, seq, k);
        if (!cfg_is_seq(row) || cfg_seq_len(d, row) != (size_t)(1 + ncomp)) {
            cfg_errorf(d, row, "%s: expected a row %s", key, row_form);
            continue;
        }
        cfg_node_double(d, cfg_seq_item(d, row, 0), 0.0, CFG_ANY, "s", &t[k]);
        for (int c = 0; c < ncomp; c++)
            cfg_node_double(d, cfg_seq_item(d, row, 1 + (size_t)c), 0.0, CFG_ANY, unit, &r[k * (size_t)ncomp + (size_t)c]);
        if (k > 0 && !(t[k] > t[k - 1]))
            cfg_errorf(d, cfg_seq_item(d, row, 0), "%s: the times must increase strictly (%g s after %g s)", key, t[k], t[k - 1]);
    }
    return (int)len;
}

// Walls: `type` picks the shape (src/shape/), whose own table lists its geometry keys; then
// the keys every wall has (name, material, magnetic and the motion). The shape's check judges
// the values together (a box's max above its min, a motion that keeps the wall in place).
static void parse_walls(cfg_doc* d, const cfg_node* root, ms_case* c, const name_list* mats)
{
    const char* const* types = shape_names();
    const cfg_node* seq = cfg_get_seq(d, root, "walls");
    size_t n = cfg_seq_len(d, seq);
    c->walls = ms_calloc(n + 1, sizeof(ms_wall_def));
    c->world.nwalls = (int)n; // now: ms_case_free frees the meshes of a list read in part
    for (size_t k = 0; k < n; k++) {
        const cfg_node* m = cfg_seq_item(d, seq, k);
        ms_wall_def* wd = &c->walls[k];
        int type = 0;
        bool type_ok = cfg_require(d, m, "type") && cfg_enum(d, m, "type", types, 0, &type);
        wd->type = (ms_wall_type)type;
        int wm = read_name_and_material(d, m, "wall", k, mats, wd->name);
        wd->material = wm < 0 ? 0 : wm;
        if (!type_ok) continue; // the type is wrong or missing: its keys cannot be judged
        size_t errors = cfg_error_count(d);
        const shape_key* keys = shape_of(wd->type)->keys;
        for (const shape_key* q = keys; q->name; q++)
            if (q->required) cfg_require(d, m, q->name);
        for (const shape_key* q = keys; q->name; q++) {
            char* at = (char*)wd + q->offset;
            switch (q->kind) {
            case SHAPE_KEY_POINT: cfg_vec(d, m, q->name, 3, NULL, CFG_ANY, "m", (double*)at); break;
            case SHAPE_KEY_DIR:
                if (cfg_vec(d, m, q->name, 3, NULL, CFG_ANY, "", (double*)at) && norm3((double*)at) == 0)
                    cfg_errorf_key(d, m, q->name, "the %s must not be zero", q->name);
                break;
            case SHAPE_KEY_LENGTH: cfg_double(d, m, q->name, 0.0, CFG_POSITIVE, "m", (double*)at); break;
            case SHAPE_KEY_LENGTH0: cfg_double(d, m, q->name, 0.0, CFG_NONNEG, "m", (double*)at); break;
            case SHAPE_KEY_BOOL: cfg_bool(d, m, q->name, false, (bool*)at); break;
            }
        }
        if (wd->type == MS_WALL_MESH) case_wall_mesh(d, m, c->source, wd); // the STL file and its placement
        cfg_bool(d, m, "magnetic", false, &wd->magnetic);
        // the wall's permeability relative to the fluid for its magnetic image (docs/magnetics.md
        // section 6b): absent = no image; inf = infinitely permeable
        cfg_double(d, m, "image_permeability", 0.0, cfg_interval(0.0, true, INFINITY, false), "mu_w/mu_f", &wd->image_mu_r);
        cfg_vec(d, m, "velocity", 3, NULL, CFG_ANY, "m/s", wd->velocity);
        cfg_double(d, m, "angular_velocity", 0.0, CFG_ANY, "rad/s", &wd->angular_velocity);
        if (cfg_vec(d, m, "rotation_axis", 3, NULL, CFG_ANY, "", wd->rotation_axis) && norm3(wd->rotation_axis) == 0)
            cfg_errorf_key(d, m, "rotation_axis", "the rotation_axis must not be zero (leave it out to turn about the wall's own axis)");
        cfg_vec(d, m, "rotation_point", 3, NULL, CFG_ANY, "m", wd->rotation_point);
        wd->nvelocity_table = read_motion_table(d, m, "velocity_table", "velocity", 3, "m/s", wd->velocity_table_t,
                                                &wd->velocity_table_v[0][0]);
        wd->nangular_table = read_motion_table(d, m, "angular_velocity_table", "angular_velocity", 1, "rad/s",
                                               wd->angular_table_t, wd->angular_table_w);
        char msg[320];
        const char* key = "type";
        if (cfg_error_count(d) == errors && !shape_check(wd, msg, sizeof msg, &key)) cfg_errorf_key(d, m, key, "%s", msg);
        cfg_finish_map(d, m);
    }
    c->world.nwalls = (int)n;
    c->world.walls = c->walls;
}

static void parse_region(cfg_doc* d, const cfg_node* m, ms_region_def* g)
{
    int type = 0;
    bool type_ok = cfg_require(d, m, "type") && cfg_enum(d, m, "type", ms_region_type_names, 0, &type);
    g->type = (ms_region_type)type;
    if (!type_ok) return; // the type is wrong or missing: its keys cannot be judged
    if (type == MS_REGION_BOX) read_box(d, m, g->lo, g->hi);
    else read_cylinder(d, m, true, g->center, g->axis, &g->radius, &g->length);
    cfg_finish_map(d, m);
}

// The slurry's volume flow through the inlet, m^3/s, from the fluid section: a Navier-Stokes
// inlet face with a uniform profile (|u.n| x face area), or a uniform analytic flow along an axis
// (|U| x the domain's cross-section). Returns NaN (and says why in why[]) when it cannot.
static double inlet_flow(const ms_case* c, char* why, size_t nwhy)
{
    const ms_fluid_def* f = &c->fluid;
    const double* lo = c->world.lo;
    const double* hi = c->world.hi;
    if (f->solver == MS_FLUID_NAVIER_STOKES) {
        int face = -1, n = 0;
        for (int k = 0; k < 6; k++) if (f->bc[k].type == MS_BC_INLET) { face = k; n++; }
        if (n != 1) { snprintf(why, nwhy, "the Navier-Stokes fluid has %d inlets, not one", n); return NAN; }
        if (f->bc[face].profile != MS_PROFILE_UNIFORM) { snprintf(why, nwhy, "the inlet's profile is not uniform"); return NAN; }
        int ax = face / 2, a1 = (ax + 1) % 3, a2 = (ax + 2) % 3;
        return fabs(f->bc[face].velocity[ax]) * (hi[a1] - lo[a1]) * (hi[a2] - lo[a2]);
    }
    if (f->solver == MS_FLUID_ANALYTIC && f->flow.type == MS_FLOW_UNIFORM) {
        const double* u = f->flow.velocity;
        int ax = -1, nz = 0;
        for (int k = 0; k < 3; k++) if (u[k] != 0) { ax = k; nz++; }
        if (nz != 1) { snprintf(why, nwhy, "the uniform flow does not run along a coordinate axis"); return NAN; }
        int a1 = (ax + 1) % 3, a2 = (ax + 2) % 3;
        return fabs(u[ax]) * (hi[a1] - lo[a1]) * (hi[a2] - lo[a2]);
    }
    snprintf(why, nwhy, "the fluid section has neither a single uniform Navier-Stokes inlet nor a uniform analytic flow");
    return NAN;
}

// Feed given as plants give it (docs/case-format.md, `insert`), converted to particles per second
// with the mean particle mass m_p = rho_p pi/6 E[d^3] of the set's size distribution:
//   mass_flow M [kg/s]:             rate = M / m_p
//   solids_volume_percent C_v [%]:  rate = (C_v / 100) Q / (pi/6 E[d^3])
//   solids_mass_percent C_w [%]:    the same with C_v = (C_w/rho_p) / (C_w/rho_p + (100 - C_w)/rho_l)
// Q [m^3/s] is the slurry volume flow through the inlet: `slurry_flow`, else inlet_flow().
// mass_fraction f [-] of the top-level feed.mass_flow M_feed [kg/s]: M = f M_feed (given_mdot).
// Mass flows are metered by mass (ms_insert_def.mass_flow, src/dem/insert.c).
static void feed_rate(cfg_doc* d, const cfg_node* in, const ms_case* c, ms_particle_set_def* s, int mi, bool mass,
                      bool mass_percent, double given_mdot)
{
    double mdot = given_mdot, pct = 0, q = 0;
    if (mass && isnan(given_mdot)) cfg_double(d, in, "mass_flow", 0.0, CFG_POSITIVE, "kg/s", &mdot);
    const char* pkey = mass_percent ? "solids_mass_percent" : "solids_volume_percent";
    if (!mass) {
        cfg_double(d, in, pkey, 0.0, cfg_interval(0.0, true, 100.0, true), "%", &pct);
        cfg_double(d, in, "slurry_flow", NAN, CFG_POSITIVE, "m^3/s", &q);
    } else if (cfg_has(d, in, "slurry_flow"))
        cfg_errorf_key(d, in, "slurry_flow", "slurry_flow goes with solids_mass_percent or solids_volume_percent, not mass_flow");
    if (mi < 0 || !(s->size.diameter > 0)) return; // (the material or size is its own error)
    const double rho = c->materials[mi].density;
    const double vp = M_PI / 6 * ms_size_mean_cube(&s->size);
    if (!(vp > 0) || !(rho > 0)) return;
    if (mass) { s->insert.rate = mdot / (rho * vp); s->insert.mass_flow = mdot; return; }
    if (!(pct > 0 && pct < 100)) return;
    if (isnan(q)) {
        char why[160];
        q = inlet_flow(c, why, sizeof why);
        if (isnan(q)) {
            cfg_errorf_key(d, in, pkey, "a concentration needs the slurry flow: give slurry_flow (m^3/s) (%s)", why);
            return;
        }
    }
    double cv = pct / 100;
    if (mass_percent) {
        const double rl = c->world.fluid_density;
        if (!(rl > 0)) { cfg_errorf_key(d, in, pkey, "solids_mass_percent needs the liquid's density: set fluid.density"); return; }
        cv = (pct / rho) / (pct / rho + (100 - pct) / rl);
    }
    s->insert.rate = cv * q / vp;
}

static void parse_sets(cfg_doc* d, const cfg_node* root, ms_case* c, const name_list* mats)
{
    const cfg_node* seq = cfg_get_seq(d, root, "particles");
    size_t n = cfg_seq_len(d, seq);
    c->sets = ms_calloc(n + 1, sizeof(ms_particle_set_def));
    // feed: {mass_flow: M} shared by the sets with insert.mass_fraction (docs/case-format.md)
    double feed_total = NAN, frac_sum = 0;
    int nfrac = 0;
    const cfg_node* feed = cfg_get_map(d, root, "feed");
    if (feed) {
        cfg_require(d, feed, "mass_flow");
        cfg_double(d, feed, "mass_flow", NAN, CFG_POSITIVE, "kg/s", &feed_total);
        cfg_finish_map(d, feed);
    }
    for (size_t k = 0; k < n; k++) {
        const cfg_node* m = cfg_seq_item(d, seq, k);
        ms_particle_set_def* s = &c->sets[k];
        int mi = read_name_and_material(d, m, "set", k, mats, s->name);
        s->material = mi < 0 ? 0 : mi;
        if (mi >= 0 && c->materials[mi].rigid)
            cfg_errorf_key(d, m, "material", "material '%s' is rigid; particles need a deformable material", c->materials[mi].name);
        const cfg_node* sz = cfg_require_map(d, m, "size");
        int dist = 0;
        bool dist_ok = !cfg_has(d, sz, "distribution") || cfg_enum(d, sz, "distribution", ms_size_dist_names, 0, &dist);
        s->size.dist = (ms_size_dist)dist;
        if (sz) cfg_require(d, sz, "diameter");
        cfg_double(d, sz, "diameter", 1e-3, CFG_POSITIVE, "m", &s->size.diameter);
        if (dist == MS_SIZE_NORMAL) { if (sz) cfg_require(d, sz, "std"); cfg_double(d, sz, "std", 0.0, CFG_NONNEG, "m", &s->size.std); }
        if (dist == MS_SIZE_LOGNORMAL) { if (sz) cfg_require(d, sz, "sigma"); cfg_double(d, sz, "sigma", 0.0, CFG_NONNEG, "", &s->size.sigma); }
        if (dist == MS_SIZE_ROSIN_RAMMLER) { if (sz) cfg_require(d, sz, "spread"); cfg_double(d, sz, "spread", 1.0, CFG_POSITIVE, "", &s->size.spread); }
        if (dist != MS_SIZE_MONO && dist_ok) {
            cfg_double(d, sz, "min", 0.0, CFG_NONNEG, "m", &s->size.min);
            cfg_double(d, sz, "max", 0.0, CFG_NONNEG, "m", &s->size.max);
            if (s->size.min > 0 && s->size.max > 0 && s->size.min >= s->size.max)
                cfg_errorf_key(d, sz, "max", "max (%g m) must exceed min (%g m)", s->size.max, s->size.min);
            if (s->size.max > 0 && s->size.diameter > s->size.max && dist == MS_SIZE_NORMAL)
                cfg_errorf_key(d, sz, "diameter", "the mean diameter %g m lies above max %g m", s->size.diameter, s->size.max);
        }
        if (dist_ok) cfg_finish_map(d, sz);

        const cfg_node* in = cfg_require_map(d, m, "insert");
        ms_insert_def* ins = &s->insert;
        const cfg_node* reg = cfg_require_map(d, in, "region");
        if (reg) parse_region(d, reg, &ins->region);
        bool hc = cfg_has(d, in, "count"), hf = cfg_has(d, in, "volume_fraction"), hr = cfg_has(d, in, "rate");
        bool hm = cfg_has(d, in, "mass_flow"), hpm = cfg_has(d, in, "solids_mass_percent"),
             hpv = cfg_has(d, in, "solids_volume_percent"), hmf = cfg_has(d, in, "mass_fraction");
        int nmodes = hc + hf + hr + hm + hpm + hpv + hmf;
        if (in && nmodes != 1)
            cfg_errorf(d, in, "give exactly one of count, volume_fraction, rate, mass_flow, mass_fraction, solids_mass_percent or "
                              "solids_volume_percent (got %d)", nmodes);
        double given_mdot = NAN;
        if (hmf) {
            double f = 0;
            cfg_double(d, in, "mass_fraction", 0.0, cfg_interval(0.0, true, 1.0, false), "", &f);
            frac_sum += f;
            nfrac++;
            if (isnan(feed_total)) cfg_errorf_key(d, in, "mass_fraction", "mass_fraction needs the total feed: give feed.mass_flow (kg/s) at the top level");
            given_mdot = isnan(feed_total) ? 0.0 : f * feed_total;
        }
        long cnt = 0;
        cfg_int(d, in, "count", 0, 0, LONG_MAX, &cnt);
        ins->count = cnt;
        cfg_double(d, in, "volume_fraction", 0.0, cfg_interval(0.0, true, 0.35, false), "", &ins->fraction);
        cfg_double(d, in, "rate", 0.0, CFG_POSITIVE, "1/s", &ins->rate);
        if (nmodes == 1 && (hm || hmf || hpm || hpv)) feed_rate(d, in, c, s, mi, hm || hmf, hpm, given_mdot);
        else if (cfg_has(d, in, "slurry_flow"))
            cfg_errorf_key(d, in, "slurry_flow", "slurry_flow goes with solids_mass_percent or solids_volume_percent");
        ins->mode = hc ? MS_INSERT_COUNT : (hf ? MS_INSERT_FRACTION : MS_INSERT_RATE);
        cfg_double(d, in, "start", 0.0, CFG_NONNEG, "s", &ins->t_start);
        cfg_double(d, in, "stop", 0.0, CFG_NONNEG, "s", &ins->t_stop);
        if (ins->t_stop > 0 && ins->t_stop <= ins->t_start) cfg_errorf_key(d, in, "stop", "stop (%g s) must be after start (%g s)", ins->t_stop, ins->t_start);
        cfg_double(d, in, "interval", 0.0, CFG_NONNEG, "s", &ins->interval);
        double zero[3] = {0, 0, 0};
        cfg_vec(d, in, "velocity", 3, zero, CFG_ANY, "m/s", ins->velocity);
        long att = 1000;
        cfg_int(d, in, "max_attempts", 1000, 1, 100000000, &att);
        ins->max_attempts = (int)att;
        cfg_finish_map(d, in);
        cfg_finish_map(d, m);
    }
    if (feed && !isnan(feed_total)) {
        if (nfrac == 0) cfg_errorf_key(d, root, "feed", "feed.mass_flow is shared by the particle sets with insert.mass_fraction, and none has one");
        else if (fabs(frac_sum - 1.0) > 1e-9)
            cfg_errorf_key(d, root, "feed", "the mass_fraction of the particle sets add up to %.9g, not 1", frac_sum);
    }
    c->world.nsets = (int)n;
    c->world.sets = c->sets;
}

static void region_bounds(const ms_region_def* g, double lo[3], double hi[3], double* vol)
{
    if (g->type == MS_REGION_BOX) {
        memcpy(lo, g->lo, 24); memcpy(hi, g->hi, 24);
        *vol = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
        return;
    }
    double al = norm3(g->axis);
    for (int q = 0; q < 3; q++) {
        double a = al > 0 ? g->axis[q] / al : 0;
        double ext = 0.5 * g->length * fabs(a) + g->radius * sqrt(fmax(0.0, 1.0 - a * a));
        lo[q] = g->center[q] - ext; hi[q] = g->center[q] + ext;
    }
    *vol = M_PI * g->radius * g->radius * g->length;
}

// Insertion regions inside the domain, and counts that random placement cannot reach at all.
static void check_regions(cfg_doc* d, const cfg_node* root, ms_case* c)
{
    const cfg_node* seq = cfg_get_seq(d, root, "particles");
    for (int k = 0; k < c->world.nsets; k++) {
        const ms_particle_set_def* s = &c->sets[k];
        const ms_region_def* g = &s->insert.region;
        const cfg_node* m = cfg_seq_item(d, seq, (size_t)k);
        const cfg_node* in = cfg_get(d, m, "insert");
        const cfg_node* reg = cfg_get(d, in, "region");
        if (!reg || (g->type == MS_REGION_BOX && !(g->hi[0] > g->lo[0]))) continue;
        bool dom_ok = true; // a bad domain is its own error, not a second one for every region
        for (int q = 0; q < 3; q++) dom_ok = dom_ok && c->world.hi[q] > c->world.lo[q];
        if (!dom_ok) continue;
        double lo[3], hi[3], vol;
        region_bounds(g, lo, hi, &vol);
        for (int q = 0; q < 3; q++)
            if (lo[q] < c->world.lo[q] - 1e-12 * fabs(c->world.lo[q]) || hi[q] > c->world.hi[q] + 1e-12 * fabs(c->world.hi[q])) {
                cfg_errorf(d, reg, "the insertion region spans [%g, %g] m along %c, outside the domain [%g, %g] m", lo[q], hi[q],
                           "xyz"[q], c->world.lo[q], c->world.hi[q]);
                break;
            }
        // random sequential placement cannot exceed ~0.38; refuse what is clearly impossible
        double dmin = s->size.dist == MS_SIZE_MONO ? s->size.diameter : (s->size.min > 0 ? s->size.min : 0);
        if (s->insert.mode == MS_INSERT_COUNT && dmin > 0 && vol > 0) {
            double phi = (double)s->insert.count * M_PI / 6 * dmin * dmin * dmin / vol;
            if (phi > 0.4)
                cfg_errorf_key(d, in, "count", "%lld particles of at least %g m fill %.2f of the insertion region (%g m^3); "
                               "random placement cannot exceed about 0.35 (allowed: a larger region or fewer particles)",
                               (long long)s->insert.count, dmin, phi, vol);
        }
    }
}

// The folder of the case file ("" for the current one): relative file names in it start there.
static void case_dir_of(const char* source, char* dir, size_t len)
{
    snprintf(dir, len, "%s", source);
    char* slash = strrchr(dir, '/');
    if (slash) *slash = '\0';
    else dir[0] = '\0';
}

static void check_neighbour_range(cfg_doc* d, const cfg_node* root, const cfg_node* dom, const ms_case* c);

static ms_status parse(cfg_doc* d, ms_case* c)
{
    const cfg_node* root = cfg_root(d);
    if (cfg_map_len(d, root) == 0 && cfg_error_count(d) == 0) {
        cfg_errorf(d, root, "the case file is empty (start from `magsep run --print-default`)");
        return cfg_check(d);
    }
    const char* name = NULL;
    cfg_string(d, root, "name", "case", &name);
    copy_name(d, root, "name", c->name, name);
    long seed = 1;
    cfg_int(d, root, "seed", 1, 0, LONG_MAX, &seed);
    c->world = ms_world_def_default();
    c->world.seed = (uint64_t)seed;

    const cfg_node* dom = cfg_require_map(d, root, "domain");
    if (dom) read_box(d, dom, c->world.lo, c->world.hi);
    bool nper[3] = {false, false, false};
    cfg_bools(d, dom, "periodic", 3, nper, c->world.periodic);
    cfg_finish_map(d, dom);

    double g0[3] = {0, 0, -9.81};
    cfg_vec(d, root, "gravity", 3, g0, CFG_ANY, "m/s^2", c->world.gravity);
    const cfg_node* fl = cfg_get_map(d, root, "fluid");
    cfg_double(d, fl, "density", 0.0, CFG_NONNEG, "kg/m^3", &c->world.fluid_density);
    cfg_double(d, fl, "viscosity", 1.0e-3, CFG_NONNEG, "Pa s", &c->world.fluid_viscosity);
    char cdir[4096];
    case_dir_of(c->source, cdir, sizeof cdir);
    MS_TRY(case_parse_fluid(d, fl, cdir, &c->fluid));
    cfg_finish_map(d, fl);

    name_list mats;
    memset(&mats, 0, sizeof mats);
    parse_materials(d, root, c, &mats);
    parse_pairs(d, root, c, &mats);
    parse_walls(d, root, c, &mats);
    parse_sets(d, root, c, &mats);
    check_regions(d, root, c);
    for (int k = 0; k < c->world.nsets; k++) {
        const ms_material_def* m = &c->materials[c->sets[k].material];
        if (c->world.fluid_density >= m->density && c->world.gravity[2] != 0 && m->density > 0)
            ms_log(MS_LOG_WARN, "%s: particle set '%s': material density %g kg/m^3 does not exceed the fluid's %g: the particles float",
                   cfg_file(d), c->sets[k].name, m->density, c->world.fluid_density);
    }

    const cfg_node* num = cfg_require_map(d, root, "numerics");
    if (num) { cfg_require(d, num, "dt"); cfg_require(d, num, "end_time"); }
    cfg_double(d, num, "dt", 1e-5, CFG_POSITIVE, "s", &c->world.dt);
    cfg_double(d, num, "end_time", 0.0, CFG_POSITIVE, "s", &c->end_time);
    if (c->end_time > 0 && c->world.dt > c->end_time) cfg_errorf_key(d, num, "dt", "dt (%g s) exceeds end_time (%g s)", c->world.dt, c->end_time);
    else if (c->end_time > 0 && c->world.dt > 0 && !(c->end_time / c->world.dt <= MS_CASE_MAX_STEPS)) // the step count is an int64
        cfg_errorf_key(d, num, "end_time", "end_time / dt = %g s / %g s = %.3g steps (allowed: at most %.0e steps)", c->end_time,
                       c->world.dt, c->end_time / c->world.dt, MS_CASE_MAX_STEPS);
    cfg_double(d, num, "skin", 0.0, CFG_NONNEG, "m", &c->world.skin);
    long ss = 0;
    cfg_int(d, num, "skin_steps", 0, 0, 1000000, &ss);
    c->world.skin_steps = (int)ss;
    cfg_double(d, num, "skin_max", 0.0, CFG_NONNEG, "m", &c->world.skin_max);
    long se = 20;
    cfg_int(d, num, "sort_every", 20, 0, INT_MAX, &se);
    c->world.sort_every = (int)se;
    cfg_double(d, num, "max_overlap", 0.5, cfg_interval(0.0, true, 1.0, false), "", &c->world.max_overlap);
    cfg_double(d, num, "overlap_warning", 0.05, cfg_interval(0.0, false, 1.0, false), "", &c->world.overlap_warning);
    cfg_bool(d, num, "particle_contacts", true, &c->world.particle_contacts);
    long pmin = (long)c->world.parallel_min_particles; // ms_world_def_default's (src/dem/world.h DEM_PAR_MIN_DEFAULT)
    cfg_int(d, num, "parallel_min_particles", pmin, 0, LONG_MAX, &pmin);
    c->world.parallel_min_particles = (size_t)pmin;
    cfg_double(d, num, "watchdog", 600.0, cfg_interval(0.0, false, 1e8, false), "s", &c->watchdog);
    cfg_bool(d, num, "local_field_map", true, &c->local_field_map);
    cfg_bool(d, num, "distributed_fluid", false, &c->fluid.distributed);
    cfg_finish_map(d, num);

    const cfg_node* out = cfg_get_map(d, root, "output");
    cfg_double(d, out, "interval", 0.0, CFG_NONNEG, "s", &c->output.interval);
    cfg_double(d, out, "stats_interval", 0.0, CFG_NONNEG, "s", &c->output.stats_interval);
    long ck = 0;
    cfg_int(d, out, "checkpoint_every", 0, 0, LONG_MAX, &ck);
    c->output.checkpoint_every = ck;
    cfg_bool(d, out, "vtk", true, &c->output.vtk);
    cfg_bool(d, out, "compress", false, &c->output.compress);
    cfg_finish_map(d, out);

    // field-map files are relative to the case file's folder
    c->magnetic = ms_calloc(1, sizeof *c->magnetic);
    if (!c->magnetic) return ms_error(MS_ERR_NOMEM, "out of memory");
    const case_magnetic_ctx mctx = {c->walls, c->world.nwalls, c->world.lo, c->world.hi};
    ms_status ms = case_parse_magnetic_ctx(d, root, cdir[0] ? cdir : NULL, &mctx, c->magnetic);
    if (ms == MS_ERR_NOMEM) return ms;
    // rod_array entries with `walls`: one collector cylinder per rod (src/case/case_rods.c)
    for (int k = 0; k < c->magnetic->nrod_walls; k++) {
        MS_TRY(case_rod_walls(d, c->magnetic->rod_walls[k], &c->magnetic->rod_walls_def[k], c->materials, c->world.nmaterials,
                              c->world.lo, c->world.hi, c->world.periodic, &c->walls, &c->world.nwalls));
        c->world.walls = c->walls;
    }
    // `fem:` solves the applied field before the run; its map is the TOTAL field, so it
    // replaces a `field:` list instead of adding to it
    const cfg_node* fem = cfg_get_map(d, root, "fem");
    if (fem) {
        if (cfg_get(d, root, "field"))
            cfg_errorf_key(d, root, "fem", "give the applied field either as 'field:' (analytic providers and maps) or "
                                           "as 'fem:' (solved by FEM; its map is the total field), not both");
        c->fem = ms_calloc(1, sizeof *c->fem);
        if (!c->fem) return ms_error(MS_ERR_NOMEM, "out of memory");
        *c->fem = ms_fem_def_default();
        ms_status fs = case_parse_fem(d, fem, cdir, c->fem);
        if (fs == MS_ERR_NOMEM) return fs;
        if (c->fem->map.cells[0] <= 0)
            cfg_errorf_key(d, fem, "map", "a run needs the FEM field on a map grid for the particles: give fem.map "
                                          "(origin, cells, spacing)");
        // One slurry permeability: fem.mu_f is relative, magnetic.mu_f absolute (H/m). Without
        // magnetic.mu_f the FEM's value is taken; with both they must agree.
        const double mu_fem = MS_MU0 * c->fem->mu_f;
        if (c->magnetic->mu_f_given) {
            const cfg_node* mg = cfg_get(d, root, "magnetic");
            const double mu_mag = c->magnetic->def.mu_f;
            if (fabs(mu_mag - mu_fem) > 1e-9 * mu_fem)
                cfg_errorf_key(d, mg, "mu_f", "magnetic.mu_f = %g H/m disagrees with fem.mu_f = %g (relative, i.e. "
                                              "%g H/m): give the slurry permeability once (fem.mu_f) or make them agree",
                               mu_mag, c->fem->mu_f, mu_fem);
        } else
            c->magnetic->def.mu_f = mu_fem;
        c->magnetic->enabled = true;
    }
    // The wall images (docs/magnetics.md section 6b): magnetic.wall_image needs a wall with an
    // image_permeability; a wall's image_permeability without magnetic.wall_image has no effect.
    if (cfg_error_count(d) == 0) {
        int nimg = 0;
        for (int k = 0; k < c->world.nwalls; k++) nimg += c->walls[k].image_mu_r > 0.0;
        const bool on = c->magnetic->def.wall_image;
        const cfg_node* mg = cfg_get(d, root, "magnetic");
        if (on && nimg == 0)
            cfg_errorf_key(d, mg ? mg : root, mg ? "wall_image" : "magnetic",
                           "magnetic.wall_image is true but no wall has an image_permeability (walls[i].image_permeability: "
                           "mu_w/mu_f > 0, or .inf)");
        else if (!on && nimg > 0)
            ms_log(MS_LOG_WARN, "%s: %d wall%s an image_permeability but magnetic.wall_image is false: no image forces "
                                "(set magnetic.wall_image: true to include them)", cfg_file(d), nimg, nimg == 1 ? " has" : "s have");
    }
    MS_TRY(case_parse_analysis(d, root, c->world.nmaterials, c->materials, &c->analysis));
    if (cfg_error_count(d) == 0) check_neighbour_range(d, root, dom, c);
    cfg_finish_map(d, root);
    return cfg_check(d);
}

// The neighbour range the run will use (src/dem/neighbour.c, pair_cut_max: the largest diameter
// or the magnetic interaction range cutoff x largest diameter, plus the skin, 0.2 x the largest
// radius by default), checked here so that a case `check` accepts also runs: it must be finite
// and, along each periodic axis, less than half the domain (a periodic image may not be a
// neighbour twice). Without this the run stops at its first neighbour-list build, after the FEM
// solve, without a location (docs/reliability.md, "Runs that lie").
static void check_neighbour_range(cfg_doc* d, const cfg_node* root, const cfg_node* dom, const ms_case* c)
{
    double rmax = 0.0;
    for (int k = 0; k < c->world.nsets; k++) rmax = fmax(rmax, 0.5 * dem_size_max(&c->sets[k].size));
    if (!(rmax > 0.0)) return;
    const ms_case_magnetic* m = c->magnetic;
    double range = fmax(2.0 * rmax, c->world.interaction_range);
    bool mag = m && m->enabled && m->def.model != MS_INTERACT_NONE && m->def.cutoff * 2.0 * rmax > range;
    if (mag) range = m->def.cutoff * 2.0 * rmax;
    const double skin = c->world.skin > 0 ? c->world.skin : 0.2 * rmax;
    const double rc = range + skin;
    const cfg_node* mg = cfg_get_map(d, root, "magnetic");
    if (!isfinite(rc)) {
        if (mg) cfg_errorf_key(d, mg, "cutoff", "cutoff x largest particle diameter = %g x %g m is not a finite length "
                               "(allowed: a cutoff that keeps it finite and below half of each periodic length)", m->def.cutoff, 2.0 * rmax);
        else cfg_errorf_key(d, root, "domain", "the neighbour range %g m is not finite", rc);
        return;
    }
    for (int a = 0; a < 3; a++) {
        const double L = c->world.hi[a] - c->world.lo[a];
        if (!c->world.periodic[a] || L > 2.0 * rc) continue;
        if (mag && mg && cfg_get(d, mg, "cutoff"))
            cfg_errorf_key(d, mg, "cutoff", "the neighbour range (cutoff %g x largest diameter %g m + skin %g m = %g m) "
                           "is not below half the periodic length %g m along %c (allowed: cutoff < %.4g)", m->def.cutoff,
                           2.0 * rmax, skin, rc, L, "xyz"[a], (0.5 * L - skin) / (2.0 * rmax));
        else
            cfg_errorf_key(d, dom, "periodic", "the periodic length %g m along %c is not more than twice the neighbour range "
                           "%g m (%s %g m + skin %g m): make the domain longer along %c or the particles smaller", L, "xyz"[a],
                           rc, mag ? "magnetic cutoff x largest diameter" : "largest diameter", range, skin, "xyz"[a]);
        return;
    }
}

static ms_status finish_load(cfg_doc* d, ms_status st, const char* source, const char* text, FILE* errors, ms_case** out)
{
    *out = NULL;
    ms_case* c = ms_calloc(1, sizeof *c);
    if (!c) { cfg_free(&d); return ms_error(MS_ERR_NOMEM, "out of memory"); }
    snprintf(c->source, sizeof c->source, "%s", source);
    if (st == MS_OK) st = parse(d, c);
    if (st != MS_OK) {
        if (errors) {
            if (cfg_error_count(d)) cfg_print_errors(d, errors);
            else fprintf(errors, "%s\n", ms_last_error());
        }
        cfg_free(&d);
        ms_case_free(&c);
        return st;
    }
    cfg_free(&d);
    c->text = core_strdup(text ? text : "");
    *out = c;
    return MS_OK;
}

ms_status ms_case_load(const char* path, FILE* errors, ms_case** out)
{
    char* text = NULL;
    size_t len = 0;
    ms_status st = core_read_file_limit(path, CORE_CASE_MAX_BYTES, &text, &len);
    if (st != MS_OK) {
        if (errors) fprintf(errors, "magsep: error: %s\n", ms_last_error());
        *out = NULL;
        return st;
    }
    cfg_doc* d = NULL;
    st = cfg_load_buffer(path, text, len, &d); // the length: a NUL byte is refused, not an end
    if (!d) { ms_free(text, len + 1); *out = NULL; return st; }
    st = finish_load(d, st, path, text, errors, out);
    ms_free(text, len + 1);
    return st;
}

ms_status ms_case_load_string(const char* name, const char* text, FILE* errors, ms_case** out)
{
    cfg_doc* d = NULL;
    ms_status st = cfg_load_string(name, text, &d);
    if (!d) { *out = NULL; return st; }
    return finish_load(d, st, name, text, errors, out);
}

void ms_case_free(ms_case** pc)
{
    if (!pc || !*pc) return;
    ms_case* c = *pc;
    if (c->magnetic) { case_magnetic_free(c->magnetic); ms_free(c->magnetic, sizeof *c->magnetic); }
    if (c->fem) { case_fem_free(c->fem); ms_free(c->fem, sizeof *c->fem); }
    ms_free(c->analysis.products, sizeof *c->analysis.products);
    for (int k = 0; c->walls && k < c->world.nwalls; k++) ms_mesh_destroy(&c->walls[k].mesh);
    ms_free(c->materials, 0); ms_free(c->pairs, 0); ms_free(c->walls, 0); ms_free(c->sets, 0); core_strfree(c->text);
    ms_free(c, sizeof *c);
    *pc = NULL;
}
