/// @file field.h
/// Module-internal part of the applied-field providers (the public API is
/// include/magsep/field.h): the ops table of one kind of field and the common header of every
/// implementation.
#ifndef MS_FIELD_FIELD_H
#define MS_FIELD_FIELD_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include "magsep/fem.h"
#include "magsep/field.h"

// ---- module-internal ---------------------------------------------------------------------------

/// Bits returned by field_ops.eval1.
enum {
    FIELD_OUT_EXTENT = 1, ///< the point is outside a map's extent (counted)
    FIELD_OUT_FLAG = 2,   ///< ... and the caller must see outside[i] = 1
    FIELD_OUT_LOCAL = 4   ///< the point needs map coefficients this rank does not keep (an error)
};

/// Operations of one kind of field.
typedef struct field_ops {
    const char* name;
    /// Evaluate one point: H[3] and, if G != NULL, G[9]. Returns FIELD_OUT_* bits (0 inside).
    /// Must be safe to call concurrently.
    int (*eval1)(const ms_field* f, const double x[3], double H[3], double G[9]);
    /// Free everything the field owns, the field itself included.
    void (*destroy)(ms_field* f);
} field_ops;

/// Common header, first member of every implementation's struct.
struct ms_field {
    const field_ops* ops;
    _Atomic size_t n_outside; ///< evaluations outside a map's extent
};

/// Initialise the common header.
void field_init(ms_field* f, const field_ops* ops);

/// Doubles per point of the hold of field_eval_held: x_e[3], H(x_e)[3], G(x_e)[9], valid flag.
#define FIELD_HOLD_STRIDE 16

/// ms_field_eval with a held evaluation (docs/magnetics.md, "The held applied field"): point i
/// (hold[FIELD_HOLD_STRIDE i ..]) is evaluated anew when reset is true, when its hold is not
/// valid (zeroed, or its last evaluation fell outside a map's extent) or when it lies farther than
/// dmax (m) from the point x_e of its last evaluation; otherwise H = H(x_e) + G(x_e) (x - x_e)
/// and G = G(x_e). Points not evaluated are not counted outside and get outside[i] = 0.
/// *evaluated (may be NULL) is set to the number of points evaluated.
ms_status field_eval_held(const ms_field* f, size_t n, const double* x, double* H, double* G, uint8_t* outside,
                          double* hold, double dmax, bool reset, size_t* evaluated);

/// The checks every body field makes of its radius (> 0, finite) and relative permeability
/// (> 0): false with ms_error (naming `who` and the value) otherwise.
bool field_check_body(const char* who, double radius, double mu_r);

/// Replace NaN grid points, and grid points inside d->bodies when d->inside is slurry, by the
/// slurry field continued from outside (fieldmap_fill.c). H[3 (i + n0 (j + n1 k))] in A/m on the
/// grid lo + i h; counts the NaN and the replaced points. Errors name `path`.
ms_status fieldmap_fill(const char* path, const ms_fieldmap_def* d, int dims, const size_t n[3],
                        const double lo[3], const double h[3], double* H, size_t* nan_points,
                        size_t* filled_points, int* bodies_filled);

// ---- the part of a field map that a rank keeps (docs/parallel.md "The field map under MPI") ----
// A map's B-spline coefficients are indexed 0 .. m[d] - 1 along each axis (m = n + 2); a map
// keeps the block [a[d], b[d]) of them (all of them when built). Evaluating at a point whose
// 4 x 4 (x 4) coefficients are not all in the block is an error (FIELD_OUT_LOCAL, and
// ms_field_eval returns MS_ERR_RANGE naming the point), never a silent value.

/// True if f is a field map (not a sum containing one: see ms_field_part).
bool field_is_map(const ms_field* f);
/// The coefficient block [a, b) that evaluations at every point of the box [lo, hi] (m; faces may
/// be infinite) read, the outside policy's clamping included. f must be a map.
void field_map_range(const ms_field* f, const double lo[3], const double hi[3], size_t a[3], size_t b[3]);
/// The block kept now, its coefficients (3 per index, x fastest within the block) and, if m is
/// not NULL, the full coefficient counts per axis.
const double* field_map_block(const ms_field* f, size_t a[3], size_t b[3], size_t m[3]);
/// Replace the block by [a, b) with the coefficients coef (ms_alloc'ed, `bytes` long; taken over).
void field_map_set_block(ms_field* f, const size_t a[3], const size_t b[3], double* coef, size_t bytes);
/// Keep only the block [a, b) (inside the block kept now) of map f, compacted in its own storage
/// (no second copy: the start-up peak of a distributed run, docs/parallel.md "The field map under
/// MPI"); the coefficients are moved, not recomputed.
ms_status field_map_shrink_block(ms_field* f, const size_t a[3], const size_t b[3]);
/// The samples of a map built per block (field_map_defer): row(ctx, j, k, H) writes the n[0]
/// samples (A/m, 3 components each, x fastest) of the grid line along x at (j, k) into H; it is
/// called from several threads at once (OpenMP builds). release(ctx), if not NULL, is called
/// once when the samples are no longer needed (after the block is built, or with the map).
/// Or, with xpass instead of row (a map sampled by parts, src/parallel/localmap.c): xpass(ctx,
/// c, a0, b0) writes the x pass of the block's columns: for every grid line L = j + n1 k the x
/// coefficients a0 .. b0 - 1 of the line's 1-D prefilter (field_map_xfilter_lines) at
/// c + 3 (b0 - a0) L. It may be collective (MPI: every rank calls it once), and is called with c
/// NULL on a rank that could not allocate (it must then take part and fail).
typedef struct field_map_rows {
    ms_status (*row)(void* ctx, size_t j, size_t k, double* H);
    void (*release)(void* ctx);
    void* ctx;
    ms_status (*xpass)(void* ctx, double* c, size_t a0, size_t b0);
} field_map_rows;
/// A map of the grid (dims, n, origin, spacing as ms_field_map_from_grid) that holds no
/// coefficients yet (every evaluation is outside the part kept, FIELD_OUT_LOCAL) until
/// field_map_build_block gives it a block, computed from the samples of `rows` (taken over, also
/// on failure): a distributed run's rank builds only its block, never the whole map
/// (docs/parallel.md "The field map under MPI"). The coefficients are bitwise those of the
/// whole map ms_field_map_from_grid builds from the same samples.
ms_status field_map_defer(int dims, const size_t n[3], const double origin[3], const double spacing[3],
                          ms_fieldmap_outside outside, const field_map_rows* rows, ms_field** out);
/// The 1-D prefilter along x of nlines grid lines of n0 samples each, in place: line q holds its
/// n0 samples (3 components each) at lines + 3 (n0 + 2) q on entry and its n0 + 2 B-spline
/// coefficients there on return (the x pass of the whole map's build, the same arithmetic).
ms_status field_map_xfilter_lines(size_t n0, size_t nlines, double* lines);
/// The map grid of a FEM result's definition (as ms_fem_result_field's map) and its outside policy.
ms_status fem_result_map_grid(const ms_fem_result* r, int* dims, size_t n[3], double origin[3], double spacing[3],
                             ms_fieldmap_outside* outside);
/// The samples of the map grid's x lines L0 .. L1 - 1 (line L = j + n1 k) from the FEM solution,
/// as ms_fem_result_field's map samples them (the same bits): line L's n0 points (3 components
/// each) at H + 3 pitch (L - L0). An error names the first point outside the mesh or not finite.
ms_status fem_result_sample_lines(const ms_fem_result* r, size_t L0, size_t L1, double* H, size_t pitch);
/// Free the whole grid's samples of a solve without map.defer (a map sampled by lines instead).
void fem_result_drop_samples(ms_fem_result* r);
/// field_map.csv (ms_fem_write_map_csv): the column header, then the points of lines L0 .. L1 - 1
/// (samples at H + 3 pitch (L - L0), as fem_result_sample_lines).
void fem_map_csv_header(FILE* f, int dims);
void fem_map_csv_lines(FILE* f, int dims, const size_t n[3], const double origin[3], const double spacing[3], size_t L0,
                       size_t L1, const double* H, size_t pitch);
/// True if f is a map of field_map_defer whose block is not built yet.
bool field_map_deferred(const ms_field* f);
/// Build the block [a, b) of a deferred map from its samples (every x line of the grid is read
/// once), then release the samples.
ms_status field_map_build_block(ms_field* f, const size_t a[3], const size_t b[3]);
/// Build every deferred map of f (f itself or the parts of a sum) whole: a run that is not
/// distributed keeps the whole map.
ms_status field_maps_build_whole(ms_field* f);
/// Bytes of coefficients kept by the maps of f (f itself or the parts of a sum).
size_t field_map_bytes(const ms_field* f);

#endif
