// The magnetic step of a distributed world (ordered mode, src/dem/ordered.c; docs/parallel.md).
//
// Same equations and the same models as mutual.c and force.c, evaluated so that the result
// does not depend on the rank layout:
//   - each owned magnetic particle i sums the dipole fields T_ij m_j and the pair forces of its
//     partners j (owned or ghost, from the world's full long-range list) in partner-id order,
//     from its own side (n = (x_j - x_i)/r); each pair is evaluated by both members;
//   - before every cycle the ghosts' input moments are refreshed from their owners (one
//     point-to-point exchange with the neighbouring ranks), and after the solve the final
//     moments once more, for the force pass;
//   - the cycle statistics (max relative change, change norm, max |m|, non-finite flag) are
//     reduced over all ranks, so every rank takes the same convergence decision.
// The max reductions are exact; the change norm (a sum) is only compared with its value of the
// cycle before, to detect divergence.
// Not distributed yet: the SELFCONSISTENT model (Anderson mixing needs global inner products)
// and the Anderson rescue of a diverging CYCLIC solve (such a step uses the fixed moments, as
// with magnetic.rescue = false).
#include <float.h>
#include <math.h>
#include <string.h>

#include "magnetic/magnetic_internal.h"


// Candidates: the magnetic partners of each owned magnetic particle, in the list's id order.
static ms_status topology(ms_magnetic* M)
{
    ms_world* w = M->w;
    const dem_particles* p = &w->p;
    const size_t n = p->n, m = p->n + p->ng;
    MS_TRY(mag_reserve_particles(M, n));
    MS_TRY(GROW(M->fstart, M->fstart_cap, n + 1));
    MS_TRY(GROW(M->acnt, M->acnt_cap, n + 1));
    if (3 * m + 3 > M->ocap) {
        size_t oc = M->ocap, nc = 3 * m + 3 + m + 64;
        double* a = ms_realloc(M->oma, sizeof(double) * oc, sizeof(double) * nc);
        if (!a) return ms_error(MS_ERR_NOMEM, "out of memory in the magnetic module");
        M->oma = a;
        double* b = ms_realloc(M->omb, sizeof(double) * oc, sizeof(double) * nc);
        if (!b) return ms_error(MS_ERR_NOMEM, "out of memory in the magnetic module");
        M->omb = b;
        M->ocap = nc;
    }
    for (size_t i = 0; i < n; i++) {
        const ms_material_def* mat = &w->materials[p->material[i]];
        M->magn[i] = mat->chi > 0.0;
        mag_law_from_material(mat, p->radius[i], &M->law[i]);
    }
    int64_t* fs = M->fstart;
    fs[0] = 0;
    const dem_full_list* L = &w->orr;
    const bool pairs = M->def.model != MS_INTERACT_NONE && w->range > 0 && L->start && L->n > 0;
    size_t e = 0;
    for (int pass = 0; pass < 2; pass++) {
        e = 0;
        for (size_t i = 0; i < n; i++) {
            if (pairs && M->magn[i])
                for (int64_t k = L->start[i]; k < L->start[i + 1]; k++) {
                    size_t j = (size_t)L->j[k];
                    if (!(w->materials[p->material[j]].chi > 0.0)) continue;
                    if (pass) M->cj[e] = (int32_t)j;
                    e++;
                }
            if (!pass) fs[i + 1] = (int64_t)e;
        }
        if (!pass) {
            MS_TRY(GROW(M->cj, M->cj_cap, e + 1));
            MS_TRY(GROW(M->aj, M->aj_cap, e + 1));
            MS_TRY(GROW(M->rec, M->rec_cap, e + 1));
        }
    }
    M->nent = e;
    M->nfar = 0;
    memset(M->acnt, 0, sizeof *M->acnt * (n + 1));
    M->builds_seen = w->builds;
    M->n_topo = n;
    M->ng_topo = p->ng;
    M->hist = 0;
    return MS_OK;
}

// Geometry of the interacting pairs of this step (as row_pass in mutual.c, from i's side).
static void geometry(ms_magnetic* M)
{
    const dem_particles* p = &M->w->p;
    const size_t n = p->n;
    const double* x = p->x;
    const double* rad = p->radius;
    const double cutoff = M->def.cutoff, taper = M->def.taper;
    const double cut0 = cutoff - taper, itaper = taper > 0.0 ? 1.0 / taper : 0.0;
#pragma omp parallel for schedule(dynamic, 256) if (n >= MAG_PAR_MIN)
    for (size_t i = 0; i < n; i++) {
        const int64_t e0 = M->fstart[i];
        int64_t a = e0;
        for (int64_t e = e0; e < M->fstart[i + 1]; e++) {
            const size_t j = (size_t)M->cj[e];
            double d0 = x[3 * j] - x[3 * i], d1 = x[3 * j + 1] - x[3 * i + 1], d2 = x[3 * j + 2] - x[3 * i + 2];
            double r2 = d0 * d0 + d1 * d1 + d2 * d2;
            double cut = cutoff * (rad[i] + rad[j]);
            if (!(r2 < cut * cut) || !(r2 > 0.0)) continue;
            double iq = 1.0 / sqrt(r2);
            double sw = 1.0;
            if (taper > 0.0) {
                double u = (r2 * iq / (rad[i] + rad[j]) - cut0) * itaper;
                u = 0.5 * (u + fabs(u));
                sw = 1.0 - u * u * (3.0 - 2.0 * u);
            }
            mag_rec* rr = &M->rec[a];
            rr->n[0] = d0 * iq; rr->n[1] = d1 * iq; rr->n[2] = d2 * iq;
            rr->c = sw * (MAG_INV_4PI * (iq * iq * iq));
            rr->q = iq;
            M->aj[a] = (int32_t)j;
            a++;
        }
        M->acnt[i] = (int32_t)(a - e0);
    }
}

// One cycle: ghosts of min refreshed, then h = H0 + sum_j T_ij m_j and mout = law(h) for every
// owned particle; q reduced over the ranks.
static ms_status cycle(ms_magnetic* M, double* min, double* mout, double* hout, double q[4])
{
    ms_world* w = M->w;
    const size_t n = w->p.n;
    MS_TRY(w->par_ops->ghost_vec3(w, min));
    double t0 = ms_wtime();
    const double floor = M->mom_floor;
    double q0 = 0.0, q1 = 0.0, q2 = 0.0, q3 = 0.0;
#pragma omp parallel for schedule(dynamic, 256) reduction(max : q0, q2, q3) reduction(+ : q1) if (n >= MAG_PAR_MIN)
    for (size_t i = 0; i < n; i++) {
        double* hi = &hout[3 * i];
        if (!M->magn[i]) {
            mout[3 * i] = mout[3 * i + 1] = mout[3 * i + 2] = 0.0;
            hi[0] = M->H0[3 * i]; hi[1] = M->H0[3 * i + 1]; hi[2] = M->H0[3 * i + 2];
            continue;
        }
        double h0 = 0.0, h1 = 0.0, h2 = 0.0;
        const int64_t e0 = M->fstart[i], e1 = e0 + M->acnt[i];
        for (int64_t e = e0; e < e1; e++) {
            const mag_rec* rr = &M->rec[e];
            const double* mo = &min[3 * (size_t)M->aj[e]];
            const double n0 = rr->n[0], n1 = rr->n[1], n2 = rr->n[2], c = rr->c;
            const double so = 3.0 * (n0 * mo[0] + n1 * mo[1] + n2 * mo[2]);
            h0 += c * (so * n0 - mo[0]);
            h1 += c * (so * n1 - mo[1]);
            h2 += c * (so * n2 - mo[2]);
        }
        hi[0] = M->H0[3 * i] + h0; hi[1] = M->H0[3 * i + 1] + h1; hi[2] = M->H0[3 * i + 2] + h2;
        double qi[4] = {0.0, 0.0, 0.0, 0.0};
        mag_finish_particle(&M->law[i], hi, &min[3 * i], &mout[3 * i], floor, qi);
        q0 = qi[0] > q0 ? qi[0] : q0;
        q1 += qi[1];
        q2 = qi[2] > q2 ? qi[2] : q2;
        q3 = qi[3] > q3 ? qi[3] : q3;
    }
    M->t.cycle += ms_wtime() - t0;
    M->t.cycle_passes++;
    double mx[3] = {q0, q2, q3};
    MS_TRY(w->par_ops->reduce(w, mx, 3, 1));
    MS_TRY(w->par_ops->reduce(w, &q1, 1, 0));
    q[0] = mx[0]; q[1] = q1; q[2] = mx[1]; q[3] = mx[2];
    return MS_OK;
}

static bool diverged_now(const ms_magnetic* M, const double q[4])
{
    double m0max = M->mom_floor * 1e12;
    return q[3] != 0.0 || (m0max > 0.0 && q[2] > 1e6 * m0max);
}

static ms_status solve(ms_magnetic* M)
{
    ms_world* w = M->w;
    dem_particles* p = &w->p;
    const size_t n = p->n;
    const ms_interaction_model model = M->def.model;
    double q[4] = {0, 0, 0, 0};
    int cycles = 0;
    const double* result = M->m0;
    const double* hres = M->H0;
    M->st.residual = 0.0;
    if (model == MS_INTERACT_MULTI) {
        memcpy(M->oma, M->m0, sizeof(double) * 3 * n);
        MS_TRY(cycle(M, M->oma, M->omb, M->h, q));
        cycles = 1;
        if (diverged_now(M, q))
            return ms_error(MS_ERR_NAN, "magnetic: the multi-dipole correction gave a non-finite moment at step %lld",
                            (long long)ms_world_step_count(w));
        result = M->omb; hres = M->h;
        M->st.residual = q[0];
    } else if (model == MS_INTERACT_CYCLIC) {
        const double t = ms_world_time(w);
        double s = 0.0;
        const bool ex = M->def.extrapolate && M->hist >= 2 && t > M->t_last && M->t_last > M->t_prev;
        if (ex) s = (t - M->t_last) / (M->t_last - M->t_prev);
        for (size_t i = 0; i < n; i++) {
            const double* mi = &p->moment[3 * i];
            double* xi = &M->oma[3 * i];
            if (!M->magn[i] || (mi[0] == 0.0 && mi[1] == 0.0 && mi[2] == 0.0))
                for (int c = 0; c < 3; c++) xi[c] = M->m0[3 * i + c];
            else if (ex) for (int c = 0; c < 3; c++) xi[c] = mi[c] + s * (mi[c] - M->mprev[3 * i + c]);
            else for (int c = 0; c < 3; c++) xi[c] = mi[c];
        }
        MS_TRY(cycle(M, M->oma, M->omb, M->h, q));
        cycles = 1;
        double last = -1.0;
        int grew = 0;
        int r = -1; // 0 converged, 1 max cycles, 2 diverged
        while (r < 0) {
            if (diverged_now(M, q)) { r = 2; break; }
            if (q[0] < M->def.tol) { r = 0; break; }
            double dn = sqrt(q[1]);
            grew = (last >= 0 && dn > last) ? grew + 1 : 0;
            last = dn;
            if (grew >= 3) { r = 2; break; }
            if (cycles >= M->def.max_cycles) { r = 1; break; }
            double* tmp = M->oma; M->oma = M->omb; M->omb = tmp;
            MS_TRY(cycle(M, M->oma, M->omb, M->h, q));
            cycles++;
        }
        M->st.residual = q[0];
        if (r == 0) { result = M->omb; hres = M->h; }
        else {
            M->st.nonconverged_steps++;
            if (r == 2) M->st.diverged_steps++;
            if (M->def.on_nonconvergence) {
                M->st.cycles = cycles;
                M->st.total_cycles += cycles;
                return ms_error(MS_ERR_NOT_CONVERGED, "magnetic: step %lld (t = %.6g s): the cyclic solve %s after %d cycles "
                                                      "(residual %.3g, tol %.3g)", (long long)ms_world_step_count(w),
                                ms_world_time(w), r == 2 ? "diverged" : "did not converge", cycles, q[0], M->def.tol);
            }
            if (r == 1) { result = M->omb; hres = M->h; }
            if (M->st.nonconverged_steps == 1 && w->rank == 0)
                ms_log(MS_LOG_WARN, "magnetic: step %lld: the cyclic solve %s (residual %.3g); %s", (long long)ms_world_step_count(w),
                       r == 2 ? "diverged" : "did not converge in max_cycles", q[0],
                       r == 2 ? "the fixed moments law(H0) are used (no Anderson rescue under MPI)" : "the last iterate is used");
        }
    }
    if (M->def.extrapolate && model == MS_INTERACT_CYCLIC) memcpy(M->mprev, p->moment, sizeof(double) * 3 * n);
    if (n) {
        memcpy(p->moment, result, sizeof(double) * 3 * n);
        memcpy(p->hloc, hres, sizeof(double) * 3 * n);
    }
    M->t_prev = M->t_last;
    M->t_last = ms_world_time(w);
    M->hist++;
    M->st.cycles = cycles;
    M->st.total_cycles += cycles;
    return MS_OK;
}

// Forces: applied-field force plus the pair forces on i from its partners, in id order.
static void forces(ms_magnetic* M, double* f, double* npairs, double* mmax_out)
{
    dem_particles* p = &M->w->p;
    const size_t n = p->n;
    const double* mom = p->moment;
    const double mu = M->def.mu_f, c3 = 3.0 * mu;
    const bool grad = M->def.applied_force;
    const bool pairs = M->def.model != MS_INTERACT_NONE;
    double np = 0.0, mmax = 0.0;
    double t0 = ms_wtime();
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : np) reduction(max : mmax) if (n >= MAG_PAR_MIN)
    for (size_t i = 0; i < n; i++) {
        double* F = &p->fmag[3 * i];
        if (!M->magn[i]) { F[0] = F[1] = F[2] = 0.0; continue; }
        const double mi0 = mom[3 * i], mi1 = mom[3 * i + 1], mi2 = mom[3 * i + 2];
        double a = sqrt(mi0 * mi0 + mi1 * mi1 + mi2 * mi2);
        mmax = a > mmax ? a : mmax;
        double fa[3] = {0.0, 0.0, 0.0};
        if (grad) {
            const double* G = &M->G0[9 * i];
            for (int c = 0; c < 3; c++) fa[c] = mu * (mi0 * G[3 * c] + mi1 * G[3 * c + 1] + mi2 * G[3 * c + 2]);
        }
        double f0 = 0.0, f1 = 0.0, f2 = 0.0;
        if (pairs) {
            const int64_t e0 = M->fstart[i], e1 = e0 + M->acnt[i];
            for (int64_t e = e0; e < e1; e++) {
                const mag_rec* rr = &M->rec[e];
                const double* mj = &mom[3 * (size_t)M->aj[e]];
                const double n0 = rr->n[0], n1 = rr->n[1], n2 = rr->n[2];
                const double aa = n0 * mi0 + n1 * mi1 + n2 * mi2;
                const double b = n0 * mj[0] + n1 * mj[1] + n2 * mj[2];
                const double pp = mi0 * mj[0] + mi1 * mj[1] + mi2 * mj[2];
                const double c = c3 * (rr->c * rr->q);
                const double t = pp - 5.0 * (aa * b);
                // the force on j from i, subtracted: the force on i from j
                f0 -= c * (aa * mj[0] + b * mi0 + t * n0);
                f1 -= c * (aa * mj[1] + b * mi1 + t * n1);
                f2 -= c * (aa * mj[2] + b * mi2 + t * n2);
            }
            np += M->acnt[i];
        }
        F[0] = fa[0] + f0; F[1] = fa[1] + f1; F[2] = fa[2] + f2;
        if (f) { f[3 * i] += F[0]; f[3 * i + 1] += F[1]; f[3 * i + 2] += F[2]; }
    }
    M->t.force += ms_wtime() - t0;
    *npairs = np;
    *mmax_out = mmax;
}

ms_status mag_evaluate_ordered(ms_magnetic* M, double* f)
{
    double t0 = ms_wtime();
    ms_world* w = M->w;
    dem_particles* p = &w->p;
    if (M->def.model == MS_INTERACT_SELFCONSISTENT)
        return ms_error(MS_ERR_UNSUPPORTED, "magnetic: model selfconsistent is not distributed yet; under MPI use cyclic "
                                            "(or none, fixed, multi)");
    if (M->def.model != MS_INTERACT_NONE) {
        double need = M->def.cutoff * 2.0 * w->rmax;
        if (need > w->range * (1.0 + 1e-12)) {
            if (!M->range_warned && w->rank == 0)
                ms_log(MS_LOG_WARN, "magnetic: particles larger than at attach time: the interaction range grows from %g m "
                                    "to %g m at the next step; this step may miss pairs", w->range, need);
            M->range_warned = true;
            MS_TRY(ms_world_set_interaction_range(w, need));
        }
    }
    if (M->builds_seen != w->builds || M->n_topo != p->n || M->ng_topo != p->ng) MS_TRY(topology(M));
    // the applied field: a local failure is reported on every rank (collective decision)
    ms_status fst = mag_field_pass(M);
    double chk[2] = {fst != MS_OK ? 1.0 : 0.0, M->mom_floor};
    MS_TRY(w->par_ops->reduce(w, chk, 2, 1));
    if (chk[0] != 0.0) return fst != MS_OK ? fst : ms_error(MS_ERR_NAN, "magnetic: the applied field is not finite on another rank");
    M->mom_floor = chk[1];
    double outside = (double)M->st.outside;
    MS_TRY(w->par_ops->reduce(w, &outside, 1, 0));
    M->st.outside = (size_t)outside;
    mag_outside_account(M);
    double tg = ms_wtime();
    geometry(M);
    M->t.tensor += ms_wtime() - tg;
    MS_TRY(solve(M));
    MS_TRY(w->par_ops->ghost_vec3(w, p->moment)); // final moments of the ghosts, for the forces
    double np, mmax;
    forces(M, f, &np, &mmax);
    double r[1] = {np};
    MS_TRY(w->par_ops->reduce(w, r, 1, 0));
    MS_TRY(w->par_ops->reduce(w, &mmax, 1, 1));
    M->st.pairs = (size_t)(0.5 * r[0]); // each pair is counted by both members
    M->st.max_moment = mmax;
    M->st.steps++;
    M->st.seconds += ms_wtime() - t0;
    return MS_OK;
}
