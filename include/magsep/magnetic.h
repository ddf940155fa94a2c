/// @file magnetic.h
/// Magnetic forces on the particles of a DEM world: induced moments from a material law, the
/// applied-field force mu_f (m . grad) H0 and the dipole-dipole interaction between particles
/// (docs/magnetics.md "Induced dipoles", "Point-dipole formulas"; docs/magnetics.md has the equations, the algorithm and the
/// references). SI units throughout: positions in m, H in A/m, moments in A m^2, forces in N.
///
/// Use:
///
///     ms_magnetic_def md = ms_magnetic_def_default();
///     md.model = MS_INTERACT_CYCLIC;
///     ms_magnetic* mag = NULL;
///     MS_TRY(ms_magnetic_attach(world, &md, field, &mag));   // before the first step
///     MS_TRY(ms_world_step(world, 1000));                     // moments, hloc, fmag every step
///     ms_magnetic_stats st; ms_magnetic_stats_get(mag, &st);
///     ms_world_destroy(&world);   // frees the module too; ms_magnetic_destroy(&mag) only clears mag
///
/// Per step the module evaluates H0 and grad H0 at every particle (one ms_field_eval call),
/// solves for the moments with the chosen interaction model, and adds the magnetic force of
/// each particle to the world's force array. It stores per particle (ms_particle_view):
///   moment  m_n (A m^2),
///   hloc    the field the material law was evaluated at (A/m): H0 for the models NONE and
///           FIXED, H0 + the neighbours' dipole fields for MULTI, CYCLIC and SELFCONSISTENT,
///   fmag    the total magnetic force (N): applied-field force + pair forces.
/// Results are deterministic and bitwise independent of the number of OpenMP threads.
#ifndef MAGSEP_MAGNETIC_H
#define MAGSEP_MAGNETIC_H

#include "magsep/dem.h"

#ifdef __cplusplus
extern "C" {
#endif

/// An applied-field provider (src/field/field.h; opaque here).
typedef struct ms_field ms_field;

#ifndef MS_MU0
/// Magnetic constant mu0 in H/m (the fluid's default permeability).
#define MS_MU0 (4.0e-7 * 3.14159265358979323846)
#endif

/// Values of ms_material_def.magnetisation_law (V = 4/3 pi a^3, chi_eff = 3 chi/(3 + chi)); case key
/// materials[i].magnetisation.
#define MS_MAGNETISATION_LAW_LIST(X)                                                                                         \
    X(MS_MAGNETISATION_LINEAR, "linear", "m = V chi_eff H")                                                                  \
    X(MS_MAGNETISATION_SATURATING, "saturating", "m = V min(chi_eff |H|, Ms) H/|H| (Ms <= 0: linear)")                       \
    X(MS_MAGNETISATION_FROEHLICH_KENNELLY, "froehlich-kennelly", "m = V chi_eff H / (1 + chi_eff |H|/Ms) (Ms <= 0: linear)")
typedef enum ms_magnetisation_law { MS_MAGNETISATION_LAW_LIST(MS_ENUM_CONST_) } ms_magnetisation_law;
MS_ENUM_NAMES_DECLARE(ms_magnetisation_law, ms_magnetisation_law)

/// How the moments of neighbouring particles act on each other (docs/magnetics.md "Interaction models"); case key
/// magnetic.model.
#define MS_INTERACTION_MODEL_LIST(X)                                                                                                                        \
    X(MS_INTERACT_NONE, "none", "m_n from H0 alone; applied-field force only, no pair forces")                                                              \
    X(MS_INTERACT_FIXED, "fixed", "m_n = law(H0(x_n)), plus dipole pair forces (Pinto-Espinoza model)")                                                     \
    X(MS_INTERACT_MULTI, "multi", "one correction: m_n = law(H0 + sum_k H_k(x_n)) with the fixed m_k")                                                      \
    X(MS_INTERACT_CYCLIC, "cyclic", "the correction repeated until converged (dynamic cyclic multi-dipole algorithm), warm-started from the previous step") \
    X(MS_INTERACT_SELFCONSISTENT, "selfconsistent", "the same fixed point solved by Anderson-accelerated cycling")
typedef enum ms_interaction_model { MS_INTERACTION_MODEL_LIST(MS_ENUM_CONST_) } ms_interaction_model;
MS_ENUM_NAMES_DECLARE(ms_interaction_model, ms_interaction_model)

/// Near-field correction of close pairs (docs/magnetics.md, "The near-field correction in the DEM
/// path"); case key magnetic.near_field.
#define MS_NEAR_FIELD_LIST(X)                                                                                                  \
    X(MS_NEAR_FIELD_NONE, "none", "point dipoles only")                                                                        \
    X(MS_NEAR_FIELD_PAIR, "pair", "the exact two-sphere pair's residual in moments and forces, driven by the applied field")   \
    X(MS_NEAR_FIELD_PAIR_HYBRID, "pair-hybrid", "moments as pair; forces driven by the field in the gap of each touching pair")
typedef enum ms_near_field { MS_NEAR_FIELD_LIST(MS_ENUM_CONST_) } ms_near_field;
MS_ENUM_NAMES_DECLARE(ms_near_field, ms_near_field)

#define MS_MAGNETIC_DEF_COOKIE 0x6d736d67u

/// Settings of the magnetic module. Build with ms_magnetic_def_default(), then fill in.
typedef struct ms_magnetic_def {
    uint32_t cookie;              ///< set by ms_magnetic_def_default(), checked by attach
    ms_interaction_model model;   ///< default MS_INTERACT_CYCLIC
    double cutoff;                ///< interaction cut-off in particle diameters, >= 1: the pair (i, j)
                                  ///< interacts if its centre distance r < cutoff (r_i + r_j); default 4
    double tol;                   ///< convergence tolerance of CYCLIC/SELFCONSISTENT:
                                  ///< max_n |m_n^(j+1) - m_n^(j)| / |m_n^(j+1)| < tol; default 1e-6
    int max_cycles;               ///< most cycles (field evaluations) per step, >= 1; default 100
    int on_nonconvergence;        ///< 0: warn (with counts) and go on, 1: stop the step with
                                  ///< MS_ERR_NOT_CONVERGED; default 0
    bool applied_force;           ///< include the applied-field force mu_f (m . grad) H0; default true
    double mu_f;                  ///< permeability of the fluid, H/m; default mu0
    int anderson_depth;           ///< SELFCONSISTENT (and the rescue of a diverging CYCLIC solve):
                                  ///< Anderson mixing history, 1 .. 16; default 6
    bool rescue;                  ///< CYCLIC: re-solve a step whose cycling diverges by Anderson mixing
                                  ///< (same fixed point); false: treat it as diverged; default true
    bool extrapolate;             ///< CYCLIC/SELFCONSISTENT: start each step from the moments
                                  ///< extrapolated linearly in time from the last two steps (between
                                  ///< neighbour-list rebuilds), else from the last step's; default true
    int predictor;                ///< CYCLIC/SELFCONSISTENT with extrapolate: the warm start's extrapolation
                                  ///< in time, 0 linear (from the last two evaluations), 1 quadratic (from the
                                  ///< last three, per particle falling back to linear where the quadratic
                                  ///< term exceeds the linear one; not with the jump predictor of the hard
                                  ///< cut-off, which keeps linear); default 0 (docs/magnetics.md, "Convergence
                                  ///< control": fewer cycles, no measured gain in time yet)
    int precision;                ///< arithmetic of the pair sweeps (cycles and forces): 0 double, 1 single
                                  ///< (records and per-pair terms in float, sums into the accumulators in
                                  ///< double; moments within ~1e-7 relative of the double path, docs/magnetics.md
                                  ///< "Single precision"); default 0
    bool fused_force;             ///< CYCLIC: when the change of the next cycle is predicted below tol,
                                  ///< that cycle also sums the pair forces of its input moments, and the
                                  ///< separate force sweep is skipped if it converges (forces off by
                                  ///< O(tol) relative); default true
    bool active_set;              ///< CYCLIC, serial back-end, double precision: once at most a fraction of the particles
                                  ///< still change by more than tol, a cycle moves only those and updates
                                  ///< the fields of their partners incrementally (docs/magnetics.md,
                                  ///< "Convergence control"); the same stopping test; default false
    double taper;                 ///< width of a smooth switch-off below the cut-off, in particle
                                  ///< diameters (r_i + r_j), 0 <= taper < cutoff: dipole tensor and pair
                                  ///< force are scaled by S = 1 - 3x^2 + 2x^3, x = (r - r_c + w)/w > 0;
                                  ///< default 0 (hard cut-off). A taper removes the jumps of pairs
                                  ///< crossing the cut-off, so warm-started solves need fewer cycles
    bool wall_image;              ///< the image dipoles of magnetisable walls (ms_wall_def.image_mu_r > 0):
                                  ///< their field in every cycle and their force (docs/magnetics.md,
                                  ///< section 6b); default false
    int interaction_every;        ///< the slower clock of the dipole interactions (docs/magnetics.md,
                                  ///< "Performance"): >= 1: the moments' mutual fields and the pair forces
                                  ///< are evaluated every k-th step (and at every neighbour-list build and
                                  ///< particle-count change) and held in between, while the applied field,
                                  ///< its force and the moments' response law(H0 + held field) are evaluated
                                  ///< every step; 0: k chosen by the error control (interaction_tol); default 1
    double interaction_tol;       ///< interaction_every = 0: the largest relative change of a particle's held
                                  ///< pair force or interaction field between two evaluations that k may
                                  ///< allow, (0, 1); default 0.01
    int interaction_max_every;    ///< interaction_every = 0: the largest k, >= 1; default 16
    double field_hold;            ///< m, >= 0: the held applied field (docs/magnetics.md, "The held applied
                                  ///< field"): H0 and grad H0 of a particle are evaluated anew after every
                                  ///< neighbour-list build, particle-count change and checkpoint, and when it
                                  ///< has moved farther than this from where they were last evaluated; in
                                  ///< between H0 is carried by the first-order Taylor step and grad H0 held;
                                  ///< default 0 (every step)
    ms_near_field near_field;     ///< near-field correction of close pairs (models
                                  ///< cyclic and selfconsistent); default MS_NEAR_FIELD_NONE
    double near_field_range;      ///< pairs closer than this many diameters, r < range (r_i + r_j), are
                                  ///< corrected (at most cutoff - taper), >= 1; default 3
    double near_field_ratio_max;  ///< the largest radius ratio of the unequal pairs' exact tables (pairs
                                  ///< beyond take it), >= 1; default 3
    bool near_field_mean_radius;  ///< true: unequal pairs as two spheres of the mean radius (the model before
                                  ///< the unequal tables; one material only); default false (the exact unequal pair)
} ms_magnetic_def;

/// The defaults listed in ms_magnetic_def.
MS_API ms_magnetic_def ms_magnetic_def_default(void);

/// The magnetic module attached to one world (opaque).
typedef struct ms_magnetic ms_magnetic;

/// Attach the magnetic module to a world: registers a force term and sets the world's
/// interaction range to cutoff x 2 x ms_world_max_radius(w) (kept if already larger; not for
/// MS_INTERACT_NONE). Call before the first ms_world_step(). The field is borrowed: it must
/// outlive the world's last step. The world owns the module: ms_world_destroy() frees it, and
/// *out stays valid until then.
/// Materials are validated here: chi >= 0, finite Ms, a known magnetisation_law, and Ms > 0 for
/// the saturating and Froehlich-Kennelly laws.
/// @return MS_OK; MS_ERR_INPUT for a bad def, field or material; MS_ERR_NOMEM.
MS_API ms_status ms_magnetic_attach(ms_world* w, const ms_magnetic_def* d, const ms_field* applied,
                                    ms_magnetic** out);

/// Set *m = NULL. The module is owned and freed by the world it is attached to (see
/// ms_magnetic_attach()), so this never touches the module: it is safe before or after
/// ms_world_destroy(), and the module keeps acting until the world is destroyed.
/// NULL and *m == NULL are fine.
MS_API void ms_magnetic_destroy(ms_magnetic** m);

/// Statistics of the last evaluation and totals since attach.
typedef struct ms_magnetic_stats {
    int cycles;                 ///< field evaluations of the last step's solve (0 for NONE/FIXED)
    double residual;            ///< last step's final max_n |dm_n| / |m_n| (CYCLIC/SELFCONSISTENT; MULTI:
                                ///< the relative size of its one correction; 0 for NONE/FIXED)
    int64_t nonconverged_steps; ///< steps whose solve did not reach tol (diverged ones included)
    int64_t diverged_steps;     ///< steps whose solve diverged (their moments were replaced, see docs)
    int64_t rescued_steps;      ///< CYCLIC steps that diverged and were solved by Anderson mixing
    int64_t total_cycles;       ///< field evaluations since attach
    int64_t steps;              ///< evaluations since attach
    size_t pairs;               ///< interacting pairs (r < cutoff (r_i + r_j), both magnetic), each once
    size_t outside;             ///< particles outside a field map's extent at the last step (whatever the
                                ///< map's outside policy; with `zero` they got H = 0)
    int64_t outside_total;      ///< particle-steps outside a field map's extent since attach
    size_t outside_max;         ///< most particles outside a map's extent in one step since attach
    int64_t outside_steps;      ///< steps with at least one particle outside a map's extent
    double max_moment;          ///< largest |m_n|, A m^2
    double seconds;             ///< wall time spent in the module since attach, s
    size_t candidates;          ///< magnetic candidate pairs of the current list (both magnetic, within the
                                ///< list's range; `pairs` of them interact), each once with the half list
    int64_t interaction_steps;  ///< steps that evaluated the dipole interactions (the others held them,
                                ///< def.interaction_every); equals `steps` for interaction_every = 1
    int interaction_every;      ///< the current interval k of the interaction clock, steps
    double interaction_change;  ///< at the last evaluation: the largest relative change of a particle's pair
                                ///< force or interaction field since the one before (what the held steps
                                ///< missed at most; the error control keeps it below interaction_tol)
    double interaction_change_max; ///< the largest interaction_change since attach
    double interaction_change_sum; ///< the sum of interaction_change over the evaluations (its mean:
                                   ///< / (interaction_steps - 1))
    int64_t field_evaluations;  ///< particle evaluations of the applied field since attach (particle-steps
                                ///< with def.field_hold = 0; fewer with the held applied field)
} ms_magnetic_stats;

/// Fill *s (zeros for m == NULL).
MS_API void ms_magnetic_stats_get(const ms_magnetic* m, ms_magnetic_stats* s);

/// Evaluate moments, hloc and fmag at the world's current positions without stepping and
/// without touching the world's force arrays (tests, validation, post-processing). Builds the
/// neighbour lists first if they are out of date. Counts as a step in the statistics.
/// @return as a step: MS_OK, MS_ERR_NOT_CONVERGED (on_nonconvergence = stop), MS_ERR_NAN
///         (non-finite applied field), MS_ERR_NOMEM.
MS_API ms_status ms_magnetic_evaluate(ms_magnetic* m);

/// Per owned particle: 1 where the last evaluation found it outside a field map's extent with
/// the map's outside policy "flag" (the run driver may remove these), else 0. NULL before the
/// first evaluation. Valid until the next step.
MS_API const uint8_t* ms_magnetic_outside_flags(const ms_magnetic* m);

// ms_interaction_model_name(), ms_magnetisation_law_name(): declared with the enums above
// ("?" for a value outside the list).

// ---- kernels (the formulas the module uses, for tests and tools) -----------------------------

/// Effective susceptibility of a sphere, chi_eff = 3 chi / (3 + chi) (demagnetisation included).
MS_API double ms_magnetic_chi_eff(double chi);

/// Moment of a sphere of radius a (m) of material mat in the local field H (A/m) -> m (A m^2),
/// with the material's magnetisation law.
MS_API void ms_magnetic_moment(const ms_material_def* mat, double radius, const double H[3], double m[3]);

/// Field of a point dipole m (A m^2) at the offset r = x - x_dipole (m):
/// H = (1/(4 pi)) [3 (m.n) n - m] / |r|^3 (A/m).
MS_API void ms_dipole_field(const double m[3], const double r[3], double H[3]);

/// Force on dipole j from dipole i, r = x_j - x_i (m), in a fluid of permeability mu_f (H/m):
/// F = (3 mu_f / (4 pi r^5)) [(m_i.r) m_j + (m_j.r) m_i + (m_i.m_j) r - 5 (m_i.r)(m_j.r) r / r^2] (N).
MS_API void ms_dipole_pair_force(double mu_f, const double mi[3], const double mj[3], const double r[3], double F[3]);

/// Applied-field force F = mu_f (m . grad) H0, with G[3a + b] = dH0_a/dx_b (A/m^2) -> F (N).
MS_API void ms_magnetic_applied_force(double mu_f, const double m[3], const double G[9], double F[3]);

#ifdef __cplusplus
}
#endif
#endif
