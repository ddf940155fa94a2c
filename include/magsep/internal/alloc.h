// Strings through the allocation hooks of magsep/base.h (docs/architecture.md, "Memory"): the
// modules and the app duplicate strings with these instead of strdup/strndup, so that the byte
// counter (ms_bytes_allocated, ms_bytes_peak) sees them. Free them with core_strfree (or
// ms_free); never with free().
#ifndef MS_CORE_ALLOC_H
#define MS_CORE_ALLOC_H
#include <stddef.h>
#include "magsep/base.h"

/// A copy of the NUL-terminated string s (ms_alloc'ed), or NULL when out of memory.
MS_API char* core_strdup(const char* s);
/// A copy of the first n bytes of s (fewer if s ends before), NUL-terminated; NULL when out of memory.
MS_API char* core_strndup(const char* s, size_t n);
/// ms_free a string from core_strdup/core_strndup (or any ms_alloc'ed string). NULL is fine.
MS_API void core_strfree(char* s);
/// Restart the peak of the byte counter (ms_bytes_peak) at the bytes allocated now: the tests
/// measure the peak of one phase (a first field-map localisation) with it.
MS_API void core_bytes_peak_reset(void);
#endif
