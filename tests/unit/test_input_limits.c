// Refused input (docs/reliability.md): limits on what the readers of case files and field maps
// accept, each refused with a message that names the file.
// - a 3-D field map whose distinct coordinate values make a 2^21 x 2^21 x 2^22 grid: the
//   product wraps size_t to 0, and the reader wrote past a 1-byte buffer (issue 17);
// - special files (/dev/zero, a FIFO) as case files and maps: read until memory ran out;
// - a case file over the size limit (a sparse file: nothing is written or read);
// - YAML nested 100 000 deep: 32 s in libyaml before the limit; now refused at depth 65.
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "field/field.h" // the map reader (ms_field_map_load)
#include "magsep/magsep.h"
#include "test_util.h"

static char* tmp_path(const char* name)
{
    static char buf[8][4200];
    static int k;
    const char* dir = getenv("MS_BINARY_DIR");
    char* b = buf[k++ % 8];
    snprintf(b, sizeof buf[0], "%s/limits-%ld-%s", dir ? dir : ".", (long)getpid(), name);
    return b;
}

static void expect_msg(const char* what, const char* want)
{
    if (!strstr(ms_last_error(), want)) fail_msg("%s: message '%s' lacks '%s'", what, ms_last_error(), want);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

// The smallest map whose grid wraps: 2^22 lines, line i at (i mod 2^21, i mod 2^21, i), so that
// x and y take 2^21 distinct values and z 2^22, all on a uniform lattice of spacing 1 m.
static void test_map_grid_overflow(void** state)
{
    (void)state;
    const char* path = tmp_path("wrap.csv");
    FILE* fp = fopen(path, "w");
    assert_non_null(fp);
    fputs("x,y,z,Hx,Hy,Hz\n", fp);
    const unsigned long nx = 1ul << 21, nz = 1ul << 22;
    for (unsigned long i = 0; i < nz; i++) fprintf(fp, "%lu,%lu,%lu,0,0,0\n", i % nx, i % nx, i);
    assert_int_equal(fclose(fp), 0);
    ms_fieldmap_def d = ms_fieldmap_def_default();
    d.path = path;
    ms_field* m = (ms_field*)1;
    ms_status st = ms_field_map_load(&d, &m);
    printf("  %s\n", ms_last_error());
    remove(path);
    assert_int_equal(st, MS_ERR_INPUT);
    assert_null(m);
    expect_msg("wrapping grid", "wrap.csv: the distinct coordinate values make a 2097152 x 2097152 x 4194304 grid");
    expect_msg("wrapping grid", "4194304 data lines");
}

// A grid far larger than the file (no wrap): refused before its allocation.
static void test_map_grid_too_sparse(void** state)
{
    (void)state;
    const char* path = tmp_path("sparse.csv");
    FILE* fp = fopen(path, "w");
    assert_non_null(fp);
    fputs("x,y,z,Hx,Hy,Hz\n", fp);
    for (unsigned long i = 0; i < 4000; i++) fprintf(fp, "%lu,%lu,%lu,0,0,0\n", i, i, i);
    assert_int_equal(fclose(fp), 0);
    ms_fieldmap_def d = ms_fieldmap_def_default();
    d.path = path;
    ms_field* m = NULL;
    ms_status st = ms_field_map_load(&d, &m);
    printf("  %s\n", ms_last_error());
    remove(path);
    assert_int_equal(st, MS_ERR_INPUT);
    expect_msg("sparse grid", "4000 x 4000 x 4000 grid of 64000000000 points, but the file has 4000 data lines");
}

static void test_special_files(void** state)
{
    (void)state;
    ms_fieldmap_def d = ms_fieldmap_def_default();
    d.path = "/dev/zero";
    ms_field* m = NULL;
    assert_int_equal(ms_field_map_load(&d, &m), MS_ERR_IO);
    expect_msg("map /dev/zero", "/dev/zero: is a character device (like /dev/zero), not a regular file");
    ms_case* c = NULL;
    assert_int_not_equal(ms_case_load("/dev/zero", NULL, &c), MS_OK);
    assert_null(c);
    expect_msg("case /dev/zero", "/dev/zero: is a character device");
    const char* fifo = tmp_path("fifo.yaml");
    assert_int_equal(mkfifo(fifo, 0600), 0);
    ms_status st = ms_case_load(fifo, NULL, &c); // must not block: no writer ever opens it
    remove(fifo);
    assert_int_not_equal(st, MS_OK);
    expect_msg("case FIFO", "fifo.yaml: is a pipe (FIFO), not a regular file");
}

static void test_case_size_limit(void** state)
{
    (void)state;
    const char* path = tmp_path("huge.yaml");
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    assert_true(fd >= 0);
    assert_int_equal(ftruncate(fd, (off_t)65 << 20), 0); // sparse: 65 MiB of nothing
    close(fd);
    ms_case* c = NULL;
    ms_status st = ms_case_load(path, NULL, &c);
    remove(path);
    assert_int_not_equal(st, MS_OK);
    expect_msg("65 MiB case", "huge.yaml: the file is 65 MiB, larger than the limit of 64 MiB");
}

static void test_deep_nesting(void** state)
{
    (void)state;
    enum { DEPTH = 100000 };
    char* text = malloc(2 * DEPTH + 64);
    assert_non_null(text);
    // flow lists 100 000 deep, and block mappings 65 deep (the first level over the limit)
    char* p = text + sprintf(text, "name: deep\nx: ");
    for (int i = 0; i < DEPTH; i++) *p++ = '[';
    for (int i = 0; i < DEPTH; i++) *p++ = ']';
    *p++ = '\n';
    *p = '\0';
    ms_case* c = NULL;
    double t0 = now();
    ms_status st = ms_case_load_string("deep.yaml", text, NULL, &c);
    double dt = now() - t0;
    printf("  %s (%.3f s)\n", ms_last_error(), dt);
    assert_int_equal(st, MS_ERR_INPUT);
    expect_msg("flow nesting", "deep.yaml:2:67: lists and mappings nested more than 64 deep (allowed: at most 64 levels)");
    p = text;
    for (int i = 0; i < 65; i++) p += sprintf(p, "%*sk%d:\n", i, "", i);
    sprintf(p, "%*sv: 1\n", 65, "");
    st = ms_case_load_string("block.yaml", text, NULL, &c);
    printf("  %s\n", ms_last_error());
    assert_int_equal(st, MS_ERR_INPUT);
    expect_msg("block nesting", "block.yaml:65:65: lists and mappings nested more than 64 deep");
    free(text);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_map_grid_overflow), cmocka_unit_test(test_map_grid_too_sparse),
        cmocka_unit_test(test_special_files),     cmocka_unit_test(test_case_size_limit),
        cmocka_unit_test(test_deep_nesting),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
