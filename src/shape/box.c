// Box wall, axis-aligned corners lo < hi. A solid block: the distance to the nearest surface
// point (clamping x into the box), or, for a centre inside, minus the distance to the nearest
// face. A container (inside): the faces seen from inside; for contacts it is split into six
// planes (a particle in a corner touches three). Boxes do not move.
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "shape/shape.h"

extern const shape_ops shape_plane;

static const shape_key keys[] = {
    {"min", SHAPE_KEY_POINT, true, offsetof(ms_wall_def, lo)},
    {"max", SHAPE_KEY_POINT, true, offsetof(ms_wall_def, hi)},
    {"inside", SHAPE_KEY_BOOL, false, offsetof(ms_wall_def, inside)},
    {NULL, 0, false, 0},
};

static void init(shape* s, const ms_wall_def* d)
{
    s->inside = d->inside;
    memcpy(s->lo, d->lo, sizeof s->lo);
    memcpy(s->hi, d->hi, sizeof s->hi);
}

// A container becomes its six faces, inward normals.
static int parts(const ms_wall_def* d, shape out[SHAPE_MAX_PARTS])
{
    if (!d->inside) { shape_init(&out[0], d); return 1; }
    for (int f = 0; f < 6; f++) {
        shape* q = &out[f];
        memset(q, 0, sizeof *q);
        q->ops = &shape_plane;
        int ax = f / 2;
        bool upper = f % 2;
        q->p[0] = d->lo[0]; q->p[1] = d->lo[1]; q->p[2] = d->lo[2];
        if (upper) q->p[ax] = d->hi[ax];
        q->n[ax] = upper ? -1.0 : 1.0;
    }
    return 6;
}

static bool distance(const shape* s, const double x[3], double* dist, double nrm[3])
{
    if (s->inside) { // the nearest face from inside
        double best = INFINITY;
        nrm[0] = nrm[1] = nrm[2] = 0;
        int bc = 0; double sgn = -1;
        for (int c = 0; c < 3; c++) {
            double a = x[c] - s->lo[c], b = s->hi[c] - x[c];
            if (a < best) { best = a; bc = c; sgn = -1; }
            if (b < best) { best = b; bc = c; sgn = 1; }
        }
        *dist = best;
        nrm[bc] = sgn;
        return true;
    }
    double q[3], d[3];
    bool in = true;
    for (int c = 0; c < 3; c++) {
        q[c] = x[c] < s->lo[c] ? s->lo[c] : (x[c] > s->hi[c] ? s->hi[c] : x[c]);
        d[c] = q[c] - x[c];
        if (x[c] < s->lo[c] || x[c] > s->hi[c]) in = false;
    }
    if (in) { // centre inside the block: push out through the nearest face
        double best = INFINITY; int bc = 0; double sgn = 1;
        for (int c = 0; c < 3; c++) {
            double a = x[c] - s->lo[c], b = s->hi[c] - x[c];
            if (a < best) { best = a; bc = c; sgn = -1; }
            if (b < best) { best = b; bc = c; sgn = 1; }
        }
        *dist = -best;
        nrm[0] = nrm[1] = nrm[2] = 0; nrm[bc] = -sgn;
        return true;
    }
    double l = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    *dist = l;
    if (l > 0) { nrm[0] = d[0] / l; nrm[1] = d[1] / l; nrm[2] = d[2] / l; }
    else { nrm[0] = nrm[1] = 0; nrm[2] = -1; }
    return true;
}

static void bbox(const shape* s, double lo[3], double hi[3])
{
    for (int c = 0; c < 3; c++) {
        lo[c] = s->inside ? -INFINITY : s->lo[c];
        hi[c] = s->inside ? INFINITY : s->hi[c];
    }
}

static bool check(const ms_wall_def* d, char* msg, size_t len, const char** key)
{
    for (int q = 0; q < 3; q++)
        if (!(d->hi[q] > d->lo[q])) {
            *key = "max";
            snprintf(msg, len, "max must exceed min in every component (%c: %g <= %g)", "xyz"[q], d->hi[q], d->lo[q]);
            return false;
        }
    return shape_check_motion(d, NULL, false, NULL, NULL, msg, len, key);
}

const shape_ops shape_box = {
    .name = "box", .keys = keys, .init = init, .parts = parts, .distance = distance, .bbox = bbox, .check = check,
};
