/// @file io.h
/// Case files, the run driver and its output (VTK, CSV, JSON, checkpoints).
#ifndef MAGSEP_IO_H
#define MAGSEP_IO_H

#include <stdio.h>

#include "magsep/analysis.h"
#include "magsep/dem.h"
#include "magsep/field.h"
#include "magsep/fluid.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Output settings of a run.
typedef struct ms_output_def {
    double interval;          ///< particle snapshots (.vtp) every this many seconds of simulated time (0 = first and last only)
    double stats_interval;    ///< time-series rows every this many seconds (0 = 100 rows over the run)
    int64_t checkpoint_every; ///< checkpoint every this many steps (0 = only at the end)
    bool vtk;                 ///< write .vtp snapshots and the .pvd series
    bool compress;            ///< zlib-compress the appended data of the VTK files (default false)
} ms_output_def;

/// The `analysis:` section (docs/analysis.md): capture, buildup and aggregate output of a run.
typedef struct ms_case_analysis {
    bool enabled;          ///< write the analysis files (default true)
    ms_analysis_def def;   ///< its keys; the run fills in walls, materials and the domain
    bool flow_given;       ///< flow_direction was given (else the run derives it)
    struct prod_def* products; ///< size classes, product bins, magnetic materials, matrix volume (internal: src/analysis/products.h)
} ms_case_analysis;

/// A whole run as described by one case file. Owns all its arrays.
typedef struct ms_case {
    char source[4096];          ///< file name (or "<built-in default>")
    char name[MS_NAME_MAX];     ///< case name
    char* text;                 ///< the case file text (copied into the output folder)
    ms_world_def world;
    ms_material_def* materials;
    ms_pair_def* pairs;
    ms_wall_def* walls;
    ms_particle_set_def* sets;
    double end_time;            ///< s
    double watchdog;            ///< numerics.watchdog, s: an MPI job whose ranks complete no step for this long is ended (0: off)
    bool local_field_map;       ///< numerics.local_field_map: under MPI each rank keeps only its part of a field map (default true)
    ms_output_def output;
    struct ms_case_magnetic* magnetic; ///< the `field:` and `magnetic:` sections (internal)
    ms_fluid_def fluid;         ///< the `fluid:` section beyond density and viscosity (solver none by default)
    struct ms_fem_def* fem;     ///< the `fem:` section: the applied field is solved by FEM before the run (NULL: none)
    ms_case_analysis analysis;  ///< the `analysis:` section
} ms_case;

/// Parse and validate a case file. On bad input returns MS_ERR_INPUT after printing every
/// problem to `errors` as "FILE:LINE:COL: key 'a.b': message (allowed: ...)".
MS_API ms_status ms_case_load(const char* path, FILE* errors, ms_case** out);
/// The same from text in memory; `name` stands for the file name in messages.
MS_API ms_status ms_case_load_string(const char* name, const char* text, FILE* errors, ms_case** out);
MS_API void ms_case_free(ms_case** c);
/// Print what each field map of the case's `field:` section holds (file, grid size, extent,
/// spacing, H or B and units, NaN and filled points) to `out`, one block per map; nothing if the
/// case has none. Used by `magsep check`.
MS_API void ms_case_describe_fields(const ms_case* c, FILE* out);
/// The built-in default case, as case-file text.
MS_API const char* ms_case_default_text(void);
/// Read only the `fem:` section of a case file (docs/fem.md "Case file") into *out, for
/// `magsep field`; relative paths resolve against the case's folder. On bad input returns
/// MS_ERR_INPUT after printing every problem to `errors` as for ms_case_load; MS_ERR_NOMEM
/// (nothing printed) when out of memory. Free *out with ms_case_fem_free.
MS_API ms_status ms_case_load_fem(const char* path, FILE* errors, struct ms_fem_def* out);
/// Free what ms_case_load_fem put in *def (its strings and tables).
MS_API void ms_case_fem_free(struct ms_fem_def* def);

/// The applied field of the case's `field:` section (owned by the case; NULL without one). A
/// `fem:` field is solved by the run and is not here (the run writes it to field/field_map.csv).
MS_API const ms_field* ms_case_applied_field(const ms_case* c);

/// A product bin of the case's `analysis.products` (docs/products.md), for pictures.
typedef struct ms_case_bin {
    char name[MS_NAME_MAX];
    bool plane;            ///< false: the box lo..hi; true: the half-space beyond the plane through point along normal
    double lo[3], hi[3];   ///< box corners, m
    double point[3];       ///< plane: a point on it, m
    double normal[3];      ///< plane: its normal (towards the bin)
} ms_case_bin;
/// Copy up to cap of the case's product bins to out; returns their number.
MS_API int ms_case_product_bins(const ms_case* c, ms_case_bin* out, int cap);

typedef struct ms_run_opts {
    const char* outdir;       ///< output folder (created)
    const char* restart_dir;  ///< continue from the checkpoint in this folder (NULL: fresh run)
    int threads;              ///< OpenMP threads (0 = default)
    bool quiet;               ///< no progress line and no info messages
    bool progress;            ///< progress line on stderr (only on a terminal)
    bool check_dir;           ///< fresh run: refuse an output folder that holds anything (false: write into it as it is)
    bool overwrite;           ///< with check_dir: first remove what an earlier magsep run wrote there (only magsep's file names)
} ms_run_opts;

/// Run a case to its end time, writing the output folder. Returns the status of the run;
/// a failed run still leaves every file written before it intact and a summary.json saying why.
MS_API ms_status ms_run(const ms_case* c, const ms_run_opts* o);

/// `magsep bench case`: what to time.
typedef struct ms_bench_case_def {
    int64_t steps;                  ///< timed steps, >= 1
    double start;                   ///< s: the case is stepped untimed to this time first (0: from the insertion at t = 0)
    int threads;                    ///< OpenMP threads (0 = default)
    int64_t parallel_min_particles; ///< overrides numerics.parallel_min_particles (< 0: the case's value)
} ms_bench_case_def;

/// Results of ms_bench_case(): sums over the timed steps (each pair once).
typedef struct ms_bench_case_result {
    int64_t steps;
    int threads;
    size_t particles;               ///< owned particles after the last timed step
    double mean_particles;          ///< particles averaged over the timed steps
    double pairs_per_particle;      ///< sum of interacting magnetic pairs / sum of particles
    double candidates_per_pair;     ///< sum of magnetic candidate pairs (the list) / sum of interacting pairs
    double cycles_per_step;         ///< field evaluations per step
    double ns_per_pair_step;        ///< magnetic module wall time per interacting pair per step, ns
    double particle_steps_per_s;    ///< sum of particles / wall time of the whole coupled steps
    double seconds;                 ///< wall time of the timed steps, s
    double magnetic_seconds;        ///< of which in the magnetic module, s
    double setup_seconds;           ///< FEM, attach, insertion and the untimed steps, s
    int64_t list_builds;            ///< neighbour-list builds during the timed steps
    int64_t interaction_steps;      ///< timed steps that evaluated the dipole interactions (magnetic.interaction_every)
    int interaction_every;          ///< the interaction clock's interval k after the last step
    double interaction_change_max;  ///< largest relative change of a held value between evaluations (timed steps)
    double interaction_change_mean; ///< its mean over the evaluations of the timed steps
    double cpu_seconds;             ///< processor time of the process during the timed steps (all threads), s:
                                    ///< on a shared machine a steadier measure of the work than the wall time
    double regions_per_step;        ///< executions of the recorded parallel loops (base.h MS_PAR_REGION_LIST) per timed step
    double parallel_regions_per_step; ///< of which runs of regions that ran on a team of more than one thread at least once (ms_par_threads_used > 1; their serial runs count too)
    uint64_t digest;                ///< ms_world_digest of the state after the timed steps (serial runs: equal digests, bitwise equal runs)
} ms_bench_case_result;

/// Set a case up as ms_run() does (FEM field, magnetic module, fluid, insertion), step it untimed
/// to d->start, then time d->steps steps one by one. Writes no output.
MS_API ms_status ms_bench_case(const ms_case* c, const ms_bench_case_def* d, ms_bench_case_result* r);

/// Request a clean stop of a running ms_run (signal-safe).
MS_API void ms_run_interrupt(void);

#ifdef __cplusplus
}
#endif
#endif
