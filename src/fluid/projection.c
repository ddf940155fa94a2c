// Incremental pressure-correction projection for the incompressible Navier-Stokes equations
//   du/dt + div(u u) = -grad(p)/rho + div(nu_eff (grad u + grad u^T)) + f_body + s_p/rho,
//   div u = 0,
// on the MAC grid, second order in space and time [Kim & Moin, JCP 59 (1985) 308; van Kan,
// SIAM J. Sci. Stat. Comput. 7 (1986) 870; Brown, Cortez & Minion, JCP 168 (2001) 464]:
//
//   1. (I - dt/2 L) du = dt [ -(1 + b/2) N^n + (b/2) N^(n-1) + L u^n - G p^n / rho + f ],
//      b = dt / dt_prev, N = div(u u) in divergence form with central (energy-conserving)
//      interpolation, L = div(nu_eff grad .) the 5/7-point operator; du = u* - u^n vanishes on
//      Dirichlet faces (their values at t^(n+1) are already in u^n) and on immersed nodes.
//      Crank-Nicolson viscous term, Adams-Bashforth convection; the implicit system is SPD and
//      solved by Jacobi-preconditioned CG (matrix-free, reductions in a fixed order).
//   2. immersed solids: u* = 0 inside, reconstructed on the forced nodes next to them (ibm.c);
//   3. L phi = (rho / dt) div u*     (poisson.c, PETSc);
//   4. u^(n+1) = u* - (dt / rho) G phi,  p^(n+1) = p^n + phi - (nu dt / 2) lap phi.
// The particle source s_p (two-way coupling) and the body force enter explicitly with weight
// dt, so that the impulse the particles gave up is handed to the liquid exactly. With the
// semi-implicit drag (docs/fluid.md "Semi-implicit drag") the source is Q - K u* + s_p, the
// K u* part backward Euler in step 1 (K >= 0 on the diagonal: the system stays SPD), s_p the
// explicit remainder; the impulse dt (Q - K u*) is recorded so that the coupling hands over
// only what the particles gave up beyond it [Xiao & Sun, Commun. Comput. Phys. 9 (2011) 297; Kloss et al.,
// PCFD 12 (2012) 140].
// With k-epsilon, nu_eff = nu + nu_t at the cells and the transpose part div(nu_t grad u^T)
// is explicit.
#include <math.h>
#include <string.h>

#include "fluid/fluid_internal.h"

// ---- operators -------------------------------------------------------------------------------

// Convection N_c = sum_d d(u_d u_c)/dx_d at node m of component c (ghosts filled).
static inline double conv_node(const fl_grid* G, double* const* u, int c, size_t m)
{
    const ptrdiff_t sc = G->st[c];
    const double* uc = u[c];
    double a = 0.5 * (uc[m] + uc[m + sc]), b = 0.5 * (uc[m - sc] + uc[m]);
    double N = (a * a - b * b) / G->h[c];
    for (int d = 0; d < G->dim; d++) {
        if (d == c) continue;
        const ptrdiff_t sd = G->st[d];
        const double* ud = u[d];
        double top = 0.5 * (ud[m + sd - sc] + ud[m + sd]) * 0.5 * (uc[m] + uc[m + sd]);
        double bot = 0.5 * (ud[m - sc] + ud[m]) * 0.5 * (uc[m - sd] + uc[m]);
        N += (top - bot) / G->h[d];
    }
    return N;
}

// Laplacian (constant nu = 1) at node m.
static inline double lap_node(const fl_grid* G, const double* a, size_t m, const double* ih2)
{
    double s = 0;
    for (int d = 0; d < G->dim; d++) {
        const ptrdiff_t sd = G->st[d];
        s += (a[m + sd] - 2.0 * a[m] + a[m - sd]) * ih2[d];
    }
    return s;
}

// nu_eff at the flux point between node m and m + st[d] of component c (cell field ne).
static inline double nu_face(const fl_grid* G, const double* ne, int c, int d, size_t m)
{
    if (d == c) return ne[m]; // cell centre between faces m and m + st[c]
    const ptrdiff_t sc = G->st[c], sd = G->st[d];
    return 0.25 * (ne[m] + ne[m - sc] + ne[m + sd] + ne[m + sd - sc]);
}

// div(nu_eff grad a) at node m (variable coefficient).
static inline double lapv_node(const fl_grid* G, const double* a, const double* ne, int c, size_t m, const double* ih2)
{
    double s = 0;
    for (int d = 0; d < G->dim; d++) {
        const ptrdiff_t sd = G->st[d];
        double np = nu_face(G, ne, c, d, m), nm = nu_face(G, ne, c, d, m - sd);
        s += (np * (a[m + sd] - a[m]) - nm * (a[m] - a[m - sd])) * ih2[d];
    }
    return s;
}

// Transpose part div(nu_t (grad u)^T)_c = sum_d d/dx_d (nu_t du_d/dx_c) at node m (explicit).
static inline double transpose_node(const fl_grid* G, double* const* u, const double* nt, int c, size_t m)
{
    double s = 0;
    const ptrdiff_t sc = G->st[c];
    for (int d = 0; d < G->dim; d++) {
        const ptrdiff_t sd = G->st[d];
        if (d == c) {
            // d/dx_c (nu_t du_c/dx_c): nu_t at cells m, m - sc
            double gp = nt[m] * (u[c][m + sc] - u[c][m]) / G->h[c];
            double gm = nt[m - sc] * (u[c][m] - u[c][m - sc]) / G->h[c];
            s += (gp - gm) / G->h[c];
        } else {
            // d/dx_d (nu_t du_d/dx_c) at the edges m + sd (top) and m (bottom)
            double ntp = 0.25 * (nt[m] + nt[m - sc] + nt[m + sd] + nt[m + sd - sc]);
            double ntm = 0.25 * (nt[m] + nt[m - sc] + nt[m - sd] + nt[m - sd - sc]);
            double gp = (u[d][m + sd] - u[d][m + sd - sc]) / G->h[c];
            double gm = (u[d][m] - u[d][m - sc]) / G->h[c];
            s += (ntp * gp - ntm * gm) / G->h[d];
        }
    }
    return s;
}

void fl_divergence(const ms_fluid* f, const double* const u[3], double* div)
{
    const fl_grid* G = &f->gl;
    const int n0 = G->n[0], n1 = G->n[1], n2 = G->n[2], dim = G->dim;
    const double ih[3] = {1.0 / G->h[0], 1.0 / G->h[1], 1.0 / G->h[2]};
    const double* A[3]; // the apertures in the sweep's index space (cut_cell; else NULL)
    for (int d = 0; d < 3; d++) A[d] = f->aper[d] ? f->aper[d] + f->sl.shift : NULL;
#pragma omp parallel for schedule(static) collapse(2) if (G->ncells > FL_PAR_MIN)
    for (int k = 0; k < n2; k++)
        for (int j = 0; j < n1; j++) {
            size_t m = fl_idx(G, 0, j, k);
            for (int i = 0; i < n0; i++, m++) {
                double s = 0;
                if (A[0]) // cut cell: the flux through the liquid part of each face
                    for (int d = 0; d < dim; d++) s += (A[d][m + G->st[d]] * u[d][m + G->st[d]] - A[d][m] * u[d][m]) * ih[d];
                else
                    for (int d = 0; d < dim; d++) s += (u[d][m + G->st[d]] - u[d][m]) * ih[d];
                div[m] = s;
            }
        }
    // cut cell: the flux of a cut face at its liquid part's centroid (fl_cc_node), the
    // difference from the face-centre value above
    for (int d = 0; d < dim; d++)
        for (size_t q = 0; q < f->ncc[d]; q++) {
            const fl_cc_node* r = &f->cc[d][q];
            if (!r->np) continue;
            const size_t m = (size_t)((ptrdiff_t)r->m - f->sl.shift);
            const double* ud = u[d];
            double du = 0;
            for (int e = 0; e < r->np; e++) du += r->w[e] * (ud[(size_t)((ptrdiff_t)r->p[e] - f->sl.shift)] - ud[m]);
            du *= A[d][m] * ih[d];
            div[m] -= du;           // face m is the low face of cell m
            div[m - G->st[d]] += du; // and the high face of cell m - st (an interior face)
        }
}

double fl_cfl_dt(const ms_fluid* f)
{
    const fl_grid* G = &f->g;
    double mx = 0;
    const int n0 = G->n[0], n1 = G->n[1], n2 = G->n[2], dim = G->dim;
#pragma omp parallel for schedule(static) collapse(2) reduction(max : mx) if (G->ncells > FL_PAR_MIN)
    for (int k = 0; k < n2; k++)
        for (int j = 0; j < n1; j++) {
            size_t m = fl_idx(G, 0, j, k);
            for (int i = 0; i < n0; i++, m++) {
                double s = 0;
                for (int d = 0; d < dim; d++) s += fabs(0.5 * (f->u[d][m] + f->u[d][m + G->st[d]])) / G->h[d];
                if (s > mx) mx = s;
            }
        }
    double hmin = G->h[0] < G->h[1] ? G->h[0] : G->h[1];
    if (dim == 3 && G->h[2] < hmin) hmin = G->h[2];
    double ub = f->u_ref / hmin; // boundary speeds (lid, inlet) before the flow picks them up
    if (ub > mx) mx = ub;
    double dt = mx > 0 ? f->def.cfl / mx : 0.25 * hmin * hmin / f->nu;
    if (f->def.dt_max > 0 && dt > f->def.dt_max) dt = f->def.dt_max;
    return dt;
}

// ---- implicit viscous solve (Jacobi-preconditioned CG over the free nodes) -------------------

// A dot product over the free nodes: per slab in fixed blocks, then over the ranks in rank order.
static double dot(ms_fluid* f, const size_t* L, size_t n, const double* a, const double* b)
{
    return fl_slab_sum(f, fl_dot_list(L, n, a, b, f->dotbuf));
}

// q = (I + kf K - alpha L) x at the free nodes of component c (K the semi-implicit drag
// coefficient at the nodes, NULL: none); x has zero at non-free nodes and its ghosts are
// filled homogeneously first.
static void helm_apply(ms_fluid* f, int c, double* x, double* q, double alpha, const double* ne, const double* K, double kf)
{
    const fl_grid* G = &f->gl;
    fl_fill_velocity(f, c, x, true, f->t);
    const size_t* L = f->nodes[c];
    const size_t n = f->nnodes[c];
    const double ih2[3] = {1.0 / (G->h[0] * G->h[0]), 1.0 / (G->h[1] * G->h[1]), 1.0 / (G->h[2] * G->h[2])};
    if (ne) {
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
        for (size_t k = 0; k < n; k++) {
            size_t m = L[k];
            q[m] = x[m] - alpha * lapv_node(G, x, ne, c, m, ih2);
            if (K) q[m] += kf * K[m] * x[m];
        }
    } else {
        const double an = alpha * f->nu;
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
        for (size_t k = 0; k < n; k++) {
            size_t m = L[k];
            q[m] = x[m] - an * lap_node(G, x, m, ih2);
            if (K) q[m] += kf * K[m] * x[m];
        }
        // quadratic wall ghosts, and the row weights that keep the operator symmetric
        const fl_wall_entry* W = f->wall[c];
        for (size_t k = 0; k < f->nwall[c]; k++) {
            size_t m = W[k].m;
            ptrdiff_t st = W[k].s;
            q[m] -= an * ih2[W[k].d] * (x[m - st] - 2.0 * x[m] + x[m + st]) / 3.0;
        }
        // ghost-cell links into solids: u(m + s) -> coef ub + (1 - coef) u(m), ub fixed in time
        const fl_cut_link* C = f->cut[c];
        for (size_t k = 0; k < f->ncut[c]; k++) q[C[k].m] += an * ih2[C[k].d] * C[k].kd * x[C[k].m];
        for (size_t k = 0; k < f->nwnode[c]; k++) q[f->wnode[c][k]] *= f->wwgt[c][k];
    }
}

static ms_status helm_solve(ms_fluid* f, int c, const double* b, double* x, double alpha, const double* ne, const double* K, double kf,
                            int* its)
{
    const fl_grid* G = &f->gl;
    const size_t* L = f->nodes[c];
    const size_t n = f->nnodes[c];
    double *r = f->work[0], *z = f->work[1], *p = f->work[2], *q = f->work[3];
    // the search direction is read at the fixed (Dirichlet, immersed) nodes of this component:
    // they must be zero (the work arrays are shared by the components)
    memset(p, 0, sizeof(double) * G->size);
    double sh = 0;
    for (int d = 0; d < G->dim; d++) sh += 2.0 / (G->h[d] * G->h[d]);
    // Jacobi: the diagonal (interior value; the nu_eff variant uses the local cell value)
    const double dconst = 1.0 + alpha * f->nu * sh;
    const double* cd = ne ? NULL : f->cutdiag[c]; // ghost-cell links (NULL otherwise)
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
    for (size_t k = 0; k < n; k++) {
        size_t m = L[k];
        x[m] = 0.0;
        r[m] = b[m];
    }
    if (!ne) // the row weights of the quadratic wall ghosts (helm_apply)
        for (size_t k = 0; k < f->nwnode[c]; k++) r[f->wnode[c][k]] *= f->wwgt[c][k];
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
    for (size_t k = 0; k < n; k++) {
        size_t m = L[k];
        z[m] = r[m] / ((ne ? 1.0 + alpha * ne[m] * sh : dconst) + (K ? kf * K[m] : 0.0) + (cd ? alpha * f->nu * cd[m] : 0.0));
        p[m] = z[m];
    }
    double bb = dot(f, L, n, r, r);
    *its = 0;
    if (bb == 0) return MS_OK;
    double rz = dot(f, L, n, r, z);
    const double tol2 = 1e-18 * bb; // relative residual 1e-9 of the increment
    for (int it = 1; it <= 500; it++) {
        helm_apply(f, c, p, q, alpha, ne, K, kf);
        double pq = dot(f, L, n, p, q);
        if (!(pq > 0)) return ms_error(MS_ERR_NAN, "fluid: the viscous solve broke down at t = %.6g s (the flow blew up; lower fluid.cfl)", f->t);
        double a = rz / pq;
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
        for (size_t k = 0; k < n; k++) {
            size_t m = L[k];
            x[m] += a * p[m];
            r[m] -= a * q[m];
            z[m] = r[m] / ((ne ? 1.0 + alpha * ne[m] * sh : dconst) + (K ? kf * K[m] : 0.0) + (cd ? alpha * f->nu * cd[m] : 0.0));
        }
        double rr = dot(f, L, n, r, r);
        *its = it;
        if (rr <= tol2) return MS_OK;
        double rz1 = dot(f, L, n, r, z);
        double beta = rz1 / rz;
        rz = rz1;
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
        for (size_t k = 0; k < n; k++) {
            size_t m = L[k];
            p[m] = z[m] + beta * p[m];
        }
    }
    return ms_error(MS_ERR_NOT_CONVERGED, "fluid: the viscous solve did not converge in 500 iterations at t = %.6g s", f->t);
}

// ---- the step --------------------------------------------------------------------------------

ms_status fl_ns_step(ms_fluid* f, double dt)
{
    fl_grid* G = &f->gl; // the slab (distributed) or the whole grid
    double* uv[3];       // u in the slab's index space
    for (int c = 0; c < 3; c++) uv[c] = fl_v(f, f->u[c]);
    double* const pv = fl_v(f, f->p);
    double* const phiv = f->phi; // (per slab: phi, nprev, src, kdrag, given)
    const size_t NS = fl_sweep_size(f);
    // the padded sweeps of the projection: layers 0 .. n along the slab axis (the halo is exchanged after)
    const size_t q0 = f->sl.on ? (size_t)G->g[f->sl.ax] * (size_t)G->st[f->sl.ax] : 0;
    const size_t q1 = f->sl.on ? (size_t)(G->n[f->sl.ax] + 1 + G->g[f->sl.ax]) * (size_t)G->st[f->sl.ax] : G->size;
    const int dim = G->dim;
    const double t1 = f->t + dt;
    const double tstart = ms_wtime();
    const double irho = 1.0 / f->rho;
    const double ih2[3] = {1.0 / (G->h[0] * G->h[0]), 1.0 / (G->h[1] * G->h[1]), 1.0 / (G->h[2] * G->h[2])};
    const double beta = f->have_prev ? 0.5 * dt / f->dt_prev : 0.0;
    const bool semi = f->kdrag_valid && f->kdrag[0]; // semi-implicit drag (attached, two-way)
    double* ne = NULL; // nu_eff at the cells (k-epsilon)
    if (f->turb) {
        MS_TRY(fl_turb_step(f, dt)); // k, eps and nu_t from u^n
        ne = f->nueff;               // nu + nu_t with wall-function ghosts (turbulence.c)
    }

    // convection at t^n (ghosts of u^n at t^n are filled)
    for (int c = 0; c < dim; c++) {
        const size_t* L = f->nodes[c];
        const size_t n = f->nnodes[c];
        double* N = f->rhs[c];
        double* Np = f->nprev[c];
        double* const* u = uv;
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
        for (size_t k = 0; k < n; k++) {
            size_t m = L[k];
            double Nn = conv_node(G, u, c, m);
            N[m] = (1.0 + beta) * Nn - beta * Np[m]; // (beta = 0: Euler start)
            Np[m] = Nn;
        }
    }
    // boundary values at t^(n+1); explicit viscous, pressure, forces
    fl_fill_all(f, t1);
    int vits_total = 0;
    for (int c = 0; c < dim; c++) {
        const size_t* L = f->nodes[c];
        const size_t n = f->nnodes[c];
        double* R = f->rhs[c];
        const double* uc = uv[c];
        const double* p = pv;
        const double* s = f->src[c];
        const ptrdiff_t sc = G->st[c];
        const double ihc = 1.0 / G->h[c];
        const double bf = f->def.body_force[c];
        const double nu = f->nu;
        double* const* u = uv;
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
        for (size_t k = 0; k < n; k++) {
            size_t m = L[k];
            double visc = ne ? lapv_node(G, uc, ne, c, m, ih2) : nu * lap_node(G, uc, m, ih2);
            double r = -R[m] + visc - (p[m] - p[m - sc]) * ihc * irho + bf + s[m] * irho;
            R[m] = dt * r;
        }
        if (!ne) {
            const fl_cut_link* C = f->cut[c];
            for (size_t k = 0; k < f->ncut[c]; k++) {
                size_t m = C[k].m;
                double g = C[k].coef * C[k].ub + (1.0 - C[k].coef) * uc[m];
                // the quadratic link (cut cell): its off-diagonal part explicit, its diagonal
                // part -(coef - 1) u(m) here and in the implicit operator (kd)
                if (C[k].sw > 0) g += C[k].sw * (uc[m - C[k].s] + C[k].coef * C[k].ub) - (C[k].coef - 1.0) * uc[m];
                R[m] += dt * nu * ih2[C[k].d] * (g - uc[m + C[k].s]);
            }
            const fl_wall_entry* W = f->wall[c];
            for (size_t k = 0; k < f->nwall[c]; k++) {
                size_t m = W[k].m;
                ptrdiff_t st = W[k].s;
                R[m] += dt * nu * ih2[W[k].d] * (uc[m - st] - 2.0 * uc[m] + uc[m + st]) / 3.0;
            }
        }
        if (f->turb) {
            const double* nt = f->nut;
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
            for (size_t k = 0; k < n; k++) {
                size_t m = L[k];
                R[m] += dt * transpose_node(G, u, nt, c, m);
            }
        }
        const double* K = NULL;
        if (semi) { // the drag source Q - K u^(n+1) (backward Euler): Q - K u^n here, K du in the operator
            K = f->kdrag[c];
            const double* Q = fl_v(f, f->qdrag[c]);
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
            for (size_t k = 0; k < n; k++) {
                size_t m = L[k];
                R[m] += dt * (Q[m] - K[m] * uc[m]) * irho;
            }
        }
        int its = 0;
        MS_TRY(helm_solve(f, c, R, f->du[c], 0.5 * dt, ne, K, dt * irho, &its));
        vits_total += its;
    }
    // u* = u^n + du; immersed solids; divergence
    for (int c = 0; c < dim; c++) {
        const size_t* L = f->nodes[c];
        const size_t n = f->nnodes[c];
        double* uc = uv[c];
        const double* du = f->du[c];
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
        for (size_t k = 0; k < n; k++) uc[L[k]] += du[L[k]];
        if (semi) { // the impulse density the implicit drag gave, dt (Q - K u*) (the projection keeps the total)
            const double* K = f->kdrag[c];
            const double* Q = fl_v(f, f->qdrag[c]);
            double* gv = f->given[c];
#pragma omp parallel for schedule(static) if (n > FL_PAR_MIN)
            for (size_t k = 0; k < n; k++) {
                size_t m = L[k];
                gv[m] += dt * (Q[m] - K[m] * uc[m]);
            }
        }
        fl_fill_velocity(f, c, uc, false, t1);
        if (f->nibm[c]) {
            // distributed: the forcing's stencils reach beyond the halo; every rank forces every
            // node of the gathered u* (the same values as the serial step)
            fl_slab_gather(f, f->u[c]);
            fl_ibm_apply(f, c, f->u[c]);
            fl_fill_velocity(f, c, uc, false, t1);
        }
    }
    fl_divergence(f, (const double* const*)uv, f->div);
    {
        const double s = f->rho / dt;
        const size_t N = NS;
        double* b = f->div;
#pragma omp parallel for schedule(static) if (N > FL_PAR_MIN)
        for (size_t q = 0; q < N; q++) b[q] *= s;
    }
    int its = 0;
    double res = 0;
    double tp = ms_wtime();
    MS_TRY(fl_poisson_solve(f, f->div, phiv, &its, &res));
    f->stats.pressure_seconds += ms_wtime() - tp;
    fl_fill_cells_slab(f, phiv, true, 0.0);
    // correction on every node that is not a Dirichlet face (solid and forced nodes included,
    // so that the discrete divergence vanishes in every cell); with the cut-cell pressure on the
    // faces open to the liquid only (the divergence and the Poisson links are weighted by the
    // apertures, so that it vanishes in every open cell)
    for (int c = 0; c < dim; c++) {
        double* uc = uv[c];
        const double* phi = phiv;
        const ptrdiff_t sc = G->st[c];
        const double s = dt * irho / G->h[c];
        const size_t N = q1;
#pragma omp parallel for schedule(static) if (N > FL_PAR_MIN)
        for (size_t q = q0; q < N; q++)
            if (fl_projected(f, c, q)) uc[q] -= s * (phi[q] - phi[q - sc]);
        // cut cell: the adjoint of the centroid-located flux at the nodes it reads (fl_cc_node)
        for (size_t q = 0; q < f->ncc[c]; q++) {
            const fl_cc_node* r = &f->cc[c][q];
            const size_t m = (size_t)((ptrdiff_t)r->m - f->sl.shift);
            double gr = 0;
            for (int e = 0; e < r->ng; e++) {
                const size_t g = (size_t)((ptrdiff_t)r->g[e] - f->sl.shift);
                gr += r->gc[e] * (phi[g] - phi[g - sc]);
            }
            uc[m] += s * ((phi[m] - phi[m - sc]) - gr);
        }
        fl_fill_velocity(f, c, uc, false, t1);
    }
    {
        // p^(n+1) = p^n + phi - (nu dt / 2) lap(phi): the rotational correction that makes the
        // pressure second order in time [Brown, Cortez & Minion 2001] (lap phi = b)
        const size_t N = q1;
        double* p = pv;
        const double* phi = phiv;
        const double* b = f->div;
        const double cr = f->rot_pressure ? 0.5 * f->nu * dt : 0.0;
#pragma omp parallel for schedule(static) if (N > FL_PAR_MIN)
        for (size_t q = q0; q < N; q++) p[q] += phi[q] - cr * b[q];
        for (size_t q = 0; q < f->nmerge; q++) p[f->merge[q].s] = p[f->merge[q].m]; // cut-cell merging: one pressure
        if (f->ndead || f->npghost) {
            fl_slab_gather(f, f->p); // (the cells filled read neighbours beyond the halo)
            fl_ibm_pressure_fill(f, f->p);
        }
        fl_fill_cells_slab(f, pv, true, 0.0);
    }
    if (f->nmerge) {
        // cut-cell merging: the projection made the merged pair's summed divergence vanish; the
        // face between the two takes up what is left in the merged cell (a the weight of its own
        // velocity in its flux: ibm.c merges_weigh; no other face's flux reads it), so that both
        // vanish (f->div holds the divergence before it)
        fl_divergence(f, (const double* const*)uv, f->div);
        for (size_t q = 0; q < f->nmerge; q++) {
            const fl_merge* M = &f->merge[q];
            uv[M->c][M->face] -= (double)M->sg * f->div[M->s] * G->h[M->c] / M->a;
        }
    }
    if (f->sl.on) { // the replicated u and p (the coupling, the statistics, the output)
        for (int c = 0; c < dim; c++) fl_slab_gather(f, f->u[c]);
        fl_slab_gather(f, f->p);
    }
    f->t = t1;
    f->step++;
    f->dt_prev = dt;
    f->have_prev = true;
    f->stats.pressure_iterations = its;
    f->stats.pressure_residual = res;
    f->stats.pressure_iterations_total += its;
    f->stats.velocity_iterations = vits_total;
    f->stats.dt = dt;
    f->stats.step_seconds += ms_wtime() - tstart;
    return MS_OK;
}

// Tangential nodes next to wall/inlet faces. With the mirror ghost g = 2 U_w - u_0 the wall
// Laplacian is only first-order consistent; the quadratic ghost (8 U_w - 6 u_0 + u_1)/3 makes it
// exact for parabolas (Poiseuille flow comes out exact). Its difference from the mirror ghost is
// (g - 2 u_0 + u_1)/3 with the mirror ghost in the array, added here to L; rows of such nodes
// scaled by 3/4 per face keep the implicit operator symmetric (for CG).
ms_status fl_wall_lists_build(ms_fluid* f)
{
    const fl_grid* G = &f->gl; // the node lists are in the slab's index space; faces in global indices
    for (int c = 0; c < G->dim; c++) {
        size_t cap = 0;
        for (int pass = 0; pass < 2; pass++) {
            size_t cnt = 0, nn = 0;
            for (size_t q = 0; q < f->nnodes[c]; q++) {
                size_t m = f->nodes[c][q];
                int faces = 0;
                for (int d = 0; d < G->dim; d++) {
                    if (d == c || G->per[d]) continue;
                    for (int side = 0; side < 2; side++) {
                        ms_fluid_bc_type t = f->def.bc[2 * d + side].type;
                        if (t != MS_BC_WALL && t != MS_BC_INLET) continue;
                        // index along d of node m
                        size_t rem = m;
                        int id[3];
                        id[2] = (int)(rem / (size_t)G->st[2]) - G->g[2];
                        rem %= (size_t)G->st[2];
                        id[1] = (int)(rem / (size_t)G->st[1]) - G->g[1];
                        id[0] = (int)(rem % (size_t)G->st[1]) - G->g[0];
                        if (id[d] + G->o[d] != (side ? f->g.n[d] - 1 : 0)) continue;
                        if (f->g.n[d] < 2) continue;
                        if (pass) f->wall[c][cnt] = (fl_wall_entry){m, side ? -G->st[d] : G->st[d], d};
                        cnt++;
                        faces++;
                    }
                }
                if (faces) {
                    if (pass) {
                        f->wnode[c][nn] = m;
                        f->wwgt[c][nn] = faces == 1 ? 0.75 : (faces == 2 ? 0.5625 : 0.421875);
                    }
                    nn++;
                }
            }
            if (!pass) {
                cap = cnt;
                f->wall[c] = ms_alloc((cap + 1) * sizeof(fl_wall_entry));
                f->wnode[c] = ms_alloc((nn + 1) * sizeof(size_t));
                f->wwgt[c] = ms_alloc((nn + 1) * sizeof(double));
                if (!f->wall[c] || !f->wnode[c] || !f->wwgt[c]) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
            } else {
                f->nwall[c] = cnt;
                f->nwnode[c] = nn;
            }
        }
        (void)cap;
    }
    return MS_OK;
}

ms_status fl_ns_alloc(ms_fluid* f)
{
    // replicated (the whole grid g): u, p, the masks; per slab (gl): nprev, phi and the step's
    // work arrays (docs/parallel.md "The distributed fluid"); the velocity arrays only for the
    // components of the flow (2-D: x and y)
    const fl_grid* G = &f->g;
    const fl_grid* S = &f->gl;
    for (int c = 0; c < 3; c++) {
        if (!(f->mask[c] = ms_calloc(G->size, 1))) return ms_error(MS_ERR_NOMEM, "fluid: out of memory (%lld cells)", (long long)G->ncells);
        if (c >= G->dim) continue;
        if (!(f->u[c] = fl_alloc(G)) || !(f->nprev[c] = fl_alloc(S)) || !(f->rhs[c] = fl_alloc(S)) || !(f->du[c] = fl_alloc(S)))
            return ms_error(MS_ERR_NOMEM, "fluid: out of memory (%lld cells)", (long long)G->ncells);
    }
    if (!(f->p = fl_alloc(G)) || !(f->phi = fl_alloc(S)) || !(f->div = fl_alloc(S)))
        return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    for (int k = 0; k < 4; k++)
        if (!(f->work[k] = fl_alloc(S))) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    if (!(f->dotbuf = ms_calloc(S->size / FL_BLOCK + 2, sizeof(double)))) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    if (!(f->solid_cell = ms_calloc(G->size, 1))) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    // masks
    for (int c = 0; c < 3; c++) {
        uint8_t* mk = f->mask[c];
        memset(mk, FL_GHOST, G->size);
        if (c >= G->dim) continue;
        int lo[3], hi[3];
        for (int d = 0; d < 3; d++) {
            lo[d] = 0;
            hi[d] = (d == c && !G->per[d]) ? G->n[d] + 1 : G->n[d];
        }
        for (int k = lo[2]; k < hi[2]; k++)
            for (int j = lo[1]; j < hi[1]; j++)
                for (int i = lo[0]; i < hi[0]; i++) {
                    int id[3] = {i, j, k};
                    uint8_t t = FL_FREE;
                    if (!G->per[c] && (id[c] == 0 || id[c] == G->n[c])) {
                        int side = id[c] == 0 ? 0 : 1;
                        if (f->def.bc[2 * c + side].type != MS_BC_OUTLET) t = FL_BOUND;
                    }
                    mk[fl_idx(G, i, j, k)] = t;
                }
    }
    return MS_OK;
}
