// Scene output of the run driver (src/io/run_output.c). Internal to src/io.
#ifndef MS_IO_RUN_OUTPUT_H
#define MS_IO_RUN_OUTPUT_H

#include "magsep/io.h"

/// Write the case's walls as surfaces (VTK UnstructuredGrid) to path.
ms_status run_walls_write(const ms_case* c, const char* path);

#endif
