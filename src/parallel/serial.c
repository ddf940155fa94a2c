// The MPI layer of a build without MPI (-DMS_MPI=OFF): one rank, nothing to distribute.
#include <string.h>

#include "dem/world.h"
#include "field/field.h"
#include "magsep/parallel.h"

ms_status ms_parallel_init(int* argc, char*** argv, bool force)
{
    (void)argc; (void)argv;
    if (force) return ms_error(MS_ERR_UNSUPPORTED, "this magsep was built without MPI (-DMS_MPI=OFF)");
    return MS_OK;
}
void ms_parallel_finalize(void) {}
bool ms_parallel_active(void) { return false; }
int ms_parallel_rank(void) { return 0; }
int ms_parallel_size(void) { return 1; }
ms_status ms_parallel_reduce(double* v, int k, int op) { (void)v; (void)k; (void)op; return MS_OK; }
ms_status ms_parallel_agree(ms_status st, bool any) { (void)any; return st; }
ms_status ms_parallel_attach(ms_world* w, double imbalance)
{
    (void)w; (void)imbalance;
    return ms_error(MS_ERR_UNSUPPORTED, "this magsep was built without MPI (-DMS_MPI=OFF)");
}
void ms_parallel_stats_get(const ms_world* w, ms_parallel_stats* s)
{
    memset(s, 0, sizeof *s);
    s->ranks = 1; s->owned = w->p.n; s->ghosts = w->p.ng; s->imbalance = 1.0;
}
ms_status ms_parallel_gather(const ms_world* w, ms_gathered** g, ms_particle_view* view)
{
    *g = NULL;
    *view = ms_world_particles(w);
    return MS_OK;
}
void ms_parallel_gather_free(ms_gathered** g) { if (g) *g = NULL; }
// not distributed: the world keeps the whole map (a FEM map built per block is built whole)
ms_status ms_parallel_local_field(ms_world* w, ms_field* f) { (void)w; return field_maps_build_whole(f); }
ms_status ms_parallel_fem_map(ms_world* w, ms_fem_result** r, const char* csv, ms_field** map)
{
    (void)w; (void)csv;
    if (map) *map = NULL;
    if (r) ms_fem_result_destroy(r);
    return ms_error(MS_ERR_UNSUPPORTED, "ms_parallel_fem_map: built without MPI (-DMS_MPI=OFF)");
}
