/// @file base.h
/// magsep base layer: export macro, status codes, version, allocation hooks, logging.
/// Every fallible public function returns an ms_status (MS_OK = 0, negative = error).
#ifndef MAGSEP_BASE_H
#define MAGSEP_BASE_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

/// Marks a function (or table) of the API: the library is compiled with -fvisibility=hidden,
/// so these are the only symbols it exports (docs/architecture.md, "Public and internal
/// headers"; test ms_exports). Declared only in headers under include/magsep/.
#if defined(__GNUC__) || defined(__clang__)
#define MS_API __attribute__((visibility("default")))
#else
#define MS_API
#endif

#define MS_VERSION_MAJOR 0
#define MS_VERSION_MINOR 1
#define MS_VERSION_PATCH 0
#define MS_VERSION_STRING "0.1.0"

#ifdef __cplusplus
extern "C" {
#endif

/// Name tables of enums, generated once from an X-macro list LIST(X) of X(CONSTANT, "name", doc)
/// entries in enum order (values 0, 1, ...): the enum, the NULL-terminated table
/// `<prefix>_names[]` that the case parser accepts and `<prefix>_name()` that the outputs print
/// come from the same list and cannot disagree.
#define MS_ENUM_CONST_(id, name, doc) id,
#define MS_ENUM_NAME_(id, name, doc) name,
/// In a public header, after the enum: declares the table and the name function.
#define MS_ENUM_NAMES_DECLARE(type, prefix)            \
    MS_API extern const char* const prefix##_names[]; \
    MS_API const char* prefix##_name(type value);
/// In one .c file: defines them ("?" for a value outside the list).
#define MS_ENUM_NAMES_DEFINE(type, prefix, LIST)                                                  \
    const char* const prefix##_names[] = {LIST(MS_ENUM_NAME_) NULL};                             \
    const char* prefix##_name(type value)                                                       \
    {                                                                                            \
        const int n_ = (int)(sizeof prefix##_names / sizeof prefix##_names[0]) - 1;              \
        return ((int)value >= 0 && (int)value < n_) ? prefix##_names[(int)value] : "?";          \
    }

/// Status of a fallible call. MS_OK = 0; errors are negative.
typedef enum ms_status {
    MS_OK = 0,
    MS_ERR_INPUT = -1,          ///< bad input (case file, argument, geometry)
    MS_ERR_NOMEM = -2,          ///< allocation failed
    MS_ERR_IO = -3,             ///< file could not be read or written
    MS_ERR_NOT_CONVERGED = -4,  ///< an iterative solve did not converge
    MS_ERR_NAN = -5,            ///< a NaN or Inf appeared
    MS_ERR_BLOWUP = -6,         ///< the simulation became unstable (e.g. overlap beyond limit)
    MS_ERR_RANGE = -7,          ///< value out of the allowed range
    MS_ERR_INTERNAL = -8,       ///< invariant broken (a bug)
    MS_ERR_UNSUPPORTED = -9,    ///< feature not available in this build
    MS_ERR_INTERRUPTED = -10    ///< stopped by a signal
} ms_status;

/// Human-readable name of a status code.
MS_API const char* ms_status_str(ms_status s);

/// Record a formatted error message (thread-local "last error") and return the status.
MS_API ms_status ms_error(ms_status s, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
/// The last error message recorded on this thread ("" if none).
MS_API const char* ms_last_error(void);
/// Clear the last error message.
MS_API void ms_clear_error(void);

/// Propagate a non-OK status to the caller.
#define MS_TRY(call)                      \
    do {                                  \
        ms_status ms_try_s_ = (call);     \
        if (ms_try_s_ != MS_OK) return ms_try_s_; \
    } while (0)

/// Version string "MAJOR.MINOR.PATCH".
MS_API const char* ms_version(void);

/// Allocation hooks: every magsep allocation goes through these; a byte counter tracks use.
MS_API void* ms_alloc(size_t bytes);
MS_API void* ms_calloc(size_t count, size_t size);
MS_API void* ms_realloc(void* p, size_t old_bytes, size_t new_bytes);
MS_API void ms_free(void* p, size_t bytes);
/// Bytes currently allocated through the hooks: the block sizes the C library reports
/// (malloc_usable_size) where it does, so exact whatever bytes callers pass to ms_free;
/// elsewhere the bytes callers pass (approximate when they pass 0).
MS_API int64_t ms_bytes_allocated(void);
/// Peak of ms_bytes_allocated() so far.
MS_API int64_t ms_bytes_peak(void);

/// Log levels.
typedef enum ms_log_level { MS_LOG_ERROR = 0, MS_LOG_WARN = 1, MS_LOG_INFO = 2, MS_LOG_DEBUG = 3 } ms_log_level;
/// Set the global log threshold (messages above it are dropped). Default MS_LOG_INFO.
MS_API void ms_log_set_level(ms_log_level level);
MS_API ms_log_level ms_log_get_level(void);
/// Log a message to stderr ("magsep: warning: ..."). Thread-safe.
MS_API void ms_log(ms_log_level level, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
/// Number of warnings logged so far.
MS_API int64_t ms_log_warning_count(void);
/// Warnings whose text is kept (the first ones), and the longest text kept (bytes, with the NUL).
enum { MS_LOG_KEPT = 32, MS_LOG_KEPT_LEN = 1024 };
/// The text of the k-th warning logged (0-based, k < MS_LOG_KEPT), or NULL.
MS_API const char* ms_log_warning_message(int64_t k);

/// Monotonic wall clock in seconds.
MS_API double ms_wtime(void);

/// Parallel regions (OpenMP loops) whose thread use is recorded, generated once from this list:
/// X(enum suffix, name in summary.json). The record is diagnostic: it lets the determinism tests
/// prove that each loop really ran on several threads (docs/parallel.md "Thread use record").
#define MS_PAR_REGION_LIST(X)                                                               \
    X(DEM_PAIR_FORCES, "dem_pair_forces")       /* src/dem/contact_loops.h, half-list pair kernel */ \
    X(DEM_GATHER, "dem_gather")                 /* src/dem/contact_loops.h, per-particle sums, walls */ \
    X(DEM_GRAVITY, "dem_gravity")               /* src/dem/contact.c, body forces */           \
    X(DEM_ORDERED_CONTACTS, "dem_ordered_contacts") /* src/dem/contact_loops.h, full list (MPI) */ \
    X(DEM_GHOSTS, "dem_ghosts")                 /* src/dem/neighbour.c, periodic images */     \
    X(DEM_LIST, "dem_list")                     /* src/dem/neighbour.c, half or full list build */ \
    X(DEM_HISTORY, "dem_history")               /* src/dem/neighbour.c, contact history carry */ \
    X(DEM_KICK, "dem_kick")                     /* src/dem/world.c, velocity half step */      \
    X(DEM_KICK_DRIFT, "dem_kick_drift")         /* src/dem/world.c, velocity and position */   \
    X(FLUID_COUPLING, "fluid_coupling")         /* src/coupling/couple.c, drag on particles */ \
    X(MAG_CLEAR, "mag_clear")                   /* src/magnetic/pairs.c, field and force accumulators */ \
    X(MAG_ROWS, "mag_rows")                     /* src/magnetic/pairs.c, dipole field rows */ \
    X(MAG_REDUCE, "mag_reduce")                 /* src/magnetic/mutual.c, moments and residuals */ \
    X(MAG_ANDERSON_DOTS, "mag_anderson_dots")   /* src/magnetic/mutual.c, mixing products */   \
    X(MAG_ANDERSON_MIX, "mag_anderson_mix")     /* src/magnetic/mutual.c, mixing update */     \
    X(MAG_GUESS, "mag_guess")                   /* src/magnetic/mutual.c, initial moments */   \
    X(MAG_FIELD, "mag_field")                   /* src/magnetic/force.c, applied field pass */ \
    X(MAG_FORCE_ROWS, "mag_force_rows")         /* src/magnetic/pairs.c, pair force rows */    \
    X(MAG_FORCE_SUM, "mag_force_sum")           /* src/magnetic/force.c, per-particle sums */ \
    X(MAG_NEAR_FIELD, "mag_near_field")         /* src/magnetic/nearfield.c, close-pair corrections */ \
    X(MAG_FAR, "mag_far")                       /* src/magnetic/pairs.c, far slots after a geometry */

typedef enum ms_par_region {
#define MS_PAR_ENUM_(id, name) MS_PAR_##id,
    MS_PAR_REGION_LIST(MS_PAR_ENUM_)
#undef MS_PAR_ENUM_
    MS_PAR_NREGIONS
} ms_par_region;

/// Name of a parallel region ("dem_pair_forces", ...; "?" when out of range).
MS_API const char* ms_par_region_name(ms_par_region r);
/// Largest team of threads that has executed region r since the last ms_par_reset():
/// 0 = the region has not run, 1 = it ran serially (below the threshold or one thread).
MS_API int ms_par_threads_used(ms_par_region r);
/// How many times region r has run (serially or on a team) since the last ms_par_reset(): the
/// count of parallel regions per step that `magsep bench case` reports (each costs a fork and a
/// join when it runs on a team).
MS_API long long ms_par_region_runs(ms_par_region r);
/// Forget the record (all regions back to 0).
MS_API void ms_par_reset(void);
/// Record that the calling thread runs region r inside its team (called once per execution
/// of a region, by the thread that runs its first iteration; see src/core/par.h).
MS_API void ms_par_note(ms_par_region r);
/// As ms_par_note, for a loop that runs inside the parallel region of an earlier loop (an
/// `omp for` after that loop's, docs/parallel.md "Thread use record"): records the team size of r
/// but not a run, so ms_par_region_runs counts the teams that were started, not the loops.
MS_API void ms_par_note_shared(ms_par_region r);

#ifdef __cplusplus
}
#endif
#endif
