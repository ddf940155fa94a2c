// Linked into the test programs of a sanitizer tree (MS_SANITIZE; tests/tests.cmake): a dlclose
// that keeps the shared object loaded. OpenMPI (started by PETSc) dlopens its MCA components and
// closes them at MPI_Finalize; what they leave behind at exit was then allocated from a module
// that is no longer mapped, which LeakSanitizer prints as "<unknown module>" and no suppression
// of tests/lsan.supp can name. With the components still mapped, the first frame of such a stack
// names the component (mca_*.so), so the suppressions match with ASan's fast frame-pointer
// unwinder; before, the slow unwinder (fast_unwind_on_malloc=0, several times the run time) was
// needed to reach a frame in libopen-pal. The executable's definition takes precedence over the
// C library's for every library of the process (it is exported: -Wl,--export-dynamic-symbol).
int dlclose(void* handle);

int dlclose(void* handle)
{
    (void)handle;
    return 0;
}
