// Single-wire capture radius (src/verify/capture.c; docs/validation.md "Single-wire capture radius").
//   - the trajectory velocity equals, point by point, the DEM's applied-field force (a world with
//     the magnetic module, model none, and the analytic saturated wire of src/field) divided by
//     the Stokes drag 6 pi eta b, plus the potential flow, for the three moment laws;
//   - ms_capture_from_physical: Vm of docs/models.md "Capture theory (single-wire HGMS)" (with the DEM's chi_eff), K, hs;
//   - Rc/a against the classic limits: (Vm/V0) x slope(K) for Vm/V0 -> 0 (and where the limiting
//     particle lands), (3 sqrt 3 / 4)(Vm/V0)^(1/3) for Vm/V0 -> inf, each converging;
//   - the interception limit of a finite contact radius, the saturated-particle large-Vm law,
//     insensitivity to the start distance, one band, monotonic growth, bad input.
#include <complex.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "field/field.h"
#include "magsep/magnetic.h"
#include "magsep/magsep.h"
#include "magsep/verify.h"
#include "test_util.h"

#ifdef MS_HAVE_FLUID_MODULE
#include "magsep/fluid.h"
#endif

#define PI 3.14159265358979323846

static double rc_of(ms_capture_config c, double K, double vm, ms_capture_info* info)
{
    ms_capture_def d = ms_capture_def_default();
    d.config = c;
    d.K = K;
    d.vm_over_v0 = vm;
    double rc = NAN;
    ms_capture_info in;
    ms_status st = ms_capture_radius(&d, &rc, &in);
    if (st != MS_OK) fail_msg("ms_capture_radius(config %d, K %g, Vm/V0 %g): %s", (int)c, K, vm, ms_last_error());
    assert_int_equal(in.bands, 1);
    assert_int_equal(in.undecided, 0);
    if (info) *info = in;
    return rc;
}

// A dimensional case (SI): steel wire a = 50 um, Ms = 1.6 MA/m in H0 = 1 MA/m (K = 0.8),
// particles b = 2 um of chi = 0.05 in water, 1 cm/s. hs_ratio picks the particle Ms as
// hs_ratio chi_eff H0 (where |H|/H0 exceeds hs_ratio the saturating law saturates).
static ms_capture_physical sample_case(ms_capture_config c, int law, double hs_ratio)
{
    ms_capture_physical p;
    memset(&p, 0, sizeof p);
    p.config = c;
    p.wire_radius = 50e-6;
    p.wire_Ms = 1.6e6;
    p.H0 = 1.0e6;
    p.particle_radius = 2e-6;
    p.chi = 0.05;
    p.law = law;
    p.particle_Ms = hs_ratio * ms_magnetic_chi_eff(p.chi) * p.H0;
    p.viscosity = 1e-3;
    p.U0 = 0.01;
    p.particle_density = 5000;
    p.fluid_density = 1000;
    return p;
}

// Independent potential flow (polar form about the flow direction): u_r = U (1 - a^2/r^2) cos f,
// u_f = -U (1 + a^2/r^2) sin f, f the angle from the downstream direction.
static void potential_flow(double U, double alpha, double a, const double x[2], double u[2])
{
    double r = hypot(x[0], x[1]), th = atan2(x[1], x[0]), f = th - alpha, q = a * a / (r * r);
    double ur = U * (1 - q) * cos(f), uf = -U * (1 + q) * sin(f);
    u[0] = ur * cos(th) - uf * sin(th);
    u[1] = ur * sin(th) + uf * cos(th);
}

// The DEM's magnetic force on particles at the given points (world + magnetic module, model
// none, the analytic wire of src/field), in N.
static void dem_forces(const ms_capture_physical* p, int n, const double (*xy)[2], double (*F)[3])
{
    ms_material_def m;
    memset(&m, 0, sizeof m);
    snprintf(m.name, sizeof m.name, "particle");
    m.density = 5000; m.youngs_modulus = 1e7; m.poisson_ratio = 0.3; m.restitution = 0.5; m.friction = 0.5;
    m.chi = p->chi;
    m.Ms = p->particle_Ms;
    m.magnetisation_law = p->law;
    ms_world_def def = ms_world_def_default();
    for (int c = 0; c < 3; c++) { def.lo[c] = -20 * p->wire_radius; def.hi[c] = 20 * p->wire_radius; def.gravity[c] = 0; }
    def.dt = 1e-6;
    def.nmaterials = 1; def.materials = &m;
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    assert_non_null(w);
    int64_t ids[64];
    for (int k = 0; k < n; k++) {
        const double x[3] = {xy[k][0], xy[k][1], 0.0};
        assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, p->particle_radius, 0, 0, &ids[k]), MS_OK);
    }
    ms_wire_def wd;
    memset(&wd, 0, sizeof wd);
    wd.axis[2] = 1;
    wd.radius = p->wire_radius;
    wd.H0[0] = p->H0;
    wd.mu_r = INFINITY; // saturates: M_w = min(2 H0, Ms) = Ms for H0 >= Ms/2
    wd.Ms = p->wire_Ms;
    ms_field* f = ms_field_wire(&wd);
    assert_non_null(f);
    ms_magnetic_def md = ms_magnetic_def_default();
    md.model = MS_INTERACT_NONE;
    md.mu_f = p->mu_f > 0 ? p->mu_f : MS_MU0;
    ms_magnetic* mag = NULL;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_OK);
    assert_int_equal(ms_world_step(w, 0), MS_OK); // one force evaluation
    ms_particle_view v = ms_world_particles(w);
    assert_int_equal((int)v.n, n);
    for (size_t i = 0; i < v.n; i++) {
        int k = -1;
        for (int j = 0; j < n; j++)
            if (v.id[i] == ids[j]) k = j;
        assert_true(k >= 0);
        for (int c = 0; c < 3; c++) F[k][c] = v.fmag[3 * i + c];
    }
    ms_world_destroy(&w);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&f);
}

// The trajectory velocity is the DEM's magnetic force over the Stokes drag plus the flow.
static void test_velocity_dem_path(void** state)
{
    (void)state;
    const double rs[] = {1.0, 1.05, 1.5, 2.5, 6.0};
    const double ts[] = {0.0, 0.3, 1.1, 1.9, 2.7, 3.6, 4.4, 5.5};
    enum { NP = 40 };
    double xy[NP][2];
    for (int c = 0; c < 2; c++)
        for (int law = 0; law < 3; law++) {
            // saturating law: saturated where |H| > 1.2 H0 (near the poles); Froehlich-Kennelly
            // with Ms = 0.7 chi_eff H0 (strongly nonlinear everywhere)
            ms_capture_physical p = sample_case((ms_capture_config)c, law, law == 1 ? 1.2 : 0.7);
            ms_capture_def d;
            ms_capture_scales s;
            assert_int_equal(ms_capture_from_physical(&p, &d, &s), MS_OK);
            int n = 0;
            for (int i = 0; i < 5; i++)
                for (int j = 0; j < 8; j++) {
                    xy[n][0] = rs[i] * p.wire_radius * cos(ts[j] + 0.1 * i);
                    xy[n][1] = rs[i] * p.wire_radius * sin(ts[j] + 0.1 * i);
                    n++;
                }
            double F[NP][3];
            dem_forces(&p, n, (const double (*)[2])xy, F);
            const double drag = 6 * PI * p.viscosity * p.particle_radius;
            const double alpha = c == MS_CAPTURE_TRANSVERSE ? 0.5 * PI : 0.0;
            for (int k = 0; k < n; k++) {
                double u[2];
                potential_flow(p.U0, alpha, p.wire_radius, xy[k], u);
                double ref[2] = {u[0] + F[k][0] / drag, u[1] + F[k][1] / drag};
                double xa[2] = {xy[k][0] / p.wire_radius, xy[k][1] / p.wire_radius}, v[2];
                ms_capture_velocity(&d, xa, v);
                double scale = hypot(ref[0], ref[1]) + s.Vm;
                ASSERT_ABS(v[0] * p.U0, ref[0], 1e-12 * scale);
                ASSERT_ABS(v[1] * p.U0, ref[1], 1e-12 * scale);
                assert_true(fabs(F[k][2]) <= 1e-12 * hypot(F[k][0], F[k][1])); // no axial force
            }
        }
}

// The flow is the fluid module's cylinder-potential flow and the drag its Stokes law (built
// only when the fluid module is part of the build).
static void test_flow_and_drag_fluid_module(void** state)
{
    (void)state;
#ifdef MS_HAVE_FLUID_MODULE
    for (int c = 0; c < 2; c++) {
        ms_fluid_def fd = ms_fluid_def_default();
        fd.solver = MS_FLUID_ANALYTIC;
        fd.flow.type = MS_FLOW_CYLINDER_POTENTIAL;
        fd.flow.velocity[c == 0 ? 0 : 1] = 0.01;
        fd.flow.axis[2] = 1;
        fd.flow.radius = 50e-6;
        fd.density = 1000;
        fd.viscosity = 1e-3;
        ms_status st;
        ms_fluid* fl = ms_fluid_create(&fd, &st);
        if (!fl) fail_msg("ms_fluid_create: %s", ms_last_error());
        ms_capture_def d = ms_capture_def_default();
        d.config = (ms_capture_config)c;
        for (int k = 0; k < 20; k++) {
            double r = 1.0 + 0.3 * k, t = 0.37 * k;
            double x[3] = {r * 50e-6 * cos(t), r * 50e-6 * sin(t), 0}, u[3], v1[2], v2[2], xa[2] = {r * cos(t), r * sin(t)};
            ms_fluid_velocity(fl, x, u);
            // the velocity is flow + (Vm/V0) x magnetic part: extrapolate to Vm/V0 = 0
            d.vm_over_v0 = 1e-3;
            ms_capture_velocity(&d, xa, v1);
            d.vm_over_v0 = 2e-3;
            ms_capture_velocity(&d, xa, v2);
            ASSERT_ABS((2 * v1[0] - v2[0]) * 0.01, u[0], 1e-13);
            ASSERT_ABS((2 * v1[1] - v2[1]) * 0.01, u[1], 1e-13);
        }
        ms_fluid_destroy(&fl);
    }
    double u[3] = {0.01, 0, 0}, vp[3] = {0, 0, 0}, F[3];
    ms_fluid_drag_force(MS_DRAG_STOKES, MS_VOIDAGE_NONE, 1000, 1e-3, 4e-6, 1.0, u, vp, F);
    ASSERT_REL(F[0], 6 * PI * 1e-3 * 2e-6 * 0.01, 1e-12);
#else
    skip();
#endif
}

static void test_from_physical(void** state)
{
    (void)state;
    ms_capture_physical p = sample_case(MS_CAPTURE_TRANSVERSE, 0, 1.0);
    ms_capture_def d;
    ms_capture_scales s;
    assert_int_equal(ms_capture_from_physical(&p, &d, &s), MS_OK);
    const double chi_eff = 3 * 0.05 / 3.05;
    // docs/models.md "Capture theory (single-wire HGMS)": Vm = 2 mu0 chi Ms H0 b^2 / (9 eta a), with the DEM's chi_eff for chi
    const double Vm = 2 * (4e-7 * PI) * chi_eff * 1.6e6 * 1.0e6 * 4e-12 / (9 * 1e-3 * 50e-6);
    ASSERT_REL(s.Vm, Vm, 1e-14);
    ASSERT_REL(d.vm_over_v0, Vm / 0.01, 1e-14);
    ASSERT_REL(s.chi_eff, chi_eff, 1e-15);
    ASSERT_REL(d.K, 0.8, 1e-15);
    assert_int_equal(d.config, MS_CAPTURE_TRANSVERSE);
    assert_int_equal(d.law, 0);
    ASSERT_REL(s.contact, 1.04, 1e-14);
    ASSERT_REL(s.time_scale, 5e-3, 1e-14);
    ASSERT_REL(s.stokes, 2 * 5000 * 4e-12 * 0.01 / (9 * 1e-3 * 50e-6), 1e-14);
    ASSERT_REL(s.re_wire, 1000 * 0.01 * 100e-6 / 1e-3, 1e-14);
    ASSERT_REL(s.re_particle, 1000 * 0.01 * 4e-6 / 1e-3, 1e-14);
    p = sample_case(MS_CAPTURE_LONGITUDINAL, 1, 0.6);
    assert_int_equal(ms_capture_from_physical(&p, &d, NULL), MS_OK);
    assert_int_equal(d.law, 1);
    ASSERT_REL(d.hs, 0.6, 1e-14);
    // a saturating law without Ms is linear
    p.particle_Ms = 0;
    assert_int_equal(ms_capture_from_physical(&p, &d, NULL), MS_OK);
    assert_int_equal(d.law, 0);
    // unsaturated wire, bad numbers
    p = sample_case(MS_CAPTURE_LONGITUDINAL, 0, 1.0);
    p.H0 = 0.7e6;
    assert_int_equal(ms_capture_from_physical(&p, &d, NULL), MS_ERR_INPUT);
    assert_non_null(strstr(ms_last_error(), "not saturated"));
    p = sample_case(MS_CAPTURE_LONGITUDINAL, 0, 1.0);
    p.viscosity = 0;
    assert_int_equal(ms_capture_from_physical(&p, &d, NULL), MS_ERR_INPUT);
    p = sample_case(MS_CAPTURE_LONGITUDINAL, 0, 1.0);
    p.particle_radius = NAN;
    assert_int_equal(ms_capture_from_physical(&p, &d, NULL), MS_ERR_INPUT);
}

// Vm/V0 -> 0. The thin-layer limit is exact to leading order; the first correction comes from
// the particles' approach to the stagnation point and decays at least like (Vm/V0)^(1/2)
// (measured: about like (Vm/V0)^0.85, errors 0.1-1.3 % at 1e-3 and 0.02-0.17 % at 1e-4).
// Asserted: error < 0.5 % at 1e-4 and at least 3x smaller than at 1e-3 (10^(1/2) = 3.2), the
// limiting particle lands within 1 degree of the predicted point.
static void test_small_vm_limit(void** state)
{
    (void)state;
    const struct { ms_capture_config c; double K; } cases[] = {
        {MS_CAPTURE_LONGITUDINAL, 1.0}, {MS_CAPTURE_LONGITUDINAL, 0.1}, {MS_CAPTURE_TRANSVERSE, 0.5},
        {MS_CAPTURE_TRANSVERSE, 1.0}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double phi;
        double slope = ms_capture_small_slope(cases[i].c, cases[i].K, &phi);
        ms_capture_info info;
        double e3 = fabs(rc_of(cases[i].c, cases[i].K, 1e-3, NULL) / (slope * 1e-3) - 1);
        double e4 = fabs(rc_of(cases[i].c, cases[i].K, 1e-4, &info) / (slope * 1e-4) - 1);
        printf("small Vm/V0: config %d K %.2f slope %.6f phi %.2f: error %.2e (1e-3) %.2e (1e-4), lands at %.2f deg\n",
               (int)cases[i].c, cases[i].K, slope, phi, e3, e4, info.phi_edge_deg);
        assert_true(e4 < 5e-3);
        assert_true(e4 < e3 / 3);
        assert_true(fabs(info.phi_edge_deg - phi) < 1.0);
    }
    // the slopes themselves (closed forms of docs/validation.md)
    ASSERT_REL(ms_capture_small_slope(MS_CAPTURE_LONGITUDINAL, 1.0, NULL), PI, 1e-15);
    ASSERT_REL(ms_capture_small_slope(MS_CAPTURE_TRANSVERSE, 1.0, NULL), PI, 1e-15);
    ASSERT_REL(ms_capture_small_slope(MS_CAPTURE_LONGITUDINAL, 0.1, NULL), 0.5 * sqrt(0.99) + 0.05 * acos(-0.1), 1e-15);
    ASSERT_REL(ms_capture_small_slope(MS_CAPTURE_TRANSVERSE, 0.5, NULL), 0.5 * (PI - PI / 6) + 0.5 * sqrt(0.75), 1e-15);
}

// Vm/V0 -> inf: the wire shrinks to a point in the scaled far field, where the flow plus the
// magnetic velocity has the complex potential z + (Vm/V0)/(2 z^2); the band is bounded by the
// separatrices of its upstream stagnation points, at |z| = (Vm/V0)^(1/3). Corrections (the flow's
// 1/z^2, K/r^5, the finite wire) are O((Vm/V0)^(-2/3)), measured 0.1 % at 1e4 and 0.03 % at 1e5.
// Asserted: error < 0.5 % at 1e4, < 0.1 % at 1e5, and falling by at least 3 (10^(2/3) = 4.6).
static void test_large_vm_limit(void** state)
{
    (void)state;
    const double C = ms_capture_large_coefficient();
    ASSERT_REL(C, 3 * sqrt(3.0) / 4, 1e-15);
    for (int c = 0; c < 2; c++)
        for (int k = 0; k < 2; k++) {
            double K = k ? 0.1 : 1.0;
            double e4 = fabs(rc_of((ms_capture_config)c, K, 1e4, NULL) / (C * cbrt(1e4)) - 1);
            double e5 = fabs(rc_of((ms_capture_config)c, K, 1e5, NULL) / (C * cbrt(1e5)) - 1);
            printf("large Vm/V0: config %d K %.2f: error %.2e (1e4) %.2e (1e5)\n", c, K, e4, e5);
            assert_true(e4 < 5e-3);
            assert_true(e5 < 1e-3);
            assert_true(e5 < e4 / 3);
        }
}

// A saturated particle (hs below the smallest |H|/H0 = 1 - K outside the wire) has s = hs/|h|,
// so its magnetic velocity is (Vm/V0) hs grad|h| / (2K), whose far field is that of a linear
// particle with Vm hs: Rc/a -> (3 sqrt 3/4) (hs Vm/V0)^(1/3) (error O((hs Vm/V0)^(-2/3)) ~ 0.1 %).
static void test_saturated_particle_large_vm(void** state)
{
    (void)state;
    ms_capture_def d = ms_capture_def_default();
    d.config = MS_CAPTURE_LONGITUDINAL;
    d.K = 0.5;
    d.law = 1;
    d.hs = 0.25;
    d.vm_over_v0 = 1e5;
    double rc;
    assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_OK);
    ASSERT_REL(rc, ms_capture_large_coefficient() * cbrt(0.25e5), 2e-3);
    // hs far above any |h|: the saturating law is the linear one, bit for bit
    double lin;
    d.hs = 1e9;
    assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_OK);
    d.law = 0;
    assert_int_equal(ms_capture_radius(&d, &lin, NULL), MS_OK);
    assert_true(rc == lin);
}

// Contact radius c > 1 and vanishing Vm/V0: pure interception. A fluid particle reaches r = c
// iff its stream function |psi| = |(r - 1/r) sin f| is below c - 1/c (the streamline touching
// the circle r = c at f = 90 deg), so Rc/a -> c - 1/c in both configurations.
static void test_interception_limit(void** state)
{
    (void)state;
    for (int c = 0; c < 2; c++) {
        ms_capture_def d = ms_capture_def_default();
        d.config = (ms_capture_config)c;
        d.contact = 1.1;
        d.vm_over_v0 = 1e-6;
        double rc;
        assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_OK);
        // magnetic part O(Vm/V0) = 1e-6 (times a slope < pi)
        ASSERT_ABS(rc, 1.1 - 1 / 1.1, 5e-6);
    }
}

// The start distance (default >= 50 a) does not matter: four times further changes Rc by
// less than 1e-7 (the stream-function mapping leaves O((Vm/V0)/L^5)).
static void test_start_distance(void** state)
{
    (void)state;
    for (int c = 0; c < 2; c++)
        for (int k = 0; k < 3; k++) {
            double vm = k == 0 ? 0.01 : k == 1 ? 1.0 : 1e3;
            ms_capture_def d = ms_capture_def_default();
            d.config = (ms_capture_config)c;
            d.K = 0.5;
            d.vm_over_v0 = vm;
            double r1, r2;
            ms_capture_info i1;
            assert_int_equal(ms_capture_radius(&d, &r1, &i1), MS_OK);
            assert_true(i1.start >= 50);
            d.start = 4 * i1.start;
            assert_int_equal(ms_capture_radius(&d, &r2, NULL), MS_OK);
            ASSERT_REL(r2, r1, 1e-7);
        }
}

// One band, Rc/a growing with Vm/V0 over eight decades; a finer scan finds the same band.
static void test_monotone_single_band(void** state)
{
    (void)state;
    for (int c = 0; c < 2; c++) {
        double prev = 0;
        for (double vm = 1e-3; vm < 2e5; vm *= 10) {
            double rc = rc_of((ms_capture_config)c, 1.0, vm, NULL);
            assert_true(rc > prev);
            prev = rc;
        }
        ms_capture_def d = ms_capture_def_default();
        d.config = (ms_capture_config)c;
        d.vm_over_v0 = 3.0;
        d.scan = 512;
        double fine, coarse;
        ms_capture_info info;
        assert_int_equal(ms_capture_radius(&d, &fine, &info), MS_OK);
        assert_int_equal(info.bands, 1);
        coarse = rc_of((ms_capture_config)c, 1.0, 3.0, NULL);
        ASSERT_REL(fine, coarse, 1e-8);
    }
}

static void test_bad_input(void** state)
{
    (void)state;
    double rc;
    ms_capture_def d = ms_capture_def_default();
    d.K = 0;
    assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_ERR_INPUT);
    d.K = 1.5;
    assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_ERR_INPUT);
    assert_non_null(strstr(ms_last_error(), "saturated wire"));
    d = ms_capture_def_default();
    d.vm_over_v0 = 0;
    assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_ERR_INPUT);
    d.vm_over_v0 = NAN;
    assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_ERR_INPUT);
    d = ms_capture_def_default();
    d.contact = 0.5;
    assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_ERR_INPUT);
    d = ms_capture_def_default();
    d.law = 3;
    assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_ERR_INPUT);
    d.law = 1;
    d.hs = 0;
    assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_ERR_INPUT);
    d = ms_capture_def_default();
    d.config = (ms_capture_config)7;
    assert_int_equal(ms_capture_radius(&d, &rc, NULL), MS_ERR_INPUT);
    assert_int_equal(ms_capture_radius(NULL, &rc, NULL), MS_ERR_INPUT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_velocity_dem_path),
        cmocka_unit_test(test_flow_and_drag_fluid_module),
        cmocka_unit_test(test_from_physical),
        cmocka_unit_test(test_small_vm_limit),
        cmocka_unit_test(test_large_vm_limit),
        cmocka_unit_test(test_saturated_particle_large_vm),
        cmocka_unit_test(test_interception_limit),
        cmocka_unit_test(test_start_distance),
        cmocka_unit_test(test_monotone_single_band),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
