// The pressure solve's direct path (poisson.c, docs/fluid.md "Pressure solver") and the one
// BLAS thread (src/core/petsc_init.c, docs/parallel.md "The BLAS library's threads").
//
// - direct_path: a 2-D channel with an inlet and an outlet (a regular operator) takes the sparse
//   LU: CG stops after one iteration, and the velocity after the projection is discretely
//   divergence-free to round-off (the divergence of u^(n+1) is div u* - (dt/rho) L phi, zero for
//   the exact phi; the iterative solve leaves its tolerance, 1e-8 of the right-hand side);
// - direct_choice: grids without an outlet (singular), 3-D grids and 2-D grids above
//   FL_DIRECT_MAX_CELLS keep the algebraic multigrid;
// - direct_equals_amg: the same steps with BoomerAMG at a tolerance of 1e-13 (fluid.petsc_options)
//   give the same velocities to 1e-9 of the inlet speed: two independent solves of one discrete
//   problem (this test sets PETSc options for the rest of the process, so it runs last);
// - blas_one_thread: after PETSc's initialisation OpenBLAS (if it is the BLAS) runs on one thread.
#include <dlfcn.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fluid/fluid_internal.h"
#include "magsep/fluid.h"
#include "test_util.h"

#define NEED_SOLVER()                                                                   \
    do {                                                                                \
        if (!ms_fluid_have_solver()) { print_message("no PETSc in this build\n"); skip(); } \
    } while (0)

static const double U = 0.05; // inlet speed, m/s

// A 2-D channel, 4 mm x 2 mm of water, no-slip walls at y = 0 and y = H, inlet at x = 0.
static ms_fluid_def channel(int nx, int ny)
{
    ms_fluid_def d = ms_fluid_def_default();
    d.solver = MS_FLUID_NAVIER_STOKES;
    d.density = 1000.0;
    d.viscosity = 1e-3;
    d.hi[0] = 4e-3; d.hi[1] = 2e-3; d.hi[2] = 1e-4;
    d.cells[0] = nx; d.cells[1] = ny; d.cells[2] = 1;
    d.periodic[2] = true;
    d.bc[MS_FACE_XMIN].type = MS_BC_INLET;
    d.bc[MS_FACE_XMIN].velocity[0] = U;
    d.bc[MS_FACE_XMAX].type = MS_BC_OUTLET;
    return d;
}

static ms_fluid* make(const ms_fluid_def* d)
{
    ms_status st;
    ms_fluid* f = ms_fluid_create(d, &st);
    if (!f) fail_msg("ms_fluid_create: %s", ms_last_error());
    return f;
}

// 20 steps of dt = 0.2 ms from rest (Courant number 0.16) (the flow develops: every step has a pressure correction).
static void steps(ms_fluid* f, int* its_max, double* div_max)
{
    *its_max = 0;
    *div_max = 0;
    for (int s = 0; s < 20; s++) {
        if (ms_fluid_step(f, 2e-4) != MS_OK) fail_msg("ms_fluid_step: %s", ms_last_error());
        ms_fluid_stats st;
        ms_fluid_stats_get(f, &st);
        if (st.pressure_iterations > *its_max) *its_max = st.pressure_iterations;
        if (st.max_divergence > *div_max) *div_max = st.max_divergence;
    }
}

static void test_direct_path(void** state)
{
    (void)state;
    NEED_SOLVER();
    ms_fluid_def d = channel(64, 32);
    ms_fluid* f = make(&d);
    assert_true(fl_poisson_direct(f, 1));
    int its;
    double dv;
    steps(f, &its, &dv);
    const double scale = U / (d.hi[0] / d.cells[0]); // |div u| of a velocity error of U over a cell
    print_message("direct pressure solve, 64 x 32 channel: at most %d CG iteration(s), max |div u| %.2e (U/h = %.2e)\n", its, dv,
                  scale);
    assert_int_equal(its, 1);
    assert_true(dv < 1e-13 * scale); // measured 7e-15 (AMG at its tolerance 1e-8: 4e-11)
    ms_fluid_destroy(&f);
}

static void test_direct_choice(void** state)
{
    (void)state;
    NEED_SOLVER();
    ms_fluid_def d = channel(16, 8); // no outlet: constants are a null space
    d.bc[MS_FACE_XMIN].type = MS_BC_WALL;
    d.bc[MS_FACE_XMAX].type = MS_BC_WALL;
    ms_fluid* f = make(&d);
    assert_false(fl_poisson_direct(f, 1));
    ms_fluid_destroy(&f);
    d = channel(16, 8); // 3-D
    d.cells[2] = 4;
    f = make(&d);
    assert_false(fl_poisson_direct(f, 1));
    ms_fluid_destroy(&f);
    d = channel(16, 8); // 2-D with an outlet: direct on one rank, not on several
    f = make(&d);
    assert_true(fl_poisson_direct(f, 1));
    assert_false(fl_poisson_direct(f, 2));
    ms_fluid_destroy(&f);
    d = channel(257, 256); // above FL_DIRECT_MAX_CELLS
    assert_true(257 * 256 > FL_DIRECT_MAX_CELLS);
    f = make(&d);
    assert_false(fl_poisson_direct(f, 1));
    ms_fluid_destroy(&f);
}

static void test_direct_equals_amg(void** state)
{
    (void)state;
    NEED_SOLVER();
    ms_fluid_def d = channel(64, 32);
    ms_fluid* a = make(&d);
    int its;
    double dv;
    steps(a, &its, &dv);
    snprintf(d.petsc_options, sizeof d.petsc_options, "-ms_p_pc_type hypre -ms_p_pc_hypre_type boomeramg");
    d.pressure_tol = 1e-13;
    ms_fluid* b = make(&d);
    int its_b;
    double dv_b;
    steps(b, &its_b, &dv_b);
    double emax = 0;
    for (int j = 0; j < 40; j++)
        for (int i = 0; i < 40; i++) {
            double x[3] = {(i + 0.37) * 1e-4, (j + 0.61) * 5e-5, 5e-5}, ua[3], ub[3];
            ms_fluid_velocity(a, x, ua);
            ms_fluid_velocity(b, x, ub);
            for (int c = 0; c < 2; c++) emax = fmax(emax, fabs(ua[c] - ub[c]));
        }
    print_message("direct against BoomerAMG at 1e-13: max |u difference| %.2e of U (AMG: %d iterations in the last step)\n", emax / U, its_b);
    assert_true(its_b > 1); // the options did switch the solver
    assert_true(emax < 1e-9 * U);
    ms_fluid_destroy(&a);
    ms_fluid_destroy(&b);
}

static void test_blas_one_thread(void** state)
{
    (void)state;
    NEED_SOLVER();
    ms_fluid_def d = channel(8, 4);
    ms_fluid* f = make(&d); // initialises PETSc
    int (*get_threads)(void) = NULL;
    *(void**)&get_threads = dlsym(RTLD_DEFAULT, "openblas_get_num_threads");
    if (!get_threads) {
        ms_fluid_destroy(&f);
        print_message("the BLAS is not OpenBLAS: nothing to check\n");
        skip();
    }
    print_message("OpenBLAS threads after PETSc's initialisation: %d\n", get_threads());
    assert_int_equal(get_threads(), 1);
    ms_fluid_destroy(&f);
}

int main(void)
{
    // the user's OPENBLAS_NUM_THREADS is left alone (petsc_init.c): check the default
    unsetenv("OPENBLAS_NUM_THREADS");
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_blas_one_thread),
        cmocka_unit_test(test_direct_choice),
        cmocka_unit_test(test_direct_path),
        cmocka_unit_test(test_direct_equals_amg), // last: it sets PETSc options
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
