#include "core/petsc_init.h"

#include <dlfcn.h>
#include <petscsys.h>
#include <stdbool.h>
#include <stdlib.h>

static bool petsc_ours;

// Run-to-run determinism under MPI (docs/parallel.md "Run to run"). PETSc's default PtAP for
// MPIAIJ matrices ("nonscalable" in PETSc 3.18, MatPtAPNumeric_MPIAIJ_MPIAIJ) adds the product
// rows owned by another rank through the matrix stash, which MatAssemblyEnd sums in the order
// the messages arrive: with three or more ranks a row that two neighbours contribute to gets
// its two parts in either order, and GAMG's coarse operators differ in the last bits between
// identical runs (measured on the FEM solve: 268-270 linear iterations of the hgms-small
// field on 4 ranks, the field map different in every run; the 3-D pressure solve is GAMG
// too). "allatonce" gathers the remote rows through a star forest into fixed slots and adds
// them in row order: the same sums in every run. A -matptap_via the user gave (petsc_options)
// is left alone; one rank has no MPIAIJ products and gets no option (the sequential PtAP knows
// no "allatonce").
static void deterministic_products(void)
{
    PetscMPIInt size = 1;
    if (MPI_Comm_size(PETSC_COMM_WORLD, &size) != MPI_SUCCESS || size < 2) return;
    PetscBool set = PETSC_FALSE;
    PetscOptionsHasName(NULL, NULL, "-matptap_via", &set);
    if (!set) PetscOptionsSetValue(NULL, "-matptap_via", "allatonce");
}

// One BLAS thread (docs/parallel.md "The BLAS library's threads"). PETSc's vector operations
// call BLAS; the OpenBLAS that Debian links (libopenblas0-pthread) splits a level-1 call of more
// than 10000 entries (a dot product or an axpy of the pressure solve on a grid of 128 x 80
// cells) over as many threads as the machine has cores, whatever --threads says. That makes
// the results depend on the machine: the partial sums of a dot product are added in another
// grouping (the 1e3-particle benchmark's digest differs between OPENBLAS_NUM_THREADS=1 and 2),
// and after each call the worker spins in sched_yield on the other core for a while, which
// doubled the processor time of that benchmark on one thread and took the core that a second
// OpenMP thread needed. So, unless the user set OPENBLAS_NUM_THREADS, BLAS runs on the caller's
// thread. Looked up at run time: other BLAS libraries (reference BLAS, BLIS) have no such
// function and nothing is done.
static void blas_one_thread(void)
{
    if (getenv("OPENBLAS_NUM_THREADS")) return; // the user's choice
    void (*set_threads)(int) = NULL;
    *(void**)&set_threads = dlsym(RTLD_DEFAULT, "openblas_set_num_threads"); // (POSIX's cast of an object pointer to a function)
    if (set_threads) set_threads(1);
}

static void petsc_fini(void)
{
    if (petsc_ours) {
        PetscFinalize();
        petsc_ours = false;
    }
}

ms_status core_petsc_init(const char* who)
{
    PetscBool done = PETSC_FALSE;
    PetscInitialized(&done);
    if (!done) {
        PetscOptionsSetValue(NULL, "-no_signal_handler", NULL);
        PetscOptionsSetValue(NULL, "-options_left", "no");
        PetscErrorCode ierr = PetscInitializeNoArguments();
        if (ierr) return ms_error(MS_ERR_INTERNAL, "%s: PETSc (and MPI) could not be initialised (error %d)", who, (int)ierr);
        PetscPushErrorHandler(PetscReturnErrorHandler, NULL);
        petsc_ours = true;
        atexit(petsc_fini);
    }
    deterministic_products();
    blas_one_thread();
    return MS_OK;
}
