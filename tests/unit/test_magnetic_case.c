// Case-file sections `field:` and `magnetic:` and the material magnetic keys: values, the field
// that is built (background + perturbations), relative field-map paths, and the error messages.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "field/field.h"
#include "case/case_magnetic.h"
#include "cfg_errors.h"
#include "magsep/fluid.h"
#include "magsep/io.h"
#include "magsep/magnetic.h"
#include "test_util.h"

static cfg_doc* load(const char* text)
{
    cfg_doc* d = NULL;
    assert_int_equal(cfg_load_string("case.yaml", text, &d), MS_OK);
    return d;
}

/// Parse the sections, finish the root, and return the joined error text ("" if none).
static ms_material_def first_mat; // magnetic keys of the first material of the last parse
static const char* parse(const char* text, const char* dir, ms_case_magnetic* out, ms_status* st)
{
    cfg_doc* d = load(text);
    const cfg_node* root = cfg_root(d);
    *st = case_parse_magnetic(d, root, dir, out);
    // the lead's parser reads the rest; here only 'materials' may appear
    const cfg_node* mats = cfg_get_seq(d, root, "materials");
    for (size_t k = 0; k < cfg_seq_len(d, mats); k++) {
        const cfg_node* m = cfg_seq_item(d, mats, k);
        ms_material_def md;
        memset(&md, 0, sizeof md);
        case_parse_material_magnetic(d, m, &md);
        const char* name = NULL;
        cfg_string(d, m, "name", "", &name);
        if (k == 0) first_mat = md;
        cfg_finish_map(d, m);
    }
    cfg_finish_map(d, root);
    return cfg_errors_text(&d);
}

static void test_full_section(void** state)
{
    (void)state;
    const char* text =
        "magnetic:\n"
        "  model: selfconsistent\n"
        "  cutoff: 3.5\n"
        "  taper: 0.5\n"
        "  tol: 1.0e-8\n"
        "  max_cycles: 40\n"
        "  on_nonconvergence: stop\n"
        "  applied_force: false\n"
        "  mu_f: 1.3e-6\n"
        "  anderson_depth: 4\n"
        "  extrapolate: false\n"
        "  rescue: false\n"
        "  interaction_every: auto\n"
        "  interaction_tol: 0.02\n"
        "  interaction_max_every: 5\n"
        "  field_hold: 5.0e-8\n"
        "field:\n"
        "  - type: uniform\n"
        "    B: [0.0, 0.0, 0.13]\n"
        "  - type: wire\n"
        "    center: [0.0, 0.0, 0.0]\n"
        "    axis: [0, 1, 0]\n"
        "    radius: 1.0e-3\n"
        "    mu_r: 200\n"
        "    Ms: 1.2e6\n"
        "  - type: sphere\n"
        "    center: [0.01, 0.0, 0.0]\n"
        "    radius: 2.0e-3\n"
        "    mu_r: 50\n"
        "  - type: gradient\n"
        "    H: [10, 0, 0]\n"
        "    gradient: [[1.0e3, 0, 0], [0, -4.0e2, 0], [0, 0, -6.0e2]]\n";
    ms_case_magnetic c;
    ms_status st;
    const char* err = parse(text, NULL, &c, &st);
    assert_string_equal(err, "");
    assert_int_equal(st, MS_OK);
    assert_true(c.enabled);
    assert_int_equal(c.def.model, MS_INTERACT_SELFCONSISTENT);
    ASSERT_REL(c.def.cutoff, 3.5, 0); ASSERT_REL(c.def.taper, 0.5, 0); ASSERT_REL(c.def.tol, 1e-8, 0);
    assert_int_equal(c.def.max_cycles, 40);
    assert_int_equal(c.def.on_nonconvergence, 1);
    assert_false(c.def.applied_force);
    ASSERT_REL(c.def.mu_f, 1.3e-6, 0);
    assert_int_equal(c.def.anderson_depth, 4);
    assert_false(c.def.extrapolate);
    assert_false(c.def.rescue);
    assert_int_equal(c.def.interaction_every, 0); // auto
    ASSERT_REL(c.def.interaction_tol, 0.02, 0);
    assert_int_equal(c.def.interaction_max_every, 5);
    ASSERT_REL(c.def.field_hold, 5e-8, 0);
    assert_non_null(c.field);
    // the same field by hand: background B/mu_f, the bodies' perturbations, the gradient
    double H0[3] = {0, 0, 0.13 / 1.3e-6};
    ms_wire_def wd;
    memset(&wd, 0, sizeof wd);
    wd.axis[1] = 1; wd.radius = 1e-3; wd.mu_r = 200; wd.Ms = 1.2e6; memcpy(wd.H0, H0, sizeof H0);
    double sc[3] = {0.01, 0, 0}, Hg[3] = {10, 0, 0}, G[9] = {1e3, 0, 0, 0, -4e2, 0, 0, 0, -6e2};
    ms_field* parts[4] = {ms_field_uniform(H0), ms_field_gradient(Hg, G), ms_field_wire_perturbation(&wd),
                          ms_field_sphere_perturbation(sc, 2e-3, H0, 50)};
    ms_field* ref = ms_field_sum(parts, 4);
    double x[6] = {1.5e-3, 0.2e-3, 0.7e-3, 0.013, -0.001, 0.002}, Ha[6], Hb[6], Ga[18], Gb[18];
    assert_int_equal(ms_field_eval(c.field, 2, x, Ha, Ga, NULL), MS_OK);
    assert_int_equal(ms_field_eval(ref, 2, x, Hb, Gb, NULL), MS_OK);
    for (int k = 0; k < 6; k++) ASSERT_ABS(Ha[k], Hb[k], 1e-12 * fabs(Hb[k]) + 1e-9);
    for (int k = 0; k < 18; k++) ASSERT_ABS(Ga[k], Gb[k], 1e-12 * fabs(Gb[k]) + 1e-6);
    ms_field_destroy(&ref);
    case_magnetic_free(&c);
    assert_null(c.field);
}

static void test_defaults_and_single_body(void** state)
{
    (void)state;
    // no sections: disabled, default def
    ms_case_magnetic c;
    ms_status st;
    assert_string_equal(parse("materials: []\n", NULL, &c, &st), "");
    assert_int_equal(st, MS_OK);
    assert_false(c.enabled);
    assert_null(c.field);
    assert_int_equal(c.def.model, MS_INTERACT_CYCLIC);
    ASSERT_REL(c.def.cutoff, 4.0, 0);
    // one wire with its own H0 (no uniform entry) = the total field of ms_field_wire
    const char* text =
        "field:\n"
        "  type: wire\n"
        "  center: [0, 0, 0]\n"
        "  axis: [0, 0, 1]\n"
        "  radius: 1.0e-3\n"
        "  mu_r: 100\n"
        "  H0: [5.0e4, 0, 0]\n";
    assert_string_equal(parse(text, NULL, &c, &st), "");
    assert_true(c.enabled);
    ms_wire_def wd;
    memset(&wd, 0, sizeof wd);
    wd.axis[2] = 1; wd.radius = 1e-3; wd.mu_r = 100; wd.H0[0] = 5e4;
    ms_field* ref = ms_field_wire(&wd);
    double x[3] = {1.3e-3, 0.4e-3, 0}, Ha[3], Hb[3];
    ms_field_eval(c.field, 1, x, Ha, NULL, NULL);
    ms_field_eval(ref, 1, x, Hb, NULL, NULL);
    for (int k = 0; k < 3; k++) ASSERT_ABS(Ha[k], Hb[k], 1e-12 * 5e4);
    ms_field_destroy(&ref);
    case_magnetic_free(&c);
}

static void test_field_map_relative(void** state)
{
    (void)state;
    char dir[256];
    snprintf(dir, sizeof dir, "test_magnetic_case_%d", (int)getpid());
    mkdir(dir, 0755);
    char path[512];
    snprintf(path, sizeof path, "%s/map.csv", dir);
    FILE* fp = fopen(path, "w");
    assert_non_null(fp);
    fprintf(fp, "x (mm),y (mm),z (mm),Bx (T),By (T),Bz (T)\n");
    for (int k = 0; k < 4; k++)
        for (int j = 0; j < 4; j++)
            for (int i = 0; i < 4; i++) fprintf(fp, "%d,%d,%d,0,0,%g\n", i, j, k, 0.1 + 0.01 * i);
    fclose(fp);
    const char* text =
        "field:\n"
        "  - type: map\n"
        "    file: map.csv\n"
        "    quantity: B\n"
        "    outside: flag\n";
    ms_case_magnetic c;
    ms_status st;
    assert_string_equal(parse(text, dir, &c, &st), "");
    assert_non_null(c.field);
    double x[3] = {2e-3, 1e-3, 1e-3}, H[3];
    assert_int_equal(ms_field_eval(c.field, 1, x, H, NULL, NULL), MS_OK);
    ASSERT_REL(H[2], 0.12 / MS_MU0, 1e-10);
    case_magnetic_free(&c);
    // the same name without the folder is not found, and the message says where
    parse(text, NULL, &c, &st);
    assert_int_equal(st, MS_ERR_INPUT);
    assert_non_null(strstr(errbuf, "case.yaml:3:11: key 'field[0].file'"));
    assert_null(c.field);
    remove(path);
    rmdir(dir);
}

static void test_errors(void** state)
{
    (void)state;
    struct { const char* text; const char* expect; } cases[] = {
        {"magnetic:\n  cutof: 3\nfield: {type: uniform, H: [0, 0, 1]}\n", "case.yaml:2:3: key 'magnetic.cutof': unknown key (did you mean 'cutoff'?"},
        {"magnetic:\n  model: cyclc\nfield: {type: uniform, H: [0, 0, 1]}\n", "did you mean 'cyclic'"},
        {"magnetic:\n  tol: 1.5\nfield: {type: uniform, H: [0, 0, 1]}\n", "case.yaml:2:8: key 'magnetic.tol'"},
        {"magnetic:\n  cutoff: 0.5\nfield: {type: uniform, H: [0, 0, 1]}\n", "key 'magnetic.cutoff'"},
        {"magnetic:\n  taper: 5\nfield: {type: uniform, H: [0, 0, 1]}\n", "key 'magnetic.taper'"},
        {"magnetic:\n  on_nonconvergence: abort\nfield: {type: uniform, H: [0, 0, 1]}\n", "allowed: warn, stop"},
        {"magnetic:\n  model: fixed\n", "key 'magnetic': the magnetic section needs an applied field"},
        {"magnetic:\n  interaction_every: 0\nfield: {type: uniform, H: [0, 0, 1]}\n",
         "case.yaml:2:22: key 'magnetic.interaction_every': expected an integer from 1 to 1000000 or auto, got '0'"},
        {"magnetic:\n  interaction_every: often\nfield: {type: uniform, H: [0, 0, 1]}\n", "or auto, got 'often'"},
        {"magnetic:\n  interaction_tol: 0\nfield: {type: uniform, H: [0, 0, 1]}\n", "key 'magnetic.interaction_tol'"},
        {"magnetic:\n  interaction_max_every: 0\nfield: {type: uniform, H: [0, 0, 1]}\n", "key 'magnetic.interaction_max_every'"},
        {"magnetic:\n  field_hold: -1.0e-7\nfield: {type: uniform, H: [0, 0, 1]}\n", "key 'magnetic.field_hold'"},
        {"field: []\n", "at least one provider"},
        {"field:\n  - type: unifrm\n    H: [0, 0, 1]\n", "did you mean 'uniform'"},
        {"field:\n  - type: uniform\n    H: [0, 0, 1]\n    B: [0, 0, 1]\n", "give either H (A/m) or B (T), not both"},
        {"field:\n  - type: uniform\n    H: [0, 0, 1]\n  - type: uniform\n    H: [1, 0, 0]\n", "only one uniform background"},
        {"field:\n  - type: uniform\n    H: [0, 0, 1]\n    radius: 3\n", "key 'field[0].radius': unknown key"},
        {"field:\n  - type: wire\n    center: [0, 0, 0]\n    axis: [0, 0, 1]\n    radius: 1.0e-3\n    mu_r: 100\n",
         "give the applied field H0 (A/m) or B0 (T) of this wire"},
        {"field:\n  - type: uniform\n    H: [0, 0, 1]\n  - type: sphere\n    center: [0, 0, 0]\n    radius: 1\n    mu_r: 3\n    H0: [1, 0, 0]\n",
         "differs from the background"},
        {"field:\n  - type: wire\n    center: [0, 0, 0]\n    axis: [0, 0, 0]\n    radius: 1.0e-3\n    mu_r: 100\n    H0: [1, 0, 0]\n", "the axis must not be zero"},
        {"field:\n  - type: sphere\n    center: [0, 0, 0]\n    mu_r: 3\n    H0: [1, 0, 0]\n", "missing required key 'radius'"},
        {"field:\n  - type: gradient\n    H: [0, 0, 0]\n    gradient: [1, 2, 0, 0, 0, 0, 0, 0, 0]\n", "key 'field[0].gradient'"},
        {"field:\n  - type: gradient\n    H: [0, 0, 0]\n    gradient: [1, 2, 3]\n", "expected 9 numbers"},
        {"field:\n  - type: map\n    file: nothere.csv\n    length_unit: furlong\n", "allowed: auto, m, dm, cm, mm, um, nm, in"},
        {"field:\n  - {type: uniform, H: [0, 0, 1]}\nmaterials:\n  - name: a\n    magnetisation: saturating\n    susceptibility: 2\n",
         "the saturating law needs saturation_magnetisation > 0"},
        {"field:\n  - {type: uniform, H: [0, 0, 1]}\nmaterials:\n  - name: a\n    saturation_magnetisation: 4.0e5\n",
         "used only with magnetisation: saturating or froehlich-kennelly"},
        {"field:\n  - {type: uniform, H: [0, 0, 1]}\nmaterials:\n  - name: a\n    susceptibility: -1\n", "key 'materials[0].susceptibility'"},
        {"field:\n  - {type: uniform, H: [0, 0, 1]}\nmaterials:\n  - name: a\n    magnetisation: froehlich\n", "unknown value 'froehlich' (allowed: linear, saturating, froehlich-kennelly)"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        ms_case_magnetic c;
        ms_status st;
        const char* err = parse(cases[k].text, NULL, &c, &st);
        if (!strstr(err, cases[k].expect)) fail_msg("case %zu: expected '%s' in:\n%s", k, cases[k].expect, err);
        if (!strstr(cases[k].text, "materials")) { assert_null(c.field); assert_int_equal(st, MS_ERR_INPUT); }
        case_magnetic_free(&c);
    }
}

static void test_material_keys(void** state)
{
    (void)state;
    const char* text =
        "materials:\n"
        "  - name: magnetite\n"
        "    susceptibility: 3.5\n"
        "    saturation_magnetisation: 4.8e5\n"
        "    magnetisation: froehlich-kennelly\n";
    ms_case_magnetic c;
    ms_status st;
    assert_string_equal(parse(text, NULL, &c, &st), "");
    ms_material_def m = first_mat;
    ASSERT_REL(m.chi, 3.5, 0);
    ASSERT_REL(m.Ms, 4.8e5, 0);
    assert_int_equal(m.magnetisation_law, MS_MAGNETISATION_FROEHLICH_KENNELLY);
    assert_string_equal(parse("materials:\n  - name: glass\n", NULL, &c, &st), "");
    m = first_mat;
    assert_true(m.chi == 0.0 && m.Ms == 0.0 && m.magnetisation_law == MS_MAGNETISATION_LINEAR);
}

// Material presets through the whole case parser: the preset's values, keys next to it override,
// a linear override drops the preset's saturation, and an unknown preset is one clear error.
static void test_material_presets(void** state)
{
    (void)state;
    const char* head = "name: p\ndomain: {min: [0, 0, 0], max: [1.0e-3, 1.0e-3, 1.0e-3]}\nmaterials:\n";
    const char* tail = "particles:\n  - {name: a, material: ore, size: {distribution: mono, diameter: 1.0e-5},\n"
                       "     insert: {region: {type: box, min: [0, 0, 0], max: [1.0e-3, 1.0e-3, 1.0e-3]}, count: 5}}\n"
                       "numerics: {dt: 1.0e-7, end_time: 1.0e-6}\n";
    char text[2048];
    snprintf(text, sizeof text, "%s%s%s", head,
             "  - {name: ore, preset: magnetite, youngs_modulus: 1.0e7}\n  - {name: h, preset: hematite}\n"
             "  - {name: q, preset: magnetite, magnetisation: linear, density: 5000}\n", tail);
    ms_case* c = NULL;
    assert_int_equal(ms_case_load_string("p.yaml", text, stderr, &c), MS_OK);
    const ms_material_def* m = c->materials;
    assert_true(m[0].density == 5175.0 && m[0].youngs_modulus == 1.0e7 && m[0].chi == 3.0 && m[0].Ms == 4.8e5);
    assert_int_equal(m[0].magnetisation_law, MS_MAGNETISATION_SATURATING);
    assert_true(m[1].chi == 3.0e-3 && m[1].Ms == 0.0 && m[1].magnetisation_law == MS_MAGNETISATION_LINEAR);
    assert_true(m[1].youngs_modulus == 2.1e11);
    assert_true(m[2].density == 5000.0 && m[2].Ms == 0.0 && m[2].magnetisation_law == MS_MAGNETISATION_LINEAR);
    ms_case_free(&c);
    snprintf(text, sizeof text, "%s%s%s", head, "  - {name: ore, preset: magnetit}\n", tail);
    char* buf = NULL;
    size_t len = 0;
    FILE* err = open_memstream(&buf, &len);
    assert_int_equal(ms_case_load_string("p.yaml", text, err, &c), MS_ERR_INPUT);
    fclose(err);
    assert_non_null(strstr(buf, "p.yaml:4:25: key 'materials[0].preset': unknown value 'magnetit' (did you mean 'magnetite'?"));
    assert_null(strstr(buf, "missing required key")); // no cascade
    free(buf);
}

// The name tables generated from the X-macro lists (include/magsep/*.h, base.h
// MS_ENUM_NAMES_DEFINE): every name the parser accepts gives the enum value whose *_name() is
// that name again, the tables hold one name per enum value, and an unknown name is answered with
// the table's names in enum order.
static void test_enum_names(void** state)
{
    (void)state;
    int n = 0;
    for (; ms_interaction_model_names[n]; n++) {
        char text[256];
        snprintf(text, sizeof text, "field:\n  - {type: uniform, H: [0, 0, 8.0e4]}\nmagnetic:\n  model: %s\n", ms_interaction_model_names[n]);
        ms_case_magnetic out;
        memset(&out, 0, sizeof out);
        ms_status st;
        assert_string_equal(parse(text, NULL, &out, &st), "");
        assert_int_equal((int)out.def.model, n);
        assert_string_equal(ms_interaction_model_name(out.def.model), ms_interaction_model_names[n]);
        case_magnetic_free(&out);
    }
    assert_int_equal(n, MS_INTERACT_SELFCONSISTENT + 1);
    assert_string_equal(ms_interaction_model_name((ms_interaction_model)n), "?");
    for (n = 0; ms_magnetisation_law_names[n]; n++) {
        char text[256];
        snprintf(text, sizeof text, "materials:\n  - {name: a, susceptibility: 1, %smagnetisation: %s}\n",
                 n == MS_MAGNETISATION_LINEAR ? "" : "saturation_magnetisation: 4.8e5, ", ms_magnetisation_law_names[n]);
        ms_case_magnetic out;
        memset(&out, 0, sizeof out);
        ms_status st;
        assert_string_equal(parse(text, NULL, &out, &st), "");
        assert_int_equal((int)first_mat.magnetisation_law, n);
        assert_string_equal(ms_magnetisation_law_name(first_mat.magnetisation_law), ms_magnetisation_law_names[n]);
        case_magnetic_free(&out);
    }
    assert_int_equal(n, MS_MAGNETISATION_FROEHLICH_KENNELLY + 1);
    { // the message names the allowed values from the same table
        ms_case_magnetic out;
        memset(&out, 0, sizeof out);
        ms_status st;
        const char* e = parse("field:\n  - {type: uniform, H: [0, 0, 8.0e4]}\nmagnetic:\n  model: cyclc\n", NULL, &out, &st);
        print_message("%s", e);
        assert_non_null(strstr(e, "none, fixed, multi, cyclic, selfconsistent"));
        case_magnetic_free(&out);
    }
    // the other tables: one name per value, in enum order
    assert_string_equal(ms_size_dist_name(MS_SIZE_ROSIN_RAMMLER), "rosin-rammler");
    assert_null(ms_size_dist_names[MS_SIZE_ROSIN_RAMMLER + 1]);
    assert_string_equal(ms_wall_type_name(MS_WALL_CYLINDER), "cylinder");
    assert_null(ms_wall_type_names[MS_WALL_NTYPES]);
    assert_string_equal(ms_region_type_name(MS_REGION_CYLINDER), "cylinder");
    assert_null(ms_region_type_names[MS_REGION_CYLINDER + 1]);
    assert_string_equal(ms_fluid_solver_name(MS_FLUID_NAVIER_STOKES), "navier-stokes");
    assert_null(ms_fluid_solver_names[MS_FLUID_NAVIER_STOKES + 1]);
    assert_string_equal(ms_flow_type_name(MS_FLOW_POISEUILLE), "poiseuille");
    assert_null(ms_flow_type_names[MS_FLOW_POISEUILLE + 1]);
    assert_string_equal(ms_fluid_bc_type_name(MS_BC_OUTLET), "outlet");
    assert_string_equal(ms_fluid_bc_type_name(MS_BC_PERIODIC), "?"); // not a case-file name
    assert_string_equal(ms_inlet_profile_name(MS_PROFILE_PARABOLIC), "parabolic");
    assert_null(ms_inlet_profile_names[MS_PROFILE_PARABOLIC + 1]);
    assert_string_equal(ms_drag_law_name(MS_DRAG_SCHILLER_NAUMANN), "schiller-naumann");
    assert_null(ms_drag_law_names[MS_DRAG_SCHILLER_NAUMANN + 1]);
    assert_string_equal(ms_voidage_model_name(MS_VOIDAGE_DI_FELICE), "di-felice");
    assert_null(ms_voidage_model_names[MS_VOIDAGE_DI_FELICE + 1]);
    assert_string_equal(ms_turbulence_model_name(MS_TURB_K_EPSILON), "k-epsilon");
    assert_null(ms_turbulence_model_names[MS_TURB_K_EPSILON + 1]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_enum_names),
        cmocka_unit_test(test_full_section),
        cmocka_unit_test(test_defaults_and_single_body),
        cmocka_unit_test(test_field_map_relative),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_material_keys),
        cmocka_unit_test(test_material_presets),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
