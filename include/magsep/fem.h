/// @file fem.h
/// Finite-element magnetostatics of separator geometry (docs/fem.md).
///
/// A bounded domain (a box in 3D, a rectangle in a 2D cross-section) holds the slurry (relative
/// permeability mu_f) and magnetisable or permanently magnetised bodies: spheres, cylinders
/// (wires, rods, any axis), axis-aligned boxes (pole pieces, magnet blocks), regular arrays of
/// parallel wires (rows or staggered) and, in 2D, polygons (back yokes, shaped pole pieces). The applied field H0 is imposed on the domain boundary.
/// The total magnetic scalar potential psi (H = -grad psi) solves
///
///     div( mu(|H|) grad psi ) = div( mu0 M_r ),     B = mu(|H|) H + mu0 M_r,
///
/// Current sources (docs/fem.md section 1b): a 2D case whose boxes or cylinders carry a current
/// is solved for the vector potential A_z instead (-div(nu grad A_z) = mu0 J_z, nonlinear nu);
/// 3D coil bodies add their Biot-Savart field H_s and psi becomes the reduced potential,
/// H = H_s - grad psi.
///
/// with first- or second-order (isoparametric) Lagrange elements on tetrahedra or triangles,
/// meshed with gmsh (OpenCASCADE kernel, boolean fragments so that bodies are conforming).
/// Linear systems: PETSc KSP (CG + GAMG by default). Nonlinear B-H laws: Picard or Newton
/// iterations. Results: H, B, |B|, grad(H^2) on the mesh (.vtu), the mesh (.msh), the Maxwell-
/// stress force on a body, and a regular-grid field map (ms_field) for the particle code.
///
/// Units: SI. Lengths m, H and M in A/m, B in T, forces N (per metre of depth in 2D).
/// Permeabilities are relative to mu0 (mu_r = mu/mu0).
///
/// The module needs gmsh (>= 4.8) and PETSc at build time; without them the library still builds
/// and ms_fem_solve() returns MS_ERR_UNSUPPORTED (ms_fem_available() says which).
/// Not thread-safe: gmsh and PETSc are process-wide; call ms_fem_solve() from one thread at a time.
#ifndef MAGSEP_FEM_H
#define MAGSEP_FEM_H

#include "magsep/base.h"

#ifdef __cplusplus
extern "C" {
#endif

/// An applied-field provider (src/field/field.h); the FEM result is resampled into one.
typedef struct ms_field ms_field;
/// A solved problem: mesh, potential, recovered field, statistics (opaque).
typedef struct ms_fem_result ms_fem_result;

/// Longest name (material or body) including the terminating NUL.
#define MS_FEM_NAME_MAX 32
/// Length of the nonlinear residual history kept in ms_fem_stats.
#define MS_FEM_HISTORY_MAX 64

/// Kind of a body.
typedef enum ms_fem_body_type {
    MS_FEM_SPHERE = 0,     ///< centre, radius (3D only)
    MS_FEM_CYLINDER = 1,   ///< centre (axis midpoint), axis, radius, length (0 = through the domain)
    MS_FEM_BOX = 2,        ///< centre, size (axis-aligned, or along u, axis x u, axis when u is set)
    MS_FEM_WIRE_ARRAY = 3, ///< a regular matrix of parallel cylinders (see ms_fem_body)
    MS_FEM_COIL = 4,       ///< 3D solenoid of rectangular winding cross-section: centre, axis,
                           ///< radius (inner), radius_outer, length, current x turns. Not meshed:
                           ///< its Biot-Savart field H_s is the source of the reduced potential
                           ///< (docs/fem.md section 1b). 2D conductors are boxes or cylinders
                           ///< with a current instead.
    MS_FEM_POLYGON = 5     ///< 2D only: a simple closed polygon (vertices, nvertices), any
                           ///< material (soft steel, linear or nonlinear, or a magnet): back
                           ///< yokes, pole pieces, shaped magnets. `center` is not used
} ms_fem_body_type;

/// One body. Bodies may touch but not overlap; each lies inside the domain unless `clip` is set.
typedef struct ms_fem_body {
    ms_fem_body_type type;          ///< kind
    char name[MS_FEM_NAME_MAX];     ///< label for messages ("" = "body N")
    char material[MS_FEM_NAME_MAX]; ///< name of an entry of ms_fem_def.materials
    double center[3];   ///< centre (m): sphere, box, cylinder axis midpoint, array centre
    double radius;      ///< radius (m): sphere, cylinder, wires of an array
    double axis[3];     ///< cylinder / array axis direction (any length > 0). 2D: z (0 = z)
    double length;      ///< cylinder / array wire length (m); 0 = through the whole domain
                        ///< (then clipped to it whatever `clip` says). Ignored in 2D.
    double size[3];     ///< box edge lengths along x, y, z (m); in 2D size[2] is ignored
    int count[2];       ///< wire array: number of wires along u and along v = axis x u (>= 1)
    double pitch[2];    ///< wire array: centre spacing along u and v (m)
    double u[3];        ///< wire array: first lattice direction (made perpendicular to axis);
                        ///< box: its first edge direction (size[0] along u, size[1] along
                        ///< axis x u, size[2] along axis; axis 0 = z); 0 = axis-aligned
    bool staggered;     ///< wire array: every second row (along v) shifted by pitch[0]/2 along u
    double h;           ///< mesh size on the body's surface (m); 0 = ms_fem_mesh_def.h_body
    bool clip;          ///< cut away what lies outside the domain instead of reporting an error
    // current-carrying conductors (docs/fem.md section 1b)
    double current;          ///< current of one turn (A): 2D conductors (box, cylinder) carry
                             ///< current x turns along +z through their cross-section; a 3D coil
                             ///< carries it around its axis (right-handed). 0 = none
    double turns;            ///< number of turns (-), > 0; 0 = 1
    double current_density;  ///< 2D conductors: J_z (A/m^2) instead of current (not both)
    double radius_outer;     ///< coil: outer winding radius (m), >= radius (= radius: a thin sheet)
    // polygon (2D)
    const double* vertices;  ///< polygon: x, y of vertex k at [2k], [2k + 1] (m), in order around
                             ///< the outline (either sense), the last joined to the first; at
                             ///< least 3, no edge crossing another. Not owned by the def; must
                             ///< stay valid while the result is used (the Maxwell force)
    int nvertices;           ///< polygon: number of vertices, 3 .. 100000
} ms_fem_body;

/// Magnetisation law of a material: B = mu0 (H + M(|H|) H/|H|) + mu0 M_r.
typedef enum ms_fem_law {
    MS_FEM_LINEAR = 0,      ///< M = (mu_r - 1) H
    MS_FEM_SATURATING = 1,  ///< M = min((mu_r - 1) |H|, Ms), piecewise linear
    MS_FEM_FROEHLICH = 2,   ///< Froehlich-Kennelly M = chi0 Ms |H| / (Ms + chi0 |H|)
    MS_FEM_BH_TABLE = 3     ///< B(|H|) from a table (monotone cubic; slope mu0 beyond its end)
} ms_fem_law;

/// A material of the bodies (the slurry is ms_fem_def.mu_f).
typedef struct ms_fem_material {
    char name[MS_FEM_NAME_MAX]; ///< referenced by ms_fem_body.material
    ms_fem_law law;             ///< magnetisation law
    double mu_r;                ///< relative permeability (LINEAR, SATURATING; the recoil
                                ///< permeability of a permanent magnet), > 0 (-)
    double Ms;                  ///< saturation magnetisation (A/m), SATURATING and FROEHLICH, > 0
    double chi0;                ///< initial susceptibility, FROEHLICH, > 0 (-)
    const double* bh_H;         ///< BH_TABLE: field values (A/m), strictly increasing, >= 0
    const double* bh_B;         ///< BH_TABLE: flux densities (T), strictly increasing
    int bh_n;                   ///< BH_TABLE: number of points (>= 2; (0,0) is added if absent)
    double Mr[3];               ///< remanent magnetisation (A/m) of a permanent magnet
                                ///< (Br = mu0 Mr); 0 for soft materials
} ms_fem_material;

/// Outer boundary condition.
typedef enum ms_fem_bc {
    MS_FEM_BC_DIRICHLET = 0, ///< psi = -H0.x on the boundary: the applied field is imposed
                             ///< there; the bodies' perturbation is cut off (error ~ (a/R)^3 for
                             ///< a compact body at distance R)
    MS_FEM_BC_ROBIN = 1      ///< asymptotic far field: d(psi - psi0)/dn = -k (r.n)/r^2 (psi - psi0),
                             ///< k = 2 (3D dipole) or 1 (2D line dipole), r from the domain
                             ///< centre: exact for a centred dipole on a sphere, approximate on
                             ///< a box (docs/fem.md)
} ms_fem_bc;

/// Nonlinear iteration.
typedef enum ms_fem_nonlinear {
    MS_FEM_PICARD = 0, ///< secant permeability mu(|H_k|) (Kacanov), robust, linear convergence
    MS_FEM_NEWTON = 1  ///< differential permeability tensor, with backtracking line search; a step
                       ///< whose linear solve fails on the (anisotropic) tangent is replaced by a
                       ///< secant step
} ms_fem_nonlinear;

/// Mesh sizes and element order.
typedef struct ms_fem_mesh_def {
    double h_max;        ///< largest element size inside the domain (m)
    double h_body;       ///< element size on body surfaces (m), for bodies with h = 0
    double grading;      ///< growth of the size with distance from a surface (-), > 0
                         ///< (h = h_surface + grading * distance)
    double refine_lo[3]; ///< refinement box (where particles travel): lower corner (m)
    double refine_hi[3]; ///< upper corner (m)
    double h_refine;     ///< size inside the refinement box (m); 0 = no refinement box
    int order;           ///< element order, 1 or 2 (2: curved, isoparametric elements)
    int optimize;        ///< 1: gmsh mesh optimisation (default), 0: none
    int algorithm;       ///< 3D mesher: 0 gmsh Delaunay (default), 1 HXT (faster, multithreaded)
} ms_fem_mesh_def;

/// Linear and nonlinear solver settings.
typedef struct ms_fem_solver_def {
    char ksp[16];              ///< PETSc KSP type ("cg")
    char pc[16];               ///< PETSc PC type ("gamg")
    double rtol;               ///< relative tolerance of each linear solve (unpreconditioned
                               ///< residual norm) (-)
    int max_iterations;        ///< linear iterations per solve
    ms_fem_nonlinear nonlinear;///< Picard or Newton (nonlinear materials only)
    double nl_rtol;            ///< nonlinear convergence: residual norm / initial residual (-)
    int nl_max_iterations;     ///< nonlinear iterations
    char petsc_options[512];   ///< extra PETSc options, inserted before KSPSetFromOptions; the
                               ///< solver's prefix is "fem_" (e.g. "-fem_ksp_monitor")
} ms_fem_solver_def;

/// The regular grid onto which the solution is resampled for the particle code.
typedef struct ms_fem_map_def {
    double origin[3];  ///< first grid point (m)
    double spacing[3]; ///< grid spacing (m), > 0
    int cells[3];      ///< cells per axis (points = cells + 1, >= 4 per axis); all 0 = no map.
                       ///< 2D: cells[2], origin[2], spacing[2] are ignored
    int outside;       ///< policy outside the grid: 0 zero, 1 clamp, 2 flag (ms_fieldmap_outside)
    int inside;        ///< grid points inside bodies: 0 = the slurry's field continued into the
                       ///< body (default: no jump for the spline to ring on near surfaces),
                       ///< 1 = the body's own field
    int defer;         ///< 1: the solve does not sample the grid (no ms_fem_result_field or
                       ///< ms_fem_write_map_csv then): ms_fem_result_field_local samples the part
                       ///< of it a rank keeps, later. 0 (default): sampled in the solve
} ms_fem_map_def;

/// Problem definition. Build with ms_fem_def_default() and change what you need.
/// The def does not own the arrays it points to (bodies, materials, tables).
typedef struct ms_fem_def {
    int dim;                          ///< 3 (tetrahedra) or 2 (triangles, cross-section in x-y)
    double lo[3], hi[3];              ///< domain box (m); 2D: lo[2], hi[2] ignored
    ms_fem_bc bc;                     ///< outer boundary condition
    bool neumann[3];                  ///< true: the two faces normal to axis c carry the applied
                                      ///< flux instead, B.n = mu0 mu_f H0.n (natural condition:
                                      ///< symmetry planes, long bodies through the domain such
                                      ///< as wires along z); not all axes (2D: x and y)
    double padding;                   ///< >= 1: the meshed box is the domain scaled by this
                                      ///< factor about its centre, coarsening outwards (1 = none)
    double H0[3];                     ///< applied field (A/m)
    double mu_f;                      ///< slurry relative permeability (-), > 0
    const ms_fem_body* bodies;        ///< nbodies bodies
    int nbodies;
    const ms_fem_material* materials; ///< nmaterials materials
    int nmaterials;
    ms_fem_mesh_def mesh;             ///< mesh sizes, element order
    ms_fem_solver_def solver;         ///< solvers
    ms_fem_map_def map;               ///< output grid
    int verbose;                      ///< 0 quiet, 1 one line per nonlinear iteration (ms_log info)
    uint32_t cookie;                  ///< set by ms_fem_def_default(), checked by ms_fem_solve()
} ms_fem_def;

/// Statistics of a solve (sizes, convergence, timings, memory).
typedef struct ms_fem_stats {
    int64_t nodes;              ///< mesh nodes (vertices, plus edge nodes for order 2)
    int64_t elements;           ///< tetrahedra or triangles
    int64_t dofs;               ///< unknowns (nodes not on a Dirichlet face)
    int64_t nnz;                ///< nonzeros of the assembled matrix
    int linear_iterations;      ///< Krylov iterations, all solves together
    int linear_solves;          ///< number of linear solves
    int nonlinear_iterations;   ///< Picard or Newton iterations (0 for a linear problem)
    int secant_steps;           ///< Newton iterations that fell back to a secant (Picard) step
                                ///< because the linear solve failed on the tangent matrix
    double residual_initial;    ///< residual norm |R(psi0)| at the start (units of B/mu0 x area: A m^(d-2))
    double residual_final;      ///< nonlinear residual norm at the end
    double ksp_residual;        ///< final residual norm of the last linear solve
    int history_n;              ///< entries of history
    double history[MS_FEM_HISTORY_MAX]; ///< nonlinear residual / initial residual per iteration
    double t_mesh;              ///< meshing time (s)
    double t_assembly;          ///< assembly time, all iterations (s)
    double t_solve;             ///< linear solve time, preconditioner setup included (s)
    double t_pc_setup;          ///< of which preconditioner setup (s)
    double t_sampling;          ///< recovery and resampling onto the map grid (s)
    int64_t peak_bytes;         ///< peak of magsep's own allocations (ms_bytes_peak) (bytes)
    int64_t peak_rss_bytes;     ///< peak resident memory of the process, gmsh and PETSc included
} ms_fem_stats;

/// Whether this build has the FEM solver (gmsh and PETSc found at build time).
MS_API bool ms_fem_available(void);

/// The default definition: a 3D unit box (-0.5 .. 0.5 m) with Dirichlet boundary, no padding,
/// H0 = 0, mu_f = 1, no bodies; mesh h_max 0.1 m, h_body 0.02 m, grading 0.3, order 2,
/// optimisation on; solver cg + gamg, rtol 1e-9, 2000 iterations, Newton, nl_rtol 1e-8,
/// 100 nonlinear iterations; no map.
MS_API ms_fem_def ms_fem_def_default(void);

/// Mesh, assemble and solve; with a map grid also recover H at the nodes and resample it.
/// Errors (message in ms_last_error()): MS_ERR_INPUT for a bad def (unknown material, bodies
/// that overlap or leave the domain, a sphere in 2D, bad sizes, a map grid outside the domain),
/// MS_ERR_NOT_CONVERGED when a linear or nonlinear solve fails (the message names the solver,
/// its reason and residuals), MS_ERR_UNSUPPORTED without gmsh/PETSc, MS_ERR_NOMEM, MS_ERR_INTERNAL
/// for a gmsh or PETSc failure. *out is NULL on error.
MS_API ms_status ms_fem_solve(const ms_fem_def* def, ms_fem_result** out);

/// The resampled field map (a new ms_field, owned by the caller; ms_field_destroy()).
/// H is the recovered (nodal-averaged, per material region) FEM field sampled on the map grid,
/// then interpolated by the tricubic spline of ms_field_map_from_grid(): H is C2, grad H C1.
/// Grid points inside a body take the slurry's field continued into the body (map.inside = 0:
/// first-order Taylor expansion of the recovered slurry field about the nearest surface point,
/// to two grid spacings deep, constant along the normal below), so that the spline stays
/// accurate in the slurry up to the surface; use a grid spacing about the local mesh size;
/// with map.inside = 1 they take the body's own field. MS_ERR_INPUT if the def had no map grid.
MS_API ms_status ms_fem_result_field(const ms_fem_result* r, ms_field** map);
/// The same map for a distributed run whose ranks keep only their part of it (docs/parallel.md
/// "The field map under MPI"): the result moves into the map (*r is NULL after, also on failure)
/// and the map holds no coefficients until ms_parallel_local_field's first localisation builds
/// the rank's block from the solution (every grid line sampled once, the same samples and, bit
/// for bit, the same coefficients as ms_field_map_from_grid of the whole grid) and then frees the
/// result. Before that every evaluation is outside the part kept (MS_ERR_RANGE). Works with or
/// without the solve's samples (map.defer); MS_ERR_INPUT if the def had no map grid.
MS_API ms_status ms_fem_result_field_local(ms_fem_result** r, ms_field** map);

/// Write the mesh and fields as VTK XML UnstructuredGrid (.vtu). Points are the mesh nodes,
/// duplicated where material regions meet so that the normal jump of H is kept. Point data:
/// psi (A; the reduced potential with 3D coils, A_z/mu0 with 2D conductors), H (A/m,
/// recovered), B (T), B_magnitude (T), grad_H2 (A^2/m^3, gradient of the recovered
/// |H|^2), region (0 slurry, 1 + body index); cell data: region, mu_r (secant permeability at
/// the centroid), H_cell (A/m, the element's own field at the centroid).
MS_API ms_status ms_fem_write_vtu(const ms_fem_result* r, const char* path);

/// Write the mesh as gmsh MSH 2.2 ASCII (physical tag = region: 1 slurry, 2 + body index;
/// boundary faces on physical tag 1000).
MS_API ms_status ms_fem_write_msh(const ms_fem_result* r, const char* path);

/// Write the resampled map as CSV (x,y,z,Hx,Hy,Hz; 2D: x,y,Hx,Hy,Hz), readable by
/// ms_field_map_load(). MS_ERR_INPUT if the def had no map grid.
MS_API ms_status ms_fem_write_map_csv(const ms_fem_result* r, const char* path);

/// Statistics of the solve (valid until the result is destroyed).
MS_API const ms_fem_stats* ms_fem_result_stats(const ms_fem_result* r);

/// Evaluate the FEM field at n points.
/// @param x  positions x[3i + c] (m); 2D: z is ignored
/// @param H  out: H[3i + c] (A/m) (0 outside the mesh)
/// @param recovered 1: the recovered nodal field (continuous within a region), 0: the element's own
/// @return MS_OK, or MS_ERR_RANGE if some point lies outside the mesh (its H is 0)
MS_API ms_status ms_fem_eval(const ms_fem_result* r, size_t n, const double* x, double* H,
                             int recovered);

/// Magnetic force on a body from the Maxwell stress of the slurry, T = mu0 mu_f (H H - |H|^2 I/2):
/// the weighted-volume form of the surface integral (a family of surfaces around the body),
///     F_i = -int_slurry T_ij d_j xi dV + oint_outer xi T_ij n_j dS,
/// xi = 1 on the body, 0 beyond a shell of thickness delta (the finite-element interpolant of a
/// C2 step in the distance to the body); delta = 0.45 x the distance to the nearest other body
/// and to the domain boundary, at most 2 x the body's size (radius, half-width). A body that
/// touches the boundary (e.g. a wire through the domain) gets the force on its part inside the
/// domain. For a wire array, the force on the whole array. MS_ERR_INPUT if the body touches
/// another body (no room for the shell).
/// @param body  index into def->bodies
/// @param F     out: force (N; N/m in 2D, F[2] = 0)
MS_API ms_status ms_fem_force_maxwell(const ms_fem_result* r, int body, double F[3]);

/// Free a result and set *r = NULL. NULL and *r == NULL are fine.
MS_API void ms_fem_result_destroy(ms_fem_result** r);

#ifdef __cplusplus
}
#endif
#endif
