// The analysis module (include/magsep/analysis.h) on hand-built particle states: capture through
// a chain touching the wire, floating clusters, union-find components against a brute-force
// O(N^2) count, aggregate events (formation, break-up, merge, restructuring), buildup binning
// upstream and downstream, periodic images, independence of the view order, saved event state.
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "magsep/analysis.h"
#include "test_util.h"

#define NMAX 2048
typedef struct scene {
    size_t n;
    double x[3 * NMAX], r[NMAX];
    int32_t mat[NMAX], set[NMAX];
    int64_t id[NMAX];
} scene;

static void add(scene* s, int64_t id, double x, double y, double z, double r)
{
    size_t i = s->n++;
    s->x[3 * i] = x; s->x[3 * i + 1] = y; s->x[3 * i + 2] = z;
    s->r[i] = r; s->mat[i] = 0; s->set[i] = 0; s->id[i] = id;
}

static ms_particle_view view_of(const scene* s)
{
    ms_particle_view v;
    memset(&v, 0, sizeof v);
    v.n = s->n; v.x = s->x; v.radius = s->r; v.material = s->mat; v.set = s->set; v.id = s->id;
    return v;
}

static const double A = 1e-3, R = 1e-4, RHO = 5000;

// A wire of radius A along z through the origin; flow +x (upstream: -x).
static ms_analysis* make(double bond, bool magnetic_flag, bool extra_wall)
{
    static ms_wall_def w[2];
    static ms_material_def m;
    memset(w, 0, sizeof w);
    memset(&m, 0, sizeof m);
    m.density = RHO;
    w[0].type = MS_WALL_CYLINDER; w[0].axis[2] = 1; w[0].radius = A; w[0].magnetic = magnetic_flag;
    w[1].type = MS_WALL_PLANE; w[1].point[2] = -1; w[1].normal[2] = 1; // far floor, not a collector
    ms_analysis_def d = ms_analysis_def_default();
    d.bond_distance = bond;
    d.nwalls = extra_wall ? 2 : 1; d.walls = w;
    d.nmaterials = 1; d.materials = &m;
    ms_analysis* a = NULL;
    assert_int_equal(ms_analysis_create(&d, &a), MS_OK);
    return a;
}

// Particle centre at angle th (degrees from upstream, counter-clockwise about +z), distance rho.
static void at_angle(scene* s, int64_t id, double th, double rho)
{
    double t = th * M_PI / 180;
    add(s, id, -rho * cos(t), -rho * sin(t), 0, R);
}

static void test_capture_chain(void** st)
{
    (void)st;
    scene* s = calloc(1, sizeof *s);
    // a chain of 3 upstream at 25 degrees: the first touches the wire (overlap 1e-7)
    for (int k = 0; k < 3; k++) at_angle(s, k, 25, A + R + 2 * R * k - 1e-7);
    at_angle(s, 3, 178, A + R - 1e-8);          // one downstream, touching
    at_angle(s, 4, -90, A + R + 1e-6);          // gap 1e-2 r: beyond the contact tolerance
    add(s, 5, 5 * A, 0, 0, R);                  // a floating pair
    add(s, 6, 5 * A + 2 * R, 0, 0, R);
    add(s, 7, 0, 5 * A, 0, R);                  // a floating singlet
    ms_analysis* a = make(0, true, true);
    ms_particle_view v = view_of(s);
    assert_int_equal(ms_analysis_update(a, &v, 10, 0.5, MS_ANALYSIS_ALL), MS_OK);
    const ms_capture_stats* c = ms_analysis_capture(a);
    assert_int_equal(c->present, 8);
    assert_int_equal(c->captured, 4);
    assert_int_equal(c->on_wire, 2);
    assert_int_equal(c->in_deposit, 2);
    assert_int_equal(c->upstream, 3);
    assert_int_equal(c->downstream, 1);
    assert_int_equal(c->contacts, 3); // two in the chain, one in the floating pair
    ASSERT_REL(c->deposit_mass, 4 * 4.0 / 3.0 * M_PI * R * R * R * RHO, 1e-12);
    const int32_t* col;
    const int8_t* stt = ms_analysis_particle_state(a, &col);
    int want[8] = {2, 1, 1, 2, 0, 0, 0, 0};
    for (int i = 0; i < 8; i++) { assert_int_equal(stt[i], want[i]); assert_int_equal(col[i], want[i] ? 0 : -1); }
    double th, ro;
    assert_true(ms_analysis_particle_polar(a, 2, &th, &ro));
    ASSERT_ABS(th, 25, 1e-9);
    ASSERT_REL(ro, (A + 5 * R - 1e-7) / A, 1e-12);
    assert_false(ms_analysis_particle_polar(a, 5, &th, &ro));
    // buildup: bin of [20, 30) degrees holds 3, envelope (A + 6 R) / A; bin [170, 180) holds 1
    assert_int_equal(ms_analysis_nbins(a), 36);
    assert_int_equal(ms_analysis_ncollectors(a), 1);
    const int64_t* bc = ms_analysis_buildup_count(a, 0);
    const double* rb = ms_analysis_buildup_rb(a, 0);
    assert_non_null(bc);
    int64_t tot = 0;
    for (int b = 0; b < 36; b++) tot += bc[b];
    assert_int_equal(tot, 4);
    assert_int_equal(bc[20], 3);
    assert_int_equal(bc[35], 1);
    ASSERT_REL(rb[20], (A + 6 * R - 1e-7) / A, 1e-12);
    ASSERT_REL(rb[35], (A + 2 * R - 1e-8) / A, 1e-12);
    ASSERT_ABS(rb[0], 1.0, 0); // empty bins: the bare wire
    ms_analysis_destroy(&a);
    assert_null(a);
    // no wall flagged magnetic: every solid cylinder collects (the plane does not)
    a = make(0, false, true);
    assert_int_equal(ms_analysis_ncollectors(a), 1);
    assert_int_equal(ms_analysis_collector_wall(a, 0), 0);
    assert_int_equal(ms_analysis_update(a, &v, 10, 0.5, MS_ANALYSIS_CAPTURE), MS_OK);
    assert_int_equal(ms_analysis_capture(a)->captured, 4);
    ms_analysis_destroy(&a);
    free(s);
}

static void test_floating_cluster(void** st)
{
    (void)st;
    scene* s = calloc(1, sizeof *s);
    // a compact cluster of 7 near the wire but 2 r away from it: not captured
    for (int k = 0; k < 7; k++) add(s, 100 + k, -(A + 3 * R + 2 * R * k), 0, 0, R);
    ms_analysis* a = make(0, true, false);
    ms_particle_view v = view_of(s);
    assert_int_equal(ms_analysis_update(a, &v, 0, 0, MS_ANALYSIS_ALL), MS_OK);
    assert_int_equal(ms_analysis_capture(a)->captured, 0);
    assert_int_equal(ms_analysis_capture(a)->upstream, 0);
    assert_int_equal(ms_analysis_aggregates(a)->aggregates, 1);
    assert_int_equal(ms_analysis_aggregates(a)->max_size, 7);
    // move it by 2 r towards the wire: now all 7 are captured, one on the wire
    for (int k = 0; k < 7; k++) s->x[3 * k] += 2 * R;
    assert_int_equal(ms_analysis_update(a, &v, 1, 0, MS_ANALYSIS_ALL), MS_OK);
    assert_int_equal(ms_analysis_capture(a)->captured, 7);
    assert_int_equal(ms_analysis_capture(a)->on_wire, 1);
    ms_analysis_destroy(&a);
    free(s);
}

// xorshift for reproducible random scenes
static uint64_t rng = 88172645463325252ull;
static double urand(void)
{
    rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static int64_t bf_find(int64_t* p, int64_t i) { while (p[i] != i) i = p[i] = p[p[i]]; return i; }

// Components, contacts and sizes against a brute-force O(N^2) reference, with a bond distance,
// polydisperse radii and a periodic axis.
static void test_components_bruteforce(void** st)
{
    (void)st;
    scene* s = calloc(1, sizeof *s);
    const double L = 80 * R;
    const size_t n = 1500;
    for (size_t i = 0; i < n; i++) add(s, (int64_t)(3 * i + 7), urand() * L, urand() * L, (urand() - 0.5) * 0.3 * L, R * (0.6 + 0.8 * urand()));
    static ms_wall_def w;
    memset(&w, 0, sizeof w);
    w.type = MS_WALL_CYLINDER; w.axis[2] = 1; w.radius = A; w.center[0] = w.center[1] = -10; // far away
    const double bond = 0.05;
    ms_analysis_def d = ms_analysis_def_default();
    d.bond_distance = bond;
    d.nwalls = 1; d.walls = &w;
    d.periodic[0] = true; d.lo[0] = 0; d.hi[0] = L;
    ms_analysis* a = NULL;
    assert_int_equal(ms_analysis_create(&d, &a), MS_OK);
    ms_particle_view v = view_of(s);
    assert_int_equal(ms_analysis_update(a, &v, 0, 0, MS_ANALYSIS_ALL), MS_OK);
    int64_t* p = calloc(n, sizeof *p);
    int64_t* sz = calloc(n + 1, sizeof *sz);
    for (size_t i = 0; i < n; i++) p[i] = (int64_t)i;
    int64_t contacts = 0, bonds = 0;
    for (size_t i = 0; i < n; i++)
        for (size_t j = i + 1; j < n; j++) {
            double dd = 0;
            for (int k = 0; k < 3; k++) {
                double q = s->x[3 * j + k] - s->x[3 * i + k];
                if (k == 0) q -= L * nearbyint(q / L);
                dd += q * q;
            }
            double gap = sqrt(dd) - s->r[i] - s->r[j];
            double gc = 1e-3 * fmin(s->r[i], s->r[j]);
            if (gap <= gc) contacts++;
            if (gap <= fmax(gc, bond * (s->r[i] + s->r[j]))) { bonds++; p[bf_find(p, (int64_t)i)] = bf_find(p, (int64_t)j); }
        }
    int64_t comps = 0, single = 0, mx = 0;
    for (size_t i = 0; i < n; i++) sz[bf_find(p, (int64_t)i)]++;
    for (size_t i = 0; i < n; i++)
        if (sz[i]) { comps++; single += sz[i] == 1; mx = sz[i] > mx ? sz[i] : mx; }
    const ms_aggregate_stats* g = ms_analysis_aggregates(a);
    printf("random scene: %lld contacts, %lld bonds, %lld components, %lld singlets, largest %lld\n", (long long)contacts,
           (long long)bonds, (long long)comps, (long long)single, (long long)mx);
    assert_true(bonds > 100 && comps > 10 && mx > 2); // a scene that tests something
    assert_int_equal(ms_analysis_capture(a)->contacts, contacts);
    assert_int_equal(g->bonds, bonds);
    assert_int_equal(g->components, comps);
    assert_int_equal(g->singlets, single);
    assert_int_equal(g->max_size, mx);
    int64_t ms_ = 0;
    const int64_t* h = ms_analysis_size_counts(a, &ms_);
    assert_int_equal(ms_, mx);
    int64_t tot = 0;
    for (int64_t k = 1; k <= ms_; k++) tot += k * h[k];
    assert_int_equal(tot, (int64_t)n);
    free(p); free(sz);
    ms_analysis_destroy(&a);
    free(s);
}

// Three chains of 1, 2 and 5 particles: components, singlets, sizes, histogram.
static void test_union_find_counts(void** st)
{
    (void)st;
    scene* s = calloc(1, sizeof *s);
    int64_t id = 0;
    int len[3] = {1, 2, 5};
    for (int c = 0; c < 3; c++)
        for (int k = 0; k < len[c]; k++) add(s, id++, 10 * A + 2 * R * k, 10 * A * c, 0, R);
    ms_analysis* a = make(0, true, false);
    ms_particle_view v = view_of(s);
    assert_int_equal(ms_analysis_update(a, &v, 0, 0, MS_ANALYSIS_AGGREGATES), MS_OK);
    const ms_aggregate_stats* g = ms_analysis_aggregates(a);
    assert_int_equal(g->components, 3);
    assert_int_equal(g->singlets, 1);
    assert_int_equal(g->aggregates, 2);
    assert_int_equal(g->in_aggregates, 7);
    ASSERT_ABS(g->mean_size, 3.5, 0);
    assert_int_equal(g->max_size, 5);
    assert_int_equal(g->bonds, 5);
    int64_t mx;
    const int64_t* h = ms_analysis_size_counts(a, &mx);
    assert_int_equal(mx, 5);
    assert_int_equal(h[1], 1); assert_int_equal(h[2], 1); assert_int_equal(h[3], 0); assert_int_equal(h[5], 1);
    ms_analysis_destroy(&a);
    // bond distance: a gap of 0.5 diameters bonds with 0.6, not with 0.4
    scene* t = calloc(1, sizeof *t);
    add(t, 0, 0, 5 * A, 0, R);
    add(t, 1, 2 * R + 0.5 * 2 * R, 5 * A, 0, R);
    ms_particle_view tv = view_of(t);
    a = make(0.6, true, false);
    assert_int_equal(ms_analysis_update(a, &tv, 0, 0, MS_ANALYSIS_ALL), MS_OK);
    assert_int_equal(ms_analysis_aggregates(a)->aggregates, 1);
    assert_int_equal(ms_analysis_capture(a)->contacts, 0); // bonded, not in contact
    ms_analysis_destroy(&a);
    a = make(0.4, true, false);
    assert_int_equal(ms_analysis_update(a, &tv, 0, 0, MS_ANALYSIS_ALL), MS_OK);
    assert_int_equal(ms_analysis_aggregates(a)->aggregates, 0);
    ms_analysis_destroy(&a);
    free(t);
    free(s);
}

// Place particle id at slot position (gx, gy) of a grid with spacing 2 R (touching neighbours).
static void put(scene* s, int64_t id, double gx, double gy)
{
    for (size_t i = 0; i < s->n; i++)
        if (s->id[i] == id) { s->x[3 * i] = 20 * A + 2 * R * gx; s->x[3 * i + 1] = 2 * R * gy; s->x[3 * i + 2] = 0; return; }
    add(s, id, 20 * A + 2 * R * gx, 2 * R * gy, 0, R);
}

static void remove_id(scene* s, int64_t id)
{
    for (size_t i = 0; i < s->n; i++)
        if (s->id[i] == id) {
            for (size_t j = i + 1; j < s->n; j++) {
                memcpy(&s->x[3 * (j - 1)], &s->x[3 * j], 3 * sizeof(double));
                s->r[j - 1] = s->r[j]; s->id[j - 1] = s->id[j]; s->mat[j - 1] = s->mat[j]; s->set[j - 1] = s->set[j];
            }
            s->n--;
            return;
        }
}

typedef struct ev { int64_t f, b, m, r; } ev;
static ev step_events(ms_analysis* a, const scene* s, int64_t step)
{
    ms_particle_view v = view_of(s);
    assert_int_equal(ms_analysis_update(a, &v, step, (double)step, MS_ANALYSIS_AGGREGATES), MS_OK);
    const ms_aggregate_stats* g = ms_analysis_aggregates(a);
    return (ev){g->formations, g->breakups, g->merges, g->restructurings};
}
#define ASSERT_EV(e, F, B, M, RR) do { ev e_ = (e); \
    if (e_.f != (F) || e_.b != (B) || e_.m != (M) || e_.r != (RR)) \
        fail_msg("events f=%lld b=%lld m=%lld r=%lld, expected %d %d %d %d", (long long)e_.f, (long long)e_.b, (long long)e_.m, (long long)e_.r, F, B, M, RR); } while (0)

static void test_events(void** st)
{
    (void)st;
    scene* s = calloc(1, sizeof *s);
    ms_analysis* a = make(0, true, false);
    // step 0: singlets 1..4 apart, a pair 5-6
    put(s, 1, 0, 0); put(s, 2, 0, 10); put(s, 3, 0, 20); put(s, 4, 0, 30);
    put(s, 5, 10, 0); put(s, 6, 11, 0);
    ASSERT_EV(step_events(a, s, 0), 0, 0, 0, 0); // first update: no events
    ASSERT_EV(step_events(a, s, 1), 0, 0, 0, 0); // nothing moved
    // 1 and 2 meet (formation), the pair 5-6 separates (break-up)
    put(s, 2, 1, 0); put(s, 6, 15, 0);
    ASSERT_EV(step_events(a, s, 2), 1, 1, 0, 0);
    // 3-4 pair forms (formation), then merges with 1-2 (merge)
    put(s, 3, 5, 5); put(s, 4, 6, 5);
    ASSERT_EV(step_events(a, s, 3), 1, 0, 0, 0);
    put(s, 3, 2, 0); put(s, 4, 3, 0); // chain 1-2-3-4
    ASSERT_EV(step_events(a, s, 4), 0, 0, 1, 0);
    // same members, rearranged: 2-1-4-3 shares 2 of 4 distinct bonds (Jaccard distance 0.5)
    put(s, 2, 0, 0); put(s, 1, 1, 0); put(s, 4, 2, 0); put(s, 3, 3, 0);
    ASSERT_EV(step_events(a, s, 5), 0, 0, 0, 1);
    // the chain sheds particle 3 as a singlet: break-up
    put(s, 3, 3, 8);
    ASSERT_EV(step_events(a, s, 6), 0, 1, 0, 0);
    // 2-1-4 split into 2 | 1-4 with 3 joining 2: 2-3 and 1-4 (one break-up; 2-3 is no formation,
    // it holds a member of an earlier aggregate)
    put(s, 2, -5, 0); put(s, 3, -4, 0);
    ASSERT_EV(step_events(a, s, 7), 0, 1, 0, 0);
    // a particle of 1-4 leaves the domain, the other stays alone: not a shed member, no event for
    // the removed one; but 1 is now a singlet: break-up
    remove_id(s, 4);
    ASSERT_EV(step_events(a, s, 8), 0, 1, 0, 0);
    // new particles inserted in contact with each other: formation
    put(s, 50, 30, 30); put(s, 51, 31, 30);
    ASSERT_EV(step_events(a, s, 9), 1, 0, 0, 0);
    // restructuring threshold: a chain of 20 (19 bonds) that changes 1 bond is not restructured
    // (Jaccard distance 2 / 20 = 0.1, not above 0.1); one that changes 3 is (5 / 22)
    ms_analysis_destroy(&a);
    a = make(0, true, false);
    scene* q = calloc(1, sizeof *q);
    for (int k = 0; k < 20; k++) put(q, 100 + k, k, 0); // a chain of 20: 19 bonds
    ASSERT_EV(step_events(a, q, 0), 0, 0, 0, 0);
    // the last particle moves over to touch the one two before it: 118-119 out, 117-119 in
    put(q, 119, 17, 1);
    ASSERT_EV(step_events(a, q, 1), 0, 0, 0, 0);
    // the last three fold back over the chain: 17 bonds kept of 22
    put(q, 118, 16, 1); put(q, 119, 17, 1); put(q, 117, 15, 1);
    ASSERT_EV(step_events(a, q, 2), 0, 0, 0, 1);
    ms_analysis_destroy(&a);
    free(q);
    free(s);
}

// The same scene in another order of the view gives the same numbers, to the last bit.
static void test_order_independent(void** st)
{
    (void)st;
    scene* s = calloc(1, sizeof *s);
    scene* t = calloc(1, sizeof *t);
    for (int k = 0; k < 300; k++) at_angle(s, k, 360 * urand() - 180, A + R + (urand() < 0.5 ? 0 : 6 * R * urand()));
    for (int k = 0; k < 300; k++) add(t, s->id[299 - k], s->x[3 * (299 - k)], s->x[3 * (299 - k) + 1], s->x[3 * (299 - k) + 2], s->r[299 - k]);
    ms_analysis* a = make(0.02, true, false);
    ms_analysis* b = make(0.02, true, false);
    ms_particle_view va = view_of(s), vb = view_of(t);
    assert_int_equal(ms_analysis_update(a, &va, 0, 0, MS_ANALYSIS_ALL), MS_OK);
    assert_int_equal(ms_analysis_update(b, &vb, 0, 0, MS_ANALYSIS_ALL), MS_OK);
    assert_true(ms_analysis_capture(a)->captured > 100);
    assert_memory_equal(ms_analysis_capture(a), ms_analysis_capture(b), sizeof(ms_capture_stats));
    assert_memory_equal(ms_analysis_aggregates(a), ms_analysis_aggregates(b), sizeof(ms_aggregate_stats));
    assert_memory_equal(ms_analysis_buildup_rb(a, 0), ms_analysis_buildup_rb(b, 0), 36 * sizeof(double));
    assert_memory_equal(ms_analysis_buildup_count(a, 0), ms_analysis_buildup_count(b, 0), 36 * sizeof(int64_t));
    ms_analysis_destroy(&a);
    ms_analysis_destroy(&b);
    free(s); free(t);
}

// Events after save + load in a fresh analysis equal those of the uninterrupted one.
static void test_save_load(void** st)
{
    (void)st;
    scene* s = calloc(1, sizeof *s);
    ms_analysis* a = make(0, true, false);
    put(s, 1, 0, 0); put(s, 2, 1, 0); put(s, 3, 5, 0); put(s, 4, 6, 0);
    step_events(a, s, 0);
    char path[64];
    snprintf(path, sizeof path, "analysis_state_%d.bin", (int)getpid());
    assert_int_equal(ms_analysis_save(a, path), MS_OK);
    put(s, 3, 2, 0); put(s, 4, 3, 0); // merge
    ev e1 = step_events(a, s, 1);
    ms_analysis* b = make(0, true, false);
    assert_int_equal(ms_analysis_load(b, path), MS_OK);
    ev e2 = step_events(b, s, 1);
    ASSERT_EV(e1, 0, 0, 1, 0);
    ASSERT_EV(e2, 0, 0, 1, 0);
    FILE* fp = fopen(path, "rb");
    unsigned char good[4096], bad[4096];
    size_t len = fread(good, 1, sizeof good, fp);
    fclose(fp);
    assert_true(len > 40 && len < sizeof good);
    // every byte flipped, every truncation, extra bytes: refused, the file named (docs/reliability.md)
    for (size_t k = 0; k <= 2 * len; k++) {
        size_t n = k < len ? len : k - len; // flips, then truncations to n bytes
        memcpy(bad, good, len);
        if (k < len) bad[k] ^= 0x21;
        if (k == 2 * len) { memset(bad + len, 0, 8); n = len + 8; }
        fp = fopen(path, "wb");
        fwrite(bad, 1, n, fp);
        fclose(fp);
        ms_status r = ms_analysis_load(b, path);
        if (r != MS_ERR_INPUT || !strstr(ms_last_error(), path)) fail_msg("analysis state, case %zu: %d %s", k, r, ms_last_error());
    }
    fp = fopen(path, "wb");
    fputs("garbage", fp);
    fclose(fp);
    assert_int_equal(ms_analysis_load(b, path), MS_ERR_INPUT);
    remove(path);
    ms_analysis_destroy(&a);
    ms_analysis_destroy(&b);
    free(s);
}

static void test_bad_def(void** st)
{
    (void)st;
    ms_analysis* a = NULL;
    ms_analysis_def d = ms_analysis_def_default();
    d.nbins = 2;
    assert_int_equal(ms_analysis_create(&d, &a), MS_ERR_INPUT);
    assert_null(a);
    d = ms_analysis_def_default();
    d.cookie = 0;
    assert_int_equal(ms_analysis_create(&d, &a), MS_ERR_INPUT);
    // no particles at all: zeros, no failure
    d = ms_analysis_def_default();
    assert_int_equal(ms_analysis_create(&d, &a), MS_OK);
    ms_particle_view v;
    memset(&v, 0, sizeof v);
    assert_int_equal(ms_analysis_update(a, &v, 0, 0, MS_ANALYSIS_ALL), MS_OK);
    assert_int_equal(ms_analysis_capture(a)->captured, 0);
    assert_int_equal(ms_analysis_aggregates(a)->components, 0);
    assert_int_equal(ms_analysis_ncollectors(a), 0);
    ms_analysis_destroy(&a);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_capture_chain),     cmocka_unit_test(test_floating_cluster),
        cmocka_unit_test(test_components_bruteforce), cmocka_unit_test(test_union_find_counts),
        cmocka_unit_test(test_events),            cmocka_unit_test(test_order_independent),
        cmocka_unit_test(test_save_load),         cmocka_unit_test(test_bad_def),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
