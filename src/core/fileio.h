// Atomic file output: write to "<path>.tmp.<pid>", then rename over <path>.
// A failed or interrupted run never leaves a half-written file under the final name.
#ifndef MS_CORE_FILEIO_H
#define MS_CORE_FILEIO_H
#include <stddef.h>
#include <stdio.h>
#include "magsep/base.h"

typedef struct core_afile {
    FILE* fp;            ///< write through this
    char path[4096];     ///< final name
    char tmp[4200];      ///< temporary name
} core_afile;

/// Open a temporary file next to path for writing ("wb").
ms_status core_afile_open(core_afile* af, const char* path);
/// Flush, fsync, close and rename onto the final path. On any error the temp file is removed.
ms_status core_afile_commit(core_afile* af);
/// Close and delete the temporary file (the final path is left untouched).
void core_afile_abort(core_afile* af);

/// Create a directory and its parents (like mkdir -p). OK if it exists.
ms_status core_mkdir_p(const char* dir);
/// Read a whole file into a malloc'ed NUL-terminated buffer (free with free()).
/// Only a regular file is read: folders, FIFOs and devices (/dev/zero) are refused by name.
ms_status core_read_file(const char* path, char** out, size_t* len);
/// core_read_file, refusing a file of more than max bytes (SIZE_MAX: no limit).
ms_status core_read_file_limit(const char* path, size_t max, char** out, size_t* len);

/// Largest case file read (docs/reliability.md, "Refused input"); real ones are a few kB.
#define CORE_CASE_MAX_BYTES ((size_t)64 << 20)
/// Largest field-map file read: a text grid of 2 GiB holds about 10^8 samples.
#define CORE_MAP_MAX_BYTES ((size_t)2 << 30)
#endif
