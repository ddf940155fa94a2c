// Case-file reader of a `field:` entry of type rod_array (src/field/rod_array.c);
// docs/case-format.md "field" lists the keys.
#ifndef MS_IO_CASE_RODS_H
#define MS_IO_CASE_RODS_H

#include "field/field.h"
#include "format/cfg.h"
#include "magsep/dem.h"

/// Read the geometry and material keys of a rod_array entry m into *out (not H0/B0, which the
/// caller reads like those of the other bodies). Errors are recorded in d.
/// *walls: the entry's `walls` mapping (the collector walls to generate), NULL if absent.
void case_parse_rod_array(cfg_doc* d, const cfg_node* m, ms_rod_array_def* out, const cfg_node** walls);

/// The `walls` mapping of a rod_array entry: one `cylinder` wall (magnetic: true, axis z,
/// infinite) per rod whose axis lies in [min, max) (x, y; default the domain), named
/// NAME1, NAME2, ... (rows upwards in y, then x), appended to *walls / *nwalls (reallocated).
/// Rods cut by a periodic side are an error (the walls have no periodic images). Errors in d.
ms_status case_rod_walls(cfg_doc* d, const cfg_node* m, const ms_rod_array_def* rods, const ms_material_def* mats, int nmats,
                         const double lo[3], const double hi[3], const bool periodic[3], ms_wall_def** walls, int* nwalls);

/// The rods that case_rod_walls() makes of the `walls` mapping m, as field-map bodies (infinite
/// cylinders along z, at mid-domain z) for a map's `inside: slurry` (at most cap into out; the
/// count of rods returned, which may exceed cap). Records no error: case_rod_walls reports them.
int case_rod_wall_bodies(cfg_doc* d, const cfg_node* m, const ms_rod_array_def* rods, const double lo[3], const double hi[3],
                         ms_fieldmap_body* out, int cap);

#endif
