// Boundary conditions of the MAC grid through ghost layers (docs/fluid.md, "Boundaries").
//
// Normal component on a boundary face (index 0 or n along its axis):
//   wall, slip: u_n = 0; inlet: u_n = U_in(x, t) (Dirichlet faces, FL_BOUND), the ramp and the
//   pulsation (pulsation.c) scaling the given velocity
//   outlet: the face is an unknown of the momentum equation (zero-gradient ghost beyond it) and
//   is corrected by the projection with p = 0 on the face
// Tangential components, half a cell inside (ghost node mirrored across the face):
//   wall (velocity U_w), inlet: ghost = 2 U - interior (second-order Dirichlet)
//   slip, outlet: ghost = interior (zero normal gradient)
// Pressure (and its increment): zero normal gradient at walls, slip walls and inlets; p = 0 on
// outlet faces (ghost = -interior); periodic axes wrap.
// The increment form (homogeneous = true) uses the same rules with zero boundary values.
#include <math.h>

#include "fluid/fluid_internal.h"

static double ramp(const ms_fluid_bc* b, double t)
{
    if (b->ramp_time > 0 && t < b->ramp_time) {
        double s = sin(0.5 * M_PI * t / b->ramp_time);
        return s * s;
    }
    return 1.0;
}

double fl_bc_velocity(const ms_fluid* f, int axis, int side, int c, const double x[3], double t)
{
    const ms_fluid_bc* b = &f->def.bc[2 * axis + side];
    const fl_grid* G = &f->g;
    switch (b->type) {
    case MS_BC_WALL:
        return c == axis ? 0.0 : b->velocity[c] * ramp(b, t);
    case MS_BC_INLET: {
        double v = b->velocity[c] * ramp(b, t) * fl_pulse_factor(&b->pulsation, b->velocity, t, NULL);
        if (b->profile == MS_PROFILE_PARABOLIC)
            for (int d = 0; d < G->dim; d++) {
                if (d == axis || G->per[d]) continue;
                double xi = (x[d] - G->lo[d]) / (G->hi[d] - G->lo[d]);
                if (xi < 0) xi = 0;
                if (xi > 1) xi = 1;
                v *= 4.0 * xi * (1.0 - xi);
            }
        return v;
    }
    default:
        return 0.0;
    }
}

// Loop over the full padded ranges of the two axes other than ax; m0 = index of ax-index 0.
// z2 bounds the z range (G->sz; 1 on a 2-D slab, whose views of the replicated arrays hold only
// the k = 0 block).
#define FOR_FACE_LINES(G, ax, z2, m0, ...)                                                      \
    do {                                                                                         \
        int b1_ = (ax) == 0 ? 1 : 0, b2_ = (ax) == 2 ? 1 : 2;                                    \
        int lo1_ = -(G)->g[b1_], hi1_ = (b1_ == 0 ? (G)->sx : b1_ == 1 ? (G)->sy : (G)->sz) - (G)->g[b1_]; \
        int lo2_ = -(G)->g[b2_], hi2_ = (b2_ == 0 ? (G)->sx : b2_ == 1 ? (G)->sy : (z2)) - (G)->g[b2_]; \
        for (int q2_ = lo2_; q2_ < hi2_; q2_++)                                                  \
            for (int q1_ = lo1_; q1_ < hi1_; q1_++) {                                            \
                int id_[3];                                                                      \
                id_[ax] = 0; id_[b1_] = q1_; id_[b2_] = q2_;                                     \
                size_t m0 = fl_idx(G, id_[0], id_[1], id_[2]);                                   \
                int i_ = id_[0], j_ = id_[1], k_ = id_[2];                                       \
                (void)i_; (void)j_; (void)k_;                                                    \
                __VA_ARGS__                                                                      \
            }                                                                                    \
    } while (0)

// Periodic ghosts along ax: the two layers beyond each face take the values across the box.
static void wrap_axis(const fl_grid* G, int ax, int z2, double* a)
{
    const int n = G->n[ax];
    const ptrdiff_t s = G->st[ax];
    FOR_FACE_LINES(G, ax, z2, m0, {
        a[m0 - s] = a[m0 + (ptrdiff_t)(n - 1) * s];
        a[m0 + (ptrdiff_t)n * s] = a[m0];
        a[m0 + (ptrdiff_t)(n + 1) * s] = a[m0 + s];
    });
}

// The grid (slab or whole), its z bound, and whether face (ax, side) is held here: a slab holds
// the lower face of its axis on the first rank, the upper one on the last.
static int z_bound(const ms_fluid* f, const fl_grid* G) { return f->sl.on && G->dim == 2 ? 1 : G->sz; }
static bool holds_face(const ms_fluid* f, int ax, int side)
{
    if (!f->sl.on || ax != f->sl.ax) return true;
    return side ? f->sl.rank == f->sl.size - 1 : f->sl.rank == 0;
}
// The slab axis is exchanged, not wrapped or filled at internal faces.
static bool exchanged(const ms_fluid* f, const fl_grid* G, int ax) { return f->sl.on && ax == f->sl.ax && G == &f->gl; }

void fl_fill_velocity(ms_fluid* f, int c, double* a, bool homogeneous, double t)
{
    const fl_grid* G = &f->gl;
    const int z2 = z_bound(f, G);
    for (int ax = 0; ax < G->dim; ax++) {
        const int n = G->n[ax];
        const ptrdiff_t s = G->st[ax];
        const bool ex = exchanged(f, G, ax);
        if (G->per[ax]) {
            if (ex) fl_slab_exchange(f, a);
            else wrap_axis(G, ax, z2, a);
            continue;
        }
        for (int side = 0; side < 2; side++) {
            if (ex && !holds_face(f, ax, side)) continue;
            const ms_fluid_bc* b = &f->def.bc[2 * ax + side];
            const bool dir_tan = b->type == MS_BC_WALL || b->type == MS_BC_INLET;
            FOR_FACE_LINES(G, ax, z2, m0, {
                if (c == ax) {
                    // boundary face at index 0 or n, ghost beyond it
                    size_t mb = side ? m0 + (size_t)((ptrdiff_t)n * s) : m0;
                    size_t mi = side ? mb - (size_t)s : mb + (size_t)s;
                    size_t mg = side ? mb + (size_t)s : mb - (size_t)s;
                    if (b->type == MS_BC_OUTLET) {
                        a[mg] = a[mb];
                    } else {
                        if (!homogeneous) {
                            double x[3];
                            int id[3] = {i_, j_, k_};
                            id[ax] = side ? n : 0;
                            fl_node_pos(G, c, id[0], id[1], id[2], x);
                            a[mb] = fl_bc_velocity(f, ax, side, c, x, t);
                        }
                        a[mg] = 2.0 * a[mb] - a[mi];
                    }
                } else {
                    size_t mi = side ? m0 + (size_t)((ptrdiff_t)(n - 1) * s) : m0;
                    size_t mg = side ? mi + (size_t)s : mi - (size_t)s;
                    if (dir_tan) {
                        double v = 0.0;
                        if (!homogeneous) {
                            double x[3];
                            int id[3] = {i_, j_, k_};
                            id[ax] = side ? n - 1 : 0;
                            fl_node_pos(G, c, id[0], id[1], id[2], x);
                            v = fl_bc_velocity(f, ax, side, c, x, t);
                        }
                        a[mg] = 2.0 * v - a[mi];
                    } else {
                        a[mg] = a[mi];
                    }
                    if (side) a[mg + (size_t)s] = a[mg]; // unused slot n + 1
                }
            });
        }
        if (ex) fl_slab_exchange(f, a);
    }
}

static void fill_cells(const ms_fluid* f, const fl_grid* G, double* a, bool dirichlet_outlet, double outlet_value)
{
    const int z2 = z_bound(f, G);
    for (int ax = 0; ax < G->dim; ax++) {
        const int n = G->n[ax];
        const ptrdiff_t s = G->st[ax];
        const bool ex = exchanged(f, G, ax);
        if (G->per[ax]) {
            if (ex) fl_slab_exchange(f, a);
            else wrap_axis(G, ax, z2, a);
            continue;
        }
        for (int side = 0; side < 2; side++) {
            if (ex && !holds_face(f, ax, side)) continue;
            const bool dir = dirichlet_outlet && f->def.bc[2 * ax + side].type == MS_BC_OUTLET;
            FOR_FACE_LINES(G, ax, z2, m0, {
                size_t mi = side ? m0 + (size_t)((ptrdiff_t)(n - 1) * s) : m0;
                size_t mg = side ? mi + (size_t)s : mi - (size_t)s;
                a[mg] = dir ? 2.0 * outlet_value - a[mi] : a[mi];
                if (side) a[mg + (size_t)s] = a[mg];
            });
        }
        if (ex) fl_slab_exchange(f, a);
    }
}

void fl_fill_cells(const ms_fluid* f, double* a, bool dirichlet_outlet, double outlet_value)
{
    fill_cells(f, &f->g, a, dirichlet_outlet, outlet_value);
}

void fl_fill_cells_slab(const ms_fluid* f, double* a, bool dirichlet_outlet, double outlet_value)
{
    fill_cells(f, &f->gl, a, dirichlet_outlet, outlet_value);
}

void fl_wrap_periodic(const ms_fluid* f, double* a)
{
    const fl_grid* G = &f->g;
    for (int ax = 0; ax < G->dim; ax++) {
        if (G->per[ax]) wrap_axis(G, ax, G->sz, a);
    }
}

void fl_zero_ghosts(const ms_fluid* f, double* a)
{
    const fl_grid* G = &f->g;
    for (int ax = 0; ax < G->dim; ax++) {
        if (G->per[ax]) continue;
        const int n = G->n[ax];
        const ptrdiff_t s = G->st[ax];
        FOR_FACE_LINES(G, ax, G->sz, m0, {
            a[m0 - s] = 0.0;
            a[m0 + (ptrdiff_t)n * s] = 0.0;
            a[m0 + (ptrdiff_t)(n + 1) * s] = 0.0;
        });
    }
}

void fl_fill_all(ms_fluid* f, double t)
{
    for (int c = 0; c < f->g.dim; c++) fl_fill_velocity(f, c, fl_v(f, f->u[c]), false, t);
}
