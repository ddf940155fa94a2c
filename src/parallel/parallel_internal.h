// Internal state of the MPI decomposition (src/parallel only; docs/parallel.md).
#ifndef MS_PARALLEL_INTERNAL_H
#define MS_PARALLEL_INTERNAL_H

#include <mpi.h>

#include "dem/world.h"
#include "magsep/field.h"
#include "magsep/parallel.h"

/// A node of the RCB tree: ranks [r0, r1) own the box [lo, hi]; inner nodes split it at `cut`
/// along `axis` (left: x < cut, ranks [r0, r0 + (r1 - r0)/2)); leaves have axis -1.
typedef struct par_node { int axis; double cut; int left, right; int r0, r1; double lo[3], hi[3]; } par_node;

typedef struct ms_par {
    MPI_Comm comm;
    int rank, size;
    double threshold;          // rebalance above this max/mean owned
    bool have_decomp;
    bool fresh;                // decomposed by op_decompose since the last list build
    par_node* node; int nnode; // RCB tree, 2 size - 1 nodes
    double* boxes;             // 6 size: lo, hi of each rank (outer faces infinite where not periodic)
    // ghost plan: send entries grouped by destination rank (this rank included: periodic images)
    size_t ns;
    int64_t* sidx; size_t sidx_cap;   // owned index of each entry
    double* sshift; size_t sshift_cap;// 3 per entry: image shift
    int *scount, *rcount, *sdispl, *rdispl; // per rank (displacements size + 1)
    int* nb; int nnb;          // neighbour ranks (something to send or receive)
    MPI_Request* req;
    double* sbuf; size_t sbuf_cap;
    double* rbuf; size_t rbuf_cap;
    int *i_a, *i_b, *i_c, *i_d; // scratch per rank
    int vec_k;                 // width of the array in the current ghost_vecn exchange
    // field maps kept per rank (localmap.c)
    ms_field** maps; int nmaps;
    // statistics
    int64_t rebalances, migrated, ghost_updates, moment_exchanges, map_moves;
    double bytes_map;
    double bytes_step, bytes_moments, bytes_rebuild, imbalance;
} ms_par;

int par_owner(const ms_par* P, const double x[3]);
ms_status par_attach(ms_world* w, MPI_Comm comm, double threshold);
void par_free(ms_par* P);
void par_free_void(void* p);
void par_stats(const ms_world* w, ms_parallel_stats* s);
/// Bytes of the pieces in which par_gather_particles sends the particle records (at most).
#define PAR_GATHER_PIECE 65536
/// Owned particles of every rank into *out on rank 0, sorted by id (collective; out is
/// zeroed on the other ranks). Free with dem_particles_free on rank 0.
ms_status par_gather_particles(ms_par* P, const ms_world* w, dem_particles* out);
/// Keep each field map of ms_parallel_local_field on the block of coefficients that this rank's
/// box (after migration) reads until the next rebuild; moves the blocks between ranks when the
/// box has moved (collective; localmap.c).
ms_status par_maps_localise(ms_par* P, ms_world* w);

#endif
