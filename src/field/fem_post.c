// FEM post-processing: field recovery, point location, resampling onto the map grid, output
// (.vtu, .msh, map .csv), Maxwell-stress forces and error norms.
//
// Recovery (Zienkiewicz & Zhu 1992 style nodal averaging, per material region): the element field
// H_e = -grad psi_h is discontinuous between elements; at every node n and for every material
// region r touching it, the recovered value is the volume-weighted mean of the H_e(x_n) of the
// elements of region r around n:
//     H*(n, r) = sum_e |e| H_e(x_n) / sum_e |e|.
// Keeping one value per (node, region) "slot" keeps the jump of the normal component of H at
// body surfaces (the tangential part is continuous anyway). H* is interpolated with the element's
// shape functions (P1 or P2), giving a field that is continuous inside each region; it is
// sampled on the map grid, and the tricubic spline of ms_field_map_from_grid() then gives grad H
// as the analytic derivative of a C2 interpolant (instead of the element-wise constant grad H of
// P1 elements or the discontinuous one of P2).
//
// Maxwell force (weighted-volume form of the surface integral, e.g. Coulomb 1983 virtual work,
// IEEE Trans. Magn. 19:2514): for a body b with the stress of the (linear) slurry
// T = mu0 mu_f (H H - |H|^2 I / 2), div T = 0 in the slurry and for every surface S around b,
// F = oint_S T n dS. Averaging over the level sets of a weight xi (1 on b, 0 beyond a shell)
// gives F_i = -int_slurry T_ij d_j xi dV (+ oint_outer xi T_ij n_j dS where the shell meets the
// outer boundary), which needs no surface mesh and converges faster than a single surface
// integral of the element fields. xi is the finite-element interpolant of the C2
// step 1 - (10 s^3 - 15 s^4 + 6 s^5), s = dist/delta (see fem_force_maxwell_delta).
#include "fem_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "magsep/internal/fileio.h"
#include "field.h"
#include "magsep/internal/vtk.h"

void ms_fem_result_destroy(ms_fem_result** rp)
{
    if (!rp || !*rp) return;
    ms_fem_result* r = *rp;
    const fem_mesh* m = &r->mesh;
    ms_free(r->psi, sizeof(double) * (size_t)m->nnodes);
    ms_free(r->slot_start, sizeof(int64_t) * ((size_t)m->nnodes + 1));
    ms_free(r->slot_region, sizeof(int32_t) * (size_t)r->nslots);
    ms_free(r->slot_node, sizeof(int32_t) * (size_t)r->nslots);
    ms_free(r->eslot, sizeof(int32_t) * (size_t)m->npe * (size_t)m->nelem);
    ms_free(r->Hrec, sizeof(double) * 3 * (size_t)r->nslots);
    ms_free(r->curved, (size_t)m->nelem);
    if (r->have_loc) {
        ms_free(r->loc.start, sizeof(int64_t) * ((size_t)r->loc.nb[0] * r->loc.nb[1] * r->loc.nb[2] + 1));
        ms_free(r->loc.items, r->loc.bytes);
    }
    ms_free(r->map_H, sizeof(double) * 3 * r->map_n[0] * r->map_n[1] * r->map_n[2]);
    fem_laws_free(&r->laws, r->nregions);
    ms_free(r->coils, sizeof(fem_coil) * (size_t)r->ncoils);
    ms_free(r->prims, sizeof(fem_prim) * (size_t)r->nprims);
    ms_free((void*)r->def.bodies, sizeof(ms_fem_body) * (size_t)r->def.nbodies);
    fem_mesh_free(&r->mesh);
    ms_free(r, sizeof *r);
    *rp = NULL;
}

const ms_fem_stats* ms_fem_result_stats(const ms_fem_result* r) { return r ? &r->stats : NULL; }

void fem_H_from_grad(const ms_fem_result* r, int region, const double g[3], const double xq[3], double H[3])
{
    if (r->vecpot) {
        // b' = B/mu0 - Mr = curl(a e_z) - Mr = (a_y - Mr_x, -a_x - Mr_y); H = h(|b'|) b'/|b'|
        const fem_law* L = &r->laws[region];
        double bx = g[1] - L->Mr[0], by = -g[0] - L->Mr[1], bb = sqrt(bx * bx + by * by), h, dh;
        fem_form_energy_inverse(L, bb, &h, &dh);
        double nu = bb > 0 ? h / bb : dh;
        H[0] = nu * bx;
        H[1] = nu * by;
        H[2] = 0;
        return;
    }
    double hs[3] = {0, 0, 0};
    if (r->ncoils > 0) fem_coils_H(r->coils, r->ncoils, xq, hs);
    for (int a = 0; a < 3; a++) H[a] = hs[a] - g[a];
}

void fem_elem_H(const ms_fem_result* r, int64_t e, const double xi[3], double H[3], double xq[3])
{
    const fem_mesh* m = &r->mesh;
    double X[3 * FEM_MAXN], N[FEM_MAXN], dN[FEM_MAXN][3], G[FEM_MAXN][3], xx[3];
    fem_elem_coords(m, e, X);
    fem_shape(m->dim, m->order, xi, N, dN);
    double* xp = xq ? xq : xx;
    fem_grad_phys(m->dim, m->order, X, dN, N, G, xp);
    const int32_t* c = m->conn + (size_t)e * m->npe;
    double g[3] = {0, 0, 0};
    for (int k = 0; k < m->npe; k++) {
        double p = r->psi[c[k]];
        for (int a = 0; a < 3; a++) g[a] += p * G[k][a];
    }
    fem_H_from_grad(r, m->region[e], g, xp, H);
}

static double elem_measure(const fem_mesh* m, int64_t e)
{
    const fem_quad* q = fem_quad_cell(m->dim, m->order == 1 ? 1 : 2);
    double X[3 * FEM_MAXN], N[FEM_MAXN], dN[FEM_MAXN][3], G[FEM_MAXN][3];
    fem_elem_coords(m, e, X);
    double v = 0;
    for (int p = 0; p < q->n; p++) {
        fem_shape(m->dim, m->order, q->xi[p], N, dN);
        v += q->w[p] * fabs(fem_grad_phys(m->dim, m->order, X, dN, N, G, NULL));
    }
    return v;
}

static double body_distance(const ms_fem_result* r, int body, const double x[3])
{
    double d = INFINITY;
    for (int i = 0; i < r->nprims; i++)
        if (r->prims[i].body == body) d = fmin(d, fem_prim_distance(&r->prims[i], r->mesh.dim, x));
    return d;
}

// ---- locator ----------------------------------------------------------------------------------

static void elem_bbox(const fem_mesh* m, int64_t e, double lo[3], double hi[3])
{
    const int32_t* c = m->conn + (size_t)e * m->npe;
    for (int a = 0; a < 3; a++) { lo[a] = INFINITY; hi[a] = -INFINITY; }
    for (int k = 0; k < m->npe; k++)
        for (int a = 0; a < 3; a++) {
            double v = m->x[3 * (size_t)c[k] + a];
            if (v < lo[a]) lo[a] = v;
            if (v > hi[a]) hi[a] = v;
        }
}

static ms_status locator_build(ms_fem_result* r)
{
    const fem_mesh* m = &r->mesh;
    fem_locator* L = &r->loc;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int64_t i = 0; i < m->nnodes; i++)
        for (int a = 0; a < 3; a++) {
            double v = m->x[3 * i + a];
            if (v < lo[a]) lo[a] = v;
            if (v > hi[a]) hi[a] = v;
        }
    int nd = m->dim;
    double vol = 1;
    for (int a = 0; a < nd; a++) vol *= (hi[a] - lo[a]);
    double target = fmax(1.0, (double)m->nelem / 2.0);
    double cell = pow(vol / target, 1.0 / nd);
    size_t total = 1;
    for (int a = 0; a < 3; a++) {
        if (a < nd) {
            double nb = ceil((hi[a] - lo[a]) / cell);
            if (nb < 1) nb = 1;
            if (nb > 2048) nb = 2048;
            L->nb[a] = (int)nb;
            L->inv[a] = L->nb[a] / (hi[a] - lo[a]);
        } else {
            L->nb[a] = 1;
            L->inv[a] = 0;
        }
        L->lo[a] = lo[a];
        total *= (size_t)L->nb[a];
    }
    L->start = ms_calloc(total + 1, sizeof(int64_t));
    if (!L->start) return ms_error(MS_ERR_NOMEM, "fem: out of memory (locator)");
    int pass;
    size_t nitems = 0;
    for (pass = 0; pass < 2; pass++) {
        for (int64_t e = 0; e < m->nelem; e++) {
            double a0[3], a1[3];
            elem_bbox(m, e, a0, a1);
            int i0[3], i1[3];
            for (int a = 0; a < 3; a++) {
                if (a >= nd) { i0[a] = i1[a] = 0; continue; }
                i0[a] = (int)floor((a0[a] - L->lo[a]) * L->inv[a]);
                i1[a] = (int)floor((a1[a] - L->lo[a]) * L->inv[a]);
                if (i0[a] < 0) i0[a] = 0;
                if (i1[a] >= L->nb[a]) i1[a] = L->nb[a] - 1;
                if (i0[a] > i1[a]) i0[a] = i1[a];
            }
            for (int k = i0[2]; k <= i1[2]; k++)
                for (int j = i0[1]; j <= i1[1]; j++)
                    for (int i = i0[0]; i <= i1[0]; i++) {
                        size_t b = (size_t)i + (size_t)L->nb[0] * ((size_t)j + (size_t)L->nb[1] * (size_t)k);
                        if (pass == 0) L->start[b + 1]++;
                        else L->items[L->start[b]++] = (int32_t)e;
                    }
        }
        if (pass == 0) {
            for (size_t b = 0; b < total; b++) L->start[b + 1] += L->start[b];
            nitems = (size_t)L->start[total];
            L->bytes = sizeof(int32_t) * (nitems ? nitems : 1);
            L->items = ms_alloc(L->bytes);
            if (!L->items) { ms_free(L->start, sizeof(int64_t) * (total + 1)); return ms_error(MS_ERR_NOMEM, "fem: out of memory (locator)"); }
        }
    }
    // the fill advanced start[b] to the end of bucket b: shift back
    for (size_t b = total; b > 0; b--) L->start[b] = L->start[b - 1];
    L->start[0] = 0;
    r->have_loc = true;
    return MS_OK;
}

// Reference coordinates of x in element e: affine guess from the vertices, then Newton on the
// isoparametric map for P2. Returns the smallest barycentric coordinate (>= 0 inside).
static double elem_xi(const fem_mesh* m, int64_t e, const double x[3], double xi[3], bool curved)
{
    const int dim = m->dim;
    double X[3 * FEM_MAXN];
    fem_elem_coords(m, e, X);
    double N[FEM_MAXN], dN[FEM_MAXN][3], G[FEM_MAXN][3];
    // affine: vertices
    double J[3][3], b[3];
    for (int a = 0; a < 3; a++) {
        for (int r = 0; r < 3; r++) J[a][r] = (r < dim) ? X[3 * (r + 1) + a] - X[a] : (a == r ? 1.0 : 0.0);
        b[a] = x[a] - X[a];
    }
    if (dim == 2) { J[2][0] = J[2][1] = 0; J[0][2] = J[1][2] = 0; J[2][2] = 1; b[2] = 0; }
    double det = J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) - J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0]) +
                 J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]);
    if (det == 0) return -INFINITY;
    // Cramer
    for (int r = 0; r < 3; r++) {
        double M[3][3];
        memcpy(M, J, sizeof M);
        for (int a = 0; a < 3; a++) M[a][r] = b[a];
        xi[r] = (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                 M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])) / det;
    }
    if (dim == 2) xi[2] = 0;
    double l0a = 1.0 - xi[0] - xi[1] - (dim == 3 ? xi[2] : 0), mna = l0a;
    for (int r = 0; r < dim; r++) mna = fmin(mna, xi[r]);
    // curved elements: Newton on the isoparametric map, only when x is near the element
    if (curved && mna > -0.25) {
        for (int itn = 0; itn < 4; itn++) {
            fem_shape(dim, 2, xi, N, dN);
            double xq[3];
            fem_grad_phys(dim, 2, X, dN, N, G, xq);
            // Jacobian of the map at xi
            double Jm[3][3] = {{0}};
            for (int k = 0; k < m->npe; k++)
                for (int a = 0; a < dim; a++)
                    for (int r = 0; r < dim; r++) Jm[a][r] += X[3 * k + a] * dN[k][r];
            double res[3] = {x[0] - xq[0], x[1] - xq[1], dim == 3 ? x[2] - xq[2] : 0};
            double dx[3] = {0, 0, 0};
            if (dim == 3) {
                double dd = Jm[0][0] * (Jm[1][1] * Jm[2][2] - Jm[1][2] * Jm[2][1]) - Jm[0][1] * (Jm[1][0] * Jm[2][2] - Jm[1][2] * Jm[2][0]) +
                            Jm[0][2] * (Jm[1][0] * Jm[2][1] - Jm[1][1] * Jm[2][0]);
                if (dd == 0) break;
                for (int r = 0; r < 3; r++) {
                    double M[3][3];
                    memcpy(M, Jm, sizeof M);
                    for (int a = 0; a < 3; a++) M[a][r] = res[a];
                    dx[r] = (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                             M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])) / dd;
                }
            } else {
                double dd = Jm[0][0] * Jm[1][1] - Jm[0][1] * Jm[1][0];
                if (dd == 0) break;
                dx[0] = (res[0] * Jm[1][1] - Jm[0][1] * res[1]) / dd;
                dx[1] = (Jm[0][0] * res[1] - res[0] * Jm[1][0]) / dd;
            }
            for (int r = 0; r < dim; r++) xi[r] += dx[r];
            if (fabs(dx[0]) + fabs(dx[1]) + fabs(dx[2]) < 1e-13) break;
        }
    }
    double l0 = 1.0 - xi[0] - xi[1] - (dim == 3 ? xi[2] : 0);
    double mn = l0;
    for (int r = 0; r < dim; r++) mn = fmin(mn, xi[r]);
    return mn;
}

// Element containing x (-1 if none within tolerance); xi its reference coordinates.
static int64_t locate(const ms_fem_result* r, const double x[3], double xi[3])
{
    const fem_locator* L = &r->loc;
    const fem_mesh* m = &r->mesh;
    int id[3];
    for (int a = 0; a < 3; a++) {
        if (a >= m->dim) { id[a] = 0; continue; }
        id[a] = (int)floor((x[a] - L->lo[a]) * L->inv[a]);
        if (id[a] < 0) id[a] = 0;
        if (id[a] >= L->nb[a]) id[a] = L->nb[a] - 1;
    }
    size_t b = (size_t)id[0] + (size_t)L->nb[0] * ((size_t)id[1] + (size_t)L->nb[1] * (size_t)id[2]);
    int64_t best = -1;
    double bestv = -INFINITY, bxi[3] = {0, 0, 0}, t[3];
    for (int64_t q = L->start[b]; q < L->start[b + 1]; q++) {
        int64_t e = L->items[q];
        double v = elem_xi(m, e, x, t, r->curved && r->curved[e]);
        if (v >= -1e-10) { memcpy(xi, t, sizeof t); return e; }
        if (v > bestv) { bestv = v; best = e; memcpy(bxi, t, sizeof t); }
    }
    // gaps between a curved boundary and the straight guess, round-off: accept the nearest
    if (best >= 0 && bestv > -0.05) {
        memcpy(xi, bxi, sizeof bxi);
        return best;
    }
    return -1;
}

// ---- recovery ---------------------------------------------------------------------------------

ms_status fem_post_recover(ms_fem_result* r)
{
    const fem_mesh* m = &r->mesh;
    const int npe = m->npe;
    const int64_t nn = m->nnodes;
    // regions around each node (incidence counting)
    int64_t* inc_start = ms_calloc((size_t)nn + 1, sizeof(int64_t));
    int32_t* inc_reg = ms_alloc(sizeof(int32_t) * (size_t)npe * (size_t)m->nelem);
    if (!inc_start || !inc_reg) { ms_free(inc_start, 0); ms_free(inc_reg, 0); return ms_error(MS_ERR_NOMEM, "fem: out of memory (recovery)"); }
    for (int64_t e = 0; e < m->nelem; e++)
        for (int k = 0; k < npe; k++) inc_start[m->conn[e * npe + k] + 1]++;
    for (int64_t i = 0; i < nn; i++) inc_start[i + 1] += inc_start[i];
    {
        int64_t* fill = ms_alloc(sizeof(int64_t) * (size_t)nn);
        if (!fill) { ms_free(inc_start, 0); ms_free(inc_reg, 0); return ms_error(MS_ERR_NOMEM, "fem: out of memory (recovery)"); }
        memcpy(fill, inc_start, sizeof(int64_t) * (size_t)nn);
        for (int64_t e = 0; e < m->nelem; e++)
            for (int k = 0; k < npe; k++) inc_reg[fill[m->conn[e * npe + k]]++] = m->region[e];
        ms_free(fill, 0);
    }
    r->slot_start = ms_alloc(sizeof(int64_t) * ((size_t)nn + 1));
    if (!r->slot_start) { ms_free(inc_start, 0); ms_free(inc_reg, 0); return ms_error(MS_ERR_NOMEM, "fem: out of memory (recovery)"); }
    // distinct regions per node: compact in place at the start of each node's incidence range
    int64_t ns = 0;
    r->slot_start[0] = 0;
    for (int64_t i = 0; i < nn; i++) {
        int64_t a = inc_start[i], b = inc_start[i + 1], w = a;
        for (int64_t q = a; q < b; q++) {
            int32_t g = inc_reg[q];
            bool seen = false;
            for (int64_t t = a; t < w; t++)
                if (inc_reg[t] == g) { seen = true; break; }
            if (!seen) inc_reg[w++] = g;
        }
        ns += w - a;
        r->slot_start[i + 1] = ns;
    }
    r->nslots = ns;
    r->slot_region = ms_alloc(sizeof(int32_t) * (size_t)ns);
    r->slot_node = ms_alloc(sizeof(int32_t) * (size_t)ns);
    r->eslot = ms_alloc(sizeof(int32_t) * (size_t)npe * (size_t)m->nelem);
    r->Hrec = ms_calloc(3 * (size_t)ns, sizeof(double));
    double* wsum = ms_calloc((size_t)ns, sizeof(double));
    if (!r->slot_region || !r->slot_node || !r->eslot || !r->Hrec || !wsum) {
        ms_free(inc_start, 0); ms_free(inc_reg, 0); ms_free(wsum, 0);
        return ms_error(MS_ERR_NOMEM, "fem: out of memory (recovery)");
    }
    for (int64_t i = 0; i < nn; i++) {
        int64_t a = inc_start[i];
        for (int64_t s = r->slot_start[i]; s < r->slot_start[i + 1]; s++) {
            r->slot_region[s] = inc_reg[a + (s - r->slot_start[i])];
            r->slot_node[s] = (int32_t)i;
        }
    }
    ms_free(inc_start, 0);
    ms_free(inc_reg, 0);
    for (int64_t e = 0; e < m->nelem; e++)
        for (int k = 0; k < npe; k++) {
            int32_t nd = m->conn[e * npe + k];
            int64_t s = r->slot_start[nd];
            while (s < r->slot_start[nd + 1] - 1 && r->slot_region[s] != m->region[e]) s++;
            r->eslot[e * npe + k] = (int32_t)s;
        }
    // volume-weighted averages of the element fields at the nodes
    for (int64_t e = 0; e < m->nelem; e++) {
        double w = elem_measure(m, e);
        for (int k = 0; k < npe; k++) {
            double H[3];
            fem_elem_H(r, e, fem_ref_node(m->dim, m->order, k), H, NULL);
            int32_t s = r->eslot[e * npe + k];
            for (int a = 0; a < 3; a++) r->Hrec[3 * (size_t)s + a] += w * H[a];
            wsum[s] += w;
        }
    }
    for (int64_t s = 0; s < ns; s++)
        for (int a = 0; a < 3; a++) r->Hrec[3 * s + a] /= wsum[s] > 0 ? wsum[s] : 1.0;
    ms_free(wsum, 0);
    // curved (isoparametric) elements: an edge node off the midpoint of its edge
    if (m->order == 2) {
        static const int TE[6][2] = {{0, 1}, {1, 2}, {2, 0}, {3, 0}, {3, 2}, {3, 1}};
        static const int RE[3][2] = {{0, 1}, {1, 2}, {2, 0}};
        int nv = m->dim + 1, ne = m->dim == 3 ? 6 : 3;
        r->curved = ms_calloc((size_t)m->nelem, 1);
        if (!r->curved) return ms_error(MS_ERR_NOMEM, "fem: out of memory (recovery)");
        for (int64_t e = 0; e < m->nelem; e++) {
            const int32_t* c = m->conn + (size_t)e * npe;
            for (int k = 0; k < ne && !r->curved[e]; k++) {
                int a = m->dim == 3 ? TE[k][0] : RE[k][0], b = m->dim == 3 ? TE[k][1] : RE[k][1];
                double dev = 0, len = 0;
                for (int q = 0; q < 3; q++) {
                    double xa = m->x[3 * (size_t)c[a] + q], xb = m->x[3 * (size_t)c[b] + q];
                    double t = m->x[3 * (size_t)c[nv + k] + q] - 0.5 * (xa + xb);
                    dev += t * t;
                    len += (xb - xa) * (xb - xa);
                }
                if (dev > 1e-20 * len) r->curved[e] = 1;
            }
        }
    }
    return locator_build(r);
}

// recovered H at reference point xi of element e
static void rec_H(const ms_fem_result* r, int64_t e, const double xi[3], double H[3])
{
    const fem_mesh* m = &r->mesh;
    double N[FEM_MAXN], dN[FEM_MAXN][3];
    fem_shape(m->dim, m->order, xi, N, dN);
    H[0] = H[1] = H[2] = 0;
    for (int k = 0; k < m->npe; k++) {
        const double* h = r->Hrec + 3 * (size_t)r->eslot[e * m->npe + k];
        for (int a = 0; a < 3; a++) H[a] += N[k] * h[a];
    }
}

// The slurry's field continued into body `body` at x (inside it): a first-order Taylor expansion
// of the recovered slurry field about the point just outside the nearest surface point (value and
// gradient of the recovered polynomial there), down to a depth of 2 grid spacings, constant along
// the normal below. The continuation is C1 across the surface. The map's spline then sees a smooth field where particles can be,
// instead of the jump of H at the surface (which would ring through the spline into the
// slurry). Returns false (caller uses the body's own field) if no slurry lies outside.
static bool slurry_extension(const ms_fem_result* r, int body, const double x[3], double hg, double H[3])
{
    const fem_mesh* m = &r->mesh;
    const int dim = m->dim;
    double d = body_distance(r, body, x);
    if (!isfinite(d)) return false;
    double n[3] = {0, 0, 0}, st = 1e-7 * hg, nn = 0;
    for (int a = 0; a < dim; a++) {
        double xp[3] = {x[0], x[1], x[2]}, xm[3] = {x[0], x[1], x[2]};
        xp[a] += st;
        xm[a] -= st;
        n[a] = (body_distance(r, body, xp) - body_distance(r, body, xm)) / (2 * st);
        nn += n[a] * n[a];
    }
    nn = sqrt(nn);
    if (!(nn > 0.5)) return false; // on a medial axis: no unique normal
    for (int a = 0; a < 3; a++) n[a] /= nn;
    // d >= 0: x lies in a body element but outside the exact surface (the mesh's surface is
    // an approximation): continue from just outside to x itself
    double xs[3], xf[3], xt[3], depth = d < 0 ? fmin(-d, 2.0 * hg) : -d;
    for (int a = 0; a < 3; a++) {
        xs[a] = x[a] - d * n[a];             // surface point
        xf[a] = xs[a] + 0.05 * hg * n[a];    // just outside, in the slurry
        xt[a] = xs[a] - depth * n[a];        // where the extension is evaluated
    }
    if (dim == 2) xs[2] = xf[2] = xt[2] = 0;
    double xi[3];
    int64_t e = locate(r, xf, xi);
    if (e < 0 || m->region[e] != 0) return false;
    // first-order Taylor continuation from xf with the recovered field's gradient there
    double X[3 * FEM_MAXN], N[FEM_MAXN], dN[FEM_MAXN][3], G[FEM_MAXN][3], Hf[3] = {0, 0, 0}, Gf[3][3] = {{0}};
    fem_elem_coords(m, e, X);
    fem_shape(dim, m->order, xi, N, dN);
    fem_grad_phys(dim, m->order, X, dN, N, G, NULL);
    for (int k = 0; k < m->npe; k++) {
        const double* h = r->Hrec + 3 * (size_t)r->eslot[e * m->npe + k];
        for (int a = 0; a < 3; a++) {
            Hf[a] += N[k] * h[a];
            for (int q = 0; q < 3; q++) Gf[a][q] += h[a] * G[k][q];
        }
    }
    for (int a = 0; a < 3; a++) {
        H[a] = Hf[a];
        for (int q = 0; q < 3; q++) H[a] += Gf[a][q] * (xt[q] - xf[q]);
    }
    return true;
}

// The def's map grid into the result (map_dims, map_n, map_origin, map_spacing).
void fem_post_map_grid(ms_fem_result* r)
{
    const ms_fem_map_def* G = &r->def.map;
    const int dim = r->mesh.dim;
    r->map_dims = dim;
    for (int a = 0; a < 3; a++) {
        r->map_n[a] = a < dim ? (size_t)G->cells[a] + 1 : 1;
        r->map_origin[a] = a < dim ? G->origin[a] : 0;
        r->map_spacing[a] = a < dim ? G->spacing[a] : 1;
    }
}

// The sample at grid point (i, j, k): the recovered H, or inside a body (the default) the
// slurry's field continued into it. False if the point is in no element.
static bool sample_point(const ms_fem_result* r, size_t i, size_t j, size_t k, double H[3])
{
    const int dim = r->mesh.dim;
    const double hg = fmax(r->map_spacing[0], fmax(r->map_spacing[1], dim == 3 ? r->map_spacing[2] : 0.0));
    const bool extend = r->def.map.inside == 0;
    double x[3] = {r->map_origin[0] + (double)i * r->map_spacing[0], r->map_origin[1] + (double)j * r->map_spacing[1],
                   dim == 3 ? r->map_origin[2] + (double)k * r->map_spacing[2] : 0.0};
    double xi[3];
    H[0] = H[1] = H[2] = 0;
    int64_t e = locate(r, x, xi);
    if (e < 0) return false;
    if (!extend || r->mesh.region[e] == 0 || !slurry_extension(r, r->mesh.region[e] - 1, x, hg, H)) rec_H(r, e, xi, H);
    return true;
}

static ms_status sample_missing(const ms_fem_result* r, int64_t missing, size_t i, size_t j, size_t k)
{
    const int dim = r->map_dims;
    return ms_error(MS_ERR_INTERNAL, "fem: %lld map grid points were not found in the mesh (first at %g, %g, %g m)", (long long)missing,
                    r->map_origin[0] + (double)i * r->map_spacing[0], r->map_origin[1] + (double)j * r->map_spacing[1],
                    dim == 3 ? r->map_origin[2] + (double)k * r->map_spacing[2] : 0.0);
}

ms_status fem_post_sample_map(ms_fem_result* r)
{
    fem_post_map_grid(r);
    size_t np = r->map_n[0] * r->map_n[1] * r->map_n[2];
    r->map_H = ms_alloc(sizeof(double) * 3 * np);
    if (!r->map_H) return ms_error(MS_ERR_NOMEM, "fem: out of memory (map, %zu points)", np);
    int64_t missing = 0;
    const int64_t npl = (int64_t)np;
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : missing)
    for (int64_t p = 0; p < npl; p++) {
        size_t i = (size_t)p % r->map_n[0], j = ((size_t)p / r->map_n[0]) % r->map_n[1], k = (size_t)p / (r->map_n[0] * r->map_n[1]);
        if (!sample_point(r, i, j, k, r->map_H + 3 * (size_t)p)) missing++;
    }
    if (missing) {
        for (size_t p = 0; p < np; p++) {
            size_t i = p % r->map_n[0], j = (p / r->map_n[0]) % r->map_n[1], k = p / (r->map_n[0] * r->map_n[1]);
            double x[3] = {r->map_origin[0] + (double)i * r->map_spacing[0], r->map_origin[1] + (double)j * r->map_spacing[1],
                           r->map_dims == 3 ? r->map_origin[2] + (double)k * r->map_spacing[2] : 0.0};
            double xi[3];
            if (locate(r, x, xi) < 0) return sample_missing(r, missing, i, j, k);
        }
    }
    return MS_OK;
}

ms_status ms_fem_result_field(const ms_fem_result* r, ms_field** map)
{
    if (!r || !map) return ms_error(MS_ERR_INPUT, "fem: NULL argument");
    *map = NULL;
    if (!r->map_H) return ms_error(MS_ERR_INPUT, "fem: the definition had no map grid (map cells)");
    ms_fieldmap_outside pol = r->def.map.outside == 1 ? MS_FIELDMAP_CLAMP : r->def.map.outside == 2 ? MS_FIELDMAP_FLAG : MS_FIELDMAP_ZERO;
    return ms_field_map_from_grid(r->map_dims, r->map_n, r->map_origin, r->map_spacing, r->map_H, pol, map);
}

// The x line (j, k) of the map grid, sampled from the solution as fem_post_sample_map does
// (the same samples, bit for bit): the rows of a map built per block (field_map_defer).
static ms_status fem_map_row(void* ctx, size_t j, size_t k, double* H)
{
    const ms_fem_result* r = ctx;
    int64_t missing = 0;
    size_t first = 0;
    for (size_t i = 0; i < r->map_n[0]; i++)
        if (!sample_point(r, i, j, k, H + 3 * i) && !missing++) first = i;
    return missing ? sample_missing(r, missing, first, j, k) : MS_OK;
}

ms_status fem_result_map_grid(const ms_fem_result* r, int* dims, size_t n[3], double origin[3], double spacing[3],
                             ms_fieldmap_outside* outside)
{
    const ms_fem_map_def* G = &r->def.map;
    if (!(G->cells[0] || G->cells[1] || (r->mesh.dim == 3 && G->cells[2])))
        return ms_error(MS_ERR_INPUT, "fem: the definition had no map grid (map cells)");
    ms_fem_result* w = (ms_fem_result*)r; // (the grid's description only)
    fem_post_map_grid(w);
    *dims = r->map_dims;
    for (int a = 0; a < 3; a++) { n[a] = r->map_n[a]; origin[a] = r->map_origin[a]; spacing[a] = r->map_spacing[a]; }
    *outside = G->outside == 1 ? MS_FIELDMAP_CLAMP : G->outside == 2 ? MS_FIELDMAP_FLAG : MS_FIELDMAP_ZERO;
    return MS_OK;
}

void fem_result_drop_samples(ms_fem_result* r)
{
    if (!r->map_H) return;
    ms_free(r->map_H, sizeof(double) * 3 * r->map_n[0] * r->map_n[1] * r->map_n[2]);
    r->map_H = NULL;
}

ms_status fem_result_sample_lines(const ms_fem_result* r, size_t L0, size_t L1, double* H, size_t pitch)
{
    int64_t missing = 0, first = -1, nonfinite = -1;
    const int64_t nl = (int64_t)(L1 - L0);
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : missing)
    for (int64_t q = 0; q < nl; q++) {
        const size_t L = L0 + (size_t)q;
        double* h = H + 3 * pitch * (size_t)q;
        for (size_t i = 0; i < r->map_n[0]; i++) {
            if (!sample_point(r, i, L % r->map_n[1], L / r->map_n[1], h + 3 * i)) {
                missing++;
#pragma omp critical
                if (first < 0 || (int64_t)(i + r->map_n[0] * L) < first) first = (int64_t)(i + r->map_n[0] * L);
            }
            for (int c = 0; c < 3; c++)
                if (!isfinite(h[3 * i + (size_t)c])) {
#pragma omp critical
                    if (nonfinite < 0 || (int64_t)(i + r->map_n[0] * L) < nonfinite) nonfinite = (int64_t)(i + r->map_n[0] * L);
                }
        }
    }
    if (missing) {
        const size_t p = (size_t)first;
        return sample_missing(r, missing, p % r->map_n[0], (p / r->map_n[0]) % r->map_n[1], p / (r->map_n[0] * r->map_n[1]));
    }
    if (nonfinite >= 0) {
        const size_t p = (size_t)nonfinite;
        return ms_error(MS_ERR_NAN, "fem: the map sample (%zu, %zu, %zu) is not finite", p % r->map_n[0], (p / r->map_n[0]) % r->map_n[1],
                        p / (r->map_n[0] * r->map_n[1]));
    }
    return MS_OK;
}

static void fem_map_release(void* ctx)
{
    ms_fem_result* r = ctx;
    ms_fem_result_destroy(&r);
}

ms_status ms_fem_result_field_local(ms_fem_result** rp, ms_field** map)
{
    if (!rp || !*rp || !map) return ms_error(MS_ERR_INPUT, "fem: NULL argument");
    *map = NULL;
    ms_fem_result* r = *rp;
    const ms_fem_map_def* G = &r->def.map;
    if (!(G->cells[0] || G->cells[1] || (r->mesh.dim == 3 && G->cells[2])))
        return ms_error(MS_ERR_INPUT, "fem: the definition had no map grid (map cells)");
    *rp = NULL; // the map owns the result from here, also on failure
    fem_post_map_grid(r);
    ms_free(r->map_H, sizeof(double) * 3 * r->map_n[0] * r->map_n[1] * r->map_n[2]); // the rows are sampled again
    r->map_H = NULL;
    ms_fieldmap_outside pol = G->outside == 1 ? MS_FIELDMAP_CLAMP : G->outside == 2 ? MS_FIELDMAP_FLAG : MS_FIELDMAP_ZERO;
    const field_map_rows rows = {fem_map_row, fem_map_release, r, NULL};
    return field_map_defer(r->map_dims, r->map_n, r->map_origin, r->map_spacing, pol, &rows, map);
}

ms_status ms_fem_eval(const ms_fem_result* r, size_t n, const double* x, double* H, int recovered)
{
    if (!r || (n && (!x || !H))) return ms_error(MS_ERR_INPUT, "fem: NULL argument");
    int64_t bad = 0;
    for (size_t i = 0; i < n; i++) {
        double xi[3], p[3] = {x[3 * i], x[3 * i + 1], r->mesh.dim == 3 ? x[3 * i + 2] : 0};
        int64_t e = locate(r, p, xi);
        if (e < 0) { H[3 * i] = H[3 * i + 1] = H[3 * i + 2] = 0; bad++; continue; }
        if (recovered) rec_H(r, e, xi, H + 3 * i);
        else fem_elem_H(r, e, xi, H + 3 * i, NULL);
    }
    if (bad) return ms_error(MS_ERR_RANGE, "fem: %lld of %zu points lie outside the mesh", (long long)bad, n);
    return MS_OK;
}

// ---- output -----------------------------------------------------------------------------------

static void slot_B(const ms_fem_result* r, int32_t region, const double H[3], double B[3], double* mu)
{
    const fem_law* L = &r->laws[region];
    double h = sqrt(H[0] * H[0] + H[1] * H[1] + H[2] * H[2]);
    double m = fem_law_mu(L, h);
    for (int a = 0; a < 3; a++) B[a] = FEM_MU0 * (m * H[a] + L->Mr[a]);
    if (mu) *mu = m;
}

ms_status ms_fem_write_vtu(const ms_fem_result* r, const char* path)
{
    if (!r || !path) return ms_error(MS_ERR_INPUT, "fem: NULL argument");
    const fem_mesh* m = &r->mesh;
    const int npe = m->npe;
    const size_t ns = (size_t)r->nslots, ne = (size_t)m->nelem;
    double* xyz = ms_alloc(sizeof(double) * 3 * ns);
    double* psi = ms_alloc(sizeof(double) * ns);
    double* B = ms_alloc(sizeof(double) * 3 * ns);
    double* Bm = ms_alloc(sizeof(double) * ns);
    double* g2 = ms_calloc(3 * ns, sizeof(double));
    double* gw = ms_calloc(ns, sizeof(double));
    int32_t* sreg = ms_alloc(sizeof(int32_t) * ns);
    int64_t* conn = ms_alloc(sizeof(int64_t) * (size_t)npe * ne);
    int64_t* off = ms_alloc(sizeof(int64_t) * ne);
    uint8_t* types = ms_alloc(ne);
    int32_t* creg = ms_alloc(sizeof(int32_t) * ne);
    double* cmu = ms_alloc(sizeof(double) * ne);
    double* cH = ms_alloc(sizeof(double) * 3 * ne);
    ms_status st = MS_OK;
    if (!xyz || !psi || !B || !Bm || !g2 || !gw || !sreg || !conn || !off || !types || !creg || !cmu || !cH) {
        st = ms_error(MS_ERR_NOMEM, "fem: out of memory (vtu output)");
        goto done;
    }
    for (size_t s = 0; s < ns; s++) {
        int32_t nd = r->slot_node[s];
        for (int a = 0; a < 3; a++) xyz[3 * s + a] = m->x[3 * (size_t)nd + a];
        psi[s] = r->psi[nd];
        slot_B(r, r->slot_region[s], r->Hrec + 3 * s, B + 3 * s, NULL);
        Bm[s] = sqrt(B[3 * s] * B[3 * s] + B[3 * s + 1] * B[3 * s + 1] + B[3 * s + 2] * B[3 * s + 2]);
        sreg[s] = r->slot_region[s];
    }
    // gradient of the recovered |H|^2 at the nodes, averaged per slot
    static const int perm10[10] = {0, 1, 2, 3, 4, 5, 6, 7, 9, 8}; // gmsh -> VTK quadratic tetra
    for (size_t e = 0; e < ne; e++) {
        double X[3 * FEM_MAXN], N[FEM_MAXN], dN[FEM_MAXN][3], G[FEM_MAXN][3];
        fem_elem_coords(m, (int64_t)e, X);
        double w = elem_measure(m, (int64_t)e);
        for (int k = 0; k < npe; k++) {
            fem_shape(m->dim, m->order, fem_ref_node(m->dim, m->order, k), N, dN);
            fem_grad_phys(m->dim, m->order, X, dN, N, G, NULL);
            double Hk[3] = {0, 0, 0}, dH[3][3] = {{0}};
            for (int j = 0; j < npe; j++) {
                const double* h = r->Hrec + 3 * (size_t)r->eslot[e * npe + j];
                for (int a = 0; a < 3; a++) {
                    Hk[a] += N[j] * h[a];
                    for (int b = 0; b < 3; b++) dH[a][b] += h[a] * G[j][b];
                }
            }
            int32_t s = r->eslot[e * npe + k];
            for (int b = 0; b < 3; b++) g2[3 * (size_t)s + b] += w * 2.0 * (Hk[0] * dH[0][b] + Hk[1] * dH[1][b] + Hk[2] * dH[2][b]);
            gw[s] += w;
        }
        for (int k = 0; k < npe; k++) conn[e * npe + k] = r->eslot[e * npe + (npe == 10 ? perm10[k] : k)];
        off[e] = (int64_t)((e + 1) * (size_t)npe);
        types[e] = m->dim == 3 ? (m->order == 1 ? 10 : 24) : (m->order == 1 ? 5 : 22);
        creg[e] = m->region[e];
        double xc[3] = {0.25, 0.25, 0.25};
        if (m->dim == 2) { xc[0] = xc[1] = 1.0 / 3.0; xc[2] = 0; }
        fem_elem_H(r, (int64_t)e, xc, cH + 3 * e, NULL);
        double Bc[3];
        slot_B(r, m->region[e], cH + 3 * e, Bc, &cmu[e]);
    }
    for (size_t s = 0; s < ns; s++)
        for (int b = 0; b < 3; b++) g2[3 * s + b] /= gw[s] > 0 ? gw[s] : 1.0;
    {
        vtk_array pa[6] = {{"psi", VTK_F64, 1, psi}, {"H", VTK_F64, 3, r->Hrec}, {"B", VTK_F64, 3, B},
                           {"B_magnitude", VTK_F64, 1, Bm}, {"grad_H2", VTK_F64, 3, g2}, {"region", VTK_I32, 1, sreg}};
        vtk_array ca[3] = {{"region", VTK_I32, 1, creg}, {"mu_r", VTK_F64, 1, cmu}, {"H_cell", VTK_F64, 3, cH}};
        st = vtk_write_unstructured(path, ns, xyz, ne, conn, off, types, pa, 6, ca, 3);
    }
done:
    ms_free(xyz, 0); ms_free(psi, 0); ms_free(B, 0); ms_free(Bm, 0); ms_free(g2, 0); ms_free(gw, 0); ms_free(sreg, 0);
    ms_free(conn, 0); ms_free(off, 0); ms_free(types, 0); ms_free(creg, 0); ms_free(cmu, 0); ms_free(cH, 0);
    return st;
}

ms_status ms_fem_write_msh(const ms_fem_result* r, const char* path)
{
    if (!r || !path) return ms_error(MS_ERR_INPUT, "fem: NULL argument");
    const fem_mesh* m = &r->mesh;
    core_afile af;
    MS_TRY(core_afile_open(&af, path));
    FILE* f = af.fp;
    int et = m->dim == 3 ? (m->order == 1 ? 4 : 11) : (m->order == 1 ? 2 : 9);
    int ft = m->dim == 3 ? (m->order == 1 ? 2 : 9) : (m->order == 1 ? 1 : 8);
    fprintf(f, "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n%d\n", m->nregions + 1);
    fprintf(f, "%d 1 \"slurry\"\n", m->dim);
    for (int b = 0; b + 1 < m->nregions; b++) {
        const char* nm = r->def.bodies[b].name;
        if (nm[0]) fprintf(f, "%d %d \"%.*s\"\n", m->dim, 2 + b, MS_FEM_NAME_MAX, nm);
        else fprintf(f, "%d %d \"body%d\"\n", m->dim, 2 + b, b);
    }
    fprintf(f, "%d 1000 \"boundary\"\n$EndPhysicalNames\n$Nodes\n%lld\n", m->dim - 1, (long long)m->nnodes);
    for (int64_t i = 0; i < m->nnodes; i++)
        fprintf(f, "%lld %.17g %.17g %.17g\n", (long long)i + 1, m->x[3 * i], m->x[3 * i + 1], m->x[3 * i + 2]);
    fprintf(f, "$EndNodes\n$Elements\n%lld\n", (long long)(m->nelem + m->nbface));
    int64_t id = 1;
    for (int64_t fc = 0; fc < m->nbface; fc++) {
        fprintf(f, "%lld %d 2 1000 1000", (long long)id++, ft);
        for (int k = 0; k < m->npf; k++) fprintf(f, " %d", m->bconn[fc * m->npf + k] + 1);
        fputc('\n', f);
    }
    for (int64_t e = 0; e < m->nelem; e++) {
        fprintf(f, "%lld %d 2 %d %d", (long long)id++, et, m->region[e] + 1, m->region[e] + 1);
        for (int k = 0; k < m->npe; k++) fprintf(f, " %d", m->conn[e * m->npe + k] + 1);
        fputc('\n', f);
    }
    fprintf(f, "$EndElements\n");
    return core_afile_commit(&af);
}

void fem_map_csv_header(FILE* f, int dims) { fputs(dims == 3 ? "x,y,z,Hx,Hy,Hz\n" : "x,y,Hx,Hy,Hz\n", f); }

void fem_map_csv_lines(FILE* f, int dims, const size_t n[3], const double origin[3], const double spacing[3], size_t L0,
                       size_t L1, const double* H, size_t pitch)
{
    const bool d3 = dims == 3;
    for (size_t L = L0; L < L1; L++) {
        const size_t j = L % n[1], k = L / n[1];
        const double y = origin[1] + (double)j * spacing[1], z = origin[2] + (double)k * spacing[2];
        const double* h = H + 3 * pitch * (L - L0);
        for (size_t i = 0; i < n[0]; i++, h += 3) {
            double x = origin[0] + (double)i * spacing[0];
            if (d3) fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", x, y, z, h[0], h[1], h[2]);
            else fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g\n", x, y, h[0], h[1], h[2]);
        }
    }
}

ms_status ms_fem_write_map_csv(const ms_fem_result* r, const char* path)
{
    if (!r || !path) return ms_error(MS_ERR_INPUT, "fem: NULL argument");
    if (!r->map_H) return ms_error(MS_ERR_INPUT, "fem: the definition had no map grid (map cells)");
    core_afile af;
    MS_TRY(core_afile_open(&af, path));
    fem_map_csv_header(af.fp, r->map_dims);
    fem_map_csv_lines(af.fp, r->map_dims, r->map_n, r->map_origin, r->map_spacing, 0, r->map_n[1] * r->map_n[2], r->map_H, r->map_n[0]);
    return core_afile_commit(&af);
}

// ---- forces and errors ------------------------------------------------------------------------

// The Maxwell-stress shell width when none is given: 0.45 x the gap to the nearest other body and
// to the boundary, at most 2 x the body's size; a body that touches the boundary (clipped,
// through the domain) ignores it: the boundary term makes the formula exact whatever xi does on
// the boundary. Returns 0 when the body touches another body.
static double maxwell_shell_width(const ms_fem_result* r, int body)
{
    const fem_mesh* m = &r->mesh;
    const int dim = m->dim, npe = m->npe;
    double dmin = INFINITY, dbnd = INFINITY, size = 0;
    for (int i = 0; i < r->nprims; i++) {
        const fem_prim* p = &r->prims[i];
        if (p->body != body) continue;
        double sz = p->type == FEM_PRIM_POLYGON ? fmin(p->half[0], p->half[1])
                    : p->type == FEM_PRIM_BOX ? fmin(p->half[0], fmin(p->half[1], dim == 3 ? p->half[2] : INFINITY)) : p->r;
        size = fmax(size, sz);
    }
    for (int64_t e = 0; e < m->nelem; e++) {
        int g = m->region[e];
        if (g == 0 || g == body + 1) continue;
        for (int k = 0; k < npe; k++) dmin = fmin(dmin, body_distance(r, body, m->x + 3 * (size_t)m->conn[e * npe + k]));
    }
    for (int64_t f = 0; f < m->nbface * m->npf; f++) dbnd = fmin(dbnd, body_distance(r, body, m->x + 3 * (size_t)m->bconn[f]));
    if (dbnd > 1e-6 * size) dmin = fmin(dmin, dbnd);
    double delta = fmin(0.45 * dmin, 2.0 * size);
    return delta > 0 ? delta : 0.0;
}

// The weight as a finite-element function: xi_h = interpolant of xi(dist / delta) at the nodes
// (a C2 quintic step), 1 on the body's own nodes (curved surfaces, round-off).
static void maxwell_weight(const ms_fem_result* r, int body, double delta, double* xi)
{
    const fem_mesh* m = &r->mesh;
    const int npe = m->npe;
    for (int64_t i = 0; i < m->nnodes; i++) {
        double s = body_distance(r, body, m->x + 3 * i) / delta;
        xi[i] = s <= 0 ? 1.0 : s >= 1 ? 0.0 : 1.0 - s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    }
    for (int64_t e = 0; e < m->nelem; e++)
        if (m->region[e] == body + 1)
            for (int k = 0; k < npe; k++) xi[m->conn[e * npe + k]] = 1.0;
}

// Volume term: acc -= int_fluid T(H_h) : grad xi_h dV over the fluid elements where xi_h varies.
static void maxwell_volume_term(const ms_fem_result* r, const double* xi, double acc[3])
{
    const fem_mesh* m = &r->mesh;
    const int dim = m->dim, npe = m->npe;
    const fem_quad* q = fem_quad_cell(dim, 5);
    const double muf = FEM_MU0 * r->def.mu_f;
    double N[FEM_MAXQ][FEM_MAXN], dN[FEM_MAXQ][FEM_MAXN][3];
    for (int p = 0; p < q->n; p++) fem_shape(dim, m->order, q->xi[p], N[p], dN[p]);
    for (int64_t e = 0; e < m->nelem; e++) {
        if (m->region[e] != 0) continue;
        const int32_t* c = m->conn + (size_t)e * npe;
        double x0 = xi[c[0]];
        bool flat = true;
        for (int k = 1; k < npe && flat; k++) flat = xi[c[k]] == x0;
        if (flat) continue;
        double X[3 * FEM_MAXN], G[FEM_MAXN][3];
        fem_elem_coords(m, e, X);
        for (int p = 0; p < q->n; p++) {
            double xq[3];
            double det = fem_grad_phys(dim, m->order, X, dN[p], N[p], G, xq);
            double H[3], gp[3] = {0, 0, 0}, gx[3] = {0, 0, 0};
            for (int k = 0; k < npe; k++)
                for (int a = 0; a < 3; a++) {
                    gp[a] += r->psi[c[k]] * G[k][a];
                    gx[a] += xi[c[k]] * G[k][a];
                }
            fem_H_from_grad(r, 0, gp, xq, H);
            double H2 = H[0] * H[0] + H[1] * H[1] + H[2] * H[2];
            double w = q->w[p] * fabs(det);
            for (int i = 0; i < 3; i++) {
                double t = 0;
                for (int j = 0; j < 3; j++) t += muf * (H[i] * H[j] - (i == j ? 0.5 * H2 : 0.0)) * gx[j];
                acc[i] -= w * t;
            }
        }
    }
}

// The fluid element behind boundary face f (-1 if none): the element whose vertices hold the
// face's; es/el is the node -> elements table of the faces' vertices.
static int64_t maxwell_face_owner(const fem_mesh* m, const int64_t* es, const int32_t* el, int64_t f)
{
    const int npf = m->npf, npe = m->npe, dim = m->dim, fv = dim; // face vertices: 3 or 2
    const int32_t* c = m->bconn + (size_t)f * npf;
    for (int64_t t = es[c[0]]; t < es[c[0] + 1]; t++) {
        const int32_t* ec = m->conn + (size_t)el[t] * npe;
        int hit = 0;
        for (int k = 0; k < fv; k++)
            for (int j = 0; j <= dim; j++) hit += ec[j] == c[k];
        if (hit == fv) return m->region[el[t]] == 0 ? el[t] : -1;
    }
    return -1;
}

// + oint_Gamma xi T n dS over boundary face f, with H from its owner element.
static void maxwell_face_term(const ms_fem_result* r, const double* xi, int64_t f, int64_t owner, const double mc[3], double acc[3])
{
    const fem_mesh* m = &r->mesh;
    const int npf = m->npf, dim = m->dim;
    const int32_t* c = m->bconn + (size_t)f * npf;
    const fem_quad* fq = fem_quad_face(dim, 5);
    const double muf = FEM_MU0 * r->def.mu_f;
    double Xf[3 * FEM_MAXN];
    for (int k = 0; k < npf; k++)
        for (int a = 0; a < 3; a++) Xf[3 * k + a] = m->x[3 * (size_t)c[k] + a];
    for (int p = 0; p < fq->n; p++) {
        double Nf[FEM_MAXN], dNf[FEM_MAXN][2], xq[3] = {0, 0, 0}, t1[3] = {0, 0, 0}, t2[3] = {0, 0, 0}, xiq = 0;
        fem_face_shape(dim, m->order, fq->xi[p], Nf, dNf);
        for (int k = 0; k < npf; k++) {
            xiq += Nf[k] * xi[c[k]];
            for (int a = 0; a < 3; a++) {
                xq[a] += Nf[k] * Xf[3 * k + a];
                t1[a] += dNf[k][0] * Xf[3 * k + a];
                t2[a] += dNf[k][1] * Xf[3 * k + a];
            }
        }
        double nv[3];
        fem_face_normal(dim, t1, t2, nv);
        double js = sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
        for (int a = 0; a < 3; a++) nv[a] /= js;
        if ((xq[0] - mc[0]) * nv[0] + (xq[1] - mc[1]) * nv[1] + (xq[2] - mc[2]) * nv[2] < 0)
            for (int a = 0; a < 3; a++) nv[a] = -nv[a];
        double rxi[3], H[3];
        elem_xi(m, owner, xq, rxi, r->curved && r->curved[owner]);
        fem_elem_H(r, owner, rxi, H, NULL);
        double H2 = H[0] * H[0] + H[1] * H[1] + H[2] * H[2], Hn = H[0] * nv[0] + H[1] * nv[1] + H[2] * nv[2];
        double w = fq->w[p] * js * xiq;
        for (int i = 0; i < 3; i++) acc[i] += w * muf * (H[i] * Hn - 0.5 * H2 * nv[i]);
    }
}

// Outer boundary: + oint_Gamma xi T n dS over the faces where xi is not zero.
static ms_status maxwell_boundary_term(const ms_fem_result* r, const double* xi, double acc[3])
{
    const fem_mesh* m = &r->mesh;
    const int npf = m->npf, npe = m->npe, dim = m->dim;
    int64_t nf = 0;
    for (int64_t f = 0; f < m->nbface; f++)
        for (int k = 0; k < npf; k++)
            if (xi[m->bconn[f * npf + k]] != 0) { nf++; break; }
    if (nf == 0) return MS_OK;
    // node -> elements for the vertices
    int64_t* es = ms_calloc((size_t)m->nnodes + 1, sizeof(int64_t));
    if (!es) return ms_error(MS_ERR_NOMEM, "fem: out of memory (Maxwell force)");
    for (int64_t e = 0; e < m->nelem; e++)
        for (int k = 0; k <= dim; k++) es[m->conn[e * npe + k] + 1]++;
    for (int64_t i = 0; i < m->nnodes; i++) es[i + 1] += es[i];
    int32_t* el = ms_alloc(sizeof(int32_t) * (size_t)(es[m->nnodes] ? es[m->nnodes] : 1));
    int64_t* fill = ms_alloc(sizeof(int64_t) * (size_t)m->nnodes);
    if (!el || !fill) { ms_free(es, 0); ms_free(el, 0); ms_free(fill, 0); return ms_error(MS_ERR_NOMEM, "fem: out of memory (Maxwell force)"); }
    memcpy(fill, es, sizeof(int64_t) * (size_t)m->nnodes);
    for (int64_t e = 0; e < m->nelem; e++)
        for (int k = 0; k <= dim; k++) el[fill[m->conn[e * npe + k]]++] = (int32_t)e;
    ms_free(fill, 0);
    double lo[3], hi[3];
    fem_mesh_box(&r->def, lo, hi);
    double mc[3] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
    for (int64_t f = 0; f < m->nbface; f++) {
        const int32_t* c = m->bconn + (size_t)f * npf;
        bool any = false;
        for (int k = 0; k < npf; k++) any = any || xi[c[k]] != 0;
        if (!any) continue;
        int64_t owner = maxwell_face_owner(m, es, el, f);
        if (owner >= 0) maxwell_face_term(r, xi, f, owner, mc, acc);
    }
    ms_free(es, 0);
    ms_free(el, 0);
    return MS_OK;
}

// The Maxwell-stress force on a body with the weight xi_h: then T(H_h) : grad xi_h is a polynomial
// on straight elements (exact quadrature), a uniform field gives exactly zero force, and the result
// is the virtual-work force of the discrete solution for the displacement field xi_h (Coulomb 1983).
ms_status fem_force_maxwell_delta(const ms_fem_result* r, int body, double delta, double F[3])
{
    if (!r || !F) return ms_error(MS_ERR_INPUT, "fem: NULL argument");
    F[0] = F[1] = F[2] = 0;
    if (body < 0 || body >= r->def.nbodies) return ms_error(MS_ERR_INPUT, "fem: body index %d out of range (0 .. %d)", body, r->def.nbodies - 1);
    if (r->def.bodies[body].type == MS_FEM_COIL)
        return ms_error(MS_ERR_INPUT, "fem: body %d is a coil (a source field, not meshed): no Maxwell-stress force on it", body);
    const fem_mesh* m = &r->mesh;
    if (!(delta > 0)) {
        delta = maxwell_shell_width(r, body);
        if (!(delta > 0))
            return ms_error(MS_ERR_INPUT, "fem: body %d touches another body: no room for the Maxwell-stress shell", body);
    }
    double* xi = ms_alloc(sizeof(double) * (size_t)m->nnodes);
    if (!xi) return ms_error(MS_ERR_NOMEM, "fem: out of memory (Maxwell force)");
    maxwell_weight(r, body, delta, xi);
    double acc[3] = {0, 0, 0};
    maxwell_volume_term(r, xi, acc);
    ms_status st = maxwell_boundary_term(r, xi, acc);
    ms_free(xi, 0);
    if (st != MS_OK) return st;
    F[0] = acc[0];
    F[1] = acc[1];
    F[2] = m->dim == 3 ? acc[2] : 0.0;
    return MS_OK;
}

ms_status ms_fem_force_maxwell(const ms_fem_result* r, int body, double F[3]) { return fem_force_maxwell_delta(r, body, 0.0, F); }

ms_status fem_l2_error_H(const ms_fem_result* r, int region_sel, fem_exact_fn exact, void* ctx, double* rel_err)
{
    if (!r || !exact || !rel_err) return ms_error(MS_ERR_INPUT, "fem: NULL argument");
    const fem_mesh* m = &r->mesh;
    const int dim = m->dim, npe = m->npe;
    int sel = region_sel < 0 ? 0 : region_sel;
    const fem_quad* q = fem_quad_cell(dim, 5);
    double N[FEM_MAXQ][FEM_MAXN], dN[FEM_MAXQ][FEM_MAXN][3];
    for (int p = 0; p < q->n; p++) fem_shape(dim, m->order, q->xi[p], N[p], dN[p]);
    double num = 0, den = 0;
    for (int64_t e = 0; e < m->nelem; e++) {
        if (m->region[e] != sel) continue;
        double X[3 * FEM_MAXN], G[FEM_MAXN][3];
        fem_elem_coords(m, e, X);
        const int32_t* c = m->conn + (size_t)e * npe;
        for (int p = 0; p < q->n; p++) {
            double xq[3];
            double det = fem_grad_phys(dim, m->order, X, dN[p], N[p], G, xq);
            double H[3], gp[3] = {0, 0, 0}, He[3];
            for (int k = 0; k < npe; k++)
                for (int a = 0; a < 3; a++) gp[a] += r->psi[c[k]] * G[k][a];
            fem_H_from_grad(r, sel, gp, xq, H);
            exact(xq, He, ctx);
            double w = q->w[p] * fabs(det);
            for (int a = 0; a < dim; a++) {
                num += w * (H[a] - He[a]) * (H[a] - He[a]);
                den += w * He[a] * He[a];
            }
        }
    }
    *rel_err = den > 0 ? sqrt(num / den) : sqrt(num);
    return MS_OK;
}
