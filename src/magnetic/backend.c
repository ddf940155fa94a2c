// The two back-ends of the magnetic step (docs/architecture.md, "Magnetics: one controller, two
// back-ends"): which pair list the pair store is built from, and how the ranks talk. The solve
// controller (mutual.c) and the pair sweeps (pairs.c) are the same for both.
#include "magnetic/magnetic_internal.h"

// Serial (also threads): the half list; periodic ghosts are read through their owners (far
// slots), so there is nothing to exchange; one rank, nothing to reduce.
static void serial_list(const ms_world* w, const int64_t** start, const int64_t** j)
{
    *start = w->rpairs.start;
    *j = w->rpairs.j;
}
static ms_status serial_ghosts(ms_world* w, double* m) { (void)w; (void)m; return MS_OK; }
static ms_status serial_reduce(ms_world* w, double* v, int k, int op) { (void)w; (void)v; (void)k; (void)op; return MS_OK; }
static ms_status serial_vecn(ms_world* w, double* a, int k) { (void)w; (void)a; (void)k; return MS_OK; }

const mag_backend_ops mag_backend_serial = {"serial", true, false, true, serial_list, serial_ghosts, serial_reduce, serial_vecn};

// Distributed (ordered mode, docs/parallel.md): the full long-range list in partner-id order, so
// that each particle's sums do not depend on the rank layout; ghost moments come from their
// owners' ranks (one point-to-point exchange), statistics are reduced over all ranks.
static void dist_list(const ms_world* w, const int64_t** start, const int64_t** j)
{
    *start = w->orr.n > 0 ? w->orr.start : NULL;
    *j = w->orr.j;
}
static ms_status dist_ghosts(ms_world* w, double* m) { return w->par_ops->ghost_vec3(w, m); }
static ms_status dist_reduce(ms_world* w, double* v, int k, int op) { return w->par_ops->reduce(w, v, k, op); }
static ms_status dist_vecn(ms_world* w, double* a, int k) { return w->par_ops->ghost_vecn(w, a, k); }

const mag_backend_ops mag_backend_distributed = {"distributed", false, true, false, dist_list, dist_ghosts, dist_reduce, dist_vecn};
