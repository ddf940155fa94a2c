// Field providers: the batch evaluation loop over the ops table, and superposition.
//
// Every kind of field implements one per-point function (field_ops.eval1). ms_field_eval runs
// it over the points, in parallel with OpenMP; each point is computed independently, so the
// result does not depend on the thread count. A sum evaluates its parts point by point, which
// needs no scratch memory (no allocation inside a step).
#include "field.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#ifdef MS_HAVE_OPENMP
#include <omp.h>
#endif

// Below this many points a parallel region costs more than it saves.
#define FIELD_PARALLEL_MIN 512

void field_init(ms_field* f, const field_ops* ops)
{
    f->ops = ops;
    atomic_init(&f->n_outside, 0);
}

// The end of an evaluation of the n points x: local (the FIELD_OUT_LOCAL bit of some point) is an
// error naming the first such point; n_out points outside the extent are counted.
static ms_status eval_finish(const ms_field* f, size_t n, const double* x, int local, size_t n_out)
{
    if (local) { // a distributed map's point outside this rank's part (docs/parallel.md): never a silent value
        double h[3], g[9];
        for (size_t i = 0; i < n; i++)
            if (f->ops->eval1(f, x + 3 * i, h, g) & FIELD_OUT_LOCAL)
                return ms_error(MS_ERR_RANGE, "field map: the point (%.9g, %.9g, %.9g) m lies outside the part of the map "
                                "this rank keeps (its sub-domain and halo, docs/parallel.md \"The field map under MPI\"); "
                                "set numerics.local_field_map: false to keep the whole map on every rank",
                                x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    }
    if (n_out) {
        // The counter is bookkeeping, not part of the field's value: a const field may count.
        atomic_fetch_add_explicit((_Atomic size_t*)&f->n_outside, n_out, memory_order_relaxed);
    }
    return MS_OK;
}

ms_status ms_field_eval(const ms_field* f, size_t n, const double* x, double* H, double* G,
                        uint8_t* outside)
{
    if (!f) return ms_error(MS_ERR_INPUT, "ms_field_eval: field is NULL");
    if (n == 0) return MS_OK;
    if (!x || !H) return ms_error(MS_ERR_INPUT, "ms_field_eval: x or H is NULL");
    int (*eval1)(const ms_field*, const double*, double*, double*) = f->ops->eval1;
    size_t n_out = 0;
    int local = 0;
#ifdef MS_HAVE_OPENMP
    // Do not open a nested team when the caller already runs us inside a parallel region.
    int par = n >= FIELD_PARALLEL_MIN && !omp_in_parallel();
#pragma omp parallel for schedule(static) reduction(+ : n_out) reduction(| : local) if (par)
#endif
    for (size_t i = 0; i < n; i++) {
        int r = eval1(f, x + 3 * i, H + 3 * i, G ? G + 9 * i : NULL);
        if (outside) outside[i] = (r & FIELD_OUT_FLAG) ? 1 : 0;
        n_out += (r & FIELD_OUT_EXTENT) ? 1 : 0;
        local |= r & FIELD_OUT_LOCAL;
    }
    return eval_finish(f, n, x, local, n_out);
}

// The held evaluation (docs/magnetics.md, "The held applied field"): a point is evaluated anew
// when it has no valid hold (reset, first call, its last evaluation outside the map's extent) or
// has moved farther than dmax from where it was last evaluated; otherwise H is carried to the
// point by the first-order Taylor step H(x) = H(x_e) + G(x_e) (x - x_e) and G is held. The error
// is bounded by the field's second derivatives K = max |d2 H_q / dx_a dx_b| over the ball:
// |delta H_q| <= (3/2) K d^2 and |delta G_qa| <= sqrt(3) K d, d = |x - x_e| <= dmax (Taylor's
// theorem with the remainder). The decision is per point, so the result does not depend on the
// thread count; an evaluated point gets the bits of ms_field_eval.
ms_status field_eval_held(const ms_field* f, size_t n, const double* x, double* H, double* G, uint8_t* outside,
                          double* hold, double dmax, bool reset, size_t* evaluated)
{
    if (evaluated) *evaluated = 0;
    if (!f) return ms_error(MS_ERR_INPUT, "field_eval_held: field is NULL");
    if (n == 0) return MS_OK;
    if (!x || !H || !hold) return ms_error(MS_ERR_INPUT, "field_eval_held: x, H or hold is NULL");
    if (!(dmax >= 0.0) || !isfinite(dmax)) return ms_error(MS_ERR_INPUT, "field_eval_held: dmax must be >= 0 m and finite, got %g", dmax);
    int (*eval1)(const ms_field*, const double*, double*, double*) = f->ops->eval1;
    const double d2 = dmax * dmax;
    size_t n_out = 0, n_eval = 0;
    int local = 0;
#ifdef MS_HAVE_OPENMP
    int par = n >= FIELD_PARALLEL_MIN && !omp_in_parallel();
#pragma omp parallel for schedule(static) reduction(+ : n_out, n_eval) reduction(| : local) if (par)
#endif
    for (size_t i = 0; i < n; i++) {
        double* restrict e = hold + FIELD_HOLD_STRIDE * i;
        const double* xi = x + 3 * i;
        const double dx = xi[0] - e[0], dy = xi[1] - e[1], dz = xi[2] - e[2];
        double* Hi = H + 3 * i;
        if (reset || e[15] != 1.0 || !(dx * dx + dy * dy + dz * dz <= d2)) {
            const int r = eval1(f, xi, e + 3, e + 6);
            e[0] = xi[0]; e[1] = xi[1]; e[2] = xi[2];
            e[15] = r == 0 ? 1.0 : 0.0; // outside the extent (or NaN): evaluated again next time
            for (int q = 0; q < 3; q++) Hi[q] = e[3 + q];
            if (outside) outside[i] = (r & FIELD_OUT_FLAG) ? 1 : 0;
            n_out += (r & FIELD_OUT_EXTENT) ? 1 : 0;
            local |= r & FIELD_OUT_LOCAL;
            n_eval++;
        } else {
            const double* g = e + 6;
            for (int q = 0; q < 3; q++) Hi[q] = e[3 + q] + (g[3 * q] * dx + g[3 * q + 1] * dy + g[3 * q + 2] * dz);
            if (outside) outside[i] = 0;
        }
        if (G) for (int c = 0; c < 9; c++) G[9 * i + c] = e[6 + c];
    }
    if (evaluated) *evaluated = n_eval;
    return eval_finish(f, n, x, local, n_out);
}

void ms_field_destroy(ms_field** f)
{
    if (!f || !*f) return;
    (*f)->ops->destroy(*f);
    *f = NULL;
}

size_t ms_field_outside_count(const ms_field* f)
{
    if (!f) return 0;
    return atomic_load_explicit((_Atomic size_t*)&f->n_outside, memory_order_relaxed);
}

const char* ms_field_kind(const ms_field* f) { return f ? f->ops->name : "null"; }

// ---- superposition -----------------------------------------------------------------------------

typedef struct sum_field {
    ms_field base;
    int n;
    ms_field** parts;
} sum_field;

static int sum_eval1(const ms_field* f, const double x[3], double H[3], double G[9])
{
    const sum_field* s = (const sum_field*)f;
    double h[3], g[9];
    int out = 0;
    memset(H, 0, 3 * sizeof *H);
    if (G) memset(G, 0, 9 * sizeof *G);
    // Fixed order of the parts: the sum is deterministic.
    for (int p = 0; p < s->n; p++) {
        const ms_field* q = s->parts[p];
        out |= q->ops->eval1(q, x, h, G ? g : NULL);
        for (int c = 0; c < 3; c++) H[c] += h[c];
        if (G)
            for (int c = 0; c < 9; c++) G[c] += g[c];
    }
    return out;
}

static void sum_destroy(ms_field* f)
{
    sum_field* s = (sum_field*)f;
    for (int p = 0; p < s->n; p++) ms_field_destroy(&s->parts[p]);
    ms_free(s->parts, (size_t)s->n * sizeof *s->parts);
    ms_free(s, sizeof *s);
}

static const field_ops sum_ops = {"sum", sum_eval1, sum_destroy};

ms_field* ms_field_sum(ms_field** parts, int n)
{
    if (!parts || n < 1) {
        ms_error(MS_ERR_INPUT, "ms_field_sum: need at least one part (n = %d)", n);
        return NULL;
    }
    int bad = -1;
    for (int p = 0; p < n; p++)
        if (!parts[p] && bad < 0) bad = p;
    sum_field* s = NULL;
    if (bad < 0) {
        s = ms_alloc(sizeof *s);
        if (s) {
            s->parts = ms_alloc((size_t)n * sizeof *s->parts);
            if (!s->parts) {
                ms_free(s, sizeof *s);
                s = NULL;
            }
        }
    }
    if (!s) {
        // Ownership was transferred: free what we were given.
        for (int p = 0; p < n; p++) ms_field_destroy(&parts[p]);
        if (bad >= 0) {
            // Keep the failed constructor's message (copied: ms_error writes the same buffer).
            char prev[512];
            snprintf(prev, sizeof prev, "%s", ms_last_error());
            ms_error(MS_ERR_INPUT, "ms_field_sum: part %d is NULL%s%s", bad, prev[0] ? ": " : "",
                     prev);
        }
        else
            ms_error(MS_ERR_NOMEM, "ms_field_sum: out of memory");
        return NULL;
    }
    field_init(&s->base, &sum_ops);
    s->n = n;
    for (int p = 0; p < n; p++) {
        s->parts[p] = parts[p];
        parts[p] = NULL;
    }
    return &s->base;
}

int ms_field_part_count(const ms_field* f)
{
    if (!f) return 0;
    return f->ops == &sum_ops ? ((const sum_field*)f)->n : 1;
}

const ms_field* ms_field_part(const ms_field* f, int k)
{
    if (!f) return NULL;
    if (f->ops != &sum_ops) return k == 0 ? f : NULL;
    const sum_field* s = (const sum_field*)f;
    return k >= 0 && k < s->n ? s->parts[k] : NULL;
}

bool field_check_body(const char* who, double radius, double mu_r)
{
    if (!(radius > 0) || !isfinite(radius)) {
        ms_error(MS_ERR_INPUT, "%s: radius must be > 0 and finite (got %g m)", who, radius);
        return false;
    }
    if (!(mu_r > 0)) {
        ms_error(MS_ERR_INPUT, "%s: mu_r must be > 0 (got %g)", who, mu_r);
        return false;
    }
    return true;
}
