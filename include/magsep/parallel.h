/// @file parallel.h
/// Distributed runs over MPI (docs/parallel.md). A world attached with ms_parallel_attach() is
/// split among the ranks of MPI_COMM_WORLD by recursive coordinate bisection on particle count;
/// each rank owns the particles of its box and holds ghosts (other ranks' particles and periodic
/// images) within the halo max(contact range, magnetic interaction range) + skin. Forces are
/// summed per particle in partner-id order, so trajectories are the same on any rank count.
/// Without MPI (built with -DMS_MPI=OFF, or not launched by mpirun) every function is a no-op
/// with rank 0 of 1, and ms_parallel_attach() reports MS_ERR_UNSUPPORTED.
#ifndef MAGSEP_PARALLEL_H
#define MAGSEP_PARALLEL_H

#include "magsep/dem.h"
#include "magsep/fem.h"
#include "magsep/field.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Initialise MPI if this process was launched by an MPI launcher (mpirun/mpiexec/srun) or
/// `force` is true; otherwise do nothing. Safe to call once per process.
MS_API ms_status ms_parallel_init(int* argc, char*** argv, bool force);
/// Finalise MPI if ms_parallel_init() initialised it.
MS_API void ms_parallel_finalize(void);
/// True when MPI is initialised (even with one rank).
MS_API bool ms_parallel_active(void);
/// This process's rank in MPI_COMM_WORLD (0 when serial).
MS_API int ms_parallel_rank(void);
/// Number of ranks (1 when serial).
MS_API int ms_parallel_size(void);
/// In-place reduction of k doubles over all ranks: op 0 sum, 1 max, 2 min (no-op when serial).
MS_API ms_status ms_parallel_reduce(double* v, int k, int op);
/// The status of rank 0 (or the worst status of all ranks if `any`): keeps ranks in step after
/// rank-0-only work such as writing files. Serial: returns st.
MS_API ms_status ms_parallel_agree(ms_status st, bool any);

/// Distribute world w over MPI_COMM_WORLD. Call after ms_world_create() and before the first
/// step, on every rank with the same def (each rank creates the same world). Particles added
/// by hand must be added on ONE rank (rank 0, say; ids come from that rank's counter): they move
/// to their owners at the next list rebuild, and the largest radius, the next id and the
/// insertion count are made the same on all ranks there.
/// @param imbalance  rebalance when (max owned)/(mean owned) exceeds this at a list rebuild
///                   (> 1; 0 = default 1.2)
MS_API ms_status ms_parallel_attach(ms_world* w, double imbalance);

/// Keep on each rank only the part of the field maps of f (f a map, or a sum with maps) that the
/// particles of its sub-domain read (its box and the skin's halo), instead of the whole map on
/// every rank; the part moves with the box when the decomposition is recomputed
/// (docs/parallel.md "The field map under MPI"). The same values as the whole map, bitwise; a
/// point outside the part is an error (MS_ERR_RANGE from ms_field_eval), never a silent value.
/// Call after ms_parallel_attach() and before the first step, on every rank; f is changed and must
/// not be evaluated elsewhere than at this world's owned particles afterwards. A no-op for a
/// world that is not attached.
MS_API ms_status ms_parallel_local_field(ms_world* w, ms_field* f);

/// The FEM field's map for a distributed run whose ranks keep only their part of it
/// (docs/parallel.md "The field map under MPI"): each rank samples its share of the map grid's
/// x lines from the solution r (taken over by the map: *r is NULL after, also on failure; its
/// whole-grid samples, if the solve took them, are freed now, the rest once the block is built),
/// in pieces: rank 0 writes csv (field_map.csv, the bytes of ms_fem_write_map_csv of the whole
/// grid; NULL on rank 0: none) from the ranks' lines now, and the map holds no coefficients until
/// ms_parallel_local_field's first localisation builds the rank's block from the x-filtered
/// pieces of every rank's lines (bitwise the coefficients of ms_fem_result_field's whole map).
/// Call on every rank after ms_parallel_attach(); solve r with map.defer (no whole grid sampled).
MS_API ms_status ms_parallel_fem_map(ms_world* w, ms_fem_result** r, const char* csv, ms_field** map);

/// Communication and balance statistics of an attached world (zeros otherwise).
typedef struct ms_parallel_stats {
    int ranks;
    int64_t rebalances;       ///< decompositions computed (the first one included)
    int64_t migrated;         ///< particles sent to another rank so far (this rank)
    double bytes_step;        ///< bytes sent by this rank in ghost updates (x, v, omega) so far
    double bytes_moments;     ///< bytes sent in ghost-moment exchanges (dipole cycles) so far
    double bytes_rebuild;     ///< bytes sent in migrations and ghost builds so far
    int64_t ghost_updates;    ///< ghost updates (steps between rebuilds) so far
    int64_t moment_exchanges; ///< ghost-moment exchanges so far
    size_t owned, ghosts;     ///< this rank now
    double imbalance;         ///< max owned / mean owned at the last rebuild
    int64_t map_moves;        ///< times the field maps' parts moved (ms_parallel_local_field)
    double bytes_map;         ///< bytes of map coefficients sent by this rank so far
} ms_parallel_stats;
MS_API void ms_parallel_stats_get(const ms_world* w, ms_parallel_stats* s);

/// All owned particles of all ranks gathered on rank 0, sorted by id (collective). On rank 0
/// *view describes them until ms_parallel_gather_free(); on other ranks view->n = 0. For a world
/// that is not attached the view is the world's own (no copy).
typedef struct ms_gathered ms_gathered;
MS_API ms_status ms_parallel_gather(const ms_world* w, ms_gathered** g, ms_particle_view* view);
MS_API void ms_parallel_gather_free(ms_gathered** g);

#ifdef __cplusplus
}
#endif
#endif
