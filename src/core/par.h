// Helpers for the OpenMP loops of the modules: the thread-use record (docs/parallel.md
// "Thread use record"). The region list and ms_par_note() are in include/magsep/base.h.
#ifndef MS_CORE_PAR_H
#define MS_CORE_PAR_H

#include "magsep/base.h"

/// Put first in the body of a parallel loop: the thread that runs the first iteration records
/// the size of its team for region MS_PAR_<region>. One predictable branch per iteration.
#define MS_PAR_NOTE(region, first)                  \
    do {                                            \
        if (first) ms_par_note(MS_PAR_##region);    \
    } while (0)

/// The same for a loop that shares the parallel region of an earlier loop (an orphaned `omp for`
/// inside it): the team size is recorded, the region's run was counted by the first loop.
#define MS_PAR_NOTE_SHARED(region, first)                 \
    do {                                                  \
        if (first) ms_par_note_shared(MS_PAR_##region);   \
    } while (0)

#endif
