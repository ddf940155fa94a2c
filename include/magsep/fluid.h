/// @file fluid.h
/// The liquid: analytic flows for fast studies, an incompressible Navier-Stokes solver on a
/// Cartesian staggered (MAC) grid with immersed solids, and the unresolved CFD-DEM coupling
/// (drag, pressure-gradient force, two-way momentum exchange, void fraction). docs/models.md
/// "Drag"; docs/fluid.md has every equation, the case-file keys and the validation.
/// SI units throughout: m, s, kg/m^3, Pa s, m/s, Pa, N.
///
/// Stand-alone use (validation, studies of the flow alone):
///
///     ms_fluid_def fd = ms_fluid_def_default();
///     fd.solver = MS_FLUID_NAVIER_STOKES;
///     fd.density = 1; fd.viscosity = 0.01;  fd.cells[0] = fd.cells[1] = 64; fd.cells[2] = 1;
///     fd.bc[MS_FACE_YMAX].velocity[0] = 1;   // moving lid
///     ms_status st; ms_fluid* f = ms_fluid_create(&fd, &st);
///     while (ms_fluid_time(f) < 20) MS_TRY(ms_fluid_step(f, ms_fluid_dt(f)));
///     ms_fluid_destroy(&f);
///
/// Coupled to a particle world (the run driver):
///
///     ms_fluid* f = NULL;
///     MS_TRY(ms_fluid_attach(world, &fd, &f));       // before the first ms_world_step()
///     MS_TRY(ms_fluid_world_step(f, world, n));      // instead of ms_world_step(world, n)
///     MS_TRY(ms_fluid_write(f, outdir, t, false));   // with each particle snapshot
///     ms_world_destroy(&world);                      // frees the fluid too (it owns it)
///
/// The Navier-Stokes solver needs PETSc (pressure Poisson equation); a build without it has
/// the analytic flows and the coupling, and ms_fluid_create() of a Navier-Stokes def returns
/// MS_ERR_UNSUPPORTED. PETSc is initialised on first use (no mpirun needed) and finalised at exit.
#ifndef MAGSEP_FLUID_H
#define MAGSEP_FLUID_H

#include "magsep/dem.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MS_FLUID_DEF_COOKIE 0x6d73666cu

/// Which model provides the liquid velocity; case key fluid.solver.
#define MS_FLUID_SOLVER_LIST(X)                                                                         \
    X(MS_FLUID_NONE, "none", "no liquid motion (the DEM's apparent gravity only)")                      \
    X(MS_FLUID_ANALYTIC, "analytic", "a closed-form flow (ms_flow_def), steady")                        \
    X(MS_FLUID_NAVIER_STOKES, "navier-stokes", "the incompressible Navier-Stokes solver (needs PETSc)")
typedef enum ms_fluid_solver { MS_FLUID_SOLVER_LIST(MS_ENUM_CONST_) } ms_fluid_solver;
MS_ENUM_NAMES_DECLARE(ms_fluid_solver, ms_fluid_solver)

/// Closed-form flows; case key fluid.flow.type.
#define MS_FLOW_TYPE_LIST(X)                                                                                         \
    X(MS_FLOW_UNIFORM, "uniform", "u = U everywhere")                                                                \
    X(MS_FLOW_CYLINDER_POTENTIAL, "cylinder-potential", "inviscid potential flow around a cylinder (free stream U)") \
    X(MS_FLOW_CYLINDER_OSEEN, "cylinder-oseen", "Lamb's (1911) solution of Oseen's equations near a cylinder")       \
    X(MS_FLOW_POISEUILLE, "poiseuille", "plane channel (between two walls) or circular pipe, fully developed")
typedef enum ms_flow_type { MS_FLOW_TYPE_LIST(MS_ENUM_CONST_) } ms_flow_type;
MS_ENUM_NAMES_DECLARE(ms_flow_type, ms_flow_type)

/// Time dependence of an inlet or of an analytic flow (docs/fluid.md "Pulsation"): the velocity
/// keeps its direction e = velocity/|velocity| and its magnitude U = |velocity| becomes u(t):
///   stroke S > 0:  u(t) = U + (S/2) w cos(w t),  w = 2 pi f   (S the peak-to-peak displacement
///                  of the liquid, the stroke of a pulsating HGMS machine; velocity amplitude pi S f)
///   table:         u(t) linear between the points (t_i, u_i), held beyond the ends, or repeated
///                  with the period t_last - t_0 (repeat)
/// All zero: steady.
#define MS_PULSE_TABLE_MAX 64
typedef struct ms_pulsation {
    double stroke;                      ///< peak-to-peak displacement S, m (0 = no sinusoid)
    double frequency;                   ///< f, Hz (> 0 with a stroke)
    int ntable;                         ///< points of the velocity table (0 = none; >= 2 otherwise)
    double table_t[MS_PULSE_TABLE_MAX]; ///< times, s, strictly increasing
    double table_u[MS_PULSE_TABLE_MAX]; ///< velocity along e, m/s
    bool repeat;                        ///< repeat the table periodically
} ms_pulsation;

/// Whether p makes the flow time-dependent.
MS_API bool ms_pulsation_active(const ms_pulsation* p);
/// The velocity magnitude u(t) (m/s) of steady velocity U (m/s) under p, and if dudt is not
/// NULL its time derivative (m/s^2; the table's slope, one-sided at its points).
MS_API double ms_pulsation_speed(const ms_pulsation* p, double U, double t, double* dudt);
/// MS_ERR_INPUT (message naming `where`) for a bad pulsation: negative stroke, stroke without a
/// frequency, a table of fewer than 2 points or with times not increasing, non-finite values,
/// or a pulsation of a zero velocity (whose direction is then undefined).
MS_API ms_status ms_pulsation_check(const ms_pulsation* p, const double velocity[3], const char* where);

/// A closed-form flow. Outside its fluid region (inside the cylinder, beyond the channel walls)
/// the velocity is zero.
typedef struct ms_flow_def {
    ms_flow_type type;
    double velocity[3];  ///< uniform, cylinder: free-stream velocity U (the part along a cylinder's
                         ///< axis is carried unchanged); Poiseuille: centreline velocity, m/s
    double center[3];    ///< cylinder/pipe: a point on the axis; channel: a point on the mid-plane, m
    double axis[3];      ///< cylinder/pipe: axis direction; channel: normal of the walls (need not be unit)
    double radius;       ///< cylinder, pipe: radius; channel: half-width, m
    bool pipe;           ///< Poiseuille: circular pipe (true) or plane channel (false)
    char wall[MS_NAME_MAX]; ///< cylinder flows: take center/axis/radius from this DEM wall (attach only)
    ms_pulsation pulsation; ///< the flow scaled by u(t)/U (quasi-steady; default steady)
} ms_flow_def;

/// Boundary types of the six faces of the fluid box.
#define MS_FLUID_BC_TYPE_LIST(X)                                                                              \
    X(MS_BC_WALL, "wall", "no slip (optionally a moving wall: tangential velocity)")                          \
    X(MS_BC_SLIP, "slip", "free slip: no normal flow, no shear")                                              \
    X(MS_BC_INLET, "inlet", "prescribed velocity (uniform or parabolic profile)")                             \
    X(MS_BC_OUTLET, "outlet", "pressure outlet: p = 0 (the reference level), zero normal gradient of u")
/// Face types a case gives (fluid.boundaries.<face>.type), then MS_BC_PERIODIC: both faces of a
/// periodic axis, set through ms_fluid_def.periodic (domain.periodic), not a case-file name.
typedef enum ms_fluid_bc_type { MS_FLUID_BC_TYPE_LIST(MS_ENUM_CONST_) MS_BC_PERIODIC } ms_fluid_bc_type;
MS_ENUM_NAMES_DECLARE(ms_fluid_bc_type, ms_fluid_bc_type)

/// Face indices of ms_fluid_def.bc.
enum { MS_FACE_XMIN = 0, MS_FACE_XMAX, MS_FACE_YMIN, MS_FACE_YMAX, MS_FACE_ZMIN, MS_FACE_ZMAX };

/// Inlet velocity profiles; case key fluid.boundaries.<face>.profile.
#define MS_INLET_PROFILE_LIST(X)                                                                                                                                       \
    X(MS_PROFILE_UNIFORM, "uniform", "the same velocity over the face")                                                                                                \
    X(MS_PROFILE_PARABOLIC, "parabolic", "product of parabolas over the non-periodic tangential directions, velocity at the centre (2D channel: 4 U y (H - y) / H^2)")
typedef enum ms_inlet_profile { MS_INLET_PROFILE_LIST(MS_ENUM_CONST_) } ms_inlet_profile;
MS_ENUM_NAMES_DECLARE(ms_inlet_profile, ms_inlet_profile)

/// One face of the fluid box.
typedef struct ms_fluid_bc {
    ms_fluid_bc_type type;
    double velocity[3];      ///< wall: wall velocity (its tangential part); inlet: velocity (peak for
                             ///< a parabolic profile), m/s
    ms_inlet_profile profile;///< inlet profile
    double ramp_time;        ///< inlet, moving wall: velocity ramped up as sin^2(pi t / (2 T)) over T, s (0 = none)
    ms_pulsation pulsation;  ///< inlet: time dependence of the velocity (default steady)
} ms_fluid_bc;

/// Drag correlation of a single sphere; case key fluid.coupling.drag.
#define MS_DRAG_LAW_LIST(X)                                                                                      \
    X(MS_DRAG_STOKES, "stokes", "F = 3 pi mu d (u - v)")                                                         \
    X(MS_DRAG_SCHILLER_NAUMANN, "schiller-naumann", "C_D = 24/Re (1 + 0.15 Re^0.687) for Re < 1000, 0.44 above")
typedef enum ms_drag_law { MS_DRAG_LAW_LIST(MS_ENUM_CONST_) } ms_drag_law;
MS_ENUM_NAMES_DECLARE(ms_drag_law, ms_drag_law)

/// Correction of the single-sphere drag for the neighbours (the local void fraction); case key
/// fluid.coupling.voidage.
#define MS_VOIDAGE_MODEL_LIST(X)                                                                                                                               \
    X(MS_VOIDAGE_NONE, "none", "single-sphere drag whatever the void fraction")                                                                                \
    X(MS_VOIDAGE_DI_FELICE, "di-felice", "Di Felice (1994): F = F_single(Re_s) eps^(1 - chi), Re_s = eps Re, chi = 3.7 - 0.65 exp(-(1.5 - log10 Re_s)^2 / 2)")
typedef enum ms_voidage_model { MS_VOIDAGE_MODEL_LIST(MS_ENUM_CONST_) } ms_voidage_model;
MS_ENUM_NAMES_DECLARE(ms_voidage_model, ms_voidage_model)

/// Time treatment of the drag in the liquid's momentum equation; case key
/// fluid.coupling.drag_scheme (docs/fluid.md, "Semi-implicit drag").
#define MS_DRAG_SCHEME_LIST(X)                                                                                                   \
    X(MS_DRAG_SEMI_IMPLICIT, "semi-implicit", "-K (u_f^(n+1) - u_p) with u_f at the new time level, the rest explicit: stable")  \
    X(MS_DRAG_EXPLICIT, "explicit", "the particles' reaction of the previous interval, lagged: stable for drag numbers below 2")
typedef enum ms_drag_scheme { MS_DRAG_SCHEME_LIST(MS_ENUM_CONST_) } ms_drag_scheme;
MS_ENUM_NAMES_DECLARE(ms_drag_scheme, ms_drag_scheme)

/// Fluid-particle coupling settings (used by ms_fluid_attach()).
typedef struct ms_coupling_def {
    bool two_way;            ///< the particles' reaction forces act on the liquid (NS only); default true
    int interval;            ///< DEM steps per fluid step, >= 1; default 10 (0 = adaptive, see max_interval)
    int max_interval;        ///< adaptive interval (interval = 0): at most this many DEM steps per fluid step; default 1000
    double max_drag_number;  ///< adaptive interval: keep dt_fluid max(sum beta)/(rho_f V_cell) at most this, > 0; default 1
    int sample_every;        ///< DEM steps between a particle's evaluations of u_f, beta and the pressure force, held in
                             ///< between (F = beta (u_f - v) with the current v), >= 1, dividing a fixed interval;
                             ///< default 1 (every step; docs/fluid.md "Held coupling")
    ms_drag_scheme drag_scheme; ///< default MS_DRAG_EXPLICIT
    ms_drag_law drag;        ///< default MS_DRAG_SCHILLER_NAUMANN
    ms_voidage_model voidage;///< default MS_VOIDAGE_NONE
    double smoothing;        ///< standard deviation of the Gaussian that spreads particle volume and
                             ///< reaction forces over neighbouring cells, m (0 = trilinear weights only); default 0
    double min_void_fraction;///< lower clip of the void fraction used in the drag, (0, 1]; default 0.3
    bool pressure_force;     ///< add the pressure-gradient force -V grad(p_dyn) (p_dyn excludes the
                             ///< hydrostatic part, which the DEM's apparent gravity holds); default true
} ms_coupling_def;

/// Turbulence models; case key fluid.turbulence.
#define MS_TURBULENCE_MODEL_LIST(X)                                                                               \
    X(MS_TURB_LAMINAR, "laminar", "no turbulence model")                                                          \
    X(MS_TURB_K_EPSILON, "k-epsilon", "standard k-epsilon (Launder & Spalding 1974) with log-law wall functions")
typedef enum ms_turbulence_model { MS_TURBULENCE_MODEL_LIST(MS_ENUM_CONST_) } ms_turbulence_model;
MS_ENUM_NAMES_DECLARE(ms_turbulence_model, ms_turbulence_model)

/// How immersed solids impose their surface velocity (docs/fluid.md section 4).
#define MS_IBM_METHOD_LIST(X)                                                                                     \
    X(MS_IBM_DIRECT_FORCING, "direct_forcing", "the first liquid nodes are reconstructed along the normal (Fadlun et al. 2000)") \
    X(MS_IBM_GHOST_CELL, "ghost_cell", "the first solid nodes are ghosts extrapolated along the normal (Tseng & Ferziger 2003)") \
    X(MS_IBM_CUT_CELL, "cut_cell", "ghost-cell velocities and a cut-cell pressure equation: the face apertures weight the divergence and the Poisson links, zero normal pressure gradient on the surface")
typedef enum ms_ibm_method { MS_IBM_METHOD_LIST(MS_ENUM_CONST_) } ms_ibm_method;
MS_ENUM_NAMES_DECLARE(ms_ibm_method, ms_ibm_method)

/// Everything the fluid needs. Build with ms_fluid_def_default(), then fill in.
typedef struct ms_fluid_def {
    uint32_t cookie;
    ms_fluid_solver solver;       ///< default MS_FLUID_NONE
    double density;               ///< rho_f, kg/m^3 (> 0 for Navier-Stokes); default 1000
    double viscosity;             ///< dynamic viscosity mu, Pa s (> 0); default 1e-3
    double lo[3], hi[3];          ///< fluid box, m (attach: the world's domain); default unit cube
    int cells[3];                 ///< cells per axis; cells[2] = 1 gives a 2-D flow in x-y (uniform in z);
                                  ///< all 0 with cell_size > 0: derived from it; default 32 x 32 x 32
    double cell_size;             ///< target cell edge, m (used when cells[] are 0)
    bool periodic[3];             ///< periodic axes (attach: the world's); default none
    ms_fluid_bc bc[6];            ///< faces x_min, x_max, y_min, y_max, z_min, z_max; default walls
    bool bc_given[6];             ///< (case files) the face was set explicitly
    double cfl;                   ///< Courant number of the time step, (0, 1]; default 0.5
    double dt_max;                ///< upper bound of the fluid time step, s (0 = none)
    double body_force[3];         ///< acceleration acting on the liquid, m/s^2 (e.g. -grad p / rho that drives a
                                  ///< periodic channel; gravity is held by the hydrostatic pressure and left out)
    double initial_velocity[3];   ///< initial velocity, m/s (default 0)
    ms_flow_def flow;             ///< MS_FLUID_ANALYTIC: the flow
    ms_coupling_def coupling;
    ms_turbulence_model turbulence; ///< default MS_TURB_LAMINAR
    double turbulence_intensity;  ///< k-epsilon inlet/initial turbulence intensity I (k = 1.5 (I U)^2), -; default 0.05
    double turbulence_length;     ///< k-epsilon inlet/initial length scale l (eps = C_mu^0.75 k^1.5 / l), m;
                                  ///< 0 = 0.07 x the smallest box edge
    bool immersed_walls;          ///< attach: the world's walls become immersed solids; default true
    ms_ibm_method ibm_method;     ///< immersed-boundary treatment; default MS_IBM_DIRECT_FORCING
    bool ibm_quadratic_links;     ///< MS_IBM_CUT_CELL only: quadratic (Shortley-Weller) instead of linear links from the
                                  ///< liquid nodes to the surface in the viscous operator (docs/fluid.md section 4); default false
    bool ibm_merge_cells;         ///< MS_IBM_CUT_CELL only: the open cut cells whose centre lies in a solid share the pressure
                                  ///< of a liquid neighbour (cell merging, docs/fluid.md section 4; one rank only); default false
    int nwalls;                   ///< immersed solids (create: read and copied)
    const ms_wall_def* walls;
    double pressure_tol;          ///< relative residual of the pressure solve; default 1e-8
    int pressure_max_iter;        ///< default 500
    char petsc_options[512];      ///< extra PETSc options, e.g. "-ms_p_pc_type hypre" (prefix ms_p_)
    double output_interval;       ///< fluid snapshots at most this often, s (0 = with every ms_fluid_write call)
    bool output;                  ///< write .vti snapshots; default true
    bool distributed;             ///< under MPI: the Navier-Stokes step works on per-rank slabs of the grid
                                  ///< (case key numerics.distributed_fluid, docs/parallel.md); default false
} ms_fluid_def;

/// The defaults listed in ms_fluid_def (and ms_coupling_def).
MS_API ms_fluid_def ms_fluid_def_default(void);

typedef struct ms_fluid ms_fluid;

/// Whether this build has the Navier-Stokes solver (PETSc).
MS_API bool ms_fluid_have_solver(void);

/// Create a stand-alone fluid. On error returns NULL with *status set (MS_ERR_INPUT for a bad
/// def, MS_ERR_UNSUPPORTED for Navier-Stokes without PETSc) and ms_last_error() filled.
MS_API ms_fluid* ms_fluid_create(const ms_fluid_def* def, ms_status* status);
/// Set *f = NULL and free a fluid from ms_fluid_create(). A fluid from ms_fluid_attach() is
/// owned and freed by its world: for it this only clears the handle, never touching the fluid,
/// so it is safe before or after ms_world_destroy(). NULL and *f == NULL are fine.
MS_API void ms_fluid_destroy(ms_fluid** f);

/// The largest stable time step now (Courant limit cfl h / |u| over the cells, dt_max), s;
/// INFINITY for analytic flows.
MS_API double ms_fluid_dt(const ms_fluid* f);
/// One time step of dt seconds (Navier-Stokes: one projection step, not sub-divided).
MS_API ms_status ms_fluid_step(ms_fluid* f, double dt);
/// Advance by dt seconds in as many equal steps as the Courant limit needs.
MS_API ms_status ms_fluid_advance(ms_fluid* f, double dt);
/// Set the velocity (Navier-Stokes) from a function u(x) at every velocity node, then make it
/// divergence-free (a projection) and consistent with the boundaries and immersed solids.
MS_API ms_status ms_fluid_init_velocity(ms_fluid* f, void (*fn)(const double x[3], double u[3], void* ctx), void* ctx);
/// Simulated time of the fluid, s.
MS_API double ms_fluid_time(const ms_fluid* f);

/// Liquid velocity at x (interpolated, second order), m/s.
MS_API void ms_fluid_velocity(const ms_fluid* f, const double x[3], double u[3]);
/// Dynamic pressure at x (hydrostatic part excluded), Pa.
MS_API double ms_fluid_pressure(const ms_fluid* f, const double x[3]);
/// Gradient of the dynamic pressure at x, Pa/m.
MS_API void ms_fluid_pressure_gradient(const ms_fluid* f, const double x[3], double g[3]);
/// Liquid volume fraction at x (1 without particles), -.
MS_API double ms_fluid_void_fraction(const ms_fluid* f, const double x[3]);

/// Statistics of the current state and of the last step.
typedef struct ms_fluid_stats {
    int64_t steps;             ///< fluid steps taken
    double time;               ///< s
    double dt;                 ///< last step, s
    double cfl;                ///< Courant number of the last step, -
    int pressure_iterations;   ///< Krylov iterations of the last pressure solve
    double pressure_residual;  ///< its final relative residual
    int64_t pressure_iterations_total;
    int velocity_iterations;   ///< CG iterations of the last implicit viscous solve (all components)
    double pressure_seconds;   ///< wall time spent in pressure solves so far, s
    double step_seconds;       ///< wall time spent in fluid steps so far, s
    double max_velocity;       ///< max |u| over the cells, m/s
    double max_divergence;     ///< max |div u| over the cells after the projection, 1/s
    double kinetic_energy;     ///< 1/2 rho int |u|^2 dV over the box, J (2-D: over the box depth)
    double momentum[3];        ///< rho int u dV over the box, kg m/s
    double min_void_fraction;  ///< over the cells
    double coupling_force[3];  ///< total fluid force on the particles at the last DEM step, N
    size_t coupled_particles;  ///< particles seen by the last coupling evaluation
    double drag_number;        ///< dt_fluid max over the cells of sum(beta) / (rho_f V_cell) at the last coupling, -
    double min_relaxation_time;///< min over the particles of m_i / beta_i (voidage-corrected drag) at the last coupling, s
    int64_t interval;          ///< DEM steps of the last coupling interval
    int64_t cells;             ///< number of cells
    int ibm_nodes;             ///< velocity nodes forced by immersed solids
} ms_fluid_stats;

MS_API void ms_fluid_stats_get(const ms_fluid* f, ms_fluid_stats* s);
/// Column names of ms_fluid_stats_row(), comma-separated, starting with a comma
/// (to extend a time-series header).
MS_API const char* ms_fluid_stats_header(void);
/// The current statistics as CSV values starting with a comma; returns the length written.
MS_API int ms_fluid_stats_row(const ms_fluid* f, char* buf, size_t len);

/// Write a fluid snapshot DIR/fluid/fluid_NNNNNN.vti (cell data: velocity, pressure,
/// void_fraction, particle_force, solid, divergence, vorticity; k, epsilon, nu_t with k-epsilon)
/// and rewrite DIR/fluid.pvd. Writes when `force`, or when output is on and output_interval has
/// passed since the last snapshot (every call when it is 0). Analytic flows write the flow
/// sampled on the grid. No-op for MS_FLUID_NONE. Under MPI call it on every rank: only rank 0
/// writes the .vti (with ms_fluid_def.distributed the cells' particle force is gathered onto it
/// from the slabs: collective); every rank keeps the series and writes its DIR/fluid.pvd.
MS_API ms_status ms_fluid_write(ms_fluid* f, const char* dir, double time, bool force);

/// Under MPI, before ms_fluid_save (collective: call on every rank): the reaction impulse that
/// each rank holds for its own particles is summed onto rank 0, whose state is written; no-op
/// otherwise.
MS_API void ms_fluid_gather_state(ms_fluid* fluid);

/// Write / read the fluid state (binary; same grid and model required) for restarts; f == NULL
/// is a no-op (as for ms_fluid_write). Under MPI call ms_fluid_save on every rank: rank 0 writes
/// the file (and returns its status; the other ranks MS_OK); with ms_fluid_def.distributed the
/// arrays kept per slab are gathered onto rank 0 inside it (collective). ms_fluid_load reads the
/// whole file on every rank, and each rank keeps its slab's part.
MS_API ms_status ms_fluid_save(const ms_fluid* f, const char* path);
MS_API ms_status ms_fluid_load(ms_fluid* f, const char* path);
/// After ms_fluid_load() for a restart: take the snapshots of an earlier DIR/fluid.pvd up to
/// the loaded time into the series that ms_fluid_write() rewrites (a missing file is fine).
MS_API ms_status ms_fluid_series_restore(ms_fluid* f, const char* pvd_path);

// ---- coupling to a particle world ------------------------------------------------------------

/// Create the fluid for a world and register its force term (drag + pressure-gradient force).
/// The def's box, periodicity, density and viscosity are replaced by the world's (domain,
/// domain.periodic, fluid.density, fluid.viscosity); with immersed_walls the world's walls
/// become immersed solids. A face given in def->bc_given on a periodic axis is an error.
/// Call before the first ms_world_step(). The world owns the fluid: ms_world_destroy() frees
/// it and *out stays valid until then (ms_fluid_destroy() on it only clears the handle).
/// MS_FLUID_NONE: *out = NULL and MS_OK (nothing to do).
MS_API ms_status ms_fluid_attach(ms_world* w, const ms_fluid_def* def, ms_fluid** out);
/// Advance the world nsteps DEM steps, advancing the fluid by interval x dt at every coupling
/// interval (fluid first, with the particle momentum source accumulated over the previous
/// interval, then the DEM sub-steps with the fluid frozen); interval 0 (auto): each interval's
/// length from the Courant limit, max_drag_number and max_interval. f == NULL: plain ms_world_step().
MS_API ms_status ms_fluid_world_step(ms_fluid* f, ms_world* w, int64_t nsteps);

/// The fluid half of one coupling interval, for drivers that step the world themselves: the void
/// fraction from the current particle positions, (semi-implicit) the particles' drag
/// coefficients, the momentum source from the impulse the particles gave up since the last call
/// less what the implicit drag gave (two-way), then ms_fluid_advance(f, dt_fluid). Follow
/// it with the DEM steps covering dt_fluid (ms_fluid_world_step() does both).
MS_API ms_status ms_fluid_couple_advance(ms_fluid* f, ms_world* w, double dt_fluid);

/// Drag force on one sphere of diameter d moving at v in liquid at u (void fraction eps), N.
MS_API void ms_fluid_drag_force(ms_drag_law law, ms_voidage_model vm, double rho_f, double mu, double d,
                                double eps, const double u[3], const double v[3], double F[3]);

#ifdef __cplusplus
}
#endif
#endif
