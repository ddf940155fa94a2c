// Hertz-Mindlin (no-slip) contact forces, docs/models.md "Hertz-Mindlin contact" [Chung & Ooi 2011; Thornton 2013]:
//   F_n = (4/3) E* sqrt(R*) dn^(3/2) + 2 sqrt(5/6) |beta| sqrt(S_n m*) v_n,   S_n = 2 E* sqrt(R* dn)
//   F_t = -S_t xi - 2 sqrt(5/6) |beta| sqrt(S_t m*) v_t,  S_t = 8 G* sqrt(R* dn),  |F_t| <= mu |F_n|
//   beta = ln e / sqrt(ln^2 e + pi^2); xi = tangential spring, rotated into the tangent plane.
// Forces are computed once per pair (half list) into per-pair slots, then gathered per particle
// in a fixed order, so the result is bitwise independent of the number of threads.
#include <math.h>
#include <string.h>

#include "dem/world.h"

static inline double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static inline void cross3(const double* a, const double* b, double* c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/// One contact: i at xi (radius ri), j at xj (ri for a wall: R* = ri, m* = mi).
/// n: unit normal from i towards j (towards the contact); dn > 0 overlap; vrel = contact-point
/// velocity of i relative to j. Updates the spring xi[3]; returns force on i and u = n x F_t.
/// sqrt(S m*) is evaluated as sqrt(2 E*) sqrt(sqrt(R* dn) m*), sharing one square root between
/// the normal and the tangential damping.
static inline __attribute__((always_inline)) void hertz_mindlin(const dem_pair_coef* c, double rstar, double mstar,
                                                                 double dn, const double n[3], const double vrel[3],
                                                                 double dt, double xi[3], double F[3], double u[3],
                                                                 double* fn_mag)
{
    double vn = dot3(vrel, n);
    double vt0 = vrel[0] - vn * n[0], vt1 = vrel[1] - vn * n[1], vt2 = vrel[2] - vn * n[2];
    double sr = sqrt(rstar * dn);
    double q = sqrt(sr * mstar);
    double fn = (4.0 / 3.0) * c->estar * sr * dn + c->cn * q * vn;
    // rotate the spring into the current tangent plane, keeping its length
    double x0 = xi[0], x1 = xi[1], x2 = xi[2];
    double xn = x0 * n[0] + x1 * n[1] + x2 * n[2];
    if (xn != 0.0) {
        double l0 = x0 * x0 + x1 * x1 + x2 * x2;
        x0 -= xn * n[0]; x1 -= xn * n[1]; x2 -= xn * n[2];
        double l1 = x0 * x0 + x1 * x1 + x2 * x2;
        if (l1 > 0.0) {
            double s = sqrt(l0 / l1);
            x0 *= s; x1 *= s; x2 *= s;
        }
    }
    x0 += vt0 * dt; x1 += vt1 * dt; x2 += vt2 * dt;
    double st = 8.0 * c->gstar * sr;
    double ct = c->ct * q;
    double f0 = -st * x0 - ct * vt0, f1 = -st * x1 - ct * vt1, f2 = -st * x2 - ct * vt2;
    double ftm2 = f0 * f0 + f1 * f1 + f2 * f2;
    double lim = c->mu * fabs(fn);
    if (ftm2 > lim * lim) { // gross sliding: cap the force, let the spring carry it alone
        double s = lim / sqrt(ftm2);
        f0 *= s; f1 *= s; f2 *= s;
        if (st > 0) { double is = -1.0 / st; x0 = f0 * is; x1 = f1 * is; x2 = f2 * is; }
    }
    xi[0] = x0; xi[1] = x1; xi[2] = x2;
    F[0] = -fn * n[0] + f0;
    F[1] = -fn * n[1] + f1;
    F[2] = -fn * n[2] + f2;
    u[0] = n[1] * f2 - n[2] * f1;
    u[1] = n[2] * f0 - n[0] * f2;
    u[2] = n[0] * f1 - n[1] * f0;
    *fn_mag = fabs(fn);
}

static inline void rolling_torque(double mu_r, double fn, double r, const double* w, double* tr)
{
    double l = sqrt(dot3(w, w));
    if (l <= 0.0 || mu_r <= 0.0) { tr[0] = tr[1] = tr[2] = 0.0; return; }
    double s = -mu_r * fn * r / l;
    tr[0] = s * w[0]; tr[1] = s * w[1]; tr[2] = s * w[2];
}

void dem_contact_pair_kernel(ms_world* w)
{
    dem_particles* p = &w->p;
    dem_pairs* P = &w->pairs;
    const size_t n = p->n;
    const double dt = w->def.dt;
    const int nmat = w->nmat;
    const double* restrict x = p->x; const double* restrict v = p->v; const double* restrict om = p->w;
    const double* restrict rad = p->radius; const double* restrict im = p->inv_mass;
    const int32_t* restrict mat = p->material;
    const int64_t* restrict start = P->start; const int64_t* restrict jj = P->j;
    double* restrict hist = P->hist; double* restrict fp = P->fpair; double* restrict up = P->upair;
    const dem_pair_coef* restrict coef = w->coef;
    uint8_t* restrict touch = P->touch;
    const bool roll = w->any_rolling;
    double* restrict rj = P->rpair_j;
    double* restrict f = p->f; double* restrict t = p->t;
    const bool pc = w->def.particle_contacts; // off: particles pass through each other (walls still act)
    size_t contacts = 0;
    double maxov = 0.0;
#pragma omp parallel for schedule(dynamic, 512) reduction(+ : contacts) reduction(max : maxov) if (DEM_PAR(w, n))
    for (size_t i = 0; i < n; i++) {
        MS_PAR_NOTE(DEM_PAIR_FORCES, i == 0);
        // the forces on i as the first member of its pairs are summed here, in row order
        double Fi0 = 0, Fi1 = 0, Fi2 = 0, Ui0 = 0, Ui1 = 0, Ui2 = 0, Ri0 = 0, Ri1 = 0, Ri2 = 0;
        for (int64_t k = start[i]; k < start[i + 1]; k++) {
            size_t j = (size_t)jj[k];
            double d[3] = {x[3 * j] - x[3 * i], x[3 * j + 1] - x[3 * i + 1], x[3 * j + 2] - x[3 * i + 2]};
            double dist2 = dot3(d, d);
            double rs = rad[i] + rad[j];
            double* F = &fp[3 * k];
            double* U = &up[3 * k];
            if (dist2 >= rs * rs || !pc) {
                if (touch[k]) { // contact just ended: clear the slots once
                    F[0] = F[1] = F[2] = 0.0; U[0] = U[1] = U[2] = 0.0;
                    hist[3 * k] = hist[3 * k + 1] = hist[3 * k + 2] = 0.0;
                    if (roll) { rj[3 * k] = rj[3 * k + 1] = rj[3 * k + 2] = 0.0; }
                    touch[k] = 0;
                }
                continue;
            }
            touch[k] = 1;
            double dist = sqrt(dist2);
            double idist = 1.0 / dist;
            double nv[3] = {d[0] * idist, d[1] * idist, d[2] * idist};
            double dn = rs - dist;
            double rmin = rad[i] < rad[j] ? rad[i] : rad[j];
            double ov = dn / rmin;
            if (ov > maxov) maxov = ov;
            contacts++;
            double rstar = rad[i] * rad[j] / rs;
            double mstar = 1.0 / (im[i] + im[j]);
            double wsum[3] = {rad[i] * om[3 * i] + rad[j] * om[3 * j], rad[i] * om[3 * i + 1] + rad[j] * om[3 * j + 1],
                              rad[i] * om[3 * i + 2] + rad[j] * om[3 * j + 2]};
            double wxn[3];
            cross3(wsum, nv, wxn);
            double vrel[3] = {v[3 * i] - v[3 * j] + wxn[0], v[3 * i + 1] - v[3 * j + 1] + wxn[1], v[3 * i + 2] - v[3 * j + 2] + wxn[2]};
            const dem_pair_coef* c = &coef[mat[i] * nmat + mat[j]];
            double fn;
            hertz_mindlin(c, rstar, mstar, dn, nv, vrel, dt, &hist[3 * k], F, U, &fn);
            Fi0 += F[0]; Fi1 += F[1]; Fi2 += F[2];
            Ui0 += U[0]; Ui1 += U[1]; Ui2 += U[2];
            if (roll) {
                double tr[3];
                rolling_torque(c->mu_roll, fn, rad[i], &om[3 * i], tr);
                Ri0 += tr[0]; Ri1 += tr[1]; Ri2 += tr[2];
                rolling_torque(c->mu_roll, fn, rad[j], &om[3 * j], &rj[3 * k]);
            }
        }
        f[3 * i] += Fi0; f[3 * i + 1] += Fi1; f[3 * i + 2] += Fi2;
        t[3 * i] += rad[i] * Ui0 + Ri0; t[3 * i + 1] += rad[i] * Ui1 + Ri1; t[3 * i + 2] += rad[i] * Ui2 + Ri2;
    }
    w->contacts_last = contacts;
    w->max_overlap_last = maxov;
}

// Gather pair forces and add wall contacts, per particle in a fixed order.
static void gather(ms_world* w, double* wall_maxov, size_t* wall_contacts)
{
    dem_particles* p = &w->p;
    dem_pairs* P = &w->pairs;
    dem_wall_pairs* W = &w->wpairs;
    const size_t n = p->n, m = p->n + p->ng;
    const double dt = w->def.dt;
    const int nmat = w->nmat;
    double* restrict f = p->f; double* restrict t = p->t;
    const double* restrict rad = p->radius;
    const double* restrict fp = P->fpair; const double* restrict up = P->upair;
    const int64_t* restrict ts = P->tstart; const int64_t* restrict tp = P->tpair;
    const int64_t* restrict wstart = W->start;
    const uint8_t* restrict touch = P->touch;
    const bool roll = w->any_rolling;
    const double* restrict rj = P->rpair_j;
    double maxov = 0.0;
    size_t wc = 0;
#pragma omp parallel for schedule(static) reduction(max : maxov) reduction(+ : wc) if (DEM_PAR(w, m))
    for (size_t i = 0; i < m; i++) {
        MS_PAR_NOTE(DEM_GATHER, i == 0);
        double F[3] = {0, 0, 0}, U[3] = {0, 0, 0}, R[3] = {0, 0, 0};
        // (the first-member sums were added by the pair kernel)
        for (int64_t q = ts[i]; q < ts[i + 1]; q++) {
            int64_t k = tp[q];
            if (!touch[k]) continue; // its slots are zero
            F[0] -= fp[3 * k]; F[1] -= fp[3 * k + 1]; F[2] -= fp[3 * k + 2];
            U[0] += up[3 * k]; U[1] += up[3 * k + 1]; U[2] += up[3 * k + 2];
            if (roll) { R[0] += rj[3 * k]; R[1] += rj[3 * k + 1]; R[2] += rj[3 * k + 2]; }
        }
        if (i < n) {
            const double* x = &p->x[3 * i];
            for (int64_t k = wstart[i]; k < wstart[i + 1]; k++) {
                const dem_wall* wl = &w->walls[W->wall[k]];
                double dist, nv[3];
                double* xi = &W->hist[3 * k];
                if (!dem_wall_distance(wl, x, &dist, nv) || dist >= rad[i]) {
                    xi[0] = xi[1] = xi[2] = 0.0;
                    continue;
                }
                double dn = rad[i] - dist;
                double ov = dn / rad[i];
                if (ov > maxov) maxov = ov;
                wc++;
                const double* om = &p->w[3 * i];
                double rw[3] = {rad[i] * om[0], rad[i] * om[1], rad[i] * om[2]}, wxn[3];
                cross3(rw, nv, wxn);
                double vrel[3] = {p->v[3 * i] + wxn[0], p->v[3 * i + 1] + wxn[1], p->v[3 * i + 2] + wxn[2]};
                const dem_pair_coef* c = &w->coef[p->material[i] * nmat + wl->material];
                double Fw[3], Uw[3], fn;
                hertz_mindlin(c, rad[i], p->mass[i], dn, nv, vrel, dt, xi, Fw, Uw, &fn);
                F[0] += Fw[0]; F[1] += Fw[1]; F[2] += Fw[2];
                U[0] += Uw[0]; U[1] += Uw[1]; U[2] += Uw[2];
                if (roll) {
                    double tr[3];
                    rolling_torque(c->mu_roll, fn, rad[i], om, tr);
                    R[0] += tr[0]; R[1] += tr[1]; R[2] += tr[2];
                }
            }
        }
        f[3 * i] += F[0]; f[3 * i + 1] += F[1]; f[3 * i + 2] += F[2];
        t[3 * i] += rad[i] * U[0] + R[0];
        t[3 * i + 1] += rad[i] * U[1] + R[1];
        t[3 * i + 2] += rad[i] * U[2] + R[2];
    }
    *wall_maxov = maxov;
    *wall_contacts = wc;
}

ms_status dem_forces(ms_world* w)
{
    if (w->ordered) return dem_ordered_forces(w); // distributed: per-particle sums in id order
    dem_particles* p = &w->p;
    const size_t n = p->n, m = p->n + p->ng;
    // apparent gravity (rho_p - rho_f) V g sets the force; torques start at zero; ghosts at zero
    const double g0 = w->def.gravity[0], g1 = w->def.gravity[1], g2 = w->def.gravity[2];
    const double vf = w->def.fluid_density * (4.0 / 3.0) * M_PI;
    {
        double* restrict f = p->f;
        double* restrict t = p->t;
        const double* restrict rad = p->radius;
        const double* restrict mass = p->mass;
#pragma omp parallel for schedule(static) if (DEM_PAR(w, n))
        for (size_t i = 0; i < n; i++) {
            MS_PAR_NOTE(DEM_GRAVITY, i == 0);
            double r = rad[i];
            double mapp = mass[i] - vf * r * r * r;
            f[3 * i] = mapp * g0; f[3 * i + 1] = mapp * g1; f[3 * i + 2] = mapp * g2;
            t[3 * i] = 0.0; t[3 * i + 1] = 0.0; t[3 * i + 2] = 0.0;
        }
        if (m > n) {
            memset(p->f + 3 * n, 0, sizeof(double) * 3 * (m - n));
            memset(p->t + 3 * n, 0, sizeof(double) * 3 * (m - n));
        }
    }
    for (int k = 0; k < w->nterms; k++) MS_TRY(w->terms[k].apply(w->terms[k].ctx, w, p->f, p->t));
    dem_contact_pair_kernel(w);
    double wmax;
    size_t wc;
    gather(w, &wmax, &wc);
    if (wmax > w->max_overlap_last) w->max_overlap_last = wmax;
    w->contacts_last += 0; // particle-particle only
    // fold ghost forces into their owners, in ghost order (deterministic)
    for (size_t gi = n; gi < m; gi++) {
        size_t s = (size_t)p->ghost_src[gi];
        for (int c = 0; c < 3; c++) { p->f[3 * s + c] += p->f[3 * gi + c]; p->t[3 * s + c] += p->t[3 * gi + c]; }
    }
    if (w->max_overlap_last > w->def.max_overlap)
        return ms_error(MS_ERR_BLOWUP,
                        "at t = %.6g s (step %lld) an overlap reached %.3g of a particle radius (limit %.3g): "
                        "the contacts are too soft for the forces or the time step is too large; "
                        "reduce numerics.dt (Rayleigh time %.3g s) or raise the Young's modulus",
                        w->time, (long long)w->step, w->max_overlap_last, w->def.max_overlap, ms_world_rayleigh_time(w));
    return MS_OK;
}

// ---------------------------------------------------------------------------------------------
// Ordered mode (ordered.c): each owned particle's contacts from its own side, over its full
// list in partner-id order, then its walls in wall order. The spring in w->oc.hist is i's
// own (directed) copy. Ghost rows get no forces: their owners compute them.
static void ordered_contacts(ms_world* w, double* wall_maxov, size_t* pcontacts, size_t* wcontacts)
{
    dem_particles* p = &w->p;
    dem_full_list* L = &w->oc;
    dem_wall_pairs* W = &w->wpairs;
    const size_t n = p->n;
    const double dt = w->def.dt;
    const int nmat = w->nmat;
    const double* restrict x = p->x; const double* restrict v = p->v; const double* restrict om = p->w;
    const double* restrict rad = p->radius; const double* restrict im = p->inv_mass;
    const int32_t* restrict mat = p->material;
    const bool roll = w->any_rolling;
    double* restrict f = p->f; double* restrict t = p->t;
    size_t contacts = 0, wc = 0;
    double maxov = 0.0, wmax = 0.0;
#pragma omp parallel for schedule(dynamic, 512) reduction(+ : contacts, wc) reduction(max : maxov, wmax) if (DEM_PAR(w, n))
    for (size_t i = 0; i < n; i++) {
        MS_PAR_NOTE(DEM_ORDERED_CONTACTS, i == 0);
        double F[3] = {0, 0, 0}, U[3] = {0, 0, 0}, R[3] = {0, 0, 0};
        for (int64_t k = L->start[i]; k < L->start[i + 1]; k++) {
            size_t j = (size_t)L->j[k];
            double* xi = &L->hist[3 * k];
            double d[3] = {x[3 * j] - x[3 * i], x[3 * j + 1] - x[3 * i + 1], x[3 * j + 2] - x[3 * i + 2]};
            double dist2 = dot3(d, d);
            double rs = rad[i] + rad[j];
            if (dist2 >= rs * rs || !w->def.particle_contacts) { xi[0] = xi[1] = xi[2] = 0.0; continue; }
            double dist = sqrt(dist2);
            double idist = 1.0 / dist;
            double nv[3] = {d[0] * idist, d[1] * idist, d[2] * idist};
            double dn = rs - dist;
            double rmin = rad[i] < rad[j] ? rad[i] : rad[j];
            double ov = dn / rmin;
            if (ov > maxov) maxov = ov;
            contacts++;
            double rstar = rad[i] * rad[j] / rs;
            double mstar = 1.0 / (im[i] + im[j]);
            double wsum[3] = {rad[i] * om[3 * i] + rad[j] * om[3 * j], rad[i] * om[3 * i + 1] + rad[j] * om[3 * j + 1],
                              rad[i] * om[3 * i + 2] + rad[j] * om[3 * j + 2]};
            double wxn[3];
            cross3(wsum, nv, wxn);
            double vrel[3] = {v[3 * i] - v[3 * j] + wxn[0], v[3 * i + 1] - v[3 * j + 1] + wxn[1], v[3 * i + 2] - v[3 * j + 2] + wxn[2]};
            const dem_pair_coef* c = &w->coef[mat[i] * nmat + mat[j]];
            double Fp[3], Up[3], fn;
            hertz_mindlin(c, rstar, mstar, dn, nv, vrel, dt, xi, Fp, Up, &fn);
            F[0] += Fp[0]; F[1] += Fp[1]; F[2] += Fp[2];
            U[0] += Up[0]; U[1] += Up[1]; U[2] += Up[2];
            if (roll) {
                double tr[3];
                rolling_torque(c->mu_roll, fn, rad[i], &om[3 * i], tr);
                R[0] += tr[0]; R[1] += tr[1]; R[2] += tr[2];
            }
        }
        for (int64_t k = W->start[i]; k < W->start[i + 1]; k++) {
            const dem_wall* wl = &w->walls[W->wall[k]];
            double dist, nv[3];
            double* xi = &W->hist[3 * k];
            if (!dem_wall_distance(wl, &x[3 * i], &dist, nv) || dist >= rad[i]) { xi[0] = xi[1] = xi[2] = 0.0; continue; }
            double dn = rad[i] - dist;
            double ov = dn / rad[i];
            if (ov > wmax) wmax = ov;
            wc++;
            const double* o = &om[3 * i];
            double rw[3] = {rad[i] * o[0], rad[i] * o[1], rad[i] * o[2]}, wxn[3];
            cross3(rw, nv, wxn);
            double vrel[3] = {v[3 * i] + wxn[0], v[3 * i + 1] + wxn[1], v[3 * i + 2] + wxn[2]};
            const dem_pair_coef* c = &w->coef[mat[i] * nmat + wl->material];
            double Fw[3], Uw[3], fn;
            hertz_mindlin(c, rad[i], p->mass[i], dn, nv, vrel, dt, xi, Fw, Uw, &fn);
            F[0] += Fw[0]; F[1] += Fw[1]; F[2] += Fw[2];
            U[0] += Uw[0]; U[1] += Uw[1]; U[2] += Uw[2];
            if (roll) {
                double tr[3];
                rolling_torque(c->mu_roll, fn, rad[i], o, tr);
                R[0] += tr[0]; R[1] += tr[1]; R[2] += tr[2];
            }
        }
        f[3 * i] += F[0]; f[3 * i + 1] += F[1]; f[3 * i + 2] += F[2];
        t[3 * i] += rad[i] * U[0] + R[0]; t[3 * i + 1] += rad[i] * U[1] + R[1]; t[3 * i + 2] += rad[i] * U[2] + R[2];
    }
    *wall_maxov = wmax > maxov ? wmax : maxov;
    *pcontacts = contacts;
    *wcontacts = wc;
}

ms_status dem_ordered_forces(ms_world* w)
{
    dem_particles* p = &w->p;
    const size_t n = p->n, m = p->n + p->ng;
    const double vf = w->def.fluid_density * (4.0 / 3.0) * M_PI;
    for (size_t i = 0; i < n; i++) {
        double r = p->radius[i];
        double mapp = p->mass[i] - vf * r * r * r;
        for (int c = 0; c < 3; c++) { p->f[3 * i + c] = mapp * w->def.gravity[c]; p->t[3 * i + c] = 0.0; }
    }
    if (m > n) {
        memset(p->f + 3 * n, 0, sizeof(double) * 3 * (m - n));
        memset(p->t + 3 * n, 0, sizeof(double) * 3 * (m - n));
    }
    for (int k = 0; k < w->nterms; k++) MS_TRY(w->terms[k].apply(w->terms[k].ctx, w, p->f, p->t));
    double maxov;
    size_t pc, wc;
    ordered_contacts(w, &maxov, &pc, &wc);
    w->contacts_last = pc;
    w->wall_contacts_last = wc;
    // the blow-up check is decided for all ranks together
    MS_TRY(dem_reduce(w, &maxov, 1, 1));
    w->max_overlap_last = maxov;
    if (maxov > w->def.max_overlap)
        return ms_error(MS_ERR_BLOWUP,
                        "at t = %.6g s (step %lld) an overlap reached %.3g of a particle radius (limit %.3g): "
                        "the contacts are too soft for the forces or the time step is too large; "
                        "reduce numerics.dt (Rayleigh time %.3g s) or raise the Young's modulus",
                        w->time, (long long)w->step, maxov, w->def.max_overlap, ms_world_rayleigh_time(w));
    return MS_OK;
}
