// Internal state of the fluid module (src/fluid) and what the coupling module (src/coupling)
// may use. Not part of the public API.
//
// Grid: uniform Cartesian, n[d] cells of size h[d] per axis, MAC (staggered) layout:
//   pressure p, void fraction eps, ... at cell centres (i+1/2, j+1/2, k+1/2) h
//   velocity component c on the faces normal to axis c: u at (i, j+1/2, k+1/2) h, etc.
// Every field uses one padded index space with g ghost layers per axis (g = 1 in x, y; in z
// only for 3-D flows), sized n+1+2g per axis, so that all fields share the strides
// st[0] = 1, st[1] = sx, st[2] = sx sy and stencils read as u[m +- st[d]].
// 2-D flows (cells[2] == 1) have dim = 2, no z ghosts and w = 0.
#ifndef MS_FLUID_INTERNAL_H
#define MS_FLUID_INTERNAL_H

#include <stdint.h>

#include "magsep/fluid.h"
#include "shape/shape.h"

/// Loops over fewer items than this run on one thread.
#define FL_PAR_MIN 65536
/// 2-D grids of at most this many cells solve the pressure on one rank by a sparse LU
/// factorisation (poisson.c; larger ones and 3-D grids by algebraic multigrid).
#define FL_DIRECT_MAX_CELLS 65536

typedef struct fl_grid {
    int n[3];        // cells per axis (n[2] = 1 in 2-D)
    int dim;         // 2 or 3
    int g[3];        // ghost layers per axis (1, 1, 0 or 1)
    double lo[3], hi[3], h[3];
    bool per[3];     // periodic axes (z always "periodic" in 2-D: fields do not vary along it)
    int sx, sy, sz;  // padded extents n + 1 + 2 g
    size_t size;     // sx sy sz
    ptrdiff_t st[3]; // strides
    int64_t ncells;
    int o[3];        // global index of this grid's index 0 (a slab of the distributed fluid; 0 otherwise)
} fl_grid;

/// Linear index of (i, j, k) (cell or face indices, ghosts are negative or >= n).
static inline size_t fl_idx(const fl_grid* G, int i, int j, int k)
{
    return (size_t)(i + G->g[0]) + (size_t)G->sx * ((size_t)(j + G->g[1]) + (size_t)G->sy * (size_t)(k + G->g[2]));
}

/// Node classes of a velocity component (mask arrays).
enum {
    FL_FREE = 0,    // unknown of the momentum equation (interior node, outlet face)
    FL_BOUND = 1,   // Dirichlet boundary face (wall, slip, inlet)
    FL_SOLID = 2,   // inside an immersed solid: u = 0
    FL_FORCED = 3,  // fluid node next to a solid: u reconstructed from the surface condition
    FL_GHOST = 255  // padding
};

/// An immersed-boundary reconstruction: u[node] = sum_k w[k] u[idx[k]] (the interpolated
/// velocity at a probe point along the surface normal, scaled by d / (d + probe distance)).
typedef struct fl_ibm_node {
    size_t node;
    size_t idx[8];
    double w[8];
    double b;      // + b: the wall's surface velocity times D / (d + D) (moving walls only)
} fl_ibm_node;

/// A tangential velocity node next to a Dirichlet face: its Laplacian uses the quadratic
/// wall ghost (exact for parabolic profiles); s points from the ghost into the liquid.
typedef struct fl_wall_entry {
    size_t m;
    ptrdiff_t s;
    int d;
} fl_wall_entry;

/// Ghost-cell method: a liquid node m whose grid neighbour m + s (axis d) lies in a solid. Its
/// viscous term uses, along that link only, the value continuing the line through the surface
/// value ub at the crossing (a fraction theta = 1 / coef of the spacing from m) [Gibou et al.,
/// JCP 176 (2002) 205]: u(m + s) -> coef ub + (1 - coef) u(m). Only the diagonal changes: the
/// implicit viscous operator stays symmetric.
/// With the cut-cell pressure and fluid.ibm.quadratic_links the link is quadratic instead
/// (Shortley & Weller, J. Appl. Phys. 9 (1938) 334: the parabola through u(m - s), u(m) and ub),
///   u(m + s) -> coef ub + (1 - coef) u(m) + sw (u(m - s) + coef ub) - (coef - 1) u(m),
/// sw = (1 - theta) / (1 + theta) (0: the linear link); its diagonal part stays in the implicit
/// operator (kd = 2 (coef - 1); the linear link's kd = coef - 1), the rest is explicit, so that
/// CG still applies (docs/fluid.md section 4).
typedef struct fl_cut_link {
    size_t m;
    ptrdiff_t s;
    int d;
    double coef, ub, sw, kd;
} fl_cut_link;

/// Cut-cell pressure (fluid.ibm.method: cut_cell): a face node m of a velocity component that
/// enters the centroid-located face flux (docs/fluid.md section 4). On a cut face (0 < A < 1)
/// the flux of the liquid part is A h u at its centroid, interpolated linearly along the face
/// from the node and its neighbours towards the centroid,
///   u_c = (1 - w[0] - w[1]) u(m) + w[0] u(p[0]) + w[1] u(p[1])   (np partners, 0..2),
/// and the gradient that the projection applies at m is the adjoint of that divergence,
///   G_m phi = sum_k gc[k] (phi(g[k]) - phi(g[k] - st)) / h,  sum_k gc[k] = 1,
/// so that the Poisson operator D G stays symmetric and the projected field satisfies the
/// centroid-flux divergence exactly. np = 0: m is only a partner of neighbouring cut faces.
typedef struct fl_cc_node {
    size_t m;
    int np, ng;
    size_t p[2];
    double w[2];
    size_t g[3];
    double gc[3];
} fl_cc_node;

/// A term of the Poisson operator across an involved face f: its flux is
/// sum k (phi(g) - phi(g - st)) / h over the entries of f (cut-cell centroid flux).
typedef struct fl_cc_link {
    size_t f, g;
    double k;
} fl_cc_link;

/// Test hook: true makes the cut-cell method take the face flux at the face centre (the
/// flux of earlier versions), for the convergence test that compares the two. Default false.
extern bool fl_cut_face_centre_flux;
/// Test hook: true makes the faces inside merged cells (fluid.ibm.merge_cells) take the flux at
/// the face centre (the flux of earlier versions), for the test that compares the two. Default false.
extern bool fl_merge_face_centre_flux;

/// Cut-cell merging (fluid.ibm.merge_cells): an open cell s whose centre lies in a solid is
/// merged with a liquid neighbour m across the face node `face` of component c (m = s + sg st_c):
/// one pressure unknown for both (the Poisson rows summed, phi(s) = phi(m)), and after the
/// projection the face's velocity takes up the divergence left in s (a = the weight of the face's
/// own velocity in its flux: its aperture times its own weight in the centroid-located flux).
typedef struct fl_merge {
    size_t s, m, face;
    int c, sg;
    double a;
} fl_merge;

/// A cell closed off by immersed solids (every face imposed): its pressure is set from
/// neighbours that come earlier in the list (or are liquid cells).
typedef struct fl_dead_cell {
    size_t m;
    size_t nb[6];
    int nnb;
} fl_dead_cell;

/// The distributed fluid (ms_fluid_def.distributed under MPI, docs/parallel.md "The distributed
/// fluid"): each rank owns the slab of cells off .. off + n - 1 along the last axis (y in 2-D, z
/// in 3-D), the pressure DMDA's ownership. The Navier-Stokes step works in the slab's index space
/// (fl_grid gl: n[ax] = the slab's cells, o[ax] = off), on arrays of the slab's size (rhs, du,
/// the CG vectors, div) and on views of the replicated arrays (u, nprev, p, phi, masks, the
/// coupling's): a replicated array a read in the slab's index space is a + shift, shift =
/// off st[ax] (the strides of the two are the same below the last axis). Halo layers along ax
/// come from the neighbouring slabs (slab.c), the boundary fills act only on the ranks that
/// hold a face, and the replicated u and p are gathered after each step.
typedef struct fl_slab {
    bool on;           // distributed (more than one rank); false: gl is g, shift 0
    int ax;            // the slab axis (dim - 1)
    int rank, size;    // in PETSC_COMM_WORLD
    int lo_nb, hi_nb;  // neighbour ranks along ax (-1: none; periodic: the ring)
    ptrdiff_t shift;   // off st[ax]
    size_t plane;      // doubles of one layer along ax (k = 0 block in 2-D)
    int* cnt;          // per rank: doubles of the layers it contributes to a gather (MPI ints)
    int* dsp;          //   and their offsets in the replicated array
    double* buf;       // 6 layers of exchange buffers
} fl_slab;

typedef struct fl_poisson fl_poisson;   // poisson.c (PETSc)
typedef struct fl_turb fl_turb;         // turbulence.c

struct ms_fluid {
    ms_fluid_def def;
    ms_wall_def* walls;   // copied immersed solids
    int nwalls;
    fl_grid g;
    fl_grid gl;           // the Navier-Stokes step's index space: the rank's slab (distributed), else g
    fl_slab sl;
    double rho, mu, nu;
    double t;
    int64_t step;
    double dt_prev;
    bool have_prev;       // N^{n-1} valid (Adams-Bashforth)

    // Navier-Stokes state (NULL for analytic flows)
    double* u[3];
    double* nprev[3];     // convection term of the previous step
    double* rhs[3];
    double* du[3];        // velocity increment (delta form)
    uint8_t* mask[3];
    size_t* nodes[3];     // FL_FREE nodes of each component, in index order
    size_t nnodes[3];
    fl_wall_entry* wall[3]; // free nodes half a cell from a Dirichlet (wall, inlet) face
    size_t nwall[3];
    size_t* wnode[3];     // the distinct such nodes and their row weights (3/4)^(faces)
    double* wwgt[3];
    size_t nwnode[3];
    double* p;            // dynamic pressure (cells)
    double* phi;          // pressure increment
    double* div;          // divergence work array
    double* work[4];      // CG vectors r, z, p, q
    double* dotbuf;       // fl_dot_list blocks
    fl_ibm_node* ibm[3];
    int nibm[3];
    size_t* solid_nodes[3];
    size_t nsolid[3];
    double* solid_u[3];   // their imposed velocity (moving walls only; NULL otherwise)
    shape* shapes;        // the immersed shapes (src/shape/), fixed when the grid is built
    int nshapes;
    bool ibm_moving;      // a shape moves: solid_u and fl_ibm_node.b are used
    fl_cut_link* cut[3];  // ghost-cell method: the liquid nodes' links into solids (NULL otherwise)
    size_t ncut[3];
    double* cutdiag[3];   // their diagonal of the viscous operator, 1/h^2 units (Jacobi), per node
    fl_ibm_node* pghost;  // ghost-cell method: solid cells next to liquid ones, p = p(image point) (NULL otherwise)
    size_t npghost;
    // cut-cell pressure (fluid.ibm.method: cut_cell; NULL otherwise): the liquid fraction of
    // each face of a component (its aperture, 1 away from solids) and the cells with an open face
    double* aper[3];
    uint8_t* cell_open;
    fl_cc_node* cc[3];    // cut cell: the nodes of the centroid-located face flux (fl_cc_node; NULL otherwise)
    size_t ncc[3];
    fl_cc_link* cck[3];   // cut cell: the Poisson terms across the involved faces
    size_t ncck[3];
    uint8_t* ccmark[3];   // cut cell: 1 on the involved faces (their links come from cck), per node
    fl_merge* merge;      // cut cell, merge_cells: the merged cells (NULL otherwise)
    size_t nmerge, nunmerged; // merged cells; small cells left unmerged (no face to merge across)
    size_t* merge_to;     // per cell: the cell whose pressure unknown it takes (itself unless merged; NULL: none)
    uint8_t* mface;       // per node, bit c: a face of component c inside a merged cell (NULL: none)
    fl_dead_cell* dead;
    size_t ndead;
    uint8_t* solid_cell;  // cell centre inside a solid
    fl_poisson* ps;
    bool singular;        // pressure determined up to a constant (no outlet)
    bool has_outlet, has_inlet;
    bool rot_pressure;    // rotational pressure correction (projection.c)

    // coupling (cells; faces for the source)
    double* eps;          // liquid volume fraction at the cell centres
    double* src[3];       // particle reaction force density on the liquid at the faces, N/m^3
    double* acc_vol;      // particle volume deposited (this coupling interval), m^3
    double* acc_imp[3];   // particle reaction impulse deposited (this interval), N s (cells)
    double* tmp;          // smoothing scratch
    // semi-implicit drag (docs/fluid.md "Semi-implicit drag"): the liquid's drag source
    // Q - K u at the faces, K u taken at the new time level. NULL with the explicit scheme.
    double* kdrag[3];     // K = sum beta w / V_cell, kg/(m^3 s) (faces)
    double* qdrag[3];     // Q = sum beta v w / V_cell, N/m^3 (faces)
    double* given[3];     // impulse density given by Q - K u* since the last coupling, N s/m^3 (faces)
    bool kdrag_valid;     // kdrag/qdrag hold this interval's coefficients
    double* dscratch;     // cell scratch of cp_drag_faces
    double* acc_beta;     // sum beta w per cell, kg/s (two-way Navier-Stokes: the drag number)
    int64_t next_couple;  // world step of the next fluid advance (adaptive interval)
    bool warned_relax, warned_drag; // the coupling's warnings, once per run
    double acc_time;      // time the impulse was collected over, s
    int smooth_passes;
    bool eps_valid;
    double* pforce;       // per-particle fluid force of the last coupling evaluation (3 n)
    size_t pforce_cap;
    size_t* dep_idx;      // two-way: each particle's cloud-in-cell cells of the last force evaluation (FL_CIC_MAX n)
    double* dep_w;        // and their weights (FL_CIC_MAX n), filled on the team, summed in particle order
    size_t dep_cap;       // particles the two hold
    double world_dt;      // DEM step of the attached world, s
    int col_hold;         // coupling.sample_every > 1: the world's particle column of the held coupling (u_f, beta,
                          // pressure force, sampled flag: 8 doubles per particle), else -1
    bool attached;
    double t_flow;        // attached: the world's time at the last force evaluation (pulsating analytic flows), s

    // turbulence
    fl_turb* turb;
    double* nut;          // turbulent viscosity nu_t at the cells, ghosts zero-gradient (NULL when laminar)
    double* nueff;        // nu + nu_t at the cells, wall-function ghosts (NULL when laminar)

    // output
    void* series;         // vtk_series*
    double next_output;
    int out_index;
    char outdir[4096];

    ms_fluid_stats stats;
    double u_ref;         // velocity scale of the boundary conditions, m/s
};

/// A replicated array (of f->g's size) read in the slab's index space (itself when not distributed).
static inline double* fl_v(const ms_fluid* f, double* a) { return a ? a + f->sl.shift : NULL; }
static inline const uint8_t* fl_vm(const ms_fluid* f, const uint8_t* a) { return a + f->sl.shift; }

// grid.c
ms_status fl_grid_init(fl_grid* G, const ms_fluid_def* d);
double* fl_alloc(const fl_grid* G);
/// Doubles of the padded arrays the Navier-Stokes loops sweep (G->size; the k = 0 block of a 2-D slab).
size_t fl_sweep_size(const ms_fluid* f);
void fl_free(double** a);
// Free a fluid and everything it holds (the attached fluid's force-term destroy hook).
void fl_fluid_free(void* ctx);
// Hand a fluid from ms_fluid_create() over to a world (ms_fluid_destroy then only clears handles).
void fl_fluid_disown(ms_fluid* f);
/// Position of node (i, j, k) of a field: comp 0..2 = velocity component, 3 = cell centre.
void fl_node_pos(const fl_grid* G, int comp, int i, int j, int k, double x[3]);
/// Trilinear interpolation of a field (comp as in fl_node_pos) at x; ghosts must be filled.
double fl_interp(const fl_grid* G, const double* a, int comp, const double x[3]);
/// Surface pressure and wall-normal velocity derivative on a fixed 2-D cylinder (centre c, radius
/// R, axis z) at the point of angle th (outward normal (cos th, sin th)), read from the solved
/// fields: probes 1 h and 2 h along the normal (fl_surface_probe: p extrapolated linearly,
/// du/dn = (4 u(h) - u(2 h)) / (2 h)), or weighted least-squares fits over the liquid nodes within
/// rf of the point (fl_surface_fit: p quadratic, u = eta times a quadratic in the local polar
/// coordinates, eta = r - R; dudn may be NULL; validate.c, docs/fluid.md section 9 "The surface fit").
void fl_surface_probe(const ms_fluid* f, const double c[3], double R, double th, double* p, double dudn[2]);
void fl_surface_fit(const ms_fluid* f, const double c[3], double R, double th, double rf, double* p, double dudn[2]);
/// The 8 (4 in 2-D) indices and weights of fl_interp at x.
int fl_interp_stencil(const fl_grid* G, int comp, const double x[3], size_t idx[8], double w[8]);
/// sum_k a[list[k]] b[list[k]] over fixed blocks, summed in order: bitwise independent of the
/// thread count.
/// `part` holds n / FL_BLOCK + 1 doubles.
#define FL_BLOCK 2048
double fl_dot_list(const size_t* list, size_t n, const double* a, const double* b, double* part);

// bc.c
/// Boundary value of component c on face (axis, side) at node position x and time t.
double fl_bc_velocity(const ms_fluid* f, int axis, int side, int c, const double x[3], double t);
/// Fill ghosts (and Dirichlet boundary faces unless homogeneous) of velocity component c.
/// homogeneous: the increment form (Dirichlet 0, Neumann 0), boundary faces untouched.
/// a is in the slab's index space (f->gl): distributed, the halo layers come from the neighbours.
void fl_fill_velocity(ms_fluid* f, int c, double* a, bool homogeneous, double t);
/// fl_fill_cells of a cell field in the slab's index space (halo exchange when distributed).
void fl_fill_cells_slab(const ms_fluid* f, double* a, bool dirichlet_outlet, double outlet_value);
/// Fill the ghosts of a cell field: Neumann at walls/inlets, Dirichlet `outlet_value` at
/// outlets when dirichlet_outlet, periodic wrap.
void fl_fill_cells(const ms_fluid* f, double* a, bool dirichlet_outlet, double outlet_value);
/// Periodic wrap only (ghosts across the other faces untouched).
void fl_wrap_periodic(const ms_fluid* f, double* a);
/// Periodic wrap of a cell field, zero ghosts across non-periodic faces.
void fl_zero_ghosts(const ms_fluid* f, double* a);
/// Fill all three velocity components at time t.
void fl_fill_all(ms_fluid* f, double t);

// slab.c (the distributed fluid; serial builds and one rank: no-ops)
/// Set up f->gl and f->sl from f->g (after fl_grid_init); f->def.distributed and more than one rank.
ms_status fl_slab_init(ms_fluid* f);
void fl_slab_free(ms_fluid* f);
/// Exchange the halo layers along the slab axis of an array in the slab's index space.
void fl_slab_exchange(const ms_fluid* f, double* a);
/// Gather the slabs' layers of a replicated array (every rank gets the whole array).
void fl_slab_gather(const ms_fluid* f, double* a);
/// Sum of one value per rank, in rank order (deterministic); x itself when not distributed.
double fl_slab_sum(const ms_fluid* f, double x);
/// Gather an array kept per slab (of f->gl's size: nprev, phi, src, kdrag, given) onto rank 0's
/// whole-grid array `whole` (f->g's size; read on rank 0 only): the layers of every slab and the
/// ghost layers beyond the faces, as the whole grid would hold them (collective).
void fl_slab_gather_root(const ms_fluid* f, const double* a, double* whole);
/// Gather per-cell values (ncomp per cell, cell order i fastest) of each rank's own cell layers
/// onto rank 0's array `whole` of all cells (collective).
ms_status fl_slab_gather_cells_root(const ms_fluid* f, const double* own, int ncomp, double* whole);

/// Whether the projection corrects node q of component c (q in the sweep's index space: the
/// slab's with numerics.distributed_fluid, else the whole grid's): every node but Dirichlet
/// faces; with the cut-cell pressure only the faces open to the liquid (the Poisson links).
static inline bool fl_projected(const ms_fluid* f, int c, size_t q)
{
    const size_t g = (size_t)((ptrdiff_t)q + f->sl.shift);
    uint8_t t = f->mask[c][g];
    if (t != FL_FREE && t != FL_SOLID && t != FL_FORCED) return false;
    return !f->aper[c] || f->aper[c][g] > 0;
}

// poisson.c
ms_status fl_poisson_create(ms_fluid* f);
/// Whether the pressure solve's default preconditioner is the direct one (a sparse LU,
/// factored once): one rank, a 2-D grid of at most FL_DIRECT_MAX_CELLS cells, an outlet.
bool fl_poisson_direct(const ms_fluid* f, int nranks);
/// Solve L phi = b (b and phi cell fields in the slab's index space; Neumann walls, Dirichlet 0
/// outlets, periodic).
ms_status fl_poisson_solve(ms_fluid* f, const double* b, double* phi, int* its, double* res);
void fl_poisson_destroy(fl_poisson** ps);

// projection.c
ms_status fl_ns_step(ms_fluid* f, double dt);
ms_status fl_ns_alloc(ms_fluid* f);
ms_status fl_wall_lists_build(ms_fluid* f);
/// div u at the cells of the slab's index space (f->gl).
void fl_divergence(const ms_fluid* f, const double* const u[3], double* div);
double fl_cfl_dt(const ms_fluid* f);

// ibm.c
/// Signed distance to the immersed solids (> 0 in the liquid) and its gradient (unit normal).
double fl_sdf(const ms_fluid* f, const double x[3], double nrm[3]);
ms_status fl_ibm_build(ms_fluid* f);
void fl_ibm_apply(ms_fluid* f, int c, double* u);
/// Give the cells closed off by solids the pressure of their liquid neighbours (layer by layer).
void fl_ibm_pressure_fill(ms_fluid* f, double* p);

// pulsation.c: u(t)/U of a pulsation of the steady velocity `velocity` and its time derivative
double fl_pulse_factor(const ms_pulsation* p, const double velocity[3], double t, double* dfdt);
/// The time at which analytic flows are evaluated: the world's when attached, else the fluid's.
static inline double fl_flow_time(const ms_fluid* f) { return f->attached ? f->t_flow : f->t; }

// analytic.c
void fl_analytic_velocity(const ms_fluid* f, const double x[3], double u[3]);
void fl_analytic_pressure_gradient(const ms_fluid* f, const double x[3], double g[3]);
double fl_analytic_pressure(const ms_fluid* f, const double x[3]);
ms_status fl_analytic_check(const ms_flow_def* fl, double rho, double mu);

// turbulence.c
ms_status fl_turb_create(ms_fluid* f);
void fl_turb_destroy(fl_turb** t);
ms_status fl_turb_step(ms_fluid* f, double dt);
double* fl_turb_k(ms_fluid* f);
double* fl_turb_eps(ms_fluid* f);

// coupling (src/coupling)
/// Deposit the particle volumes (CIC + smoothing) into eps = 1 - solid fraction.
void cp_void_fraction(ms_fluid* f, size_t n, const double* x, const double* radius);
/// Turn the accumulated reaction impulse into the face force density f->src that delivers it
/// over the next fluid advance of T seconds (two-way).
void cp_source_from_impulse(ms_fluid* f, double T);
/// Cells of the cloud-in-cell stencil of a particle (8 in 3-D, 4 in 2-D).
#define FL_CIC_MAX 8
/// The cloud-in-cell cells idx and weights w of a particle at x (every deposit's stencil);
/// returns their count.
int cp_cic(const fl_grid* G, const double x[3], size_t idx[FL_CIC_MAX], double w[FL_CIC_MAX]);
/// Add the impulse -F dt = J of one particle to the cell accumulators through its stencil from
/// cp_cic (the stencils may be found on a team; these sums run in particle order).
void cp_deposit_impulse_at(ms_fluid* f, int cnt, const size_t* idx, const double* w, const double J[3]);
/// Under mpirun, at a checkpoint (collective): the reaction impulse collected since the last
/// fluid step, held by each rank for its own particles, summed onto rank 0 (the other ranks keep
/// none), so that the fluid state rank 0 writes holds all of it (loaded = false); after a restart
/// has loaded that state on every rank (loaded = true) only rank 0 keeps it. Both runs then hold
/// the same parts and sum them in the same order at the next fluid step.
void cp_impulse_to_rank0(ms_fluid* f, bool loaded);
/// Binomial smoothing passes of a cell field (conservative, walls reflect, periodic wraps).
void cp_smooth(ms_fluid* f, double* a, int passes);
/// Add one particle's drag coefficient beta (kg/s) and beta v to the cell accumulators acc_beta
/// (and, semi-implicit, qdrag as cells).
void cp_deposit_drag(ms_fluid* f, const double x[3], double beta, const double v[3]);
/// Turn the deposits of cp_deposit_drag into the face coefficients kdrag, qdrag (semi-implicit)
/// and return max over the cells of sum beta / V_cell, kg/(m^3 s).
double cp_drag_faces(ms_fluid* f);

// petsc init
ms_status fl_petsc_init(void);
#endif
