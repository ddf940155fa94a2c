// Capture radius of a single saturated wire in the dilute limit (docs/models.md "Capture theory (single-wire HGMS)"; the
// derivations and results are in docs/validation.md, "Single-wire capture radius").
//
// Model (Watson 1973): no contacts, no interactions between particles, no particle inertia,
// Stokes drag, inviscid potential flow around the wire, the analytic saturated wire. Units:
// lengths in the wire radius a, velocities in the free-stream speed V0, time in a/V0.
// Wire along z through the origin, applied field H0 along +x, flow direction e = exp(i alpha):
// alpha = 0 longitudinal (flow along the field), alpha = pi/2 transverse. Complex notation
// z = x + i y, and for a plane vector field w the complex number w_x - i w_y.
//
//   field   (src/field/analytic.c, Kc = K = Ms/(2 H0))   h = H/H0:   g = h_x - i h_y = 1 + K/z^2
//   flow    (src/fluid/analytic.c, cylinder-potential)              u_x - i u_y = conj(e) - e/z^2
//   force   (src/magnetic/force.c)  F = mu_f (m . grad) H,  m = V chi_eff H0 s(|h|) h, with
//           s = 1 (linear), min(1, hs/|h|) (hard saturation), or for Froehlich-Kennelly (the law
//           of the internal field x = |h| - M/3, src/magnetic/dipole.c) s = M/(chi_eff |h|) with
//           M = chi x/(1 + c x), c x^2 + (1 + chi/3 - c |h|) x - |h| = 0, c = chi/(hs chi_eff)
//           (all in units of H0), hs = Ms_particle/(chi_eff H0), V = 4/3 pi b^3
//   drag    F_d = 6 pi eta b (u - v)  ->  v = u + F/(6 pi eta b)
// For a curl- and divergence-free plane field, (h . grad) h has the complex form conj(g) g', so
//   F/(6 pi eta b) = [mu_f V chi_eff H0^2 / (6 pi eta b a)] s (h . grad') h
//                  = (Vm / (2K)) s conj(g) g',   Vm = 2 mu_f chi_eff Ms H0 b^2 / (9 eta a),
// and with g' = -2K/z^3:  v_m,x - i v_m,y = -(Vm/V0) s conj(g) / z^3  (no division by K).
// For a linear particle this is Watson's v_r = -Vm (cos 2t / r^3 + K / r^5), v_t = -Vm sin 2t / r^3.
//
// Trajectories start at along-flow distance L upstream with offset p across the flow and end
//   - captured: r <= contact (within 1e-12 a);
//   - passed:   along-flow coordinate beyond S_exit, where 1 - 1/S^2 - (Vm/V0)(1 + K/S^2)/S^3 = 1/2:
//               there the along-flow velocity is >= 1/2 everywhere (the flow's is >= 1 - 1/r^2,
//               |v_m| <= (Vm/V0)(1 + K/r^2)/r^3 because s <= 1), so the particle cannot come back;
//   - undecided: after a long time (a particle sitting on a separatrix near a saddle point);
//               counted as not captured.
// The limiting trajectory touches the wire tangentially at small Vm/V0, so a crossing between
// two accepted steps is looked for in the cubic Hermite interpolant of the distance (trajectory()).
//
// The far-upstream offset p_inf of a start point is the value of the stream function of the
// flow plus the far field of the magnetic velocity, which is itself a potential flow of complex
// potential (Vm/V0) s_inf / (2 z^2):  p_inf = Im(conj(e) z + e/z + (Vm/V0) s / (2 z^2)).
// What the start distance still misses is O((Vm/V0)/L^5); the default L >= 50 makes it negligible.
#include <complex.h>
#include <math.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>

#include "magsep/verify.h"

#define CAP_PI 3.14159265358979323846
#define CAP_MU0 (4.0e-7 * CAP_PI)

enum { TRAJ_PASSED = 0, TRAJ_CAPTURED = 1, TRAJ_UNDECIDED = 2, TRAJ_FAILED = 3 };

ms_capture_def ms_capture_def_default(void)
{
    ms_capture_def d;
    memset(&d, 0, sizeof d);
    d.config = MS_CAPTURE_LONGITUDINAL;
    d.K = 1.0;
    d.vm_over_v0 = 1.0;
    d.law = 0;
    d.hs = INFINITY;
    d.contact = 1.0;
    d.start = 0.0;
    d.rtol = 1e-9;
    d.scan = 64;
    return d;
}

typedef struct cap_sys {
    double complex e; // flow direction
    double vm, K, hs, chi, chi_eff;
    int law;
} cap_sys;

static double sat_factor(const cap_sys* c, double h)
{
    if (c->law == 1) return h > c->hs ? c->hs / h : 1.0;
    if (c->law == 2) {
        if (!(h > 0.0)) return 1.0;
        const double cc = c->chi / (c->hs * c->chi_eff), b = 1.0 + c->chi / 3.0 - cc * h, q = sqrt(b * b + 4.0 * cc * h);
        const double x = b >= 0.0 ? 2.0 * h / (b + q) : (q - b) / (2.0 * cc);
        return c->chi * x / (1.0 + cc * x) / (c->chi_eff * h);
    }
    return 1.0;
}

// u_x - i u_y of the total particle velocity at z.
static double complex vel(const cap_sys* c, double complex z)
{
    double complex iz2 = 1.0 / (z * z);
    double complex g = 1.0 + c->K * iz2;
    double complex flow = conj(c->e) - c->e * iz2;
    double complex mag = -c->vm * sat_factor(c, cabs(g)) * conj(g) * iz2 / z;
    return flow + mag;
}

static int rhs(double t, const double y[], double f[], void* p)
{
    (void)t;
    double complex w = vel((const cap_sys*)p, y[0] + I * y[1]);
    f[0] = creal(w);
    f[1] = -cimag(w);
    return GSL_SUCCESS;
}

static cap_sys make_sys(const ms_capture_def* d)
{
    cap_sys c;
    c.e = d->config == MS_CAPTURE_TRANSVERSE ? I : 1.0;
    c.vm = d->vm_over_v0;
    c.K = d->K;
    c.law = d->law;
    c.hs = d->hs > 0 ? d->hs : INFINITY;
    c.chi = d->chi;
    c.chi_eff = 3.0 * d->chi / (3.0 + d->chi);
    if (!(c.hs < INFINITY)) c.law = 0;
    return c;
}

void ms_capture_velocity(const ms_capture_def* d, const double x[2], double v[2])
{
    cap_sys c = make_sys(d);
    double complex w = vel(&c, x[0] + I * x[1]);
    v[0] = creal(w);
    v[1] = -cimag(w);
}

double ms_capture_large_coefficient(void) { return 0.75 * sqrt(3.0); }

double ms_capture_small_slope(ms_capture_config cfg, double K, double* phi_deg)
{
    // Thin-layer limit: psi(phi) = p_inf - (Vm/V0) F(phi), F = integral from the front stagnation
    // point of (cos 2 theta + K) (minus the surface radial magnetic velocity over Vm). Captured iff
    // psi reaches 0, i.e. p_inf <= (Vm/V0) max F.
    double slope, phi;
    if (cfg == MS_CAPTURE_TRANSVERSE) {
        // theta = phi - pi/2: F = K phi - sin(2 phi)/2, largest at phi = pi - acos(K)/2.
        phi = CAP_PI - 0.5 * acos(K);
        slope = K * phi - 0.5 * sin(2.0 * phi);
    } else {
        // theta = pi - phi: F = K phi + sin(2 phi)/2, local maximum at phi = acos(-K)/2, or pi.
        double p1 = 0.5 * acos(-K), f1 = K * p1 + 0.5 * sin(2.0 * p1), f2 = K * CAP_PI;
        if (f1 >= f2) { phi = p1; slope = f1; }
        else { phi = CAP_PI; slope = f2; }
    }
    if (phi_deg) *phi_deg = phi * 180.0 / CAP_PI;
    return slope;
}

typedef struct cap_run {
    cap_sys sys;
    double rc, L, S_exit, tmax;
    int64_t max_steps;
    gsl_odeiv2_system ode;
    gsl_odeiv2_step* step;
    gsl_odeiv2_control* con;
    gsl_odeiv2_evolve* ev;
    ms_capture_info info;
} cap_run;

static double complex start_point(const cap_run* R, double p) { return R->sys.e * (-R->L + I * p); }

static double p_inf(const cap_run* R, double p)
{
    double complex z = start_point(R, p);
    double complex g = 1.0 + R->sys.K / (z * z);
    double complex W = conj(R->sys.e) * z + R->sys.e / z + R->sys.vm * sat_factor(&R->sys, cabs(g)) / (2.0 * z * z);
    return cimag(W);
}

// Smallest value over s in [0, 1] of the cubic Hermite interpolant of the distance to the
// capture circle over one step (values d0, d1, time derivatives r0, r1 times the step h);
// *at: where it is reached.
static double hermite_min(double d0, double r0, double d1, double r1, double h, double* at)
{
    double best = d1, sb = 1.0;
    if (d0 < best) { best = d0; sb = 0.0; }
    // H'(s) = A s^2 + B s + C
    double A = 6 * d0 + 3 * h * r0 - 6 * d1 + 3 * h * r1, B = -6 * d0 - 4 * h * r0 + 6 * d1 - 2 * h * r1, C = h * r0;
    double roots[2];
    int nr = 0;
    if (fabs(A) > 1e-300) {
        double disc = B * B - 4 * A * C;
        if (disc >= 0) {
            double q = -0.5 * (B + copysign(sqrt(disc), B));
            roots[nr++] = q / A;
            if (q != 0) roots[nr++] = C / q;
        }
    } else if (fabs(B) > 1e-300) roots[nr++] = -C / B;
    for (int k = 0; k < nr; k++) {
        double t = roots[k];
        if (!(t > 0 && t < 1)) continue;
        double t2 = t * t, t3 = t2 * t;
        double v = (2 * t3 - 3 * t2 + 1) * d0 + (t3 - 2 * t2 + t) * h * r0 + (-2 * t3 + 3 * t2) * d1 + (t3 - t2) * h * r1;
        if (v < best) { best = v; sb = t; }
    }
    *at = sb;
    return best;
}

// Rate of change of r at z: (z . v)/|z|.
static double radial_rate(const cap_sys* c, double complex z)
{
    double complex w = conj(vel(c, z)); // v_x + i v_y
    return creal(conj(z) * w) / cabs(z);
}

// One trajectory from offset p; *phi: landing angle from the front stagnation point (captured).
// A step moves the particle by at most max(delta/2, 0.05) (delta = distance to the capture
// circle); a crossing inside a step is found from the cubic Hermite interpolant of delta(t),
// which is accurate to O(h^4) on these smooth trajectories (a grazing trajectory cannot slip
// through the circle between two accepted steps).
static int trajectory(cap_run* R, double p, double* phi)
{
    const double eps_cap = 1e-12 * R->rc;
    double complex z0 = start_point(R, p);
    double y[2] = {creal(z0), cimag(z0)};
    double t = 0.0, h = 1e-2;
    gsl_odeiv2_evolve_reset(R->ev);
    R->info.trajectories++;
    const double complex ce = conj(R->sys.e);
    double complex z = z0;
    double delta = cabs(z) - R->rc, rate = radial_rate(&R->sys, z);
    for (int64_t n = 0;; n++) {
        if (delta <= eps_cap) {
            if (phi) *phi = fabs(carg(-ce * z)) * 180.0 / CAP_PI;
            return TRAJ_CAPTURED;
        }
        if (creal(ce * z) > R->S_exit) return TRAJ_PASSED;
        if (t > R->tmax || n >= R->max_steps) { R->info.undecided++; return TRAJ_UNDECIDED; }
        double speed = cabs(vel(&R->sys, z));
        double hcap = speed > 0 ? fmax(0.5 * delta, 0.05) / speed : 1.0;
        double t0 = t;
        int st = gsl_odeiv2_evolve_apply(R->ev, R->con, R->step, &R->ode, &t, t + hcap, &h, y);
        if (st != GSL_SUCCESS || !isfinite(y[0]) || !isfinite(y[1])) return TRAJ_FAILED;
        R->info.steps++;
        double complex z1 = y[0] + I * y[1];
        double delta1 = cabs(z1) - R->rc, rate1 = delta1 > eps_cap ? radial_rate(&R->sys, z1) : 0.0;
        if (delta1 > eps_cap) {
            double at;
            double dmin = hermite_min(delta, rate, delta1, rate1, t - t0, &at);
            if (dmin <= eps_cap) { // dipped through the circle inside the step
                if (phi) *phi = fabs(carg(-ce * (z + at * (z1 - z)))) * 180.0 / CAP_PI;
                return TRAJ_CAPTURED;
            }
        }
        z = z1;
        delta = delta1;
        rate = rate1;
    }
}

// Bisect the offset between lo (outcome olo) and hi (the other outcome) to the tolerance.
static int bisect(cap_run* R, double lo, int olo, double hi, double tol, double* edge, double* phi_in)
{
    double phi_c = NAN;
    for (int it = 0; it < 200 && hi - lo > tol; it++) {
        double mid = 0.5 * (lo + hi), ph = NAN;
        int o = trajectory(R, mid, &ph);
        if (o == TRAJ_FAILED) return -1;
        int cap = o == TRAJ_CAPTURED;
        if (cap) phi_c = ph;
        if (cap == (olo == TRAJ_CAPTURED)) lo = mid;
        else hi = mid;
    }
    *edge = 0.5 * (lo + hi);
    if (phi_in) *phi_in = phi_c;
    return 0;
}

// Smallest S >= 2 with 1 - 1/S^2 - vm (1 + K/S^2)/S^3 >= 1/2 (the left side grows with S).
static double exit_distance(double vm, double K)
{
    double lo = 2.0, hi = 2.0;
#define EXIT_LHS(S) (1.0 - 1.0 / ((S) * (S)) - vm * (1.0 + K / ((S) * (S))) / ((S) * (S) * (S)))
    if (EXIT_LHS(lo) >= 0.5) return lo;
    while (EXIT_LHS(hi) < 0.5) hi *= 2.0;
    for (int i = 0; i < 100; i++) {
        double m = 0.5 * (lo + hi);
        if (EXIT_LHS(m) >= 0.5) hi = m;
        else lo = m;
    }
#undef EXIT_LHS
    return hi;
}

static ms_status check_def(const ms_capture_def* d)
{
    if (!d) return ms_error(MS_ERR_INPUT, "capture: definition is NULL");
    if (d->config != MS_CAPTURE_LONGITUDINAL && d->config != MS_CAPTURE_TRANSVERSE)
        return ms_error(MS_ERR_INPUT, "capture: unknown configuration %d", (int)d->config);
    if (!(d->K > 0 && d->K <= 1))
        return ms_error(MS_ERR_INPUT, "capture: K = Ms/(2 H0) must be in (0, 1] for a saturated wire, got %g", d->K);
    if (!(d->vm_over_v0 > 0) || !isfinite(d->vm_over_v0))
        return ms_error(MS_ERR_INPUT, "capture: Vm/V0 must be > 0 and finite, got %g", d->vm_over_v0);
    if (d->vm_over_v0 < 1e-6 || d->vm_over_v0 > 1e8)
        return ms_error(MS_ERR_INPUT, "capture: Vm/V0 = %g is outside the supported range 1e-6 .. 1e8", d->vm_over_v0);
    if (d->law < 0 || d->law > 2)
        return ms_error(MS_ERR_INPUT, "capture: law must be 0 (linear), 1 (saturating) or 2 (Froehlich-Kennelly), got %d", d->law);
    if (d->law != 0 && !(d->hs > 0))
        return ms_error(MS_ERR_INPUT, "capture: hs = Ms/(chi_eff H0) must be > 0 for a saturating law, got %g", d->hs);
    if (d->law == 2 && d->hs < INFINITY && !(d->chi > 0 && isfinite(d->chi)))
        return ms_error(MS_ERR_INPUT, "capture: the Froehlich-Kennelly law needs the particle's susceptibility chi > 0, got %g",
                        d->chi);
    if (!(d->contact >= 1.0) || !isfinite(d->contact))
        return ms_error(MS_ERR_INPUT, "capture: contact must be >= 1 (wire radii), got %g", d->contact);
    if (!(d->start >= 0) || !isfinite(d->start))
        return ms_error(MS_ERR_INPUT, "capture: start must be >= 0 (0 = automatic), got %g", d->start);
    if (!(d->rtol > 0 && d->rtol < 0.1)) return ms_error(MS_ERR_INPUT, "capture: rtol must be in (0, 0.1), got %g", d->rtol);
    if (d->scan < 8 || d->scan > 4096) return ms_error(MS_ERR_INPUT, "capture: scan must be in 8 .. 4096, got %d", d->scan);
    return MS_OK;
}

// Scan the offsets pk[0..N] (pk[0] stands for the neighbourhood of the symmetry line), widening
// the range until its top is not captured, then bisect every change of outcome.
static ms_status scan_and_bisect(cap_run* R, const ms_capture_def* d, double P, int* out, double* pk, double* land,
                                 double* rc_out)
{
    const int N = d->scan;
    const ms_status fail = MS_ERR_NOT_CONVERGED;
    for (int grow = 0;; grow++) {
        pk[0] = 1e-4 * P / N;
        for (int k = 0; k <= N; k++) {
            if (k > 0) pk[k] = P * k / N;
            land[k] = NAN;
            out[k] = trajectory(R, pk[k], &land[k]);
            if (out[k] == TRAJ_FAILED) return ms_error(fail, "capture: the ODE integrator failed");
        }
        if (out[N] != TRAJ_CAPTURED && out[N - 1] != TRAJ_CAPTURED) break;
        if (grow >= 12) return ms_error(fail, "capture: the captured band does not end (Vm/V0 = %g)", d->vm_over_v0);
        P *= 2.0;
        if (d->start <= 0) R->L = fmax(R->L, 20.0 * P);
    }
    double rc = 0, tol = d->rtol * P, phi_edge = NAN;
    int bands = 0;
    for (int k = 0; k <= N; k++) {
        int cap = out[k] == TRAJ_CAPTURED;
        int prev = k > 0 && out[k - 1] == TRAJ_CAPTURED;
        if (cap == prev) continue;
        if (cap) bands++;
        if (cap && k == 0) continue; // the band holds the symmetry line: its lower edge is p_inf = 0
        double e, ph;
        if (bisect(R, pk[k - 1], out[k - 1], pk[k], tol, &e, &ph) != 0) return ms_error(fail, "capture: the ODE integrator failed");
        if (cap) rc -= p_inf(R, e); // lower edge of a band
        else { // upper edge: where the limiting particle lands
            rc += p_inf(R, e);
            phi_edge = isnan(ph) ? land[k - 1] : ph;
        }
    }
    if (bands == 0) return ms_error(fail, "capture: no captured band found (Vm/V0 = %g); try a larger scan", d->vm_over_v0);
    R->info.bands = bands;
    R->info.phi_edge_deg = phi_edge;
    *rc_out = rc;
    return MS_OK;
}

ms_status ms_capture_radius(const ms_capture_def* d, double* rc_over_a, ms_capture_info* info)
{
    if (info) memset(info, 0, sizeof *info);
    MS_TRY(check_def(d));
    if (!rc_over_a) return ms_error(MS_ERR_INPUT, "capture: rc_over_a is NULL");
    *rc_over_a = NAN;
    cap_run R;
    memset(&R, 0, sizeof R);
    R.sys = make_sys(d);
    R.rc = d->contact;
    const double vm = d->vm_over_v0;

    // First guess of the band: the smaller of the two asymptotes (each overestimates the other
    // end), plus what a finite contact radius intercepts of the plain flow (psi at r = contact).
    double slope = ms_capture_small_slope(d->config, d->K, NULL);
    double guess = fmin(slope * vm, ms_capture_large_coefficient() * cbrt(vm)) + (R.rc - 1.0 / R.rc);
    double P = 2.0 * guess;
    R.S_exit = exit_distance(vm, d->K) + R.rc;
    R.L = d->start > 0 ? d->start : fmax(50.0, fmax(20.0 * R.S_exit, 20.0 * P));
    R.tmax = 1e3 * (R.L + R.S_exit) + 1e4;
    R.max_steps = 20000000;
    R.ode = (gsl_odeiv2_system){rhs, NULL, 2, &R.sys};
    // Tolerances: positions are O(1 .. L) in wire radii; 1e-11 relative keeps the edges' error
    // far below rtol (checked in tests/unit/test_capture.c by tightening them).
    R.step = gsl_odeiv2_step_alloc(gsl_odeiv2_step_rk8pd, 2);
    R.con = gsl_odeiv2_control_standard_new(1e-13, 1e-11, 1.0, 0.0);
    R.ev = gsl_odeiv2_evolve_alloc(2);
    const size_t n = (size_t)d->scan + 1;
    int* out = ms_alloc(n * sizeof *out);
    double* pk = ms_alloc(n * sizeof *pk);
    double* land = ms_alloc(n * sizeof *land);
    ms_status st;
    if (!R.step || !R.con || !R.ev || !out || !pk || !land) st = ms_error(MS_ERR_NOMEM, "capture: out of memory");
    else {
        gsl_error_handler_t* old = gsl_set_error_handler_off();
        st = scan_and_bisect(&R, d, P, out, pk, land, rc_over_a);
        gsl_set_error_handler(old);
    }
    R.info.start = R.L;
    R.info.exit = R.S_exit;
    ms_free(land, n * sizeof *land);
    ms_free(pk, n * sizeof *pk);
    ms_free(out, n * sizeof *out);
    if (R.ev) gsl_odeiv2_evolve_free(R.ev);
    if (R.con) gsl_odeiv2_control_free(R.con);
    if (R.step) gsl_odeiv2_step_free(R.step);
    if (info) *info = R.info;
    return st;
}

ms_status ms_capture_from_physical(const ms_capture_physical* p, ms_capture_def* d, ms_capture_scales* s)
{
    if (!p || !d) return ms_error(MS_ERR_INPUT, "capture: NULL argument");
#define POS(v, name) \
    if (!((v) > 0) || !isfinite(v)) return ms_error(MS_ERR_INPUT, "capture: %s must be > 0 and finite, got %g", name, (double)(v))
    POS(p->wire_radius, "wire_radius (m)");
    POS(p->wire_Ms, "wire_Ms (A/m)");
    POS(p->H0, "H0 (A/m)");
    POS(p->particle_radius, "particle_radius (m)");
    POS(p->chi, "chi");
    POS(p->viscosity, "viscosity (Pa s)");
    POS(p->U0, "U0 (m/s)");
#undef POS
    if (p->config != MS_CAPTURE_LONGITUDINAL && p->config != MS_CAPTURE_TRANSVERSE)
        return ms_error(MS_ERR_INPUT, "capture: unknown configuration %d", (int)p->config);
    if (p->law < 0 || p->law > 2) return ms_error(MS_ERR_INPUT, "capture: unknown magnetisation law %d", p->law);
    if (isnan(p->particle_Ms) || isnan(p->mu_f) || p->mu_f < 0 || !isfinite(p->mu_f))
        return ms_error(MS_ERR_INPUT, "capture: particle_Ms and mu_f must be numbers (mu_f >= 0, 0 = mu0)");
    if (!(p->particle_density >= 0) || !(p->fluid_density >= 0))
        return ms_error(MS_ERR_INPUT, "capture: densities must be >= 0 (0 = not given)");
    double K = p->wire_Ms / (2.0 * p->H0);
    if (K > 1.0)
        return ms_error(MS_ERR_INPUT, "capture: the wire is not saturated: H0 = %g A/m < Ms/2 = %g A/m (the classic theory "
                        "needs K = Ms/(2 H0) <= 1)", p->H0, 0.5 * p->wire_Ms);
    const double mu_f = p->mu_f > 0 ? p->mu_f : CAP_MU0;
    const double a = p->wire_radius, b = p->particle_radius, eta = p->viscosity;
    const double chi_eff = 3.0 * p->chi / (3.0 + p->chi);
    const double Vm = 2.0 * mu_f * chi_eff * p->wire_Ms * p->H0 * b * b / (9.0 * eta * a);
    *d = ms_capture_def_default();
    d->config = p->config;
    d->K = K;
    d->vm_over_v0 = Vm / p->U0;
    d->law = p->law;
    d->chi = p->chi;
    d->hs = (p->law != 0 && p->particle_Ms > 0 && isfinite(p->particle_Ms)) ? p->particle_Ms / (chi_eff * p->H0) : INFINITY;
    if (!(d->hs < INFINITY)) d->law = 0;
    if (s) {
        memset(s, 0, sizeof *s);
        s->Vm = Vm;
        s->chi_eff = chi_eff;
        s->contact = (a + b) / a;
        s->time_scale = a / p->U0;
        if (p->particle_density > 0) s->stokes = 2.0 * p->particle_density * b * b * p->U0 / (9.0 * eta * a);
        if (p->fluid_density > 0) {
            s->re_wire = p->fluid_density * p->U0 * 2.0 * a / eta;
            s->re_particle = p->fluid_density * p->U0 * 2.0 * b / eta;
        }
    }
    return MS_OK;
}
