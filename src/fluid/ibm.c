// Immersed solids: the DEM walls (src/shape/: planes, boxes, cylinders of any axis, drums)
// inside the fluid box, by direct forcing with reconstruction along the surface normal
// [Fadlun et al., JCP 161 (2000) 35; Balaras, Comput. Fluids 33 (2004) 375]:
//   solid nodes  (signed distance d <= 0):  u = u_s(x);
//   forced nodes (d > 0, a grid neighbour solid):  u = d / (d + D) u(x + D n) + D / (d + D) u_s(x - d n),
// the velocity interpolated (trilinear) at a probe a distance D = |h n| beyond the node along
// the outward normal n, so that u varies linearly from the wall's surface velocity u_s (zero
// for a fixed wall; v + omega x (x - x_r) for a moving one) on the surface (second order for the
// no-slip condition). The reconstruction is a fixed affine map, applied to the predicted
// velocity before the projection (three sweeps, as probes may touch other forced nodes).
// The distance d is the shapes' (the nearest wall's); n is its gradient by central differences.
// Walls that lie on or outside the fluid box (a container box equal to the domain, a plane
// on a boundary) are left to the boundary conditions of the box.
//
// fluid.ibm.method: ghost_cell [Tseng & Ferziger, JCP 192 (2003) 593; Mittal et al., JCP 227
// (2008) 4825] moves the imposed layer one node inward: every liquid node (d > 0) solves the
// momentum equation, and the solid nodes next to one (d <= 0) are ghosts whose value continues
// the liquid's profile linearly through the surface,
//   ghost nodes (d <= 0, a grid neighbour liquid):  u = (d / D) u(x_I) + (1 - d / D) u_s(x - d n),
// x_I = x + (D - d) n the image point a distance D beyond the surface, so that the linear
// profile through u_s at the surface and u(x_I) vanishes (relative to u_s) on the surface
// itself. The same affine map (weights scaled by d / D <= 0) is applied by fl_ibm_apply; a
// ghost's own weight in its image stencil is solved for at build time. A liquid node on the far
// side of its ghost's normal means the solid is thinner than the ghost layer: refused.
#include <math.h>
#include <string.h>

#include "fluid/fluid_internal.h"

// The immersed shapes: the walls' (a container box as its six faces), less those clear of the
// fluid box (in 2-D, of its mid-plane).
static ms_status shapes_build(ms_fluid* f)
{
    const fl_grid* G = &f->g;
    const double tol = 1e-9 * (G->h[0] + G->h[1] + G->h[2]);
    double lo[3] = {G->lo[0], G->lo[1], G->lo[2]}, hi[3] = {G->hi[0], G->hi[1], G->hi[2]};
    if (G->dim == 2) lo[2] = hi[2] = 0.5 * (G->lo[2] + G->hi[2]);
    shape parts[SHAPE_MAX_PARTS];
    int cnt = 0;
    for (int k = 0; k < f->nwalls; k++) {
        if (shape_has_table(&f->walls[k])) // the boundary velocities are set up once, at t = 0
            return ms_error(MS_ERR_INPUT, "walls[%d] ('%s'): a wall with a motion table (velocity_table, "
                            "angular_velocity_table) is not supported in the fluid's immersed boundary yet; give it "
                            "a constant velocity / angular_velocity", k, f->walls[k].name);
        cnt += shape_build(&f->walls[k], parts);
    }
    if (f->shapes) ms_free(f->shapes, 0);
    f->shapes = ms_alloc(sizeof(shape) * (size_t)(cnt + 1));
    if (!f->shapes) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    f->nshapes = 0;
    f->ibm_moving = false;
    for (int k = 0; k < f->nwalls; k++) {
        int np = shape_build(&f->walls[k], parts);
        for (int q = 0; q < np; q++) {
            const shape* sp = &parts[q];
            if (sp->ops->clear_of && sp->ops->clear_of(sp, lo, hi, tol)) continue;
            f->shapes[f->nshapes++] = *sp;
            if (sp->moving) f->ibm_moving = true;
        }
    }
    return MS_OK;
}

static double shape_sdf(const shape* s, const double x[3])
{
    double d, n[3];
    return shape_distance(s, x, &d, n) ? d : INFINITY;
}

// Signed distance to the nearest shape (> 0 in the liquid), its gradient and the shape's index.
static double sdf_nearest(const ms_fluid* f, const double x[3], double nrm[3], int* which)
{
    double d = INFINITY;
    int best = -1;
    for (int k = 0; k < f->nshapes; k++) {
        double q = shape_sdf(&f->shapes[k], x);
        if (q < d) { d = q; best = k; }
    }
    if (which) *which = best;
    if (nrm) {
        nrm[0] = nrm[1] = nrm[2] = 0;
        if (best >= 0 && isfinite(d)) {
            const shape* w = &f->shapes[best];
            double e = 1e-4 * (f->g.h[0] < f->g.h[1] ? f->g.h[0] : f->g.h[1]);
            double l2 = 0;
            for (int a = 0; a < f->g.dim; a++) {
                double xp[3] = {x[0], x[1], x[2]}, xm[3] = {x[0], x[1], x[2]};
                xp[a] += e;
                xm[a] -= e;
                nrm[a] = (shape_sdf(w, xp) - shape_sdf(w, xm)) / (2 * e);
                l2 += nrm[a] * nrm[a];
            }
            if (l2 > 0) for (int a = 0; a < 3; a++) nrm[a] /= sqrt(l2);
        }
    }
    return d;
}

double fl_sdf(const ms_fluid* f, const double x[3], double nrm[3]) { return sdf_nearest(f, x, nrm, NULL); }

// Cells whose faces are all imposed (solid or forced nodes, Dirichlet boundary faces). The
// momentum equation of a free node never reads their pressure, and the projection, which
// corrects the imposed nodes too, makes it drift from step to step (the reconstruction restores
// what the correction changed). It is meaningless; it is overwritten by the average of the
// neighbours, in layers from the liquid, so that pressure and its gradient sampled next to a
// solid (the pressure-gradient force on particles) stay smooth.
static ms_status dead_cells_build(ms_fluid* f)
{
    const fl_grid* G = &f->g;
    uint8_t* state = ms_calloc(G->size, 1); // 0 liquid, 1 dead unassigned, 2 dead assigned
    if (!state) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    size_t nd = 0;
    for (int k = 0; k < G->n[2]; k++)
        for (int j = 0; j < G->n[1]; j++)
            for (int i = 0; i < G->n[0]; i++) {
                int id[3] = {i, j, k};
                bool open = false;
                if (f->cell_open) open = f->cell_open[fl_idx(G, i, j, k)]; // cut cell: the cells of the pressure equation
                else
                for (int d = 0; d < G->dim && !open; d++)
                    for (int s = 0; s < 2 && !open; s++) {
                        int fid[3] = {i, j, k};
                        fid[d] = id[d] + s;
                        if (G->per[d] && fid[d] == G->n[d]) fid[d] = 0;
                        uint8_t t = f->mask[d][fl_idx(G, fid[0], fid[1], fid[2])];
                        if (t == FL_FREE) open = true;
                    }
                if (!open) { state[fl_idx(G, i, j, k)] = 1; nd++; }
            }
    f->ndead = 0;
    f->dead = ms_alloc((nd + 1) * sizeof(fl_dead_cell));
    if (!f->dead) { ms_free(state, 0); return ms_error(MS_ERR_NOMEM, "fluid: out of memory"); }
    while (f->ndead < nd) {
        size_t before = f->ndead;
        size_t layer0 = f->ndead;
        for (int k = 0; k < G->n[2]; k++)
            for (int j = 0; j < G->n[1]; j++)
                for (int i = 0; i < G->n[0]; i++) {
                    size_t m = fl_idx(G, i, j, k);
                    if (state[m] != 1) continue;
                    int id[3] = {i, j, k};
                    fl_dead_cell c = {m, {0}, 0};
                    for (int d = 0; d < G->dim; d++)
                        for (int s = -1; s <= 1; s += 2) {
                            int nid[3] = {i, j, k};
                            nid[d] = id[d] + s;
                            if (G->per[d]) nid[d] = (nid[d] + G->n[d]) % G->n[d];
                            else if (nid[d] < 0 || nid[d] >= G->n[d]) continue;
                            size_t q = fl_idx(G, nid[0], nid[1], nid[2]);
                            if (state[q] == 0 || state[q] == 2) c.nb[c.nnb++] = q;
                        }
                    if (c.nnb) f->dead[f->ndead++] = c;
                }
        for (size_t q = layer0; q < f->ndead; q++) state[f->dead[q].m] = 2; // the layer is done
        if (f->ndead == before) break; // cut off from the liquid entirely: left at zero
    }
    ms_free(state, 0);
    return MS_OK;
}

// Ghost-cell method: the pressure of solid cells next to liquid ones continues the liquid's
// with zero normal derivative, p = p(x + (D - d) n) (the image point a distance D beyond the
// surface) [Tseng & Ferziger 2003], so that the pressure gradient that drives the liquid nodes
// next to the surface does not read the pressure solved inside the solid.
static ms_status pressure_ghosts_build(ms_fluid* f)
{
    const fl_grid* G = &f->g;
    for (int pass = 0; pass < 2; pass++) {
        size_t cnt = 0;
        for (int k = 0; k < G->n[2]; k++)
            for (int j = 0; j < G->n[1]; j++)
                for (int i = 0; i < G->n[0]; i++) {
                    size_t m = fl_idx(G, i, j, k);
                    // cut cell: the closed cells next to open ones (the open cells' pressure is solved)
                    const uint8_t* liq = f->cell_open;
                    if (liq ? liq[m] : !f->solid_cell[m]) continue;
                    int id[3] = {i, j, k};
                    bool near = false;
                    for (int a = 0; a < G->dim && !near; a++)
                        for (int sg = -1; sg <= 1; sg += 2) {
                            int nid[3] = {i, j, k};
                            nid[a] = id[a] + sg;
                            if (G->per[a]) nid[a] = (nid[a] + G->n[a]) % G->n[a];
                            else if (nid[a] < 0 || nid[a] >= G->n[a]) continue;
                            size_t q = fl_idx(G, nid[0], nid[1], nid[2]);
                            if (liq ? liq[q] : !f->solid_cell[q]) near = true;
                        }
                    if (!near) continue;
                    if (pass) {
                        double x[3], nrm[3];
                        fl_node_pos(G, 3, i, j, k, x);
                        double d = fl_sdf(f, x, nrm), D = 0;
                        for (int a = 0; a < G->dim; a++) D += nrm[a] * nrm[a] * G->h[a] * G->h[a];
                        D = sqrt(D);
                        if (d > 0) d = 0;
                        double xq[3];
                        for (int a = 0; a < 3; a++) xq[a] = x[a] + (D - d) * nrm[a];
                        fl_ibm_node* nd = &f->pghost[cnt];
                        memset(nd, 0, sizeof *nd);
                        nd->node = m;
                        int nc = fl_interp_stencil(G, 3, xq, nd->idx, nd->w);
                        double self = 0;
                        for (int q = 0; q < nc; q++)
                            if (nd->idx[q] == m) { self += nd->w[q]; nd->w[q] = 0; }
                        for (int q = 0; q < nc; q++) nd->w[q] /= 1.0 - self;
                        for (int q = nc; q < 8; q++) { nd->idx[q] = m; nd->w[q] = 0; }
                    }
                    cnt++;
                }
        if (!pass) {
            f->pghost = ms_alloc((cnt + 1) * sizeof(fl_ibm_node));
            if (!f->pghost) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
        } else f->npghost = cnt;
    }
    return MS_OK;
}

void fl_ibm_pressure_fill(ms_fluid* f, double* p)
{
    for (size_t q = 0; q < f->ndead; q++) {
        const fl_dead_cell* c = &f->dead[q];
        double s = 0;
        for (int k = 0; k < c->nnb; k++) s += p[c->nb[k]];
        p[c->m] = s / c->nnb;
    }
    for (int sweep = 0; sweep < 3 && f->npghost; sweep++) // after the dead cells: their values may be read here
        for (size_t q = 0; q < f->npghost; q++) {
            const fl_ibm_node* nd = &f->pghost[q];
            double s = 0;
            for (int k = 0; k < 8; k++) s += nd->w[k] * p[nd->idx[k]];
            p[nd->node] = s;
        }
}

// Ghost-cell method: the links from liquid nodes to solid grid neighbours (fl_cut_link), the
// crossing of the surface found on the grid line by regula falsi on the signed distance.
static ms_status cut_links_build(ms_fluid* f)
{
    const fl_grid* G = &f->g;
    for (int c = 0; c < G->dim; c++) {
        const uint8_t* mk = f->mask[c];
        int hi[3];
        for (int d = 0; d < 3; d++) hi[d] = (d == c && !G->per[d]) ? G->n[d] + 1 : G->n[d];
        for (int pass = 0; pass < 2; pass++) {
            size_t cnt = 0;
            for (int k = 0; k < hi[2]; k++)
                for (int j = 0; j < hi[1]; j++)
                    for (int i = 0; i < hi[0]; i++) {
                        size_t m = fl_idx(G, i, j, k);
                        if (mk[m] != FL_FREE) continue;
                        for (int a = 0; a < G->dim; a++)
                            for (int sg = -1; sg <= 1; sg += 2) {
                                size_t nb = m + (size_t)(sg * G->st[a]);
                                if (mk[nb] != FL_FORCED && mk[nb] != FL_SOLID) continue;
                                if (pass) {
                                    double x0[3], x[3];
                                    fl_node_pos(G, c, i, j, k, x0);
                                    double t0 = 0, t1 = 1, g0 = fl_sdf(f, x0, NULL), g1;
                                    memcpy(x, x0, sizeof x);
                                    x[a] += sg * G->h[a];
                                    g1 = fl_sdf(f, x, NULL);
                                    double t = 1;
                                    for (int it = 0; it < 40 && g0 > 0 && g1 < 0; it++) { // Illinois regula falsi
                                        t = (t0 * g1 - t1 * g0) / (g1 - g0);
                                        memcpy(x, x0, sizeof x);
                                        x[a] += sg * t * G->h[a];
                                        double gt = fl_sdf(f, x, NULL);
                                        if (fabs(gt) < 1e-12 * G->h[a]) break;
                                        if ((gt > 0) == (g0 > 0)) { t0 = t; g0 = gt; g1 *= 0.5; }
                                        else { t1 = t; g1 = gt; g0 *= 0.5; }
                                    }
                                    if (t < 1e-3) t = 1e-3; // a node on the surface: a stiff but finite link
                                    fl_cut_link* L = &f->cut[c][cnt];
                                    L->m = m;
                                    L->s = sg * G->st[a];
                                    L->d = a;
                                    L->coef = 1.0 / t;
                                    L->ub = 0;
                                    L->sw = 0;
                                    L->kd = L->coef - 1.0;
                                    // cut cell, quadratic_links: the parabola through u(m - s), u(m) and the
                                    // surface value [Shortley & Weller 1938], unless the opposite
                                    // neighbour is not liquid too (a gap of one node: the linear link)
                                    if (f->def.ibm_method == MS_IBM_CUT_CELL && f->def.ibm_quadratic_links && mk[m - (size_t)(sg * G->st[a])] == FL_FREE) {
                                        L->sw = (1.0 - t) / (1.0 + t);
                                        L->kd = 2.0 * (L->coef - 1.0);
                                    }
                                    if (f->ibm_moving) {
                                        int which;
                                        double v[3];
                                        memcpy(x, x0, sizeof x);
                                        x[a] += sg * t * G->h[a];
                                        sdf_nearest(f, x, NULL, &which);
                                        if (which >= 0) { shape_velocity(&f->shapes[which], x, v); L->ub = v[c]; }
                                    }
                                    f->cutdiag[c][m] += L->kd / (G->h[a] * G->h[a]);
                                }
                                cnt++;
                            }
                    }
            if (!pass) {
                f->cut[c] = ms_alloc((cnt + 1) * sizeof(fl_cut_link));
                f->cutdiag[c] = fl_alloc(G);
                if (!f->cut[c] || !f->cutdiag[c]) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
            } else f->ncut[c] = cnt;
        }
    }
    return MS_OK;
}

// Cut-cell pressure (fluid.ibm.method: cut_cell): the liquid fraction of a segment from x
// along axis t of length len, the crossings of the surface found by regula falsi on the signed
// distance (exact for a straight segment that the surface crosses at most once).
// *mid (if not NULL): the midpoint of the liquid part, as a fraction of len from x.
static double segment_fraction(const ms_fluid* f, const double x[3], int t, double len, double* mid)
{
    double xa[3], xb[3];
    memcpy(xa, x, sizeof xa);
    memcpy(xb, x, sizeof xb);
    xb[t] += len;
    double ga = fl_sdf(f, xa, NULL), gb = fl_sdf(f, xb, NULL);
    if (mid) *mid = 0.5;
    if (ga >= 0 && gb >= 0) return 1.0;
    if (ga <= 0 && gb <= 0) return 0.0;
    double t0 = 0, t1 = 1, g0 = ga, g1 = gb, tc = ga / (ga - gb);
    for (int it = 0; it < 40; it++) { // Illinois regula falsi
        tc = (t0 * g1 - t1 * g0) / (g1 - g0);
        double xc[3];
        memcpy(xc, x, sizeof xc);
        xc[t] += tc * len;
        double gc = fl_sdf(f, xc, NULL);
        if (fabs(gc) < 1e-12 * len) break;
        if ((gc > 0) == (g0 > 0)) { t0 = tc; g0 = gc; g1 *= 0.5; }
        else { t1 = tc; g1 = gc; g0 *= 0.5; }
    }
    if (mid) *mid = ga > 0 ? 0.5 * tc : 0.5 * (1.0 + tc);
    return ga > 0 ? tc : 1.0 - tc;
}

// The apertures A of the faces of each velocity component (liquid fraction of the face:
// exact along the face in 2-D, the mean over 4 lines across it in 3-D) and the cells with an
// open Poisson link (a face with A > 0 to a cell of the grid or to an outlet). The divergence of
// a cell is sum_faces +-A u / h and the Poisson links A / h^2 (poisson.c): the finite-volume
// balance of the liquid part of the cell with no flux through a fixed surface, i.e. a zero normal
// pressure gradient there [Ng, Min & Gibou, JCP 228 (2009) 8807].
static ms_status apertures_build(ms_fluid* f)
{
    const fl_grid* G = &f->g;
    const int S = G->dim == 3 ? 4 : 1;
    for (int c = 0; c < G->dim; c++) {
        if (!(f->aper[c] = fl_alloc(G))) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
        double* A = f->aper[c];
        int ta = -1, tb = -1; // the tangential axes
        for (int a = 0; a < G->dim; a++)
            if (a != c) { if (ta < 0) ta = a; else tb = a; }
        double reach = 0; // half the face's diagonal: beyond it the face is on one side
        for (int a = 0; a < G->dim; a++)
            if (a != c) reach += 0.25 * G->h[a] * G->h[a];
        reach = sqrt(reach) * (1.0 + 1e-9);
        int hi[3];
        for (int d = 0; d < 3; d++) hi[d] = (d == c && !G->per[d]) ? G->n[d] + 1 : G->n[d];
        for (int k = 0; k < hi[2]; k++)
            for (int j = 0; j < hi[1]; j++)
                for (int i = 0; i < hi[0]; i++) {
                    double x[3];
                    fl_node_pos(G, c, i, j, k, x);
                    double d = fl_sdf(f, x, NULL), a = d > 0 ? 1.0 : 0.0;
                    if (fabs(d) < reach) {
                        a = 0;
                        for (int s = 0; s < S; s++) {
                            double xs[3] = {x[0], x[1], x[2]};
                            xs[ta] -= 0.5 * G->h[ta];
                            if (tb >= 0) xs[tb] += ((s + 0.5) / S - 0.5) * G->h[tb];
                            a += segment_fraction(f, xs, ta, G->h[ta], NULL);
                        }
                        a /= S;
                        if (a < 1e-6) a = 0; // (a sliver: a link of no weight)
                    }
                    A[fl_idx(G, i, j, k)] = a;
                }
        if (G->per[c]) // the wrapped face n is face 0
            for (int k = 0; k < hi[2]; k++)
                for (int j = 0; j < hi[1]; j++)
                    for (int i = 0; i < hi[0]; i++) {
                        int id[3] = {i, j, k};
                        if (id[c] != 0) continue;
                        id[c] = G->n[c];
                        A[fl_idx(G, id[0], id[1], id[2])] = A[fl_idx(G, i, j, k)];
                    }
    }
    if (!(f->cell_open = ms_calloc(G->size, 1))) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    for (int k = 0; k < G->n[2]; k++)
        for (int j = 0; j < G->n[1]; j++)
            for (int i = 0; i < G->n[0]; i++) {
                int id[3] = {i, j, k};
                size_t m = fl_idx(G, i, j, k);
                bool open = false;
                for (int d = 0; d < G->dim; d++)
                    for (int s = 0; s < 2; s++) {
                        int q = id[d] + (s ? 1 : -1);
                        bool link = G->per[d] || (q >= 0 && q < G->n[d]) || f->def.bc[2 * d + s].type == MS_BC_OUTLET;
                        if (link && f->aper[d][m + (size_t)(s ? G->st[d] : 0)] > 0) open = true;
                    }
                f->cell_open[m] = open;
            }
    return MS_OK;
}

bool fl_cut_face_centre_flux = false;
bool fl_merge_face_centre_flux = false;

// The centroid-located face flux of the cut-cell pressure (fl_cc_node, docs/fluid.md section 4).
// The aperture-weighted divergence sum +-A u / h takes u at the face centre; on a cut face the
// velocity varies across the face (no slip on the surface), and the flux of its liquid part is
// A h u(x_c), x_c the liquid part's centroid: for u linear across the face (u = tau eta, eta the
// distance to the surface) the centre value makes an O(h^2) error in each cut face's flux, of
// the order of the flux itself, which the projection then imposes on the cells next to the
// surface. Here u(x_c) is interpolated linearly along the face, from the node m towards its
// neighbour p along each tangential axis a with weight |x_c - x_m|_a / h_a (Pi: u_c = Pi u).
// The divergence is D u = S A Pi u / h (S the cell-face incidence), the projection's gradient
// G = W Pi^T A S^T / h with W the inverse of the column sums of A Pi at each node (so that G is
// consistent: the weights gc of each node sum to 1; with Pi = I it is the plain difference), and
// the Poisson operator D G = S (A Pi W Pi^T A) S^T / h^2 is symmetric (CG). The involved faces
// are interior and not on a periodic seam; a node that would be the partner of two cut faces
// from opposite sides along one axis is dropped from both (so that the operator couples cells
// at most one apart along each axis: a box stencil).
static ms_status centroids_build(ms_fluid* f)
{
    const fl_grid* G = &f->g;
    const int S = G->dim == 3 ? 4 : 1;
    ms_status st = MS_OK;
    int* slot = ms_alloc(sizeof(int) * G->size);
    uint8_t* pdir = ms_calloc(G->size, 1); // bits 2a + (s > 0): partner of a cut face from that side
    if (!slot || !pdir) { st = ms_error(MS_ERR_NOMEM, "fluid: out of memory"); goto done; }
    for (int c = 0; c < G->dim && st == MS_OK; c++) {
        const double* A = f->aper[c];
        const uint8_t* mk = f->mask[c];
        int ta = -1, tb = -1;
        for (int a = 0; a < G->dim; a++)
            if (a != c) { if (ta < 0) ta = a; else tb = a; }
        const int tax[2] = {ta, tb};
        // an upper bound of the cut rows: every node of the component with 0 < A < 1
        size_t ncut = 0;
        for (size_t m = 0; m < G->size; m++)
            if (A[m] > 0 && A[m] < 1) ncut++;
        fl_cc_node* rows = ms_calloc(3 * ncut + 1, sizeof(fl_cc_node));
        if (!rows) { st = ms_error(MS_ERR_NOMEM, "fluid: out of memory"); break; }
        size_t nrow = 0;
        memset(pdir, 0, G->size);
        // the cut faces and their partners (before the conflict rule); faces 1 .. n - 1 along c
        for (int k = 0; k < G->n[2]; k++)
            for (int j = 0; j < G->n[1]; j++)
                for (int i = 0; i < G->n[0]; i++) {
                    int id[3] = {i, j, k};
                    if (id[c] == 0) continue; // boundary faces and the periodic seam: face-centre flux
                    size_t m = fl_idx(G, i, j, k);
                    if (!(A[m] > 0 && A[m] < 1)) continue;
                    if (mk[m] != FL_FREE && mk[m] != FL_SOLID && mk[m] != FL_FORCED) continue;
                    // a face inside a merged cell (merges_build) is a cut row like any other (its
                    // velocity, which the small cell's mass balance sets, is read by its neighbours'
                    // viscous stencils as a nodal value), but never a partner (below)
                    if (fl_merge_face_centre_flux && f->mface && (f->mface[m] >> c & 1u)) continue;
                    // the liquid part's centroid, relative to the face centre, in units of h
                    double x[3], ca = 0, cb = 0, tot = 0;
                    fl_node_pos(G, c, i, j, k, x);
                    for (int s = 0; s < S; s++) {
                        double xs[3] = {x[0], x[1], x[2]}, mid, yb = 0;
                        xs[ta] -= 0.5 * G->h[ta];
                        if (tb >= 0) { yb = (s + 0.5) / S - 0.5; xs[tb] += yb * G->h[tb]; }
                        double fr = segment_fraction(f, xs, ta, G->h[ta], &mid);
                        ca += fr * (mid - 0.5);
                        cb += fr * yb;
                        tot += fr;
                    }
                    if (!(tot > 0)) continue;
                    const double off[2] = {ca / tot, cb / tot};
                    fl_cc_node r = {.m = m};
                    for (int q = 0; q < 2; q++) {
                        int a = tax[q];
                        if (a < 0 || fabs(off[q]) < 1e-12) continue;
                        int sg = off[q] > 0 ? 1 : -1, ip = id[a] + sg;
                        if (ip < 0 || ip >= G->n[a]) continue; // no partner beyond the box or a periodic seam
                        size_t p = m + (size_t)(sg * G->st[a]);
                        if (!(A[p] > 0) || (mk[p] != FL_FREE && mk[p] != FL_SOLID && mk[p] != FL_FORCED)) continue;
                        if (f->mface && (f->mface[p] >> c & 1u)) continue;
                        r.p[r.np] = p;
                        r.w[r.np] = fabs(off[q]);
                        r.np++;
                        pdir[p] |= (uint8_t)(1u << (2 * a + (sg > 0)));
                    }
                    if (r.np) rows[nrow++] = r;
                }
        // the conflict rule: a partner from both sides along one axis is dropped from both
        size_t keep = 0;
        for (size_t q = 0; q < nrow; q++) {
            fl_cc_node* r = &rows[q];
            int np = 0;
            for (int e = 0; e < r->np; e++) {
                size_t p = r->p[e];
                int a = -1;
                for (int b = 0; b < G->dim; b++)
                    if ((ptrdiff_t)p - (ptrdiff_t)r->m == G->st[b] || (ptrdiff_t)r->m - (ptrdiff_t)p == G->st[b]) a = b;
                if (((pdir[p] >> (2 * a)) & 3u) == 3u) continue;
                r->p[np] = p;
                r->w[np] = r->w[e];
                np++;
            }
            r->np = np;
            if (np) rows[keep++] = *r;
        }
        nrow = keep;
        // the involved nodes: the cut rows, then their partners that are not cut rows themselves
        for (size_t m = 0; m < G->size; m++) slot[m] = -1;
        for (size_t q = 0; q < nrow; q++) slot[rows[q].m] = (int)q;
        size_t nn = nrow;
        for (size_t q = 0; q < nrow; q++)
            for (int e = 0; e < rows[q].np; e++) {
                size_t p = rows[q].p[e];
                if (slot[p] < 0) { rows[nn] = (fl_cc_node){.m = p}; slot[p] = (int)nn++; }
            }
        // the columns of A Pi: node k gets (g, Pi_gk A_g) from every row g that reads it
        for (size_t q = 0; q < nn; q++) {
            fl_cc_node* r = &rows[q];
            double own = 1.0;
            for (int e = 0; e < r->np; e++) own -= r->w[e];
            r->g[r->ng] = r->m;
            r->gc[r->ng++] = own * A[r->m];
        }
        for (size_t q = 0; q < nrow; q++)
            for (int e = 0; e < rows[q].np; e++) {
                fl_cc_node* r = &rows[slot[rows[q].p[e]]];
                if (r->ng >= 3) { st = ms_error(MS_ERR_INTERNAL, "fluid: cut-cell centroid flux: a node read by more than 2 cut faces"); break; }
                r->g[r->ng] = rows[q].m;
                r->gc[r->ng++] = rows[q].w[e] * A[rows[q].m];
            }
        if (st != MS_OK) { ms_free(rows, 0); break; }
        for (size_t q = 0; q < nn; q++) {
            fl_cc_node* r = &rows[q];
            double sum = 0;
            for (int e = 0; e < r->ng; e++) sum += r->gc[e];
            for (int e = 0; e < r->ng; e++) r->gc[e] /= sum;
        }
        // the Poisson terms: K_fg = A_f sum_k Pi_fk c_kg over the involved faces f
        fl_cc_link* K = ms_alloc((9 * nn + 1) * sizeof(fl_cc_link));
        f->ccmark[c] = ms_calloc(G->size, 1);
        if (!K || !f->ccmark[c]) { ms_free(rows, 0); if (K) ms_free(K, 0); st = ms_error(MS_ERR_NOMEM, "fluid: out of memory"); break; }
        size_t nk = 0;
        for (size_t q = 0; q < nn; q++) {
            const fl_cc_node* r = &rows[q];
            size_t k0 = nk;
            double own = 1.0;
            for (int e = 0; e < r->np; e++) own -= r->w[e];
            for (int e = -1; e < r->np; e++) {
                const fl_cc_node* kn = e < 0 ? r : &rows[slot[r->p[e]]];
                const double pw = e < 0 ? own : r->w[e];
                for (int t = 0; t < kn->ng; t++) {
                    size_t g = kn->g[t];
                    double v = A[r->m] * pw * kn->gc[t];
                    size_t z = k0;
                    while (z < nk && K[z].g != g) z++;
                    if (z == nk) K[nk++] = (fl_cc_link){r->m, g, 0.0};
                    K[z].k += v;
                }
            }
            f->ccmark[c][r->m] = 1;
        }
        f->cc[c] = rows;
        f->ncc[c] = nn;
        f->cck[c] = K;
        f->ncck[c] = nk;
    }
done:
    if (slot) ms_free(slot, 0);
    if (pdir) ms_free(pdir, 0);
    return st;
}

// Cut-cell merging (fluid.ibm.merge_cells, docs/fluid.md section 4). An open cell whose centre
// lies in a solid holds a small liquid part; its pressure is set by the momentum equation of its
// one or two liquid face nodes, which their stiff viscous links to the surface hold, so that it is
// weakly determined and drifts. It is merged with a liquid neighbour (the small cell and its
// neighbour one control volume, one pressure) [Ye, Mittal, Udaykumar & Shyy, J. Comput. Phys. 156
// (1999) 209]: the neighbour across the open interior face of largest aperture whose centre is in
// the liquid. That face, inside the merged volume, is never a partner of the centroid-located
// flux of another face (f->mface, read by centroids_build), so that the divergence the projection
// leaves in the small cell can be moved onto it without changing another cell's flux; a cut one
// is itself a cut row, its flux taken at its liquid part's centroid (merges_weigh): with the
// face-centre flux its velocity, which the small cell's mass balance sets, was O(h) wrong, and
// the viscous stencils of its neighbours carried that into the pressure of the cells next to the
// surface (docs/fluid.md section 4, "Cell merging"). A small cell without such a face stays as it
// is (counted in nunmerged).
static ms_status merges_build(ms_fluid* f)
{
    const fl_grid* G = &f->g;
    size_t cnt = 0;
    for (int pass = 0; pass < 2; pass++) {
        size_t nm = 0, left = 0;
        for (int k = 0; k < G->n[2]; k++)
            for (int j = 0; j < G->n[1]; j++)
                for (int i = 0; i < G->n[0]; i++) {
                    const size_t m = fl_idx(G, i, j, k);
                    if (!f->cell_open[m] || !f->solid_cell[m]) continue;
                    int id[3] = {i, j, k};
                    fl_merge best = {.s = m, .a = 0};
                    for (int d = 0; d < G->dim; d++)
                        for (int sg = -1; sg <= 1; sg += 2) {
                            const int q = id[d] + sg;
                            if (q < 0 || q >= G->n[d]) continue; // interior faces only (no seam, no boundary)
                            const size_t face = m + (size_t)(sg > 0 ? G->st[d] : 0), nb = sg > 0 ? m + G->st[d] : m - G->st[d];
                            const double a = f->aper[d][face];
                            if (f->solid_cell[nb] || !f->cell_open[nb]) continue;
                            const uint8_t t = f->mask[d][face];
                            if (t != FL_FREE && t != FL_SOLID && t != FL_FORCED) continue;
                            if (!(a > best.a)) continue;
                            best = (fl_merge){.s = m, .m = nb, .face = face, .c = d, .sg = sg, .a = a};
                        }
                    if (best.a > 0) {
                        if (pass) f->merge[nm] = best;
                        nm++;
                    } else left++;
                }
        if (!pass) {
            cnt = nm;
            f->merge = ms_alloc((cnt + 1) * sizeof(fl_merge));
            f->merge_to = ms_alloc(G->size * sizeof(size_t));
            f->mface = ms_calloc(G->size, 1);
            if (!f->merge || !f->merge_to || !f->mface) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
            f->nunmerged = left;
        }
    }
    f->nmerge = cnt;
    for (size_t m = 0; m < G->size; m++) f->merge_to[m] = m;
    for (size_t q = 0; q < cnt; q++) {
        f->merge_to[f->merge[q].s] = f->merge[q].m;
        f->mface[f->merge[q].face] |= (uint8_t)(1u << f->merge[q].c);
    }
    return MS_OK;
}

// The weight of a merged face's own velocity in its flux, aperture included: A (1 - sum w) with
// the centroid-located flux (fl_cc_node: the face is a cut row, its partners never change after
// the projection), A with the face-centre flux. The projection's last step moves the divergence
// left in the small cell onto that face through it (projection.c).
static void merges_weigh(ms_fluid* f)
{
    for (size_t q = 0; q < f->nmerge; q++) {
        fl_merge* M = &f->merge[q];
        for (size_t r = 0; r < f->ncc[M->c]; r++) {
            const fl_cc_node* R = &f->cc[M->c][r];
            if (R->m != M->face || !R->np) continue;
            double own = 1.0;
            for (int e = 0; e < R->np; e++) own -= R->w[e];
            M->a *= own;
        }
    }
}

ms_status fl_ibm_build(ms_fluid* f)
{
    const fl_grid* G = &f->g;
    for (int c = 0; c < 3; c++) { f->nibm[c] = 0; f->nsolid[c] = 0; }
    MS_TRY(shapes_build(f));
    // cells inside solids (output, particle deposits)
    for (int k = 0; k < G->n[2]; k++)
        for (int j = 0; j < G->n[1]; j++)
            for (int i = 0; i < G->n[0]; i++) {
                double x[3];
                fl_node_pos(G, 3, i, j, k, x);
                f->solid_cell[fl_idx(G, i, j, k)] = f->nwalls && fl_sdf(f, x, NULL) <= 0;
            }
    if (!f->nwalls) return MS_OK;
    double* sd = fl_alloc(G);
    if (!sd) return ms_error(MS_ERR_NOMEM, "fluid: out of memory");
    double hmax = G->h[0] > G->h[1] ? G->h[0] : G->h[1];
    if (G->dim == 3 && G->h[2] > hmax) hmax = G->h[2];
    ms_status st = MS_OK;
    for (int c = 0; c < G->dim && st == MS_OK; c++) {
        uint8_t* mk = f->mask[c];
        int hi[3];
        for (int d = 0; d < 3; d++) hi[d] = (d == c && !G->per[d]) ? G->n[d] + 1 : G->n[d];
        size_t nsol = 0, nfor = 0;
        for (int k = 0; k < hi[2]; k++)
            for (int j = 0; j < hi[1]; j++)
                for (int i = 0; i < hi[0]; i++) {
                    size_t m = fl_idx(G, i, j, k);
                    if (mk[m] != FL_FREE) continue;
                    double x[3];
                    fl_node_pos(G, c, i, j, k, x);
                    sd[m] = fl_sdf(f, x, NULL);
                    if (sd[m] <= 0) { mk[m] = FL_SOLID; nsol++; }
                }
        const bool ghost = f->def.ibm_method != MS_IBM_DIRECT_FORCING;
        for (int k = 0; k < hi[2]; k++)
            for (int j = 0; j < hi[1]; j++)
                for (int i = 0; i < hi[0]; i++) {
                    size_t m = fl_idx(G, i, j, k);
                    // direct forcing: liquid nodes next to a solid one; ghost cell: solid nodes next to a liquid one
                    if (mk[m] != (ghost ? FL_SOLID : FL_FREE)) continue;
                    bool near = false;
                    const uint8_t other = ghost ? FL_FREE : FL_SOLID;
                    for (int d = 0; d < G->dim; d++)
                        if (mk[m + G->st[d]] == other || mk[m - G->st[d]] == other) near = true;
                    if (near) {
                        mk[m] = FL_FORCED;
                        nfor++;
                        if (ghost) nsol--;
                    }
                }
        f->solid_nodes[c] = ms_alloc((nsol + 1) * sizeof(size_t));
        f->ibm[c] = ms_alloc((nfor + 1) * sizeof(fl_ibm_node));
        if (f->ibm_moving) f->solid_u[c] = ms_alloc((nsol + 1) * sizeof(double));
        if (!f->solid_nodes[c] || !f->ibm[c] || (f->ibm_moving && !f->solid_u[c])) {
            st = ms_error(MS_ERR_NOMEM, "fluid: out of memory");
            break;
        }
        for (int k = 0; k < hi[2] && st == MS_OK; k++)
            for (int j = 0; j < hi[1] && st == MS_OK; j++)
                for (int i = 0; i < hi[0] && st == MS_OK; i++) {
                    size_t m = fl_idx(G, i, j, k);
                    if (mk[m] == FL_SOLID) {
                        if (f->ibm_moving) { // the rigid-body velocity of the solid the node lies in
                            double x[3], vs[3];
                            int which;
                            fl_node_pos(G, c, i, j, k, x);
                            sdf_nearest(f, x, NULL, &which);
                            shape_velocity(&f->shapes[which], x, vs);
                            f->solid_u[c][f->nsolid[c]] = vs[c];
                        }
                        f->solid_nodes[c][f->nsolid[c]++] = m;
                    }
                    if (mk[m] != FL_FORCED) continue;
                    double x[3], nrm[3];
                    int which;
                    fl_node_pos(G, c, i, j, k, x);
                    double d = sdf_nearest(f, x, nrm, &which);
                    // probe one grid spacing along the normal (the spacing seen in that direction)
                    double D = 0;
                    for (int a = 0; a < G->dim; a++) D += nrm[a] * nrm[a] * G->h[a] * G->h[a];
                    D = D > 0 ? sqrt(D) : hmax;
                    if (ghost) {
                        if (d > 0) d = 0; // (a ghost lies in the solid)
                        for (int a = 0; a < G->dim && st == MS_OK; a++)
                            for (int sg = -1; sg <= 1; sg += 2)
                                if (mk[m + sg * G->st[a]] == FL_FREE && sg * nrm[a] < -1e-9) {
                                    st = ms_error(MS_ERR_INPUT, "fluid: a wall is too thin for fluid.ibm.method: %s on this grid (liquid on both sides "
                                                  "of the ghost node at (%g, %g, %g) m, cell size %g m); use fluid.ibm.method: direct_forcing or a finer grid",
                                                  ms_ibm_method_names[f->def.ibm_method], x[0], x[1], x[2], hmax);
                                    break;
                                }
                        if (st != MS_OK) continue;
                    }
                    // image point: direct forcing D beyond the node, ghost cell D beyond the surface
                    const double reach = ghost ? D - d : D;
                    double xq[3];
                    for (int a = 0; a < 3; a++) xq[a] = x[a] + reach * nrm[a];
                    fl_ibm_node* nd = &f->ibm[c][f->nibm[c]++];
                    memset(nd, 0, sizeof *nd);
                    nd->node = m;
                    int cnt = fl_interp_stencil(G, c, xq, nd->idx, nd->w);
                    double fac = ghost ? d / D : d / (d + D);
                    double self = 0; // the node's own weight in its image stencil (ghost cell, oblique normals)
                    for (int q = 0; q < cnt; q++) {
                        nd->w[q] *= fac;
                        if (ghost && nd->idx[q] == m) { self += nd->w[q]; nd->w[q] = 0; }
                    }
                    for (int q = 0; q < cnt; q++) nd->w[q] /= 1.0 - self;
                    if (f->ibm_moving) { // the surface velocity at the foot of the normal, weight 1 - fac
                        double xs[3] = {x[0] - d * nrm[0], x[1] - d * nrm[1], x[2] - d * nrm[2]}, vs[3];
                        shape_velocity(&f->shapes[which], xs, vs);
                        nd->b = (1.0 - fac) * vs[c] / (1.0 - self);
                    }
                    for (int q = cnt; q < 8; q++) { nd->idx[q] = m; nd->w[q] = 0; }
                }
        if (st != MS_OK) break;
    }
    ms_free(sd, 0);
    f->stats.ibm_nodes = f->nibm[0] + f->nibm[1] + f->nibm[2];
    if (st == MS_OK && f->def.ibm_method != MS_IBM_DIRECT_FORCING) st = cut_links_build(f);
    if (st == MS_OK && f->def.ibm_method == MS_IBM_CUT_CELL) st = apertures_build(f);
    if (st == MS_OK && f->def.ibm_method == MS_IBM_CUT_CELL && f->def.ibm_merge_cells) st = merges_build(f);
    if (st == MS_OK && f->def.ibm_method == MS_IBM_CUT_CELL && !fl_cut_face_centre_flux) st = centroids_build(f);
    if (st == MS_OK) merges_weigh(f);
    if (st == MS_OK && f->def.ibm_method != MS_IBM_DIRECT_FORCING) st = pressure_ghosts_build(f);
    if (st == MS_OK) st = dead_cells_build(f);
    return st;
}

void fl_ibm_apply(ms_fluid* f, int c, double* u)
{
    const bool mv = f->ibm_moving; // fixed walls: no constant terms (keeps the results bit for bit)
    for (size_t q = 0; q < f->nsolid[c]; q++) u[f->solid_nodes[c][q]] = mv ? f->solid_u[c][q] : 0.0;
    for (int sweep = 0; sweep < 3; sweep++)
        for (int q = 0; q < f->nibm[c]; q++) {
            const fl_ibm_node* nd = &f->ibm[c][q];
            double s = 0;
            for (int k = 0; k < 8; k++) s += nd->w[k] * u[nd->idx[k]];
            u[nd->node] = mv ? s + nd->b : s;
        }
}
