# Fluid module: analytic flows, Navier-Stokes on a MAC grid (PETSc pressure solver), immersed
# solids, output (include/magsep/fluid.h, docs/fluid.md). PETSc is optional: without it the
# module still builds (analytic flows, coupling) and the Navier-Stokes solver reports
# MS_ERR_UNSUPPORTED. PETSc's pkg-config file lacks the MPI flags: MPI::MPI_C is linked too.
option(MS_PETSC "Use PETSc for the Navier-Stokes pressure solver (if found)" ON)
set(MS_HAVE_PETSC OFF)
if(MS_PETSC)
  if(NOT DEFINED ENV{PKG_CONFIG_PATH} OR NOT "$ENV{PKG_CONFIG_PATH}" MATCHES "petsc")
    set(ENV{PKG_CONFIG_PATH} "$ENV{PKG_CONFIG_PATH}:/usr/lib/petsc/lib/pkgconfig")
  endif()
  pkg_check_modules(PETSC QUIET IMPORTED_TARGET PETSc)
  if(PETSC_FOUND)
    find_package(MPI COMPONENTS C QUIET)
    if(MPI_C_FOUND)
      set(MS_HAVE_PETSC ON)
    else()
      message(STATUS "magsep: PETSc found but not MPI: the Navier-Stokes solver is disabled")
    endif()
  else()
    message(STATUS "magsep: PETSc not found (petsc-dev): the Navier-Stokes solver is disabled")
  endif()
endif()

ms_module(ms_fluid src/fluid/grid.c src/fluid/bc.c src/fluid/poisson.c src/fluid/projection.c
  src/fluid/ibm.c src/fluid/analytic.c src/fluid/pulsation.c src/fluid/turbulence.c src/fluid/fluid.c src/fluid/output.c
  src/fluid/names.c src/fluid/slab.c)
if(MS_HAVE_PETSC)
  message(STATUS "magsep: Navier-Stokes solver with PETSc ${PETSC_VERSION}")
  target_compile_definitions(ms_fluid PRIVATE MS_HAVE_PETSC=1)
  # headers only (PETSc's pkg-config cflags carry -D_FORTIFY_SOURCE=2, which warns at -O0)
  target_include_directories(ms_fluid SYSTEM PRIVATE ${PETSC_INCLUDE_DIRS} ${MPI_C_INCLUDE_DIRS})
  # object libraries do not carry their link dependencies into libmagsep.a: everything that
  # links the library (the CLI, the tests) gets PETSc and MPI through ms_flags, link only
  target_link_libraries(ms_flags INTERFACE ${PETSC_LINK_LIBRARIES} $<LINK_ONLY:MPI::MPI_C>)
  # the one PETSc initialisation shared with the FEM solver
  ms_module(ms_petsc src/core/petsc_init.c)
  target_include_directories(ms_petsc SYSTEM PRIVATE ${PETSC_INCLUDE_DIRS} ${MPI_C_INCLUDE_DIRS})
endif()
# The case-file reader of the fluid: section (called by src/case/case.c).
ms_module(ms_case_fluid src/case/case_fluid.c src/case/case_pulse.c)
