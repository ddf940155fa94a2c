// FEM magnetostatics, module-internal (prefix fem_). See include/magsep/fem.h and docs/fem.md.
//
// Files:
//   fem_def.c       defaults, checking a def, material laws b(h), geometry (distance functions,
//                   expansion of wire arrays into cylinders)
//   fem_mesh.c      gmsh: geometry, boolean fragments, size callback, mesh extraction   [gmsh]
//   fem_element.c   shape functions (P1/P2, triangles/tetrahedra), quadrature, geometry maps
//   fem_assemble.c  CSR pattern, element matrices, residual, Dirichlet/Robin conditions
//   fem_solve.c     PETSc KSP, Picard/Newton loop, ms_fem_solve()                     [PETSc]
//   fem_post.c      recovery, point location, map sampling, VTU/MSH/CSV, Maxwell force, errors
//   fem_stub.c      ms_fem_solve() without gmsh or PETSc (MS_ERR_UNSUPPORTED)
#ifndef MS_FIELD_FEM_INTERNAL_H
#define MS_FIELD_FEM_INTERNAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "magsep/base.h"
#include "magsep/fem.h"
#include "magsep/internal/fem.h"

#define FEM_COOKIE 0x46454d31u /* "FEM1" */
#define FEM_PI 3.14159265358979323846
#define FEM_MU0 (4.0e-7 * FEM_PI)

// ---- geometry: bodies expanded into primitive parts --------------------------------------------

typedef enum fem_prim_type { FEM_PRIM_SPHERE, FEM_PRIM_CYLINDER, FEM_PRIM_BOX, FEM_PRIM_POLYGON } fem_prim_type;

/// One primitive solid (a wire array gives one per wire).
typedef struct fem_prim {
    fem_prim_type type;
    int body;           // index into def->bodies
    double c[3];        // centre (cylinder: axis midpoint)
    double r;           // radius
    double a[3];        // unit axis (cylinder)
    double len;         // cylinder length (INFINITY: infinite / through the domain)
    double half[3];     // box half sizes (along its own axes); polygon: of its bounding box (c its centre)
    const double* poly; // polygon (2D): npoly vertices (x, y), the body's own array
    int npoly;
    bool rotated;       // box: edges along the rows of R instead of x, y, z
    double R[3][3];     // box: rows = its unit edge directions u, v = a x u, a (rotated only)
    double h;           // surface mesh size
    bool clip;
} fem_prim;

/// Expand the bodies into primitives (ms_alloc'd array, *n entries). 2D: cylinders along z become
/// disks (len = INFINITY). MS_ERR_INPUT for bad body parameters.
ms_status fem_expand_bodies(const ms_fem_def* d, fem_prim** out, int* n);
/// Signed distance to the primitive's surface (m): < 0 inside. Cylinders of finite length include
/// their end caps. In 2D (dim 2) z is ignored.
double fem_prim_distance(const fem_prim* p, int dim, const double x[3]);

/// Check a def (cookie, sizes, materials, bodies' parameters and material names, map grid).
/// MS_ERR_INPUT with a message naming the offending entry.
ms_status fem_def_check(const ms_fem_def* d);
/// The meshed box (the domain scaled by def->padding about its centre).
void fem_mesh_box(const ms_fem_def* d, double lo[3], double hi[3]);

// ---- materials ---------------------------------------------------------------------------------

/// A material law prepared for evaluation (region 0 = slurry is LINEAR with mu_r = mu_f).
typedef struct fem_law {
    ms_fem_law law;
    double mu_r, Ms, chi0;
    int n;              // table points (with (0,0))
    double* H;          // table (A/m), n entries
    double* b;          // B / mu0 (A/m), n entries
    double* m;          // monotone cubic slopes db/dH, n entries
    double* W;          // energy density int_0^H_k b dh at the table points, n entries
    double Mr[3];       // remanence (A/m)
    double Jz;          // 2-D source current density of the region along +z (A/m^2)
    bool nonlinear;
} fem_law;

/// Prepare the laws of the regions: laws[0] = slurry, laws[1 + i] = material of body i.
/// MS_ERR_INPUT for an unknown material name or a bad table. Free with fem_laws_free().
ms_status fem_laws_make(const ms_fem_def* d, fem_law** out, int* nregions);
void fem_laws_free(fem_law** laws, int nregions);
/// b(h) = |B|/mu0 - |Mr part| for |H| = h >= 0 (A/m) and its derivative db/dh (-).
void fem_law_eval(const fem_law* L, double h, double* b, double* db);
/// Secant relative permeability mu_r(h) = b(h)/h (b'(0) at h = 0).
double fem_law_mu(const fem_law* L, double h);
/// Co-energy density w(h) = int_0^h b(s) ds (A^2/m^2; times mu0: J/m^3), convex in h.
double fem_law_energy(const fem_law* L, double h);

// ---- current sources (fem_source.c; docs/fem.md section 1b) -----------------------------------

/// A 3-D coil: solenoid of rectangular winding cross-section.
typedef struct fem_coil {
    double c[3], a[3];  // centre (m), unit axis
    double r0, r1;      // inner, outer winding radius (m); r1 <= r0: a thin sheet of radius r0
    double half;        // half-length (m)
    double NI;          // ampere-turns (A), right-handed about a
    int body;           // index into def->bodies
} fem_coil;

/// Bulirsch's generalised complete elliptic integral C(kc, p, c, s) (p > 0 or p <= 0 alike).
double fem_cel(double kc, double p, double c, double s);
/// Free-space source field of one coil at x (A/m).
void fem_coil_H(const fem_coil* k, const double x[3], double H[3]);
/// The closed form on the coil's axis: H_z at axial coordinate z from the centre (A/m).
double fem_coil_axis_H(const fem_coil* k, double z);
/// Sum of the coils' fields at x (A/m).
void fem_coils_H(const fem_coil* coils, int n, const double x[3], double H[3]);
/// The def's coils (ms_calloc'd, *n entries; NULL when none).
ms_status fem_coils_make(const ms_fem_def* d, fem_coil** out, int* n);
/// Whether body b carries a current (a coil, or a 2-D conductor).
bool fem_body_has_current(const ms_fem_body* b);
/// Whether the def is solved for the vector potential (2D with a current-carrying body).
bool fem_def_vecpot(const ms_fem_def* d);
/// J_z (A/m^2) of body i in 2D (0 for bodies without a current, and in 3D).
double fem_body_jz(const ms_fem_def* d, int i);
/// Check the current keys of body i (lab: its label for messages). MS_ERR_INPUT with the reason.
ms_status fem_check_currents(const ms_fem_def* d, int i, const char* lab);
/// The inverse law h(b) of a region for the vector potential: h and dh/db at |b| = bb (A/m);
/// returns the energy density w*(bb) = int_0^bb h db (A^2/m^2).
double fem_form_energy_inverse(const fem_law* L, double bb, double* h, double* dhdb);

// ---- mesh --------------------------------------------------------------------------------------

/// A mesh of one element type: tetrahedra (dim 3) or triangles (dim 2), order 1 or 2.
typedef struct fem_mesh {
    int dim, order;
    int npe;            // nodes per element: 4/10 (tets), 3/6 (triangles)
    int npf;            // nodes per boundary face: 3/6 (triangles), 2/3 (lines)
    int64_t nnodes;
    double* x;          // 3 * nnodes coordinates (z = 0 in 2D)
    int64_t nelem;
    int32_t* conn;      // npe * nelem node indices; edge node order as gmsh:
                        // tets (0,1) (1,2) (2,0) (3,0) (3,2) (3,1); triangles (0,1) (1,2) (2,0)
    int32_t* region;    // per element: 0 slurry, 1 + body index
    int64_t nbface;
    int32_t* bconn;     // npf * nbface nodes of the faces on the outer boundary
    int nregions;       // 1 + nbodies
    size_t bytes;       // memory held (for the stats)
} fem_mesh;

void fem_mesh_free(fem_mesh* m);

/// Mesh the def's geometry with gmsh (fem_mesh.c). MS_ERR_INPUT for overlapping bodies or bodies
/// outside the domain, MS_ERR_INTERNAL for a gmsh failure, MS_ERR_UNSUPPORTED without gmsh.
ms_status fem_mesh_build(const ms_fem_def* d, const fem_prim* prims, int nprims, fem_mesh* out);

// ---- elements ----------------------------------------------------------------------------------

#define FEM_MAXN 10   // nodes per element
#define FEM_MAXQ 16   // quadrature points

/// A quadrature rule on the reference simplex (weights sum to its measure: 1/6 or 1/2).
typedef struct fem_quad {
    int n;
    double xi[FEM_MAXQ][3];
    double w[FEM_MAXQ];
} fem_quad;

/// Rules of (at least) degree `degree` (1, 2, 5) on the reference tetrahedron (dim 3) or
/// triangle (dim 2), and on the reference boundary face (dim - 1: triangle or segment [0,1]).
const fem_quad* fem_quad_cell(int dim, int degree);
const fem_quad* fem_quad_face(int dim, int degree);
/// Shape functions N[k] and reference gradients dN[k][0..dim-1] at xi.
void fem_shape(int dim, int order, const double xi[3], double N[FEM_MAXN], double dN[FEM_MAXN][3]);
/// Face shape functions (dimension dim-1, order) at reference point s.
void fem_face_shape(int dim, int order, const double s[2], double N[FEM_MAXN], double dN[FEM_MAXN][2]);
/// Reference coordinates of the element's nodes.
const double* fem_ref_node(int dim, int order, int k);

/// Physical gradients at one reference point: G[k][c] = dN_k/dx_c, returns det J (signed).
/// X: node coordinates (3 per node). Also gives the physical point xq.
double fem_grad_phys(int dim, int order, const double* X, const double dN[FEM_MAXN][3],
                     const double N[FEM_MAXN], double G[FEM_MAXN][3], double xq[3]);
/// Gather the element's node coordinates into X (3 * npe).
void fem_elem_coords(const fem_mesh* m, int64_t e, double* X);

// ---- assembly ----------------------------------------------------------------------------------


/// The discrete problem: dof numbering, CSR pattern, matrix values, right-hand side pieces.
typedef struct fem_system {
    int64_t nnodes;     // mesh nodes
    int64_t n;          // free dofs
    int32_t* dof;       // per node: dof index or -1 (Dirichlet)
    int32_t* rowptr;    // n + 1
    int32_t* col;       // nnz, sorted per row
    double* val;        // nnz
    int64_t nnz;
    double* psi;        // nnodes: current potential (Dirichlet values included)
    int64_t nbface;
    uint8_t* fkind;     // per boundary face: 0 Dirichlet, 1 Robin, 2 Neumann
    bool natural;       // some faces are Robin or Neumann
    double robin_k;     // 2 (3D) or 1 (2D)
    double center[3];   // centre for the Robin condition
    double energy;      // the functional Phi(psi) whose gradient is R (set with the residual)
    double rfloor;      // round-off level of |R| (set with the residual)
    bool vecpot;        // 2-D with conductors: the unknown is a = A_z/mu0 (A), b = curl(a e_z)
    const fem_coil* coils; // 3-D: H = H_s - grad psi with the coils' source field H_s
    int ncoils;
    double* Hs;         // H_s at the cell quadrature points (3 per point, nelem x points)
    size_t bytes;
} fem_system;

/// Number the dofs (Dirichlet nodes: those of the Dirichlet faces) and build the CSR pattern
/// (matrix values zero). psi is set to psi0 = bc(x) (or -H0.x) everywhere.
ms_status fem_system_build(const ms_fem_def* d, const fem_mesh* m, fem_bc_fn bc, void* bcctx,
                           fem_system* s);
void fem_system_free(fem_system* s);

/// Assemble the matrix (Picard: secant mu; Newton: tangent) at the current psi and the residual
/// R = A(psi) psi - f (free dofs only). Either output may be skipped (matrix = false, R = NULL).
/// Returns the residual's 2-norm in *rnorm if given. With R, s->energy is set to the convex
/// functional Phi(psi) = int [w(|H|) - Mr.grad psi] dV (+ Robin terms) whose gradient is R.
ms_status fem_assemble(const ms_fem_def* d, const fem_mesh* m, const fem_law* laws,
                       fem_system* s, bool matrix, bool newton, double* R, double* rnorm);

// ---- result ------------------------------------------------------------------------------------

/// Point locator: a uniform bucket grid over the elements' bounding boxes.
typedef struct fem_locator {
    double lo[3], inv[3];
    int nb[3];
    int64_t* start;     // nb0 nb1 nb2 + 1
    int32_t* items;
    size_t bytes;
} fem_locator;

struct ms_fem_result {
    ms_fem_def def;              // copy (pointers still point into the caller's arrays: not used
                                 // after the solve except bodies for the Maxwell force)
    fem_prim* prims;
    int nprims;
    fem_mesh mesh;
    fem_law* laws;
    int nregions;
    double* psi;                 // nnodes
    // recovery: per (node, region) slot
    int64_t nslots;
    int64_t* slot_start;         // nnodes + 1
    int32_t* slot_region;        // nslots
    int32_t* slot_node;          // nslots
    int32_t* eslot;              // npe * nelem: slot of each element node
    double* Hrec;                // 3 * nslots
    uint8_t* curved;             // per element (order 2): 1 if its map is not affine
    fem_locator loc;
    bool have_loc;
    // map grid samples
    int map_dims;
    size_t map_n[3];
    double map_origin[3], map_spacing[3];
    double* map_H;               // 3 * points
    bool vecpot;                 // psi holds a = A_z/mu0 (2-D conductors; docs/fem.md 1b)
    fem_coil* coils;             // 3-D coils: H = H_s - grad psi
    int ncoils;
    ms_fem_stats stats;
};

/// H (A/m) at point xq of an element of region `region` from the gradient g of the unknown there:
/// -g (scalar potential), -g + H_s(xq) (with coils), or h(b) with b = curl(a e_z) (vector
/// potential).
void fem_H_from_grad(const ms_fem_result* r, int region, const double g[3], const double xq[3], double H[3]);

/// Build the result's post-processing data: slots, recovered H, locator (fem_post.c).
ms_status fem_post_recover(ms_fem_result* r);
/// Sample the recovered H on the def's map grid (fem_post.c).
ms_status fem_post_sample_map(ms_fem_result* r);
/// The def's map grid into the result, without sampling it (fem_post.c).
void fem_post_map_grid(ms_fem_result* r);
/// Element field H at a reference point of element e (A/m); also the physical point.
void fem_elem_H(const ms_fem_result* r, int64_t e, const double xi[3], double H[3], double xq[3]);

/// Maxwell force with a given shell thickness delta (m); delta <= 0: automatic.
ms_status fem_force_maxwell_delta(const ms_fem_result* r, int body, double delta, double F[3]);


/// Kind of each outer boundary face (0 Dirichlet, 1 Robin, 2 Neumann) from the def and the face's
/// box plane; out: nbface entries (ms_alloc'd).
ms_status fem_face_kinds(const ms_fem_def* d, const fem_mesh* m, uint8_t** out);

/// Peak resident set size of the process (bytes), from getrusage.
int64_t fem_peak_rss(void);

/// Unnormalised face normal from the face's tangents: t1 x t2 in 3-D; in 2-D (an edge
/// with tangent t1) t1 turned by -90 degrees.
static inline void fem_face_normal(int dim, const double t1[3], const double t2[3], double nv[3])
{
    if (dim == 3) {
        nv[0] = t1[1] * t2[2] - t1[2] * t2[1];
        nv[1] = t1[2] * t2[0] - t1[0] * t2[2];
        nv[2] = t1[0] * t2[1] - t1[1] * t2[0];
    } else {
        nv[0] = t1[1];
        nv[1] = -t1[0];
        nv[2] = 0;
    }
}

#endif
