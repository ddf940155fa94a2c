// Base layer: status strings, last-error message, allocation hooks with a byte counter,
// logging and a monotonic clock.
#include "magsep/base.h"
#include "magsep/internal/alloc.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#if defined(__GLIBC__) || defined(__linux__)
#include <malloc.h> // malloc_usable_size
#define MS_BLOCK_SIZE(p, asked) malloc_usable_size(p)
#else
#define MS_BLOCK_SIZE(p, asked) (asked)
#endif
#ifdef MS_HAVE_OPENMP
#include <omp.h>
#endif

const char* ms_version(void) { return MS_VERSION_STRING; }

const char* ms_status_str(ms_status s)
{
    switch (s) {
    case MS_OK: return "ok";
    case MS_ERR_INPUT: return "bad input";
    case MS_ERR_NOMEM: return "out of memory";
    case MS_ERR_IO: return "i/o error";
    case MS_ERR_NOT_CONVERGED: return "not converged";
    case MS_ERR_NAN: return "NaN or Inf";
    case MS_ERR_BLOWUP: return "simulation unstable";
    case MS_ERR_RANGE: return "out of range";
    case MS_ERR_INTERNAL: return "internal error";
    case MS_ERR_UNSUPPORTED: return "unsupported";
    case MS_ERR_INTERRUPTED: return "interrupted";
    }
    return "unknown status";
}

static _Thread_local char last_error[2048];

ms_status ms_error(ms_status s, const char* fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(last_error, sizeof last_error, fmt, ap);
    va_end(ap);
    return s;
}

const char* ms_last_error(void) { return last_error; }
void ms_clear_error(void) { last_error[0] = '\0'; }

static int64_t bytes_now;
static int64_t bytes_peak;

static void count_bytes(int64_t delta)
{
    int64_t now = __atomic_add_fetch(&bytes_now, delta, __ATOMIC_RELAXED);
    int64_t peak = __atomic_load_n(&bytes_peak, __ATOMIC_RELAXED);
    while (now > peak && !__atomic_compare_exchange_n(&bytes_peak, &peak, now, false, __ATOMIC_RELAXED, __ATOMIC_RELAXED)) {
    }
}

// The counter counts the size of each block as the C library reports it (malloc_usable_size,
// where there is one), so it is exact whatever size the caller passes to ms_free/ms_realloc:
// the bytes arguments are only used where the library cannot tell.
void* ms_alloc(size_t bytes)
{
    if (bytes == 0) bytes = 1;
    void* p = malloc(bytes);
    if (p) count_bytes((int64_t)MS_BLOCK_SIZE(p, bytes));
    return p;
}

void* ms_calloc(size_t count, size_t size)
{
    if (count == 0 || size == 0) count = size = 1;
    void* p = calloc(count, size);
    if (p) count_bytes((int64_t)MS_BLOCK_SIZE(p, count * size));
    return p;
}

void* ms_realloc(void* p, size_t old_bytes, size_t new_bytes)
{
    if (new_bytes == 0) new_bytes = 1;
    int64_t old = p ? (int64_t)MS_BLOCK_SIZE(p, old_bytes) : 0;
    void* q = realloc(p, new_bytes);
    if (q) count_bytes((int64_t)MS_BLOCK_SIZE(q, new_bytes) - old);
    return q;
}

void ms_free(void* p, size_t bytes)
{
    if (!p) return;
    int64_t n = (int64_t)MS_BLOCK_SIZE(p, bytes);
    free(p);
    count_bytes(-n);
}

char* core_strndup(const char* s, size_t n)
{
    size_t len = strnlen(s, n);
    char* p = ms_alloc(len + 1);
    if (!p) return NULL;
    memcpy(p, s, len);
    p[len] = '\0';
    return p;
}

char* core_strdup(const char* s) { return core_strndup(s, SIZE_MAX); }

void core_strfree(char* s)
{
    if (s) ms_free(s, strlen(s) + 1);
}

int64_t ms_bytes_allocated(void) { return __atomic_load_n(&bytes_now, __ATOMIC_RELAXED); }
int64_t ms_bytes_peak(void) { return __atomic_load_n(&bytes_peak, __ATOMIC_RELAXED); }
void core_bytes_peak_reset(void) { __atomic_store_n(&bytes_peak, ms_bytes_allocated(), __ATOMIC_RELAXED); }

static ms_log_level log_level = MS_LOG_INFO;
static int64_t warn_count;

void ms_log_set_level(ms_log_level level) { log_level = level; }
ms_log_level ms_log_get_level(void) { return log_level; }
int64_t ms_log_warning_count(void) { return __atomic_load_n(&warn_count, __ATOMIC_RELAXED); }

// The first MS_LOG_KEPT warnings' texts (summary.json "warning_messages"): slot k belongs to
// the k-th warning (the counter hands it out), written once, complete before it is marked.
static char warn_text[MS_LOG_KEPT][MS_LOG_KEPT_LEN];
static int warn_ready[MS_LOG_KEPT];

const char* ms_log_warning_message(int64_t k)
{
    if (k < 0 || k >= MS_LOG_KEPT || !__atomic_load_n(&warn_ready[k], __ATOMIC_ACQUIRE)) return NULL;
    return warn_text[k];
}

void ms_log(ms_log_level level, const char* fmt, ...)
{
    if (level > log_level && level != MS_LOG_WARN) return; // (a warning's text is kept even when not shown)
    static const char* tag[] = {"error: ", "warning: ", "", "debug: "};
    char buf[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (level == MS_LOG_WARN) {
        int64_t k = __atomic_fetch_add(&warn_count, 1, __ATOMIC_RELAXED);
        if (k < MS_LOG_KEPT) {
            size_t len = strnlen(buf, sizeof warn_text[k] - 1); // (a longer text is cut)
            memcpy(warn_text[k], buf, len);
            warn_text[k][len] = '\0';
            __atomic_store_n(&warn_ready[k], 1, __ATOMIC_RELEASE);
        }
    }
    if (level > log_level) return;
    // One fprintf call per message keeps lines from different threads whole.
    fprintf(stderr, "magsep: %s%s\n", tag[level], buf);
}

double ms_wtime(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

// ---- thread use record of the parallel regions (base.h MS_PAR_REGION_LIST) ------------------

static const char* const par_names[MS_PAR_NREGIONS] = {
#define MS_PAR_NAME_(id, name) name,
    MS_PAR_REGION_LIST(MS_PAR_NAME_)
#undef MS_PAR_NAME_
};
static int par_team[MS_PAR_NREGIONS];
static long long par_runs[MS_PAR_NREGIONS];

const char* ms_par_region_name(ms_par_region r) { return (r >= 0 && r < MS_PAR_NREGIONS) ? par_names[r] : "?"; }

int ms_par_threads_used(ms_par_region r)
{
    return (r >= 0 && r < MS_PAR_NREGIONS) ? __atomic_load_n(&par_team[r], __ATOMIC_RELAXED) : 0;
}

long long ms_par_region_runs(ms_par_region r)
{
    return (r >= 0 && r < MS_PAR_NREGIONS) ? __atomic_load_n(&par_runs[r], __ATOMIC_RELAXED) : 0;
}

void ms_par_reset(void)
{
    for (int r = 0; r < MS_PAR_NREGIONS; r++) {
        __atomic_store_n(&par_team[r], 0, __ATOMIC_RELAXED);
        __atomic_store_n(&par_runs[r], 0, __ATOMIC_RELAXED);
    }
}

void ms_par_note_shared(ms_par_region r)
{
    if (r < 0 || r >= MS_PAR_NREGIONS) return;
    int t = 1;
#ifdef MS_HAVE_OPENMP
    t = omp_get_num_threads();
#endif
    // one writer per region execution; regions do not nest, so a relaxed max is enough
    if (t > __atomic_load_n(&par_team[r], __ATOMIC_RELAXED)) __atomic_store_n(&par_team[r], t, __ATOMIC_RELAXED);
}

void ms_par_note(ms_par_region r)
{
    if (r < 0 || r >= MS_PAR_NREGIONS) return;
    __atomic_fetch_add(&par_runs[r], 1, __ATOMIC_RELAXED);
    ms_par_note_shared(r); // the team size, as for a loop inside another loop's region
}
