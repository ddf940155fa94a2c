// Driver of the distributed-run tests (tests/mpi/mpi.sh runs it under mpirun with 1, 2 and 4
// ranks and compares the outputs). Modes:
//   traj CASE STEPS OUT              run STEPS steps, write the state by id to OUT (rank 0)
//   dipole CASE OUT                  one distributed magnetic evaluation compared (rank 0) with
//                                    the serial solve of the same particles; writes OUT
//   ckpt-write CASE STEPS DIR        run STEPS, checkpoint DIR/checkpoint.bin, run STEPS more,
//                                    write DIR/ref.txt
//   ckpt-read CASE STEPS DIR OUT     restart from DIR/checkpoint.bin, run STEPS, write OUT
//   localmap CASE STEPS LOCAL OUT    the case's field sampled on a 3-D map (plus a gradient, so that
//                                    the map is not uniform), kept per rank (LOCAL 1,
//                                    ms_parallel_local_field) or whole (0); run STEPS, write OUT.
//                                    With LOCAL and more than one rank: each rank keeps less than
//                                    the whole map, the parts moved, and a point outside a rank's
//                                    part is an error (MS_ERR_RANGE), never a value
//   femmap CASE STEPS DIR            the case's FEM field: the map each rank builds from the
//                                    lines the ranks sampled (ms_parallel_fem_map) for its part
//                                    only, against the whole map of the same solution, bitwise,
//                                    at points over the part and at the particles after STEPS;
//                                    field_map.csv written from the ranks' lines (DIR/split.csv)
//                                    byte for byte ms_fem_write_map_csv's (DIR/whole.csv); no
//                                    rank samples more than its share of the lines, and none
//                                    holds the whole map (the first step's memory peak)
//   placement CASE OUT               the particles the case places at t = 0: after the insertion
//                                    (before the first list build) each rank holds, and has grown
//                                    its store for, only those of its box, none holds them all;
//                                    after the first step they are the serial run's bit for bit;
//                                    gathering them on rank 0 rises its memory by the gathered
//                                    store and a piece (not also a buffer of every record), a
//                                    sender's by a piece; the state after the first step to OUT
// Every mode checks that no particle is lost or duplicated (ids unique, count = inserted -
// removed) and that the momentum of the gathered particles equals the reduced statistics.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem/world.h"
#include "field/field.h"
#include "parallel/parallel_internal.h"
#include "magsep/internal/alloc.h"
#include "case/case_magnetic.h"
#include "magsep/magsep.h"
#include "magsep/parallel.h"
#include "magsep/fem.h"

static int fails;
#define CHECK(c, ...) do { if (!(c)) { fprintf(stderr, "rank %d: FAIL: ", ms_parallel_rank()); fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); fails++; } } while (0)
#define TRY(call) do { ms_status s_ = (call); if (s_ != MS_OK) { fprintf(stderr, "rank %d: %s: %s\n", ms_parallel_rank(), #call, ms_last_error()); exit(1); } } while (0)

typedef struct sim { ms_case* c; ms_world* w; ms_magnetic* mag; } sim;

// The bytes of file path (malloc'ed, NULL if unreadable).
static char* read_all(const char* path, size_t* n)
{
    FILE* f = fopen(path, "rb");
    if (!f) return NULL;
    char* b = NULL;
    size_t cap = 0;
    *n = 0;
    for (;;) {
        if (*n == cap) {
            char* q = realloc(b, cap = 2 * cap + 65536);
            if (!q) { free(b); fclose(f); return NULL; }
            b = q;
        }
        size_t k = fread(b + *n, 1, cap - *n, f);
        *n += k;
        if (!k) break;
    }
    fclose(f);
    return b;
}

// The case at path and its world (distributed or not), without the magnetic module.
static void sim_world(sim* s, const char* path, bool distribute)
{
    ms_log_set_level(MS_LOG_WARN);
    TRY(ms_case_load(path, stderr, &s->c));
    ms_status st;
    s->w = ms_world_create(&s->c->world, &st);
    if (!s->w) { fprintf(stderr, "world: %s\n", ms_last_error()); exit(1); }
    if (distribute) TRY(ms_parallel_attach(s->w, 0));
    s->mag = NULL;
}

static void sim_open(sim* s, const char* path, bool distribute)
{
    sim_world(s, path, distribute);
    if (s->c->magnetic && s->c->magnetic->enabled) TRY(ms_magnetic_attach(s->w, &s->c->magnetic->def, s->c->magnetic->field, &s->mag));
}

static void sim_close(sim* s)
{
    ms_world_destroy(&s->w);
    ms_magnetic_destroy(&s->mag);
    ms_case_free(&s->c);
}

// Gather, check the bookkeeping, write the state (rank 0).
static void write_state(sim* s, const char* out)
{
    ms_world_stats st;
    ms_world_stats_get(s->w, &st); // collective
    ms_gathered* g = NULL;
    ms_particle_view v;
    TRY(ms_parallel_gather(s->w, &g, &v));
    if (ms_parallel_rank() == 0) {
        CHECK((int64_t)v.n == st.inserted - st.removed, "%zu particles gathered, %lld inserted - %lld removed", v.n,
              (long long)st.inserted, (long long)st.removed);
        CHECK(v.n == st.particles, "%zu particles gathered, statistics say %zu", v.n, st.particles);
        for (size_t i = 1; i < v.n; i++) CHECK(v.id[i] > v.id[i - 1], "id %lld twice or out of order", (long long)v.id[i]);
        double mom[3] = {0, 0, 0}, scale = 0;
        for (size_t i = 0; i < v.n; i++)
            for (int c = 0; c < 3; c++) { mom[c] += v.mass[i] * v.v[3 * i + c]; scale += fabs(v.mass[i] * v.v[3 * i + c]); }
        for (int c = 0; c < 3; c++)
            CHECK(fabs(mom[c] - st.momentum[c]) <= 1e-12 * scale, "momentum %c: gathered %.17g, statistics %.17g", "xyz"[c], mom[c],
                  st.momentum[c]);
        FILE* fp = fopen(out, "w");
        if (!fp) { perror(out); exit(1); }
        fprintf(fp, "# step %lld particles %zu contacts %zu momentum %.17g %.17g %.17g\n", (long long)st.step, v.n, st.contacts,
                mom[0], mom[1], mom[2]);
        for (size_t i = 0; i < v.n; i++) {
            fprintf(fp, "%lld", (long long)v.id[i]);
            const double* a[5] = {v.x, v.v, v.w, v.moment, v.fmag};
            for (int k = 0; k < 5; k++)
                for (int c = 0; c < 3; c++) fprintf(fp, " %.17g", a[k] ? a[k][3 * i + c] : 0.0); // no magnetic module: NULL
            fputc('\n', fp);
        }
        fclose(fp);
    }
    ms_parallel_gather_free(&g);
}

static void run_steps(sim* s, long steps)
{
    TRY(ms_world_step(s->w, 0));
    TRY(ms_world_step(s->w, steps));
}

// The `placement` mode: the store right after the insertion (the first `inserted` hook call).
typedef struct placed_probe { ms_world* w; bool seen; size_t n, cap; } placed_probe;
static void on_inserted(void* ctx, const ms_particle_view* v, size_t i)
{
    placed_probe* q = ctx;
    (void)i;
    if (q->seen) return;
    q->seen = true;
    q->n = v->n;
    q->cap = q->w->p.cap;
}

// The `columns` mode: an int64 column tag = 7 id + 3 (0 for particles inserted after it was set).
static const dem_column_def COL = {"test_tag", DEM_COL_I64, 1, true, DEM_COL_TRAVELS};
static int col_register(sim* s)
{
    int k = -1;
    TRY(dem_column_add(s->w, &COL, &k));
    return k;
}
static double col_set(sim* s, int k)
{
    const dem_particles* p = &s->w->p;
    int64_t* tag = dem_col(p, k);
    double idmax = -1;
    for (size_t i = 0; i < p->n; i++) { tag[i] = 7 * p->id[i] + 3; idmax = fmax(idmax, (double)p->id[i]); }
    ms_parallel_reduce(&idmax, 1, 1);
    return idmax;
}
static void col_check(sim* s, int k, double idmax, const char* when)
{
    const dem_particles* p = &s->w->p;
    const int64_t* tag = dem_col(p, k);
    double nset = 0;
    for (size_t i = 0; i < p->n + p->ng; i++) {
        int64_t want = (double)p->id[i] <= idmax ? 7 * p->id[i] + 3 : 0;
        CHECK(tag[i] == want, "%s: %s %zu (id %lld): column %lld, expected %lld", when, i < p->n ? "particle" : "ghost", i,
              (long long)p->id[i], (long long)tag[i], (long long)want);
        nset += i < p->n && want != 0;
    }
    ms_parallel_reduce(&nset, 1, 0);
    CHECK(nset > 0, "%s: no particle carries the column", when);
}


// The `localmap` mode's field: H of the case's field plus a gradient, sampled on a 3-D grid over
// the domain and a cell beyond it; its cells across (x, y: where the boxes are cut) are about the
// skin wide (mpi-mixed.yaml: skin = 0.2 x the largest radius = 4.8 um), so that a rank's part
// must include the skin's halo.
static ms_field* sampled_map(const sim* s)
{
    const size_t n[3] = {240, 230, 6};
    double o[3], h[3];
    for (int d = 0; d < 3; d++) {
        h[d] = (s->c->world.hi[d] - s->c->world.lo[d]) / (double)(n[d] - 3);
        o[d] = s->c->world.lo[d] - h[d];
    }
    double* H = malloc(sizeof(double) * 3 * n[0] * n[1] * n[2]);
    if (!H) exit(1);
    for (size_t k = 0; k < n[2]; k++)
        for (size_t j = 0; j < n[1]; j++)
            for (size_t i = 0; i < n[0]; i++) {
                double x[3] = {o[0] + (double)i * h[0], o[1] + (double)j * h[1], o[2] + (double)k * h[2]};
                double* q = H + 3 * (i + n[0] * (j + n[1] * k));
                TRY(ms_field_eval(s->c->magnetic->field, 1, x, q, NULL, NULL));
                q[0] += 5e9 * x[2] * x[2]; q[1] += 2e3 * sin(1e4 * x[0]); q[2] += 5e9 * x[0] * x[1];
            }
    ms_field* m = NULL;
    TRY(ms_field_map_from_grid(3, n, o, h, H, MS_FIELDMAP_CLAMP, &m));
    free(H);
    return m;
}

int main(int argc, char** argv)
{
    TRY(ms_parallel_init(&argc, &argv, true));
    if (argc < 4) { fprintf(stderr, "usage: test_mpi MODE CASE ...\n"); return 2; }
    const char* mode = argv[1];
    const char* cs = argv[2];
    sim s;
    if (!strcmp(mode, "traj") && argc == 5) {
        sim_open(&s, cs, true);
        run_steps(&s, atol(argv[3]));
        ms_world_stats st;
        ms_world_stats_get(s.w, &st);
        ms_parallel_stats ps;
        ms_parallel_stats_get(s.w, &ps);
        double b[3] = {ps.bytes_step, ps.bytes_moments, ps.bytes_rebuild};
        ms_parallel_reduce(b, 3, 0);
        if (ms_parallel_rank() == 0)
            printf("ranks %d: %zu particles, %zu contacts, %lld builds, %lld rebalances, bytes sent: %.3g ghosts, %.3g moments, "
                   "%.3g rebuilds\n", ps.ranks, st.particles, st.contacts, (long long)st.list_builds, (long long)ps.rebalances,
                   b[0], b[1], b[2]);
        CHECK(st.contacts > 0, "no contacts: the test case tests no contact forces");
        write_state(&s, argv[4]);
        sim_close(&s);
    } else if (!strcmp(mode, "dipole") && argc == 4) {
        sim_open(&s, cs, true);
        TRY(ms_world_step(s.w, 0)); // insertion, lists, one evaluation (from law(H0))
        ms_magnetic_stats ms;
        ms_magnetic_stats_get(s.mag, &ms);
        ms_gathered* g = NULL;
        ms_particle_view v;
        TRY(ms_parallel_gather(s.w, &g, &v));
        if (ms_parallel_rank() == 0) {
            sim r; // the serial solve of the same case (mutual.c), on rank 0 alone
            sim_open(&r, cs, false);
            TRY(ms_world_step(r.w, 0));
            ms_magnetic_stats rs;
            ms_magnetic_stats_get(r.mag, &rs);
            ms_particle_view u = ms_world_particles(r.w);
            CHECK(u.n == v.n, "serial %zu particles, distributed %zu", u.n, v.n);
            int64_t* at = calloc((size_t)(u.n + 1) * 2, sizeof(int64_t));
            double mmax = 0, dm = 0, fbig = 0, df = 0;
            for (size_t i = 0; i < u.n; i++) {
                size_t k = 0; // gathered view is sorted by id
                int64_t lo = 0, hi = (int64_t)v.n - 1;
                while (lo <= hi) { int64_t mid = (lo + hi) / 2; if (v.id[mid] < u.id[i]) lo = mid + 1; else hi = mid - 1; }
                k = (size_t)lo;
                if (k >= v.n || v.id[k] != u.id[i]) { CHECK(0, "id %lld missing", (long long)u.id[i]); continue; }
                for (int c = 0; c < 3; c++) {
                    mmax = fmax(mmax, fabs(u.moment[3 * i + c]));
                    dm = fmax(dm, fabs(u.moment[3 * i + c] - v.moment[3 * k + c]));
                    fbig = fmax(fbig, fabs(u.fmag[3 * i + c]));
                    df = fmax(df, fabs(u.fmag[3 * i + c] - v.fmag[3 * k + c]));
                }
            }
            free(at);
            printf("dipole: %zu particles, %zu pairs (serial %zu), cycles %d (serial %d), max |dm|/max|m| = %.3g, "
                   "max |dF|/max|F| = %.3g\n", v.n, ms.pairs, rs.pairs, ms.cycles, rs.cycles, dm / mmax, df / fbig);
            CHECK(ms.pairs == rs.pairs, "interacting pairs differ: %zu vs %zu", ms.pairs, rs.pairs);
            CHECK(ms.cycles == rs.cycles, "cycles differ: %d vs %d", ms.cycles, rs.cycles);
            CHECK(dm <= 1e-10 * mmax, "moments differ by %.3g of the largest", dm / mmax);
            CHECK(df <= 1e-10 * fbig, "magnetic forces differ by %.3g of the largest", df / fbig);
            FILE* fp = fopen(argv[3], "w");
            if (fp) { fprintf(fp, "%.3g %.3g\n", dm / mmax, df / fbig); fclose(fp); }
            sim_close(&r);
        }
        ms_parallel_gather_free(&g);
        sim_close(&s);
    } else if (!strcmp(mode, "ckpt-write") && argc == 5) {
        long n = atol(argv[3]);
        char path[4096];
        sim_open(&s, cs, true);
        run_steps(&s, n);
        snprintf(path, sizeof path, "%s/checkpoint.bin", argv[4]);
        TRY(ms_world_save(s.w, path));
        TRY(ms_world_checkpoint_build(s.w)); // as the run driver does: restarts continue bit for bit (and the warm start's history restarts)
        TRY(ms_world_step(s.w, n));
        snprintf(path, sizeof path, "%s/ref.txt", argv[4]);
        write_state(&s, path);
        sim_close(&s);
    } else if (!strcmp(mode, "ckpt-read") && argc == 6) {
        char path[4096];
        sim_open(&s, cs, true);
        snprintf(path, sizeof path, "%s/checkpoint.bin", argv[4]);
        TRY(ms_world_load(s.w, path));
        TRY(ms_world_checkpoint_build(s.w)); // as the run driver after a load
        TRY(ms_world_step(s.w, atol(argv[3])));
        write_state(&s, argv[5]);
        sim_close(&s);
    } else if (!strcmp(mode, "columns") && argc == 5) {
        // A registered particle column (tests/unit/test_columns.c) travels with its particles:
        // set to a function of the id after STEPS/2 steps, it must still be that function on
        // every rank's owned particles and ghosts after STEPS/2 more (migrations), and after a
        // checkpoint gathered on rank 0 is read back and the particles spread again.
        long n = atol(argv[3]);
        char path[4096];
        snprintf(path, sizeof path, "%s/columns.bin", argv[4]);
        sim_open(&s, cs, true);
        int k = col_register(&s);
        run_steps(&s, n / 2);
        double idmax = col_set(&s, k);
        ms_parallel_stats p0, p1;
        ms_parallel_stats_get(s.w, &p0);
        TRY(ms_world_step(s.w, n - n / 2));
        ms_parallel_stats_get(s.w, &p1);
        double moved = (double)(p1.migrated - p0.migrated);
        ms_parallel_reduce(&moved, 1, 0);
        if (ms_parallel_size() > 1) CHECK(moved > 0, "no particle migrated: the test tests no migration");
        col_check(&s, k, idmax, "after migrations");
        TRY(ms_world_save(s.w, path));
        sim_close(&s);
        sim_open(&s, cs, true);
        k = col_register(&s);
        TRY(ms_world_load(s.w, path));
        TRY(ms_world_step(s.w, 1));
        col_check(&s, k, idmax, "after a checkpoint round trip");
        sim_close(&s);
    } else if (!strcmp(mode, "localmap") && argc == 6) {
        sim_world(&s, cs, true);
        ms_field* map = sampled_map(&s);
        const size_t whole = field_map_bytes(map);
        TRY(ms_magnetic_attach(s.w, &s.c->magnetic->def, map, &s.mag));
        const bool local = atoi(argv[4]) != 0;
        if (local) TRY(ms_parallel_local_field(s.w, map));
        // step 0 holds the first localisation: the part kept in place in the whole map's
        // storage, no second block beside it (docs/parallel.md "The field map under MPI")
        core_bytes_peak_reset();
        const int64_t b0 = ms_bytes_allocated();
        TRY(ms_world_step(s.w, 0));
        const double rise = (double)(ms_bytes_peak() - b0);
        TRY(ms_world_step(s.w, atol(argv[3])));
        ms_parallel_stats ps;
        ms_parallel_stats_get(s.w, &ps);
        if (local && ps.ranks > 1) {
            size_t a[3], b[3], m[3];
            field_map_block(map, a, b, m);
            CHECK(field_map_bytes(map) < whole, "keeps %zu bytes of the map's %zu", field_map_bytes(map), whole);
            CHECK(ps.map_moves >= 1, "the map's part never moved");
            CHECK(rise < 0.1 * (double)whole, "the first step's memory peak rose by %.0f bytes, the whole map has %zu: a second "
                  "block beside the whole map", rise, whole);
            // a point of the map outside this rank's part: the map corner farthest from the part
            double x[3], H[3], lo[3], hi[3];
            TRY(ms_field_map_extent(map, lo, hi));
            for (int d = 0; d < 3; d++) x[d] = a[d] > m[d] - b[d] ? lo[d] : hi[d];
            ms_status e = ms_field_eval(map, 1, x, H, NULL, NULL);
            CHECK(e == MS_ERR_RANGE, "a point outside the rank's part (%g, %g, %g) m gave status %d, H = (%g, %g, %g)", x[0], x[1],
                  x[2], (int)e, H[0], H[1], H[2]);
            double moved[2] = {(double)ps.map_moves, ps.bytes_map};
            ms_parallel_reduce(moved, 2, 0);
            if (ms_parallel_rank() == 0)
                printf("ranks %d: the map's parts moved %.0f times, %.3g bytes sent; rank 0 keeps %zu of %zu bytes, its first step's "
                       "memory peak %.0f bytes above the start\n", ps.ranks, moved[0] / ps.ranks, moved[1], field_map_bytes(map), whole, rise);
        }
        write_state(&s, argv[5]);
        sim_close(&s);
        ms_field_destroy(&map);
    } else if (!strcmp(mode, "femmap") && argc == 5) {
        sim_world(&s, cs, true);
        if (!s.c->fem) { fprintf(stderr, "femmap: the case has no fem section\n"); exit(1); }
        ms_fem_result* r = NULL;
        TRY(ms_fem_solve(s.c->fem, &r));
        ms_field *whole = NULL, *part = NULL;
        TRY(ms_fem_result_field(r, &whole));
        const size_t wbytes = field_map_bytes(whole);
        char wpath[4096], spath[4096];
        snprintf(wpath, sizeof wpath, "%s/whole.csv", argv[4]);
        snprintf(spath, sizeof spath, "%s/split.csv", argv[4]);
        if (ms_parallel_rank() == 0) TRY(ms_fem_write_map_csv(r, wpath));
        // each rank samples its share of the lines in pieces of 64 kB here: the peak above the
        // start (the FEM solution held) is a piece, not the grid nor the rank's share of it
        fem_result_drop_samples(r); // (the solve's whole grid: the whole map above was built from it)
        core_bytes_peak_reset();
        const int64_t s0 = ms_bytes_allocated();
        TRY(ms_parallel_fem_map(s.w, &r, ms_parallel_rank() == 0 ? spath : NULL, &part)); // takes the result
        const double srise = (double)(ms_bytes_peak() - s0);
        CHECK(r == NULL && field_map_deferred(part), "the map did not take the FEM result");
        CHECK(srise < 0.15 * (double)wbytes,
              "sampling by parts rose %.0f bytes above the start on %d ranks (the whole map has %zu)", srise, ms_parallel_size(), wbytes);
        if (ms_parallel_rank() == 0) {
            size_t nw = 0, ns = 0;
            char* tw = read_all(wpath, &nw);
            char* ts = read_all(spath, &ns);
            CHECK(tw && ts && nw == ns && nw > 0 && !memcmp(tw, ts, nw), "field_map.csv from the ranks' lines (%zu bytes) differs from "
                  "the whole grid's (%zu bytes)", ns, nw);
            free(tw);
            free(ts);
        }
        TRY(ms_magnetic_attach(s.w, &s.c->magnetic->def, part, &s.mag));
        TRY(ms_parallel_local_field(s.w, part));
        core_bytes_peak_reset();
        const int64_t b0 = ms_bytes_allocated();
        TRY(ms_world_step(s.w, 0)); // the first decomposition: each rank builds its part
        const double rise = (double)(ms_bytes_peak() - b0);
        const size_t pbytes = field_map_bytes(part);
        CHECK(!field_map_deferred(part), "the part was not built at the first step");
        // the part and what its build needs, no whole map beside it (the in-place prefilter)
        CHECK(rise < (double)pbytes + 0.1 * (double)wbytes, "the first step's memory peak rose by %.0f bytes for a part of %zu bytes (the whole map "
              "has %zu)", rise, pbytes, wbytes);
        TRY(ms_world_step(s.w, atol(argv[3])));
        size_t a[3], b[3], m[3];
        field_map_block(part, a, b, m);
        double lo[3], hi[3];
        TRY(ms_field_map_extent(whole, lo, hi));
        enum { NQ = 2000 };
        static double xq[3 * NQ], Hw[3 * NQ], Hp[3 * NQ], Gw[9 * NQ], Gp[9 * NQ];
        uint64_t seed = 12345 + (uint64_t)ms_parallel_rank();
        for (int i = 0; i < NQ; i++)
            for (int d = 0; d < 3; d++) {
                seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
                double u = (double)(seed >> 11) * 0x1.0p-53;
                if (d == 2) { xq[3 * i + d] = 5e-5; continue; } // a 2-D map
                const double hd = (hi[d] - lo[d]) / (double)(m[d] - 3); // the cells a .. b - 4 of the part
                xq[3 * i + d] = lo[d] + hd * ((double)a[d] + 0.999 * u * (double)(b[d] - 3 - a[d]));
            }
        TRY(ms_field_eval(whole, NQ, xq, Hw, Gw, NULL));
        TRY(ms_field_eval(part, NQ, xq, Hp, Gp, NULL));
        CHECK(!memcmp(Hw, Hp, sizeof Hw) && !memcmp(Gw, Gp, sizeof Gw), "the part's field differs from the whole map's");
        // and at the owned particles, as the magnetic step reads it
        const ms_particle_view v = ms_world_particles(s.w);
        const size_t np = v.n < NQ ? v.n : NQ;
        if (np) {
            TRY(ms_field_eval(whole, np, v.x, Hw, Gw, NULL));
            TRY(ms_field_eval(part, np, v.x, Hp, Gp, NULL));
            CHECK(!memcmp(Hw, Hp, 3 * np * sizeof(double)) && !memcmp(Gw, Gp, 9 * np * sizeof(double)), "the field at the particles differs");
        }
        double t[4] = {(double)pbytes, rise, (double)np, srise};
        ms_parallel_reduce(t, 4, 1);
        if (ms_parallel_rank() == 0)
            printf("femmap, %d ranks: the largest part %.0f of %zu bytes, its first step's peak +%.0f bytes, the sampling's +%.0f; "
                   "up to %.0f particles compared\n", ms_parallel_size(), t[0], wbytes, t[1], t[3], t[2]);
        ms_world_destroy(&s.w);
        ms_magnetic_destroy(&s.mag);
        ms_field_destroy(&part);
        ms_field_destroy(&whole);
        ms_case_free(&s.c);
    } else if (!strcmp(mode, "placement") && argc == 4) {
        sim ref;
        sim_world(&ref, cs, false); // the serial placement (on every rank; rank 0 compares)
        TRY(ms_world_step(ref.w, 0));
        sim_world(&s, cs, true);
        placed_probe q = {s.w, false, 0, 0};
        s.w->hooks.inserted = on_inserted;
        s.w->hooks.ctx = &q;
        TRY(ms_world_step(s.w, 0));
        s.w->hooks.inserted = NULL;
        const ms_particle_view rv = ms_world_particles(ref.w);
        const size_t N = rv.n;
        CHECK(N > 1000, "the case places %zu particles: too few to see the memory of the gather", N);
        if (ms_parallel_size() > 1) {
            CHECK(q.seen && q.n < N, "this rank held %zu of the %zu placed particles after the insertion", q.n, N);
            CHECK(q.cap <= 2 * q.n + 64, "this rank's store grew to %zu particles for its %zu after the insertion", q.cap, q.n);
        }
        // the gather: the store of every particle on rank 0 and one piece in flight
        size_t row = 0;
        for (int k = 0; k < s.w->p.ncols; k++) row += s.w->p.col[k].row;
        core_bytes_peak_reset();
        const int64_t g0 = ms_bytes_allocated();
        ms_gathered* g = NULL;
        ms_particle_view v;
        TRY(ms_parallel_gather(s.w, &g, &v));
        const double rise = (double)(ms_bytes_peak() - g0);
        const double sort = 48.0 * (double)N; // the id sort's permutation and scratch (particles.c)
        const double bound = ms_parallel_rank() == 0 ? (double)row * (double)(N + 1) + (sort > PAR_GATHER_PIECE ? sort : PAR_GATHER_PIECE) + 4096
                                                     : PAR_GATHER_PIECE + 4096;
        CHECK(rise <= bound, "the gather rose this rank's memory by %.0f bytes (bound %.0f; %zu particles of %zu bytes stored)", rise, bound, N, row);
        if (ms_parallel_rank() == 0) {
            CHECK(v.n == N, "%zu particles gathered, the serial run placed %zu", v.n, N);
            // the serial run's particles by id (its lists may have sorted them)
            int64_t* at = malloc(sizeof(int64_t) * (N + 1));
            for (size_t i = 0; i < N; i++) at[i] = -1;
            for (size_t i = 0; i < N; i++) if (rv.id[i] >= 0 && (size_t)rv.id[i] < N) at[rv.id[i]] = (int64_t)i;
            size_t bad = 0;
            for (size_t k = 0; k < v.n && k < N; k++) {
                const int64_t i = v.id[k] >= 0 && (size_t)v.id[k] < N ? at[v.id[k]] : -1;
                if (i < 0 || memcmp(&v.x[3 * k], &rv.x[3 * i], 24) || memcmp(&v.v[3 * k], &rv.v[3 * i], 24) ||
                    memcmp(&v.radius[k], &rv.radius[i], 8))
                    bad++;
            }
            CHECK(bad == 0, "%zu of %zu particles differ from the serial run's placement (id, x, v, radius)", bad, N);
            free(at);
        }
        double t[3] = {(double)q.n, (double)q.cap, rise};
        ms_parallel_reduce(t, 3, 1);
        if (ms_parallel_rank() == 0)
            printf("placement, %d ranks: %zu particles; after the insertion at most %.0f on a rank (store %.0f); the gather's rise up to %.0f bytes\n",
                   ms_parallel_size(), N, t[0], t[1], t[2]);
        ms_parallel_gather_free(&g);
        write_state(&s, argv[3]);
        sim_close(&s);
        sim_close(&ref);
    } else {
        fprintf(stderr, "test_mpi: bad mode or arguments\n");
        return 2;
    }
    double f = fails;
    ms_parallel_reduce(&f, 1, 0);
    // MPI is finalised at exit (ms_parallel_init registers it), after PETSc (the femmap mode solves a FEM field)
    return f > 0 ? 1 : 0;
}
