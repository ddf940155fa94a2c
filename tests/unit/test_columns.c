// The particle column table (docs/architecture.md, "Per-particle data"): a column registered by
// a module is carried through every bookkeeping operation of the store. Two extra columns (an
// int64 tag and a 3-vector, both functions of the particle id) are registered, one before and
// one after particles exist, and after each of: growth past the initial capacity, a random
// permutation (dem_particles_sort), removal (dem_particles_compact), stepping with list
// rebuilds and re-sorting by cell, and a checkpoint round trip (format version 5, loaded into a
// world that registered the columns, and into one that did not), every particle's value must
// still be the function of its id. (Migration between ranks: tests/mpi, mode `columns`.)
// Files of the older versions 4 and 3 (made here from version-5 files by removing the overlap
// record) still load, with the same particles and a fresh overlap record. A column that is never
// saved starts at zero after a load.
#include <gsl/gsl_rng.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dem/world.h"
#include "magsep/internal/fileio.h"
#include "test_util.h"

static const dem_column_def TAG = {"test_tag", DEM_COL_I64, 1, true, DEM_COL_TRAVELS};
static const dem_column_def VEC = {"test_vec", DEM_COL_F64, 3, true, DEM_COL_TRAVELS};
static const dem_column_def SCRATCH = {"test_scratch", DEM_COL_F64, 1, false, DEM_COL_TRAVELS}; // never saved

static int64_t tag_of(int64_t id) { return 7 * id + 3; }
static double vec_of(int64_t id, int c) { return 0.25 * (double)id - (double)c + 1e-3; }

// Rewrite the version-5 checkpoint at path as a file of an older version: the header's version
// set, the overlap record (the last 88 bytes of the content) removed, the trailer made anew.
static void downgrade(const char* path, uint32_t version)
{
    FILE* fp = fopen(path, "rb");
    assert_non_null(fp);
    fseek(fp, 0, SEEK_END);
    long size = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    unsigned char* b = malloc((size_t)size);
    assert_int_equal(fread(b, 1, (size_t)size, fp), (size_t)size);
    fclose(fp);
    uint64_t len = (uint64_t)size - CORE_TRAILER_BYTES - 88; // the content without the record
    memcpy(b + 8, &version, 4);
    uint32_t crc = core_crc32(0, b, (size_t)len);
    memcpy(b + len, "MSCRC32", 8);
    memcpy(b + len + 8, &len, 8);
    memcpy(b + len + 16, &crc, 4);
    memset(b + len + 20, 0, 4);
    fp = fopen(path, "wb");
    assert_int_equal(fwrite(b, 1, (size_t)len + CORE_TRAILER_BYTES, fp), (size_t)len + CORE_TRAILER_BYTES);
    fclose(fp);
    free(b);
}

static ms_world* make_world(void)
{
    static ms_material_def m;
    memset(&m, 0, sizeof m);
    snprintf(m.name, sizeof m.name, "m");
    m.density = 2500; m.youngs_modulus = 1e7; m.poisson_ratio = 0.3; m.restitution = 0.5; m.friction = 0.5;
    ms_world_def d = ms_world_def_default();
    d.materials = &m; d.nmaterials = 1;
    for (int c = 0; c < 3; c++) { d.lo[c] = 0; d.hi[c] = 0.01; d.periodic[c] = true; }
    d.gravity[2] = 0;
    d.dt = 1e-6;
    d.sort_every = 1;
    ms_status st;
    ms_world* w = ms_world_create(&d, &st);
    assert_non_null(w);
    return w;
}

// Every owned particle carries tag_of(id) (and vec_of(id) where vec is set).
static void check(const ms_world* w, int kt, int kv, const char* when)
{
    const dem_particles* p = &w->p;
    const int64_t* tag = dem_col(p, kt);
    const double* vec = kv >= 0 ? dem_col(p, kv) : NULL;
    for (size_t i = 0; i < p->n; i++) {
        if (tag[i] != tag_of(p->id[i])) fail_msg("%s: particle %zu (id %lld): tag %lld", when, i, (long long)p->id[i], (long long)tag[i]);
        for (int c = 0; vec && c < 3; c++)
            if (vec[3 * i + c] != vec_of(p->id[i], c)) fail_msg("%s: particle id %lld: vector %g", when, (long long)p->id[i], vec[3 * i + c]);
    }
}

static void set_values(ms_world* w, int kt, int kv)
{
    dem_particles* p = &w->p;
    int64_t* tag = dem_col(p, kt);
    double* vec = dem_col(p, kv);
    for (size_t i = 0; i < p->n; i++) {
        tag[i] = tag_of(p->id[i]);
        for (int c = 0; c < 3; c++) vec[3 * i + c] = vec_of(p->id[i], c);
    }
}

static void test_columns_survive(void** state)
{
    (void)state;
    ms_world* w = make_world();
    int kt = -1, kv = -1, again = -1;
    assert_int_equal(dem_column_add(w, &TAG, &kt), MS_OK);
    assert_int_equal(dem_column_add(w, &TAG, &again), MS_OK); // same definition: the same column
    assert_int_equal(again, kt);
    dem_column_def other = TAG;
    other.ncomp = 3;
    assert_int_equal(dem_column_add(w, &other, &again), MS_ERR_INPUT); // same name, other shape
    // 30 particles on a lattice, then the vector column (zero for those present)
    gsl_rng* r = gsl_rng_alloc(gsl_rng_mt19937);
    size_t n = 0;
    for (int a = 0; a < 10 && n < 30; a++)
        for (int b = 0; b < 10 && n < 30; b++, n++) {
            double x[3] = {0.001 * a + 5e-4, 0.001 * b + 5e-4, 0.005};
            assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, 2e-4, 0, 0, NULL), MS_OK);
            ((int64_t*)dem_col(&w->p, kt))[w->p.n - 1] = tag_of(w->p.id[w->p.n - 1]);
        }
    assert_int_equal(dem_column_add(w, &VEC, &kv), MS_OK);
    for (size_t i = 0; i < w->p.n; i++)
        for (int c = 0; c < 3; c++) assert_true(((double*)dem_col(&w->p, kv))[3 * i + c] == 0.0);
    set_values(w, kt, kv);
    // growth: 200 more particles (capacity 64 -> 128 -> 256)
    size_t cap0 = w->p.cap;
    for (int a = 0; a < 10; a++)
        for (int b = 0; b < 10; b++)
            for (int z = 0; z < 2; z++) {
                double x[3] = {0.001 * a + 5e-4, 0.001 * b + 5e-4, 0.002 + 0.004 * z};
                assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, 2e-4, 0, 0, NULL), MS_OK);
                size_t i = w->p.n - 1;
                ((int64_t*)dem_col(&w->p, kt))[i] = tag_of(w->p.id[i]);
                for (int c = 0; c < 3; c++) ((double*)dem_col(&w->p, kv))[3 * i + c] = vec_of(w->p.id[i], c);
            }
    assert_true(w->p.cap > cap0);
    check(w, kt, kv, "after growth");
    // a random permutation
    int64_t* key = malloc(sizeof(int64_t) * w->p.n);
    for (size_t i = 0; i < w->p.n; i++) key[i] = (int64_t)gsl_rng_uniform_int(r, 1000);
    assert_int_equal(dem_particles_sort(&w->p, key), MS_OK);
    free(key);
    int64_t moved = 0;
    for (size_t i = 0; i < w->p.n; i++) moved += w->p.id[i] != (int64_t)i;
    assert_true(moved > 100); // the permutation did move the particles
    check(w, kt, kv, "after sorting");
    // removal of every third particle
    for (size_t i = 0; i < w->p.n; i++) if (w->p.id[i] % 3 == 0) w->p.flags[i] |= DEM_FLAG_REMOVE;
    size_t before = w->p.n;
    dem_particles_compact(w);
    assert_true(w->p.n < before && w->p.n > 100);
    for (size_t i = 0; i < w->p.n; i++) assert_true(w->p.id[i] % 3 != 0);
    check(w, kt, kv, "after removal");
    // stepping: list builds with periodic ghosts and a re-sort by cell at every build
    assert_int_equal(ms_world_step(w, 20), MS_OK);
    check(w, kt, kv, "after stepping");
    // checkpoint round trip
    char path[64];
    snprintf(path, sizeof path, "test_columns_%d.bin", (int)getpid());
    // an overlap record (these beads never touch): version 5 keeps it
    const ms_overlap_stats rec = {.max_particle = 0.07, .max_wall = 0.02, .threshold = w->overlaps.threshold,
                                  .warned = true, .step = 11, .time = 2.5e-5, .overlap = 0.051, .id = {3, 8},
                                  .material = {0, 0}, .wall = -1};
    w->overlaps = rec;
    assert_int_equal(ms_world_save(w, path), MS_OK);
    FILE* fp = fopen(path, "rb");
    assert_non_null(fp);
    char head[16];
    assert_int_equal(fread(head, 1, 16, fp), 16);
    fclose(fp);
    uint32_t version;
    memcpy(&version, head + 8, 4);
    assert_int_equal(version, 5); // version 5 (the overlap record), here with extra columns
    ms_world* w2 = make_world();
    int kt2 = -1, kv2 = -1;
    assert_int_equal(dem_column_add(w2, &VEC, &kv2), MS_OK); // registered in another order
    assert_int_equal(dem_column_add(w2, &TAG, &kt2), MS_OK);
    assert_int_equal(ms_world_load(w2, path), MS_OK);
    assert_int_equal(w2->p.n, w->p.n);
    check(w2, kt2, kv2, "after a checkpoint round trip");
    ms_overlap_stats o2;
    ms_world_overlap_get(w2, &o2);
    assert_true(o2.max_particle == rec.max_particle && o2.max_wall == rec.max_wall && o2.warned && o2.step == rec.step &&
                o2.time == rec.time && o2.overlap == rec.overlap && o2.id[0] == 3 && o2.id[1] == 8 &&
                o2.material[0] == 0 && o2.material[1] == 0 && o2.wall == -1);
    // a world without the columns reads the same file (it skips them) and continues
    ms_world* w3 = make_world();
    assert_int_equal(ms_world_load(w3, path), MS_OK);
    assert_int_equal(w3->p.n, w->p.n);
    assert_int_equal(ms_world_step(w3, 1), MS_OK);
    // a file without extra columns is version 5 too (docs/architecture.md "Checkpoints")
    assert_int_equal(ms_world_save(w3, path), MS_OK);
    fp = fopen(path, "rb");
    assert_int_equal(fread(head, 1, 16, fp), 16);
    fclose(fp);
    memcpy(&version, head + 8, 4);
    assert_int_equal(version, 5);
    // the same state as version 4 and as version 3 files: both load, with a fresh overlap record
    // (and a version-3 file with extra columns, or a version-4 one without, is refused)
    w3->overlaps = rec; // the record the old files lack
    for (uint32_t v = 3; v <= 4; v++) {
        assert_int_equal(ms_world_save(w3, path), MS_OK);
        downgrade(path, v);
        ms_world* w4 = make_world();
        assert_int_equal(ms_world_load(w4, path), v == 3 ? MS_OK : MS_ERR_INPUT);
        if (v == 3) {
            assert_int_equal(w4->p.n, w3->p.n);
            assert_true(memcmp(w4->p.x, w3->p.x, sizeof(double) * 3 * w3->p.n) == 0);
            ms_overlap_stats o4;
            ms_world_overlap_get(w4, &o4);
            assert_true(o4.max_particle == 0.0 && o4.max_wall == 0.0 && !o4.warned);
        }
        ms_world_destroy(&w4);
    }
    assert_int_equal(ms_world_save(w, path), MS_OK); // with the extra columns: version 4
    downgrade(path, 4);
    ms_world* w5 = make_world();
    int kt5 = -1, kv5 = -1;
    assert_int_equal(dem_column_add(w5, &TAG, &kt5), MS_OK);
    assert_int_equal(dem_column_add(w5, &VEC, &kv5), MS_OK);
    assert_int_equal(ms_world_load(w5, path), MS_OK);
    check(w5, kt5, kv5, "after a version-4 file");
    ms_world_destroy(&w5);
    // a column that is never saved starts at zero after a load, whatever the world held before
    int ks = -1;
    assert_int_equal(dem_column_add(w2, &SCRATCH, &ks), MS_OK);
    double* sc = dem_col(&w2->p, ks);
    for (size_t i = 0; i < w2->p.n; i++) sc[i] = 7.0;
    assert_int_equal(ms_world_save(w2, path), MS_OK);
    assert_int_equal(ms_world_load(w2, path), MS_OK);
    sc = dem_col(&w2->p, ks);
    size_t nonzero = 0;
    for (size_t i = 0; i < w2->p.n; i++) nonzero += sc[i] != 0.0;
    assert_int_equal(nonzero, 0);
    check(w2, kt2, kv2, "after loading into the same world");
    unlink(path);
    ms_world_destroy(&w3);
    ms_world_destroy(&w2);
    ms_world_destroy(&w);
    gsl_rng_free(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_columns_survive)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
