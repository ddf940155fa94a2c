// Case-file sections of the magnetic module: `field:` (applied-field providers, summed),
// `magnetic:` (ms_magnetic_def) and the magnetic keys of a material. Every key is typed and
// range-checked with the cfg_* getters; unknown keys are reported by cfg_finish_map with a
// did-you-mean suggestion. docs/magnetics.md documents every key.
//
// Superposition of bodies (src/field/field.h): the field is ONE uniform background plus the
// response (perturbation) of every wire and sphere to that background, plus gradient fields and
// field maps as given. The background is the `uniform` entry; a body's applied field H0 (or
// B0) defaults to it and must equal it if both are given. Without a uniform entry the bodies
// must give their H0 (all the same), which then serves as the background.
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "field/field.h"
#include "case/case_magnet.h"
#include "case/case_magnetic.h"
#include "case/case_rods.h"
#include "magsep/io.h"

static const char* FIELD_TYPES[] = {"uniform", "gradient", "wire", "sphere", "map", "rod_array", "magnet_block", "magnet_arc", NULL};
enum { F_UNIFORM, F_GRADIENT, F_WIRE, F_SPHERE, F_MAP, F_ROD_ARRAY, F_MAGNET_BLOCK, F_MAGNET_ARC };

static bool vec_nonzero(const double* v) { return v[0] != 0.0 || v[1] != 0.0 || v[2] != 0.0; }

/// A field vector given either as `hkey` (A/m) or as `bkey` (T, converted with H = B/mu_f).
/// Returns 1 if given (once), 0 if neither, -1 on error (recorded).
static int field_vector(cfg_doc* d, const cfg_node* m, const char* hkey, const char* bkey, double mu_f, double out[3])
{
    bool hh = cfg_has(d, m, hkey), hb = cfg_has(d, m, bkey);
    if (hh && hb) {
        cfg_errorf_key(d, m, bkey, "give either %s (A/m) or %s (T), not both", hkey, bkey);
        return -1;
    }
    if (hh) return cfg_vec(d, m, hkey, 3, NULL, CFG_ANY, "A/m", out) ? 1 : -1;
    if (hb) {
        double b[3];
        if (!cfg_vec(d, m, bkey, 3, NULL, CFG_ANY, "T", b)) return -1;
        for (int c = 0; c < 3; c++) out[c] = b[c] / mu_f;
        return 1;
    }
    return 0;
}

static void join_path(char* out, size_t cap, const char* dir, const char* file)
{
    if (file[0] == '/' || !dir || !dir[0]) snprintf(out, cap, "%s", file);
    else snprintf(out, cap, "%s/%s", dir, file);
}

static void parse_def(cfg_doc* d, const cfg_node* mg, ms_magnetic_def* def, bool* mu_f_given)
{
    static const char* onnc[] = {"warn", "stop", NULL};
    static const char* pred[] = {"linear", "quadratic", NULL};
    static const char* prec[] = {"double", "single", NULL};
    *def = ms_magnetic_def_default();
    int model = (int)def->model;
    cfg_enum(d, mg, "model", ms_interaction_model_names, model, &model);
    def->model = (ms_interaction_model)model;
    cfg_double(d, mg, "cutoff", def->cutoff, cfg_interval(1.0, false, INFINITY, true), "particle diameters", &def->cutoff);
    cfg_double(d, mg, "taper", def->taper, cfg_interval(0.0, false, def->cutoff, true), "particle diameters", &def->taper);
    cfg_bool(d, mg, "wall_image", def->wall_image, &def->wall_image);
    cfg_double(d, mg, "tol", def->tol, cfg_interval(0.0, true, 1.0, true), "", &def->tol);
    long mc = def->max_cycles;
    cfg_int(d, mg, "max_cycles", mc, 1, 1000000, &mc);
    def->max_cycles = (int)mc;
    cfg_enum(d, mg, "on_nonconvergence", onnc, def->on_nonconvergence, &def->on_nonconvergence);
    cfg_bool(d, mg, "applied_force", def->applied_force, &def->applied_force);
    *mu_f_given = mg && cfg_has(d, mg, "mu_f");
    cfg_double(d, mg, "mu_f", def->mu_f, CFG_POSITIVE, "H/m", &def->mu_f);
    long ad = def->anderson_depth;
    cfg_int(d, mg, "anderson_depth", ad, 1, 16, &ad);
    def->anderson_depth = (int)ad;
    cfg_bool(d, mg, "extrapolate", def->extrapolate, &def->extrapolate);
    cfg_enum(d, mg, "predictor", pred, def->predictor, &def->predictor);
    cfg_enum(d, mg, "precision", prec, def->precision, &def->precision);
    cfg_bool(d, mg, "fused_force", def->fused_force, &def->fused_force);
    cfg_bool(d, mg, "active_set", def->active_set, &def->active_set);
    cfg_bool(d, mg, "rescue", def->rescue, &def->rescue);
    // the interaction clock: an integer k >= 1 or `auto` (def.interaction_every = 0)
    const cfg_node* ie = mg ? cfg_get(d, mg, "interaction_every") : NULL;
    const char* iev = cfg_is_scalar(ie) ? cfg_scalar(ie) : NULL;
    if (iev && !strcmp(iev, "auto")) def->interaction_every = 0;
    else if (ie) {
        char* end = NULL;
        const long k = iev ? strtol(iev, &end, 10) : 0;
        if (iev && end != iev && !*end && k >= 1 && k <= 1000000) def->interaction_every = (int)k;
        else cfg_errorf(d, ie, "expected an integer from 1 to 1000000 or auto, got '%s'",
                        iev ? iev : "(not a scalar)");
    }
    cfg_double(d, mg, "interaction_tol", def->interaction_tol, cfg_interval(0.0, true, 1.0, true), "", &def->interaction_tol);
    long km = def->interaction_max_every;
    cfg_int(d, mg, "interaction_max_every", km, 1, 1000000, &km);
    def->interaction_max_every = (int)km;
    cfg_double(d, mg, "field_hold", def->field_hold, CFG_NONNEG, "m", &def->field_hold);
    int nfk = (int)def->near_field;
    cfg_enum(d, mg, "near_field", ms_near_field_names, nfk, &nfk);
    def->near_field = (ms_near_field)nfk;
    cfg_double(d, mg, "near_field_range", def->near_field_range, cfg_interval(1.0, false, INFINITY, true), "particle diameters",
               &def->near_field_range);
    cfg_double(d, mg, "near_field_ratio_max", def->near_field_ratio_max, cfg_interval(1.0, true, 20.0, true), "",
               &def->near_field_ratio_max);
    static const char* nfu[] = {"exact", "mean_radius", NULL};
    int nfum = def->near_field_mean_radius ? 1 : 0;
    cfg_enum(d, mg, "near_field_unequal", nfu, nfum, &nfum);
    def->near_field_mean_radius = nfum == 1;
    if (def->near_field != MS_NEAR_FIELD_NONE && def->model != MS_INTERACT_CYCLIC && def->model != MS_INTERACT_SELFCONSISTENT)
        cfg_errorf_key(d, mg, "near_field", "near_field: %s needs model: cyclic or selfconsistent (the corrected moments are "
                                            "a self-consistent solve); this case has model: %s",
                       ms_near_field_name(def->near_field), ms_interaction_model_name(def->model));
    cfg_finish_map(d, mg);
}

/// The 3x3 gradient dH_a/dx_b: a list of 9 numbers (row-major) or a list of 3 rows of 3.
static bool parse_gradient(cfg_doc* d, const cfg_node* m, double G[9])
{
    const cfg_node* g = cfg_require_seq(d, m, "gradient");
    if (!g) return false;
    size_t len = cfg_seq_len(d, g);
    const cfg_node* first = cfg_seq_item(d, g, 0);
    if (len == 3 && cfg_is_seq(first)) {
        bool ok = true;
        for (size_t a = 0; a < 3; a++) {
            const cfg_node* row = cfg_seq_item(d, g, a);
            if (!cfg_is_seq(row) || cfg_seq_len(d, row) != 3) {
                cfg_errorf(d, row, "expected a row of 3 numbers (A/m^2)");
                ok = false;
                continue;
            }
            for (size_t b = 0; b < 3; b++) ok &= cfg_node_double(d, cfg_seq_item(d, row, b), 0.0, CFG_ANY, "A/m^2", &G[3 * a + b]);
        }
        return ok;
    }
    if (len != 9) {
        cfg_errorf_key(d, m, "gradient", "expected 9 numbers dH_a/dx_b in A/m^2 (row-major) or 3 rows of 3, got %zu items", len);
        return false;
    }
    return cfg_vec(d, m, "gradient", 9, NULL, CFG_ANY, "A/m^2", G);
}

typedef struct body { int type; const cfg_node* node; double H0[3]; bool has_H0; ms_wire_def wire;
                      ms_rod_array_def rods; double center[3], radius, mu_r; } body;

/// The bodies of a map: its own `bodies:` list, then the magnetic solid cylinders among the walls
/// (every solid cylinder if no wall is marked magnetic, as the capture analysis takes them).
/// Returns the number written to out (at most cap), -1 after an error (recorded).
static int map_bodies(cfg_doc* d, const cfg_node* m, const case_magnetic_ctx* ctx, const ms_case_magnetic* cm, ms_fieldmap_body* out,
                      int cap)
{
    int nb = 0;
    bool ok = true;
    const cfg_node* seq = cfg_get_seq(d, m, "bodies");
    static const char* btypes[] = {"cylinder", NULL};
    for (size_t k = 0; k < cfg_seq_len(d, seq); k++) {
        const cfg_node* b = cfg_seq_item(d, seq, k);
        if (!cfg_is_map(b)) { cfg_errorf(d, b, "expected a mapping {type: cylinder, center, axis, radius[, length]}"); ok = false; continue; }
        if (nb >= cap) { cfg_errorf(d, b, "at most %d bodies per map", cap); ok = false; break; }
        ms_fieldmap_body* o = &out[nb];
        memset(o, 0, sizeof *o);
        int t = 0;
        cfg_enum(d, b, "type", btypes, 0, &t);
        cfg_require(d, b, "center");
        cfg_require(d, b, "axis");
        cfg_require(d, b, "radius");
        bool okb = cfg_vec(d, b, "center", 3, NULL, CFG_ANY, "m", o->center);
        if (cfg_vec(d, b, "axis", 3, NULL, CFG_ANY, "", o->axis) && !vec_nonzero(o->axis)) {
            cfg_errorf_key(d, b, "axis", "the axis must not be zero");
            okb = false;
        }
        okb &= cfg_double(d, b, "radius", 1.0, CFG_POSITIVE, "m", &o->radius);
        okb &= cfg_double(d, b, "length", 0.0, CFG_NONNEG, "m", &o->length);
        cfg_finish_map(d, b);
        if (okb) nb++;
        else ok = false;
    }
    if (ctx && ctx->walls) {
        bool any = cm && cm->nrod_walls > 0; // the generated rods below are magnetic walls
        for (int w = 0; w < ctx->nwalls; w++) any |= ctx->walls[w].magnetic;
        for (int w = 0; w < ctx->nwalls && nb < cap; w++) {
            const ms_wall_def* wd = &ctx->walls[w];
            if (wd->type != MS_WALL_CYLINDER || wd->inside || (any && !wd->magnetic)) continue;
            ms_fieldmap_body* o = &out[nb++];
            memcpy(o->center, wd->center, sizeof o->center);
            memcpy(o->axis, wd->axis, sizeof o->axis);
            o->radius = wd->radius;
            o->length = wd->length;
        }
    }
    // the rods that rod_array entries generate as walls (case_rod_walls, made after this
    // section is read): magnetic cylinders like the walls above
    for (int r = 0; ctx && ctx->domain_lo && ctx->domain_hi && cm && r < cm->nrod_walls && nb < cap; r++)
    {
        int k = case_rod_wall_bodies(d, cm->rod_walls[r], &cm->rod_walls_def[r], ctx->domain_lo, ctx->domain_hi, out + nb, cap - nb);
        if (k > cap - nb) {
            cfg_errorf_key(d, m, "inside", "with inside: slurry a map takes at most %d bodies; the rod_array walls give %d more "
                                           "(inside: body keeps the file's values)", cap, k - (cap - nb));
            ok = false;
            k = cap - nb;
        }
        nb += k;
    }
    return ok ? nb : -1;
}

/// Warn (or, with `outside: flag`, fail) when map f does not cover the DEM domain.
static void map_coverage(cfg_doc* d, const cfg_node* m, const ms_field* f, const char* file, int outside,
                         const case_magnetic_ctx* ctx)
{
    if (!ctx || !ctx->domain_lo || !ctx->domain_hi) return;
    double lo[3], hi[3];
    if (ms_field_map_extent(f, lo, hi) != MS_OK) return;
    static const char axn[] = "xyz";
    char miss[256] = "";
    size_t k = 0;
    for (int a = 0; a < 3; a++) {
        double tol = 1e-9 * fmax(fabs(ctx->domain_hi[a] - ctx->domain_lo[a]), 1e-300);
        if (ctx->domain_lo[a] < lo[a] - tol || ctx->domain_hi[a] > hi[a] + tol)
            k += (size_t)snprintf(miss + k, sizeof miss - k, "%s%c: map [%g, %g] m, domain [%g, %g] m", k ? "; " : "", axn[a],
                                  lo[a], hi[a], ctx->domain_lo[a], ctx->domain_hi[a]);
        if (k >= sizeof miss) break;
    }
    if (!miss[0]) return;
    static const char* what[] = {"get H = 0 there (outside: zero)", "get the field of the nearest map point (outside: clamp)",
                                 "are flagged"};
    if (outside == MS_FIELDMAP_FLAG)
        cfg_errorf_key(d, m, "outside", "the field map '%s' does not cover the DEM domain (%s); with outside: flag every "
                                        "particle must stay in the map: enlarge the export or shrink the domain", file, miss);
    else
        ms_log(MS_LOG_WARN, "%s:%d: the field map '%s' does not cover the DEM domain (%s): particles outside it %s; "
                            "summary.json counts them (magnetic.outside_total)",
               cfg_file(d), cfg_line(m), file, miss, what[outside]);
}

#define MAP_MAX_BODIES 256

// One `type: map` provider: the file's grid as a field (*out, NULL after an input error, which is
// recorded in d); MS_ERR_NOMEM only when memory ran out.
static ms_status parse_map_provider(cfg_doc* d, const cfg_node* m, const char* case_dir, double mu_f,
                                    const case_magnetic_ctx* ctx, const ms_case_magnetic* cm, size_t nerr0, ms_field** out)
{
    *out = NULL;
    static const char* formats[] = {"auto", "csv", "comsol", NULL};
    static const char* quantities[] = {"auto", "H", "B", NULL};
    static const char* outsides[] = {"zero", "clamp", "flag", NULL};
    static const char* units[] = {"auto", "m", "dm", "cm", "mm", "um", "nm", "in", NULL};
    static const double scales[] = {0.0, 1.0, 0.1, 0.01, 1e-3, 1e-6, 1e-9, 0.0254};
    ms_fieldmap_def fd = ms_fieldmap_def_default();
    const char* file = NULL;
    if (cfg_require(d, m, "file")) cfg_string(d, m, "file", NULL, &file);
    int fmt = 0, qty = 0, outp = 0, unit = 0;
    cfg_enum(d, m, "format", formats, 0, &fmt);
    cfg_enum(d, m, "quantity", quantities, 0, &qty);
    cfg_enum(d, m, "length_unit", units, 0, &unit);
    cfg_enum(d, m, "outside", outsides, 0, &outp);
    static const char* insides[] = {"slurry", "body", NULL};
    int insp = 0;
    cfg_enum(d, m, "inside", insides, 0, &insp);
    ms_fieldmap_body mbodies[MAP_MAX_BODIES];
    int nmb = map_bodies(d, m, ctx, insp == MS_FIELDMAP_INSIDE_SLURRY ? cm : NULL, mbodies, MAP_MAX_BODIES);
    if (insp == MS_FIELDMAP_INSIDE_BODY && cfg_has(d, m, "bodies"))
        cfg_errorf_key(d, m, "bodies", "a body list needs inside: slurry (the bodies' grid points are replaced by the "
                                       "continued slurry field); with inside: body the file's values are kept");
    fd.inside = (ms_fieldmap_inside)insp;
    fd.bodies = mbodies;
    fd.nbodies = nmb > 0 ? nmb : 0;
    double scale = 1.0;
    cfg_double(d, m, "scale", 1.0, CFG_ANY, "", &scale);
    fd.format = fmt;
    fd.quantity = (ms_fieldmap_quantity)qty;
    fd.length_scale = scales[unit];
    fd.field_scale = scale;
    if (scale == 0.0) cfg_errorf_key(d, m, "scale", "the scale factor must not be zero");
    fd.mu_f = mu_f;
    fd.outside = (ms_fieldmap_outside)outp;
    if (file && cfg_error_count(d) == nerr0) {
        char path[4096];
        join_path(path, sizeof path, case_dir, file);
        fd.path = path;
        ms_field* f = NULL;
        ms_status ls = ms_field_map_load(&fd, &f);
        if (ls == MS_ERR_NOMEM) return ls;
        else if (ls != MS_OK) cfg_errorf_key(d, m, "file", "%s", ms_last_error());
        else {
            map_coverage(d, m, f, file, outp, ctx);
            *out = f;
        }
    }
    return MS_OK;
}

static ms_status parse_field(cfg_doc* d, const cfg_node* fnode, const char* case_dir, double mu_f,
                             const case_magnetic_ctx* ctx, ms_field** out, ms_case_magnetic* cm)
{
    *out = NULL;
    const size_t nerr0 = cfg_error_count(d);
    size_t n = cfg_is_seq(fnode) ? cfg_seq_len(d, fnode) : 1;
    if (cfg_is_seq(fnode) && n == 0) { cfg_errorf(d, fnode, "the field needs at least one provider (uniform, gradient, wire, sphere, map, rod_array)"); return MS_OK; }
    if (!cfg_is_seq(fnode) && !cfg_is_map(fnode)) { cfg_errorf(d, fnode, "expected a list of field providers (or one provider as a mapping)"); return MS_OK; }
    ms_field** parts = ms_calloc(n + 1, sizeof *parts);
    body* bodies = ms_calloc(n + 1, sizeof *bodies);
    if (!parts || !bodies) { ms_free(parts, (n + 1) * sizeof *parts); ms_free(bodies, (n + 1) * sizeof *bodies); return ms_error(MS_ERR_NOMEM, "out of memory"); }
    int nparts = 0, nbodies = 0, nmaps = 0;
    int* map_at = ms_calloc(n + 1, sizeof *map_at);
    const cfg_node** map_node = ms_calloc(n + 1, sizeof *map_node);
    if (!map_at || !map_node) {
        ms_free(map_at, 0); ms_free(map_node, 0); ms_free(parts, (n + 1) * sizeof *parts); ms_free(bodies, (n + 1) * sizeof *bodies);
        return ms_error(MS_ERR_NOMEM, "out of memory");
    }
    int uniform_at = -1;
    double bg[3] = {0, 0, 0};
    const cfg_node* uniform_node = NULL;
    ms_status st = MS_OK;
    // pass 1: read everything; build the parts that need no background
    for (size_t k = 0; k < n; k++) {
        const cfg_node* m = cfg_is_seq(fnode) ? cfg_seq_item(d, fnode, k) : fnode;
        if (!cfg_is_map(m)) { cfg_errorf(d, m, "expected a mapping with a 'type' (allowed: uniform, gradient, wire, sphere, map, rod_array, magnet_block, magnet_arc)"); continue; }
        int type = -1;
        if (cfg_require(d, m, "type")) cfg_enum(d, m, "type", FIELD_TYPES, -1, &type);
        if (type < 0) { cfg_finish_map(d, m); continue; }
        if (type == F_UNIFORM) {
            double H[3] = {0, 0, 0};
            int r = field_vector(d, m, "H", "B", mu_f, H);
            if (r == 0) cfg_errorf(d, m, "a uniform field needs H (A/m) or B (T)");
            if (uniform_at >= 0) cfg_errorf(d, m, "only one uniform background is allowed (the first is at line %d): add the vectors", cfg_line(uniform_node));
            else if (r == 1) { uniform_at = (int)k; uniform_node = m; memcpy(bg, H, sizeof bg); }
        } else if (type == F_GRADIENT) {
            double H[3] = {0, 0, 0}, G[9];
            int r = field_vector(d, m, "H", "B", mu_f, H);
            bool okg = parse_gradient(d, m, G);
            if (r >= 0 && okg && cfg_error_count(d) == nerr0) {
                parts[nparts] = ms_field_gradient(H, G);
                if (!parts[nparts]) cfg_errorf_key(d, m, "gradient", "%s", ms_last_error());
                else nparts++;
            }
        } else if (type == F_ROD_ARRAY) {
            body* b = &bodies[nbodies++];
            b->type = type;
            b->node = m;
            const cfg_node* rw = NULL;
            case_parse_rod_array(d, m, &b->rods, &rw);
            if (rw && cm->nrod_walls >= 8) cfg_errorf_key(d, m, "walls", "at most 8 rod_array entries may generate walls");
            else if (rw) {
                cm->rod_walls[cm->nrod_walls] = rw;
                cm->rod_walls_def[cm->nrod_walls++] = b->rods;
            }
            b->has_H0 = field_vector(d, m, "H0", "B0", mu_f, b->H0) == 1;
        } else if (type == F_MAGNET_BLOCK || type == F_MAGNET_ARC) { // permanent magnets: closed form, no background
            ms_field* f = case_magnet_field(d, m, type == F_MAGNET_ARC);
            if (f) parts[nparts++] = f;
        } else if (type == F_WIRE || type == F_SPHERE) {
            body* b = &bodies[nbodies++];
            b->type = type;
            b->node = m;
            cfg_require(d, m, "center");
            cfg_require(d, m, "radius");
            cfg_require(d, m, "mu_r");
            cfg_vec(d, m, "center", 3, NULL, CFG_ANY, "m", b->center);
            cfg_double(d, m, "radius", 1.0, CFG_POSITIVE, "m", &b->radius);
            cfg_double(d, m, "mu_r", 1.0, CFG_POSITIVE, "", &b->mu_r);
            if (type == F_WIRE) {
                cfg_require(d, m, "axis");
                if (cfg_vec(d, m, "axis", 3, NULL, CFG_ANY, "", b->wire.axis) && !vec_nonzero(b->wire.axis))
                    cfg_errorf_key(d, m, "axis", "the axis must not be zero");
                cfg_double(d, m, "Ms", 0.0, CFG_NONNEG, "A/m", &b->wire.Ms);
            }
            b->has_H0 = field_vector(d, m, "H0", "B0", mu_f, b->H0) == 1;
        } else { // map: read after the loop, when the rods of every rod_array entry are known
            map_at[nmaps] = nparts;
            map_node[nmaps++] = m;
            parts[nparts++] = NULL;
            continue;
        }
        cfg_finish_map(d, m);
    }
    // the maps, in their places among the parts (the order of the sum)
    for (int k = 0; k < nmaps; k++) {
        ms_status ps = parse_map_provider(d, map_node[k], case_dir, mu_f, ctx, cm, nerr0, &parts[map_at[k]]);
        if (ps != MS_OK) st = ps;
        cfg_finish_map(d, map_node[k]);
    }
    int kept = 0;
    for (int k = 0; k < nparts; k++)
        if (parts[k]) parts[kept++] = parts[k];
    nparts = kept;
    ms_free(map_at, (n + 1) * sizeof *map_at);
    ms_free(map_node, (n + 1) * sizeof *map_node);
    // pass 2: the background and the bodies' perturbations
    bool have_bg = uniform_at >= 0;
    for (int k = 0; k < nbodies; k++) {
        body* b = &bodies[k];
        if (!b->has_H0) {
            if (!have_bg) cfg_errorf(d, b->node, "give the applied field H0 (A/m) or B0 (T) of this %s, or a uniform "
                                                 "background entry", b->type == F_WIRE ? "wire" : b->type == F_SPHERE ? "sphere" : "rod array");
            else memcpy(b->H0, bg, sizeof bg);
            continue;
        }
        if (!have_bg) { memcpy(bg, b->H0, sizeof bg); have_bg = true; continue; }
        for (int c = 0; c < 3; c++)
            if (fabs(b->H0[c] - bg[c]) > 1e-12 * (fabs(bg[0]) + fabs(bg[1]) + fabs(bg[2]))) {
                cfg_errorf_key(d, b->node, cfg_has(d, b->node, "H0") ? "H0" : "B0",
                               "the applied field (%g, %g, %g) A/m differs from the background (%g, %g, %g) A/m %s; "
                               "bodies respond to the one uniform background (omit H0 here)",
                               b->H0[0], b->H0[1], b->H0[2], bg[0], bg[1], bg[2],
                               uniform_at >= 0 ? "of the uniform entry" : "given by the first body");
                break;
            }
    }
    if (cfg_error_count(d) != nerr0 || st != MS_OK) {
        for (int k = 0; k < nparts; k++) ms_field_destroy(&parts[k]);
        ms_free(parts, (n + 1) * sizeof *parts); ms_free(bodies, (n + 1) * sizeof *bodies);
        return st;
    }
    const size_t nall = (size_t)nparts + (size_t)nbodies + 2;
    ms_field** all = ms_calloc(nall, sizeof *all);
    if (!all) { for (int k = 0; k < nparts; k++) ms_field_destroy(&parts[k]); ms_free(parts, (n + 1) * sizeof *parts); ms_free(bodies, (n + 1) * sizeof *bodies); return ms_error(MS_ERR_NOMEM, "out of memory"); }
    int na = 0;
    if (have_bg) all[na++] = ms_field_uniform(bg);
    for (int k = 0; k < nparts; k++) all[na++] = parts[k];
    for (int k = 0; k < nbodies; k++) {
        body* b = &bodies[k];
        if (b->type == F_ROD_ARRAY) {
            memcpy(b->rods.H0, b->H0, sizeof b->H0);
            all[na] = ms_field_rod_array_perturbation(&b->rods);
        } else if (b->type == F_WIRE) {
            memcpy(b->wire.center, b->center, sizeof b->center);
            b->wire.radius = b->radius;
            b->wire.mu_r = b->mu_r;
            memcpy(b->wire.H0, b->H0, sizeof b->H0);
            all[na] = ms_field_wire_perturbation(&b->wire);
        } else all[na] = ms_field_sphere_perturbation(b->center, b->radius, b->H0, b->mu_r);
        if (!all[na]) {
            cfg_errorf(d, b->node, "%s", ms_last_error());
            for (int q = 0; q < na; q++) ms_field_destroy(&all[q]);
            ms_free(all, nall * sizeof *all); ms_free(parts, (n + 1) * sizeof *parts); ms_free(bodies, (n + 1) * sizeof *bodies);
            return MS_OK;
        }
        na++;
    }
    ms_free(parts, (n + 1) * sizeof *parts); ms_free(bodies, (n + 1) * sizeof *bodies);
    if (na == 1) *out = all[0];
    else {
        *out = ms_field_sum(all, na); // takes ownership of the parts, also on failure
        if (!*out) { ms_free(all, nall * sizeof *all); return ms_error(MS_ERR_NOMEM, "building the applied field failed: %s", ms_last_error()); }
    }
    ms_free(all, nall * sizeof *all);
    return MS_OK;
}

ms_status case_parse_magnetic(cfg_doc* d, const cfg_node* root, const char* case_dir, ms_case_magnetic* out)
{
    return case_parse_magnetic_ctx(d, root, case_dir, NULL, out);
}

ms_status case_parse_magnetic_ctx(cfg_doc* d, const cfg_node* root, const char* case_dir, const case_magnetic_ctx* ctx,
                                  ms_case_magnetic* out)
{
    memset(out, 0, sizeof *out);
    const size_t nerr0 = cfg_error_count(d);
    const cfg_node* mg = cfg_get_map(d, root, "magnetic");
    parse_def(d, mg, &out->def, &out->mu_f_given);
    const cfg_node* fnode = cfg_get(d, root, "field");
    ms_status st = MS_OK;
    if (fnode) {
        out->enabled = true;
        st = parse_field(d, fnode, case_dir, out->def.mu_f, ctx, &out->field, out);
    } else if (mg && !cfg_get(d, root, "fem")) { // a `fem:` section gives the field (src/case/case.c)
        cfg_errorf_key(d, root, "magnetic", "the magnetic section needs an applied field: add a 'field:' section "
                                            "(e.g. '- {type: uniform, H: [0, 0, 8.0e4]}') or a 'fem:' section");
    }
    if (st != MS_OK) { case_magnetic_free(out); return st; }
    if (cfg_error_count(d) != nerr0) {
        ms_field_destroy(&out->field);
        return MS_ERR_INPUT;
    }
    return MS_OK;
}

void case_parse_material_magnetic(cfg_doc* d, const cfg_node* material_map, ms_material_def* m)
{
    // defaults: what *m holds (zero, or a material preset's values)
    cfg_double(d, material_map, "susceptibility", m->chi, CFG_NONNEG, "", &m->chi);
    cfg_double(d, material_map, "saturation_magnetisation", m->Ms, CFG_NONNEG, "A/m", &m->Ms);
    int law = m->magnetisation_law;
    cfg_enum(d, material_map, "magnetisation", ms_magnetisation_law_names, m->magnetisation_law, &law);
    m->magnetisation_law = law;
    if (law != MS_MAGNETISATION_LINEAR && !(m->Ms > 0.0))
        cfg_errorf_key(d, material_map, "magnetisation", "the %s law needs saturation_magnetisation > 0 (A/m)", ms_magnetisation_law_name((ms_magnetisation_law)law));
    if (law == MS_MAGNETISATION_LINEAR && !cfg_has(d, material_map, "saturation_magnetisation")) m->Ms = 0.0; // a preset's
    if (law == MS_MAGNETISATION_LINEAR && m->Ms > 0.0)
        cfg_errorf_key(d, material_map, "saturation_magnetisation",
                       "saturation_magnetisation is used only with magnetisation: saturating or froehlich-kennelly "
                       "(this material's law is linear)");
}

void case_magnetic_free(ms_case_magnetic* c)
{
    if (!c) return;
    ms_field_destroy(&c->field);
    memset(c, 0, sizeof *c);
    c->def = ms_magnetic_def_default();
}

const ms_field* ms_case_applied_field(const ms_case* c) { return c && c->magnetic ? c->magnetic->field : NULL; }

void ms_case_describe_fields(const ms_case* c, FILE* out)
{
    if (!c || !c->magnetic || !c->magnetic->field) return;
    const ms_field* f = c->magnetic->field;
    static const struct { double s; const char* name; } lu[] = {{1.0, "m"}, {0.1, "dm"}, {1e-2, "cm"}, {1e-3, "mm"},
                                                                {1e-6, "um"}, {1e-9, "nm"}, {0.0254, "in"}};
    for (int k = 0; k < ms_field_part_count(f); k++) {
        ms_fieldmap_info in;
        if (ms_field_map_info(ms_field_part(f, k), &in) != MS_OK) continue;
        const char* lname = "";
        for (size_t u = 0; u < sizeof lu / sizeof *lu; u++)
            if (fabs(in.length_scale - lu[u].s) <= 1e-12 * lu[u].s) lname = lu[u].name;
        static const char* pol[] = {"zero (H = 0)", "clamp (nearest map point)", "flag"};
        fprintf(out, "field map %s:\n", in.path);
        if (in.dims == 3)
            fprintf(out, "  3-D grid %zu x %zu x %zu = %zu points, spacing %g x %g x %g m\n", in.n[0], in.n[1], in.n[2],
                    in.n[0] * in.n[1] * in.n[2], in.h[0], in.h[1], in.h[2]);
        else
            fprintf(out, "  2-D grid %zu x %zu = %zu points (extruded along z), spacing %g x %g m\n", in.n[0], in.n[1],
                    in.n[0] * in.n[1], in.h[0], in.h[1]);
        fprintf(out, "  extent x [%g, %g] m, y [%g, %g] m", in.lo[0], in.hi[0], in.lo[1], in.hi[1]);
        if (in.dims == 3) fprintf(out, ", z [%g, %g] m", in.lo[2], in.hi[2]);
        fprintf(out, "\n  %s in %s%s; coordinates in %s%s; outside: %s\n", in.quantity == MS_FIELDMAP_B ? "B" : "H", in.unit,
                in.quantity == MS_FIELDMAP_B ? " (converted with H = B / mu_f)" : "", lname[0] ? lname : "m",
                lname[0] ? "" : " (scaled)", pol[in.outside]);
        fprintf(out, "  NaN points %zu, filled %zu", in.nan_points, in.filled_points);
        if (in.bodies_filled)
            fprintf(out, " (slurry field continued into %d bod%s)", in.bodies_filled, in.bodies_filled == 1 ? "y" : "ies");
        fprintf(out, "\n");
    }
}
