// Meshing with the gmsh C API (OpenCASCADE kernel).
//
// Geometry: the (padded) domain box or rectangle, one OpenCASCADE solid per primitive (wire
// arrays give one cylinder per wire; cylinders "through the domain" and bodies with clip are
// intersected with a copy of the domain first), then one boolean fragment of the domain with all
// primitives, so that every interface is conforming. The fragment's map (input entity ->
// output pieces) gives the material region of every piece and detects bad geometry in general:
//   a piece claimed by two primitives  -> the bodies overlap,
//   a piece of a primitive that is not a piece of the domain -> the body leaves the domain.
// Mesh size: one size callback, the minimum of
//   h_max + grading * (distance outside the unpadded domain)       (padding coarsens outwards)
//   h_b + grading * |signed distance to body b|                     for every primitive
//   h_refine + grading * (distance to the refinement box)           if a refinement box is set
// Second order: gmsh's setOrder(2) places the edge nodes on the CAD surfaces (curved elements).
// Elements whose curved map folds (det J changes sign) are straightened.
#include "fem_internal.h"

#include <gmshc.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef MS_HAVE_OPENMP
#include <omp.h>
#endif

static bool gmsh_ready;
static int model_counter;

static void gmsh_fini(void)
{
    if (gmsh_ready) {
        int ierr = 0;
        gmshFinalize(&ierr);
        gmsh_ready = false;
    }
}

static ms_status gmsh_err(const char* what)
{
    char* msg = NULL;
    int ierr = 0;
    gmshLoggerGetLastError(&msg, &ierr);
    ms_status st = ms_error(MS_ERR_INTERNAL, "fem: gmsh: %s failed%s%s", what, msg && msg[0] ? ": " : "", msg ? msg : "");
    if (msg) gmshFree(msg);
    return st;
}

// A gmsh call whose error flag makes the step return with the gmsh message.
#define GTRY(call, what)                          \
    do {                                          \
        ierr = 0;                                 \
        call;                                     \
        if (ierr) return gmsh_err(what);          \
    } while (0)

static ms_status gmsh_init(void)
{
    if (gmsh_ready) return MS_OK;
    int ierr = 0;
    gmshInitialize(0, NULL, 0, &ierr);
    if (ierr) return ms_error(MS_ERR_INTERNAL, "fem: gmsh could not be initialised");
    gmshOptionSetNumber("General.Terminal", 0, &ierr);
    gmshOptionSetNumber("General.Verbosity", 1, &ierr);
    gmshOptionSetNumber("General.AbortOnError", 0, &ierr);
    gmsh_ready = true;
    atexit(gmsh_fini);
    return MS_OK;
}

// ---- size field -------------------------------------------------------------------------------

typedef struct size_ctx {
    const ms_fem_def* d;
    const fem_prim* P;
    int n;
    double hmin;
} size_ctx;

static double box_outside_distance(const double lo[3], const double hi[3], int dim, double x, double y, double z)
{
    double p[3] = {x, y, z}, s = 0;
    for (int c = 0; c < dim; c++) {
        double q = p[c] < lo[c] ? lo[c] - p[c] : p[c] > hi[c] ? p[c] - hi[c] : 0;
        s += q * q;
    }
    return sqrt(s);
}

static double size_cb(int dim, int tag, double x, double y, double z, void* data)
{
    (void)dim;
    (void)tag;
    const size_ctx* c = data;
    const ms_fem_def* d = c->d;
    double g = d->mesh.grading;
    double h = d->mesh.h_max + g * box_outside_distance(d->lo, d->hi, d->dim, x, y, z);
    double p[3] = {x, y, z};
    for (int i = 0; i < c->n; i++) {
        double dist = fabs(fem_prim_distance(&c->P[i], d->dim, p));
        double hb = c->P[i].h + g * dist;
        if (hb < h) h = hb;
    }
    if (d->mesh.h_refine > 0) {
        double hr = d->mesh.h_refine + g * box_outside_distance(d->mesh.refine_lo, d->mesh.refine_hi, d->dim, x, y, z);
        if (hr < h) h = hr;
    }
    return h < c->hmin ? c->hmin : h;
}

// ---- helpers ----------------------------------------------------------------------------------

typedef struct ivec {
    int* v;
    size_t n, cap;
} ivec;

static bool ivec_push(ivec* a, int x)
{
    if (a->n == a->cap) {
        size_t nc = a->cap ? 2 * a->cap : 64;
        int* q = ms_realloc(a->v, 0, nc * sizeof(int));
        if (!q) return false;
        a->v = q;
        a->cap = nc;
    }
    a->v[a->n++] = x;
    return true;
}

static const char* prim_label(const ms_fem_def* d, int body, char* buf, size_t n)
{
    const ms_fem_body* b = &d->bodies[body];
    if (b->name[0]) snprintf(buf, n, "body %d ('%.*s')", body, MS_FEM_NAME_MAX, b->name);
    else snprintf(buf, n, "body %d", body);
    return buf;
}

// Straighten curved elements whose isoparametric map is not invertible (edge nodes -> midpoints).
static int64_t straighten_folded(fem_mesh* m)
{
    if (m->order != 2) return 0;
    const int dim = m->dim;
    static const int TE[6][2] = {{0, 1}, {1, 2}, {2, 0}, {3, 0}, {3, 2}, {3, 1}};
    static const int RE[3][2] = {{0, 1}, {1, 2}, {2, 0}};
    int nv = dim + 1, ne = dim == 3 ? 6 : 3;
    const fem_quad* q = fem_quad_cell(dim, 5);
    int64_t fixed = 0;
    double X[3 * FEM_MAXN], N[FEM_MAXN], dN[FEM_MAXN][3], G[FEM_MAXN][3];
    for (int64_t e = 0; e < m->nelem; e++) {
        fem_elem_coords(m, e, X);
        // linear (vertex) determinant
        double xi0[3] = {0.25, 0.25, 0.25};
        fem_shape(dim, 1, xi0, N, dN);
        double d1 = fem_grad_phys(dim, 1, X, dN, N, G, NULL);
        bool bad = false;
        for (int k = 0; k < q->n + m->npe && !bad; k++) {
            const double* xi = k < q->n ? q->xi[k] : fem_ref_node(dim, 2, k - q->n);
            fem_shape(dim, 2, xi, N, dN);
            double d2 = fem_grad_phys(dim, 2, X, dN, N, G, NULL);
            if (!(d2 * d1 > 0.02 * d1 * d1)) bad = true; // folded or nearly so
        }
        if (!bad) continue;
        int32_t* c = m->conn + (size_t)e * (size_t)m->npe;
        for (int k = 0; k < ne; k++) {
            int a = dim == 3 ? TE[k][0] : RE[k][0], b = dim == 3 ? TE[k][1] : RE[k][1];
            for (int s = 0; s < 3; s++)
                m->x[3 * (size_t)c[nv + k] + s] = 0.5 * (m->x[3 * (size_t)c[a] + s] + m->x[3 * (size_t)c[b] + s]);
        }
        fixed++;
    }
    return fixed;
}

// ---- second order ----------------------------------------------------------------------------
// Edge nodes: one per mesh edge, at the midpoint, moved onto the exact surface of a primitive
// when both end vertices lie on it (spheres: radial projection from the centre; cylinders:
// radial projection from the axis, which keeps the axial coordinate, so end caps and rims stay
// in their planes; box faces are flat). Vertices on an outer boundary plane keep the edge node
// in that plane. This is what gmsh's setOrder(2) does with the CAD surfaces, for our primitives,
// at a fraction of the cost.

static int cmp_u64(const void* x, const void* y)
{
    uint64_t a = *(const uint64_t*)x, b = *(const uint64_t*)y;
    return (a > b) - (a < b);
}

static int64_t find_edge(const uint64_t* keys, int64_t n, uint64_t k)
{
    int64_t lo = 0, hi = n - 1;
    while (lo <= hi) {
        int64_t mid = (lo + hi) >> 1;
        if (keys[mid] == k) return mid;
        if (keys[mid] < k) lo = mid + 1;
        else hi = mid - 1;
    }
    return -1;
}

static void project_mid(const ms_fem_def* d, const fem_prim* P, int np, const double* xa, const double* xb, double* xm)
{
    const int dim = d->dim;
    for (int q = 0; q < 3; q++) xm[q] = 0.5 * (xa[q] + xb[q]);
    for (int i = 0; i < np; i++) {
        const fem_prim* p = &P[i];
        if (p->type == FEM_PRIM_BOX || p->type == FEM_PRIM_POLYGON) continue; // straight edges
        double tol = 1e-6 * fmax(p->h, 1e-3 * p->r);
        if (p->type == FEM_PRIM_SPHERE) {
            double ra = 0, rb = 0, rm = 0;
            for (int q = 0; q < 3; q++) {
                ra += (xa[q] - p->c[q]) * (xa[q] - p->c[q]);
                rb += (xb[q] - p->c[q]) * (xb[q] - p->c[q]);
                rm += (xm[q] - p->c[q]) * (xm[q] - p->c[q]);
            }
            if (fabs(sqrt(ra) - p->r) > tol || fabs(sqrt(rb) - p->r) > tol || !(rm > 0)) continue;
            double f = p->r / sqrt(rm);
            for (int q = 0; q < 3; q++) xm[q] = p->c[q] + f * (xm[q] - p->c[q]);
            break;
        }
        // cylinder: radial distances of the end points and the midpoint
        double ua[3], ub[3], um[3];
        double ta = 0, tb = 0, tm = 0;
        for (int q = 0; q < 3; q++) {
            ua[q] = xa[q] - p->c[q];
            ub[q] = xb[q] - p->c[q];
            um[q] = xm[q] - p->c[q];
        }
        if (dim == 2) ua[2] = ub[2] = um[2] = 0;
        for (int q = 0; q < 3; q++) { ta += ua[q] * p->a[q]; tb += ub[q] * p->a[q]; tm += um[q] * p->a[q]; }
        double ra = 0, rb = 0, rm = 0;
        for (int q = 0; q < 3; q++) {
            ua[q] -= ta * p->a[q];
            ub[q] -= tb * p->a[q];
            um[q] -= tm * p->a[q];
            ra += ua[q] * ua[q];
            rb += ub[q] * ub[q];
            rm += um[q] * um[q];
        }
        if (fabs(sqrt(ra) - p->r) > tol || fabs(sqrt(rb) - p->r) > tol || !(rm > 0)) continue;
        double f = p->r / sqrt(rm);
        for (int q = 0; q < 3; q++) xm[q] = p->c[q] + tm * p->a[q] + f * um[q];
        if (dim == 2) xm[2] = 0;
        break;
    }
    // keep nodes of edges in an outer boundary plane in that plane
    double lo[3], hi[3];
    fem_mesh_box(d, lo, hi);
    for (int q = 0; q < dim; q++) {
        double tol = 1e-9 * (hi[q] - lo[q]);
        if (fabs(xa[q] - lo[q]) < tol && fabs(xb[q] - lo[q]) < tol) xm[q] = lo[q];
        if (fabs(xa[q] - hi[q]) < tol && fabs(xb[q] - hi[q]) < tol) xm[q] = hi[q];
    }
}

static ms_status elevate_p2(fem_mesh* m, const ms_fem_def* d, const fem_prim* P, int np)
{
    static const int TE[6][2] = {{0, 1}, {1, 2}, {2, 0}, {3, 0}, {3, 2}, {3, 1}};
    static const int RE[3][2] = {{0, 1}, {1, 2}, {2, 0}};
    const int dim = m->dim, nv = dim + 1, ne = dim == 3 ? 6 : 3;
    const uint64_t NN = (uint64_t)m->nnodes;
    size_t nk = (size_t)ne * (size_t)m->nelem;
    uint64_t* keys = ms_alloc(sizeof(uint64_t) * nk);
    if (!keys) return ms_error(MS_ERR_NOMEM, "fem: out of memory (second order)");
    for (int64_t e = 0; e < m->nelem; e++)
        for (int k = 0; k < ne; k++) {
            uint64_t a = (uint64_t)m->conn[e * nv + (dim == 3 ? TE[k][0] : RE[k][0])];
            uint64_t b = (uint64_t)m->conn[e * nv + (dim == 3 ? TE[k][1] : RE[k][1])];
            keys[(size_t)e * ne + k] = a < b ? a * NN + b : b * NN + a;
        }
    qsort(keys, nk, sizeof(uint64_t), cmp_u64);
    int64_t nu = 0;
    for (size_t i = 0; i < nk; i++)
        if (i == 0 || keys[i] != keys[i - 1]) keys[nu++] = keys[i];
    int64_t nn2 = m->nnodes + nu;
    if (nn2 > INT32_MAX) { ms_free(keys, 0); return ms_error(MS_ERR_RANGE, "fem: too many nodes for 32-bit indices"); }
    double* x2 = ms_alloc(sizeof(double) * 3 * (size_t)nn2);
    int npe2 = dim == 3 ? 10 : 6, npf2 = dim == 3 ? 6 : 3;
    int32_t* c2 = ms_alloc(sizeof(int32_t) * (size_t)npe2 * (size_t)m->nelem);
    int32_t* b2 = ms_alloc(sizeof(int32_t) * (size_t)npf2 * (size_t)(m->nbface ? m->nbface : 1));
    if (!x2 || !c2 || !b2) {
        ms_free(keys, 0);
        ms_free(x2, sizeof(double) * 3 * (size_t)nn2);
        ms_free(c2, sizeof(int32_t) * (size_t)npe2 * (size_t)m->nelem);
        ms_free(b2, sizeof(int32_t) * (size_t)npf2 * (size_t)(m->nbface ? m->nbface : 1));
        return ms_error(MS_ERR_NOMEM, "fem: out of memory (second order)");
    }
    memcpy(x2, m->x, sizeof(double) * 3 * (size_t)m->nnodes);
    for (int64_t k = 0; k < nu; k++) {
        int64_t a = (int64_t)(keys[k] / NN), b = (int64_t)(keys[k] % NN);
        project_mid(d, P, np, m->x + 3 * a, m->x + 3 * b, x2 + 3 * (m->nnodes + k));
    }
    for (int64_t e = 0; e < m->nelem; e++) {
        const int32_t* c = m->conn + (size_t)e * nv;
        int32_t* o = c2 + (size_t)e * npe2;
        for (int k = 0; k < nv; k++) o[k] = c[k];
        for (int k = 0; k < ne; k++) {
            uint64_t a = (uint64_t)c[dim == 3 ? TE[k][0] : RE[k][0]], b = (uint64_t)c[dim == 3 ? TE[k][1] : RE[k][1]];
            int64_t id = find_edge(keys, nu, a < b ? a * NN + b : b * NN + a);
            o[nv + k] = (int32_t)(m->nnodes + id);
        }
    }
    // boundary faces: triangles (3D, edges (0,1) (1,2) (2,0)) or segments (2D, one edge)
    int fv = dim == 3 ? 3 : 2, fe = dim == 3 ? 3 : 1;
    for (int64_t f = 0; f < m->nbface; f++) {
        const int32_t* c = m->bconn + (size_t)f * fv;
        int32_t* o = b2 + (size_t)f * npf2;
        for (int k = 0; k < fv; k++) o[k] = c[k];
        for (int k = 0; k < fe; k++) {
            uint64_t a = (uint64_t)c[RE[k][0]], b = (uint64_t)c[dim == 3 ? RE[k][1] : 1];
            int64_t id = find_edge(keys, nu, a < b ? a * NN + b : b * NN + a);
            if (id < 0) { ms_free(keys, 0); ms_free(x2, 0); ms_free(c2, 0); ms_free(b2, 0); return ms_error(MS_ERR_INTERNAL, "fem: boundary edge not in the mesh"); }
            o[fv + k] = (int32_t)(m->nnodes + id);
        }
    }
    ms_free(keys, 0);
    ms_free(m->x, sizeof(double) * 3 * (size_t)m->nnodes);
    ms_free(m->conn, sizeof(int32_t) * (size_t)nv * (size_t)m->nelem);
    ms_free(m->bconn, sizeof(int32_t) * (size_t)fv * (size_t)(m->nbface ? m->nbface : 1));
    m->x = x2;
    m->conn = c2;
    m->bconn = b2;
    m->nnodes = nn2;
    m->order = 2;
    m->npe = npe2;
    m->npf = npf2;
    return MS_OK;
}

// ---- the build, step by step ------------------------------------------------------------------
// fem_mesh_build runs the steps below in order on one shared state; each returns a status and the
// caller frees what gmsh handed back (mesh_build_free) whatever the outcome.

typedef struct mesh_build {
    const ms_fem_def* d;
    const fem_prim* P;
    int np, dim;
    double lo[3], hi[3], diag; // padded domain box and its diagonal (m)
    int dom;                   // entity tag of the domain
    ivec tools, owner;         // fragment tools (tags) and their primitive
    int max_tag;               // largest entity tag after the fragment
    int* piece_region;         // by output entity tag
    int* piece_owner;
    int* out_dt;
    size_t out_n;
    int** map;
    size_t* map_n;
    size_t map_nn;
    size_t* ntags;
    double* coord;
    double* pcoord;
    size_t ntags_n, coord_n, pcoord_n;
    int32_t* tag2idx;
    size_t tag2idx_n;
    int* ents;
    size_t ents_n;
    int* bnd;
    size_t bnd_n;
} mesh_build;

// One OpenCASCADE solid (3D) or surface (2D) for primitive p; its tag goes to *tag.
static ms_status mesh_add_primitive(const mesh_build* b, const fem_prim* p, int* tag)
{
    const int dim = b->dim;
    const double *lo = b->lo, *hi = b->hi;
    int ierr = 0;
    switch (p->type) {
    case FEM_PRIM_SPHERE:
        GTRY(*tag = gmshModelOccAddSphere(p->c[0], p->c[1], p->c[2], p->r, -1, -FEM_PI / 2, FEM_PI / 2, 2 * FEM_PI, &ierr), "add sphere");
        break;
    case FEM_PRIM_BOX:
        if (p->rotated) { // centred at the origin, then turned and moved: x -> c + R^T x
            if (dim == 3) GTRY(*tag = gmshModelOccAddBox(-p->half[0], -p->half[1], -p->half[2], 2 * p->half[0], 2 * p->half[1], 2 * p->half[2], -1, &ierr), "add box");
            else GTRY(*tag = gmshModelOccAddRectangle(-p->half[0], -p->half[1], 0, 2 * p->half[0], 2 * p->half[1], -1, 0, &ierr), "add rectangle");
            double A[12];
            for (int r = 0; r < 3; r++) {
                for (int c = 0; c < 3; c++) A[4 * r + c] = p->R[c][r];
                A[4 * r + 3] = p->c[r];
            }
            if (dim == 2) { A[2] = A[6] = 0; A[8] = A[9] = 0; A[10] = 1; A[11] = 0; }
            int dt[2] = {dim, *tag};
            GTRY(gmshModelOccAffineTransform(dt, 2, A, 12, &ierr), "rotate box");
        } else if (dim == 3)
            GTRY(*tag = gmshModelOccAddBox(p->c[0] - p->half[0], p->c[1] - p->half[1], p->c[2] - p->half[2], 2 * p->half[0],
                                           2 * p->half[1], 2 * p->half[2], -1, &ierr), "add box");
        else
            GTRY(*tag = gmshModelOccAddRectangle(p->c[0] - p->half[0], p->c[1] - p->half[1], 0, 2 * p->half[0], 2 * p->half[1], -1, 0, &ierr),
                 "add rectangle");
        break;
    case FEM_PRIM_POLYGON: { // 2D: points, lines, a curve loop, a plane surface
        int first = 0, prev = 0, first_line = 0;
        int* lines = ms_alloc(sizeof(int) * (size_t)p->npoly);
        if (!lines) return ms_error(MS_ERR_NOMEM, "fem: out of memory (polygon)");
        ierr = 0;
        for (int k = 0; k < p->npoly && !ierr; k++) {
            int pt = gmshModelOccAddPoint(p->poly[2 * k], p->poly[2 * k + 1], 0, 0, -1, &ierr);
            if (k == 0) first = pt;
            else if (!ierr) lines[k - 1] = gmshModelOccAddLine(prev, pt, -1, &ierr);
            prev = pt;
        }
        if (!ierr) lines[p->npoly - 1] = gmshModelOccAddLine(prev, first, -1, &ierr);
        if (!ierr) first_line = gmshModelOccAddCurveLoop(lines, (size_t)p->npoly, -1, &ierr);
        ms_free(lines, sizeof(int) * (size_t)p->npoly);
        if (ierr) return gmsh_err("add polygon outline");
        GTRY(*tag = gmshModelOccAddPlaneSurface(&first_line, 1, -1, &ierr), "add polygon");
        break;
    }
    case FEM_PRIM_CYLINDER:
        if (dim == 2) GTRY(*tag = gmshModelOccAddDisk(p->c[0], p->c[1], 0, p->r, p->r, -1, &ierr), "add disk");
        else {
            double L = p->len;
            if (!isfinite(L)) {
                double off = 0;
                for (int c = 0; c < 3; c++) off += (p->c[c] - 0.5 * (lo[c] + hi[c])) * (p->c[c] - 0.5 * (lo[c] + hi[c]));
                L = 2.0 * (b->diag + sqrt(off) + p->r);
            }
            double b0[3];
            for (int c = 0; c < 3; c++) b0[c] = p->c[c] - 0.5 * L * p->a[c];
            GTRY(*tag = gmshModelOccAddCylinder(b0[0], b0[1], b0[2], L * p->a[0], L * p->a[1], L * p->a[2], p->r, -1, 2 * FEM_PI, &ierr),
                 "add cylinder");
        }
        break;
    }
    return MS_OK;
}

// A clipped primitive: the pieces of its intersection with a copy of the domain become tools.
static ms_status mesh_clip_primitive(mesh_build* b, int i, int tag)
{
    const int dim = b->dim;
    char la[96];
    int ierr = 0;
    int copy_in[2] = {dim, b->dom};
    int* cp = NULL;
    size_t cpn = 0;
    GTRY(gmshModelOccCopy(copy_in, 2, &cp, &cpn, &ierr), "copy");
    int obj[2] = {dim, tag};
    int* res = NULL;
    size_t resn = 0;
    int** mp = NULL;
    size_t* mpn = NULL;
    size_t mpnn = 0;
    ierr = 0;
    gmshModelOccIntersect(obj, 2, cp, cpn, &res, &resn, &mp, &mpn, &mpnn, -1, 1, 1, &ierr);
    gmshFree(cp);
    for (size_t k = 0; k < mpnn; k++) gmshFree(mp[k]);
    gmshFree(mp);
    gmshFree(mpn);
    if (ierr) { gmshFree(res); return gmsh_err("intersect"); }
    size_t got = 0;
    for (size_t k = 0; k + 1 < resn; k += 2)
        if (res[k] == dim) {
            if (!ivec_push(&b->tools, res[k + 1]) || !ivec_push(&b->owner, i)) { gmshFree(res); return ms_error(MS_ERR_NOMEM, "fem: out of memory"); }
            got++;
        }
    gmshFree(res);
    if (!got) return ms_error(MS_ERR_INPUT, "fem: %s lies outside the domain", prim_label(b->d, b->P[i].body, la, sizeof la));
    return MS_OK;
}

// The domain box (rectangle in 2D) and one tool per primitive, or per piece of a clipped one.
static ms_status mesh_add_bodies(mesh_build* b)
{
    const int dim = b->dim;
    const double *lo = b->lo, *hi = b->hi;
    int ierr = 0;
    if (dim == 3) GTRY(b->dom = gmshModelOccAddBox(lo[0], lo[1], lo[2], hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], -1, &ierr), "add box");
    else GTRY(b->dom = gmshModelOccAddRectangle(lo[0], lo[1], 0, hi[0] - lo[0], hi[1] - lo[1], -1, 0, &ierr), "add rectangle");
    for (int i = 0; i < b->np; i++) {
        int tag = -1;
        MS_TRY(mesh_add_primitive(b, &b->P[i], &tag));
        if (b->P[i].clip) MS_TRY(mesh_clip_primitive(b, i, tag));
        else if (!ivec_push(&b->tools, tag) || !ivec_push(&b->owner, i)) return ms_error(MS_ERR_NOMEM, "fem: out of memory");
    }
    return MS_OK;
}

// One boolean fragment of the domain with all tools, so that every interface is conforming.
static ms_status mesh_fragment(mesh_build* b)
{
    if (b->tools.n == 0) {
        b->max_tag = b->dom;
        return MS_OK;
    }
    const int dim = b->dim;
    int ierr = 0;
    int obj[2] = {dim, b->dom};
    int* tl = ms_alloc(2 * b->tools.n * sizeof(int));
    if (!tl) return ms_error(MS_ERR_NOMEM, "fem: out of memory");
    for (size_t k = 0; k < b->tools.n; k++) { tl[2 * k] = dim; tl[2 * k + 1] = b->tools.v[k]; }
    gmshModelOccFragment(obj, 2, tl, 2 * b->tools.n, &b->out_dt, &b->out_n, &b->map, &b->map_n, &b->map_nn, -1, 1, 1, &ierr);
    ms_free(tl, 0);
    if (ierr) return gmsh_err("boolean fragment");
    if (b->map_nn != 1 + b->tools.n)
        return ms_error(MS_ERR_INTERNAL, "fem: gmsh fragment returned %zu maps for %zu inputs", b->map_nn, 1 + b->tools.n);
    for (size_t k = 0; k + 1 < b->out_n; k += 2)
        if (b->out_dt[k + 1] > b->max_tag) b->max_tag = b->out_dt[k + 1];
    for (size_t q = 0; q < b->map_nn; q++)
        for (size_t k = 0; k + 1 < b->map_n[q]; k += 2)
            if (b->map[q][k + 1] > b->max_tag) b->max_tag = b->map[q][k + 1];
    return MS_OK;
}

// The material region of every fragment piece, from the fragment's map; a piece claimed by two
// primitives means overlapping bodies, a piece of a primitive outside the domain's pieces a body
// that leaves the domain.
static ms_status mesh_tag_regions(mesh_build* b)
{
    const ms_fem_def* d = b->d;
    const fem_prim* P = b->P;
    const int dim = b->dim;
    char la[96], lb[96];
    ms_status st = MS_OK;
    b->piece_region = ms_calloc((size_t)b->max_tag + 1, sizeof(int));
    b->piece_owner = ms_alloc(((size_t)b->max_tag + 1) * sizeof(int));
    char* in_dom = ms_calloc((size_t)b->max_tag + 1, 1);
    if (!b->piece_region || !b->piece_owner || !in_dom) { ms_free(in_dom, 0); return ms_error(MS_ERR_NOMEM, "fem: out of memory"); }
    for (int k = 0; k <= b->max_tag; k++) b->piece_owner[k] = -1;
    if (b->tools.n > 0) {
        int** map = b->map;
        const size_t* map_n = b->map_n;
        for (size_t k = 0; k + 1 < map_n[0]; k += 2)
            if (map[0][k] == dim) in_dom[map[0][k + 1]] = 1;
        for (size_t t = 0; t < b->tools.n && st == MS_OK; t++) {
            int pi = b->owner.v[t];
            for (size_t k = 0; k + 1 < map_n[1 + t]; k += 2) {
                if (map[1 + t][k] != dim) continue;
                int tag = map[1 + t][k + 1];
                int prev = b->piece_owner[tag];
                if (prev >= 0 && prev != pi) {
                    if (P[prev].body == P[pi].body)
                        st = ms_error(MS_ERR_INPUT, "fem: %s: two of its parts overlap", prim_label(d, P[pi].body, la, sizeof la));
                    else
                        st = ms_error(MS_ERR_INPUT, "fem: %s and %s overlap (bodies may touch but not overlap)",
                                      prim_label(d, P[prev].body, la, sizeof la), prim_label(d, P[pi].body, lb, sizeof lb));
                    break;
                }
                if (!in_dom[tag]) {
                    st = ms_error(MS_ERR_INPUT, "fem: %s extends outside the domain (set clip to cut it)", prim_label(d, P[pi].body, la, sizeof la));
                    break;
                }
                b->piece_owner[tag] = pi;
                b->piece_region[tag] = 1 + P[pi].body;
            }
        }
    }
    ms_free(in_dom, 0);
    return st;
}

// Mesh options and the size callback (file header), then gmsh's first-order mesh.
static ms_status mesh_generate(const mesh_build* b)
{
    const ms_fem_def* d = b->d;
    int ierr = 0;
    GTRY(gmshModelOccSynchronize(&ierr), "synchronize");
    size_ctx sc = {d, b->P, b->np, 0};
    double hm = d->mesh.h_max;
    for (int i = 0; i < b->np; i++) hm = fmin(hm, b->P[i].h);
    if (d->mesh.h_refine > 0) hm = fmin(hm, d->mesh.h_refine);
    sc.hmin = 0.5 * hm;
    GTRY(gmshOptionSetNumber("Mesh.MeshSizeExtendFromBoundary", 0, &ierr), "option");
    GTRY(gmshOptionSetNumber("Mesh.MeshSizeFromPoints", 0, &ierr), "option");
    GTRY(gmshOptionSetNumber("Mesh.MeshSizeFromCurvature", 0, &ierr), "option");
    GTRY(gmshOptionSetNumber("Mesh.MeshSizeMin", sc.hmin, &ierr), "option");
    GTRY(gmshOptionSetNumber("Mesh.MeshSizeMax", 1e22, &ierr), "option");
    GTRY(gmshOptionSetNumber("Mesh.Optimize", d->mesh.optimize ? 1 : 0, &ierr), "option");
    GTRY(gmshOptionSetNumber("Mesh.OptimizeNetgen", 0, &ierr), "option");
    GTRY(gmshOptionSetNumber("Mesh.HighOrderOptimize", 0, &ierr), "option");
    GTRY(gmshOptionSetNumber("Mesh.SecondOrderLinear", 0, &ierr), "option");
    if (b->dim == 3) GTRY(gmshOptionSetNumber("Mesh.Algorithm3D", d->mesh.algorithm == 1 ? 10 : 1, &ierr), "option");
    GTRY(gmshModelMeshSetSizeCallback(size_cb, &sc, &ierr), "size callback");
    double tg = ms_wtime();
    GTRY(gmshModelMeshGenerate(b->dim, &ierr), "mesh generation");
    ms_log(MS_LOG_DEBUG, "fem: gmsh: mesh generated in %.2f s", ms_wtime() - tg);
    gmshModelMeshRemoveSizeCallback(&ierr);
    return MS_OK;
}

// Node coordinates and the map from gmsh node tags to indices.
static ms_status mesh_read_nodes(mesh_build* b, fem_mesh* out)
{
    const int dim = b->dim;
    int ierr = 0;
    GTRY(gmshModelMeshGetNodes(&b->ntags, &b->ntags_n, &b->coord, &b->coord_n, &b->pcoord, &b->pcoord_n, -1, -1, 0, 0, &ierr), "get nodes");
    const size_t* ntags = b->ntags;
    const size_t ntags_n = b->ntags_n;
    size_t mt = 0;
    for (size_t k = 0; k < ntags_n; k++)
        if (ntags[k] > mt) mt = ntags[k];
    b->tag2idx_n = mt + 1;
    b->tag2idx = ms_alloc(b->tag2idx_n * sizeof(int32_t));
    out->x = ms_alloc(sizeof(double) * 3 * ntags_n);
    if (out->x) out->nnodes = (int64_t)ntags_n;
    if (!b->tag2idx || !out->x || ntags_n > INT32_MAX) return ms_error(MS_ERR_NOMEM, "fem: out of memory (nodes)");
    for (size_t k = 0; k < b->tag2idx_n; k++) b->tag2idx[k] = -1;
    for (size_t k = 0; k < ntags_n; k++) {
        b->tag2idx[ntags[k]] = (int32_t)k;
        for (int c = 0; c < 3; c++) out->x[3 * k + c] = b->coord[3 * k + c];
        if (dim == 2) out->x[3 * k + 2] = 0;
    }
    out->dim = dim;
    // gmsh gives the first-order mesh; second order is made here (elevate_p2)
    out->order = 1;
    out->npe = dim == 3 ? 4 : 3;
    out->npf = dim == 3 ? 3 : 2;
    out->nregions = 1 + b->d->nbodies;
    return MS_OK;
}

// Elements, entity by entity (the entity gives the region): one pass counts, the second fills.
static ms_status mesh_read_elements(mesh_build* b, fem_mesh* out)
{
    const int etype = b->dim == 3 ? 4 : 2;
    int ierr = 0;
    GTRY(gmshModelGetEntities(&b->ents, &b->ents_n, b->dim, &ierr), "get entities");
    size_t cap = 0, ne = 0;
    for (int pass = 0; pass < 2; pass++) {
        for (size_t k = 0; k + 1 < b->ents_n; k += 2) {
            int tag = b->ents[k + 1];
            size_t *et = NULL, *en = NULL, etn = 0, enn = 0;
            GTRY(gmshModelMeshGetElementsByType(etype, &et, &etn, &en, &enn, tag, 0, 1, &ierr), "get elements");
            if (pass == 0) cap += etn;
            else {
                int reg = (tag <= b->max_tag && tag >= 0) ? b->piece_region[tag] : 0;
                for (size_t e = 0; e < etn; e++) {
                    for (int j = 0; j < out->npe; j++) {
                        size_t nt = en[e * (size_t)out->npe + (size_t)j];
                        int32_t id = nt < b->tag2idx_n ? b->tag2idx[nt] : -1;
                        if (id < 0) { gmshFree(et); gmshFree(en); return ms_error(MS_ERR_INTERNAL, "fem: gmsh element with an unknown node"); }
                        out->conn[ne * (size_t)out->npe + (size_t)j] = id;
                    }
                    out->region[ne] = reg;
                    ne++;
                }
            }
            gmshFree(et);
            gmshFree(en);
        }
        if (pass == 0) {
            if (cap == 0 || cap > INT32_MAX) return ms_error(MS_ERR_INTERNAL, "fem: gmsh produced %zu elements", cap);
            out->conn = ms_alloc(sizeof(int32_t) * (size_t)out->npe * cap);
            out->region = ms_alloc(sizeof(int32_t) * cap);
            if (!out->conn || !out->region) return ms_error(MS_ERR_NOMEM, "fem: out of memory (elements)");
            out->nelem = (int64_t)cap;
        }
    }
    return MS_OK;
}

// Faces on the outer boundary of the meshed entities, in the same two passes.
static ms_status mesh_read_boundary(mesh_build* b, fem_mesh* out)
{
    const int ftype = b->dim == 3 ? 2 : 1;
    int ierr = 0;
    GTRY(gmshModelGetBoundary(b->ents, b->ents_n, &b->bnd, &b->bnd_n, 1, 0, 0, &ierr), "get boundary");
    size_t cap = 0, nf = 0;
    for (int pass = 0; pass < 2; pass++) {
        for (size_t k = 0; k + 1 < b->bnd_n; k += 2) {
            int tag = abs(b->bnd[k + 1]);
            size_t *et = NULL, *en = NULL, etn = 0, enn = 0;
            GTRY(gmshModelMeshGetElementsByType(ftype, &et, &etn, &en, &enn, tag, 0, 1, &ierr), "get boundary elements");
            if (pass == 0) cap += etn;
            else
                for (size_t e = 0; e < etn; e++, nf++)
                    for (int j = 0; j < out->npf; j++) {
                        size_t nt = en[e * (size_t)out->npf + (size_t)j];
                        out->bconn[nf * (size_t)out->npf + (size_t)j] = nt < b->tag2idx_n ? b->tag2idx[nt] : 0;
                    }
            gmshFree(et);
            gmshFree(en);
        }
        if (pass == 0) {
            out->bconn = ms_alloc(sizeof(int32_t) * (size_t)out->npf * (cap ? cap : 1));
            if (!out->bconn) return ms_error(MS_ERR_NOMEM, "fem: out of memory (boundary)");
            out->nbface = (int64_t)cap;
        }
    }
    return MS_OK;
}

// Second order when asked, folded curved elements straightened, the memory count.
static ms_status mesh_finish(const mesh_build* b, fem_mesh* out)
{
    if (b->d->mesh.order == 2) {
        double te = ms_wtime();
        MS_TRY(elevate_p2(out, b->d, b->P, b->np));
        ms_log(MS_LOG_DEBUG, "fem: second-order mesh in %.2f s", ms_wtime() - te);
    }
    int64_t nfix = straighten_folded(out);
    if (nfix > 0) ms_log(MS_LOG_DEBUG, "fem: %lld curved elements straightened (folded isoparametric map)", (long long)nfix);
    out->bytes = sizeof(double) * 3 * (size_t)out->nnodes + sizeof(int32_t) * ((size_t)out->npe + 1) * (size_t)out->nelem +
                 sizeof(int32_t) * (size_t)out->npf * (size_t)out->nbface;
    return MS_OK;
}

static void mesh_build_free(mesh_build* b)
{
    ms_free(b->tools.v, 0);
    ms_free(b->owner.v, 0);
    ms_free(b->piece_region, 0);
    ms_free(b->piece_owner, 0);
    if (b->out_dt) gmshFree(b->out_dt);
    if (b->map) {
        for (size_t q = 0; q < b->map_nn; q++) gmshFree(b->map[q]);
        gmshFree(b->map);
    }
    if (b->map_n) gmshFree(b->map_n);
    if (b->ntags) gmshFree(b->ntags);
    if (b->coord) gmshFree(b->coord);
    if (b->pcoord) gmshFree(b->pcoord);
    if (b->ents) gmshFree(b->ents);
    if (b->bnd) gmshFree(b->bnd);
    ms_free(b->tag2idx, 0);
}

static ms_status mesh_build_gmsh(const ms_fem_def* d, const fem_prim* P, int np, fem_mesh* out)
{
    memset(out, 0, sizeof *out);
    MS_TRY(gmsh_init());
    int ierr = 0;
    char name[64];
    snprintf(name, sizeof name, "magsep_fem_%d", ++model_counter);
    mesh_build b = {.d = d, .P = P, .np = np, .dim = d->dim};
    fem_mesh_box(d, b.lo, b.hi);
    for (int c = 0; c < b.dim; c++) b.diag += (b.hi[c] - b.lo[c]) * (b.hi[c] - b.lo[c]);
    b.diag = sqrt(b.diag);

    gmshModelAdd(name, &ierr);
    if (ierr) return gmsh_err("model add");
    gmshOptionSetNumber("Geometry.OCCBooleanPreserveNumbering", 1, &ierr);
    ms_status st = mesh_add_bodies(&b);
    if (st == MS_OK) st = mesh_fragment(&b);
    if (st == MS_OK) st = mesh_tag_regions(&b);
    if (st == MS_OK) st = mesh_generate(&b);
    if (st == MS_OK) st = mesh_read_nodes(&b, out);
    if (st == MS_OK) st = mesh_read_elements(&b, out);
    if (st == MS_OK) st = mesh_read_boundary(&b, out);
    if (st == MS_OK) st = mesh_finish(&b, out);

    int e2 = 0;
    gmshModelRemove(&e2);
    mesh_build_free(&b);
    if (st != MS_OK) fem_mesh_free(out);
    return st;
}

ms_status fem_mesh_build(const ms_fem_def* d, const fem_prim* P, int np, fem_mesh* out)
{
    // Gmsh sets the OpenMP thread count to its option General.NumThreads (1) when it starts and
    // when it meshes (omp_set_num_threads, process-wide): every later parallel loop of a case with
    // a `fem:` section then ran on one thread whatever --threads said. Keep the caller's count.
    // Gmsh itself meshes on one thread, as it always did here: entered with more, its meshers
    // number the nodes in a thread-dependent order (test_fem picard_newton compares two meshes).
#ifdef MS_HAVE_OPENMP
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
#endif
    ms_status st = mesh_build_gmsh(d, P, np, out);
#ifdef MS_HAVE_OPENMP
    omp_set_num_threads(threads);
#endif
    return st;
}
