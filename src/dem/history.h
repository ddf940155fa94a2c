// Contact-history table of the list builds (serial and ordered): (key a, key b) -> spring h[3],
// open addressing with linear probing. Keys are particle ids (a >= 0) and partner ids or wall
// indices; a lookup returns the first record put under its key.
#ifndef MS_DEM_HISTORY_H
#define MS_DEM_HISTORY_H

#include "dem/world.h"

typedef struct dem_hist_entry { int64_t a, b; double h[3]; } dem_hist_entry;
typedef struct dem_hist_table { dem_hist_entry* e; size_t mask, bytes; } dem_hist_table;

static inline size_t dem_hist_slot(int64_t a, int64_t b, size_t mask)
{
    uint64_t x = (uint64_t)a * 0x9E3779B97F4A7C15ULL ^ (uint64_t)b;
    x ^= x >> 33; x *= 0xff51afd7ed558ccdULL; x ^= x >> 33; x *= 0xc4ceb9fe1a85ec53ULL; x ^= x >> 33;
    return (size_t)(x & mask);
}
/// A table for up to count records.
static inline ms_status dem_hist_init(dem_hist_table* t, size_t count)
{
    size_t cap = 16;
    while (cap < 2 * count + 16) cap <<= 1;
    t->bytes = cap * sizeof(dem_hist_entry);
    t->e = ms_alloc(t->bytes);
    if (!t->e) return ms_error(MS_ERR_NOMEM, "out of memory (contact history table)");
    for (size_t i = 0; i < cap; i++) t->e[i].a = -1;
    t->mask = cap - 1;
    return MS_OK;
}
static inline void dem_hist_put(dem_hist_table* t, int64_t a, int64_t b, const double* h)
{
    size_t s = dem_hist_slot(a, b, t->mask);
    while (t->e[s].a != -1) s = (s + 1) & t->mask;
    t->e[s].a = a; t->e[s].b = b; t->e[s].h[0] = h[0]; t->e[s].h[1] = h[1]; t->e[s].h[2] = h[2];
}
static inline const double* dem_hist_get(const dem_hist_table* t, int64_t a, int64_t b)
{
    size_t s = dem_hist_slot(a, b, t->mask);
    while (t->e[s].a != -1) {
        if (t->e[s].a == a && t->e[s].b == b) return t->e[s].h;
        s = (s + 1) & t->mask;
    }
    return NULL;
}
static inline void dem_hist_free(dem_hist_table* t) { ms_free(t->e, t->bytes); t->e = NULL; }
static inline bool dem_nonzero3(const double* h) { return h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0; }

#endif
