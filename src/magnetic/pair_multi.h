// Study model: many-body multipoles of order p plus the exact pair's remainder (pair_multi.c).
#ifndef MS_MAGNETIC_PAIR_MULTI_H
#define MS_MAGNETIC_PAIR_MULTI_H

#include "magsep/cluster.h"

/// The cluster d (equal spheres, checked by the caller) at order p (1..8) plus, for every pair
/// closer than range radii, the exact pair minus the order-p pair; the forces' remainder driven by
/// H0 (drive 0), by the dipole field in the pair's gap (1) or by the uniform field that gives the
/// order-p pair its mean moment (2). order is set to p.
ms_status cluster_multi_model(const ms_cluster_def* d, int p, int drive, double range, ms_cluster_result* out);

#endif
