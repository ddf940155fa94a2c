# FEM magnetostatics (include/magsep/fem.h). Unit tests (label unit, seconds): coarse versions of
# the validation cases, Picard vs Newton, bad geometry, the resampled map near a wire, the case
# parser. The fine validation runs (label validate) go through the CLI functions of
# app/fem_commands.c (the same functions as `magsep validate fem`), driven by test_fem_cli.
ms_add_test(test_fem SOURCES tests/unit/test_fem.c TIMEOUT 600)
ms_add_test(test_fem_case SOURCES tests/unit/test_fem_case.c)
ms_add_test(test_fem_magnet SOURCES tests/unit/test_fem_magnet.c)
ms_add_test(test_fem_polygon SOURCES tests/unit/test_fem_polygon.c) # polygon bodies vs closed forms
add_executable(test_fem_cli tests/unit/test_fem_cli.c app/fem_commands.c)
target_link_libraries(test_fem_cli PRIVATE magsep_verify magsep)
target_include_directories(test_fem_cli PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
ms_keep_modules(test_fem_cli)
if(NOT MS_HAVE_FEM)
  return() # the solver is not built: the CLI runs would only report MS_ERR_UNSUPPORTED
endif()
foreach(c sphere cylinder two-sphere)
  add_test(NAME validate_fem_${c} COMMAND test_fem_cli validate --case ${c}
           WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  set_tests_properties(validate_fem_${c} PROPERTIES LABELS validate TIMEOUT 1800
    ENVIRONMENT "OMP_WAIT_POLICY=passive")
endforeach()
add_test(NAME fem_cli_quick COMMAND test_fem_cli validate --case cylinder --quick --csv
         WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
set_tests_properties(fem_cli_quick PROPERTIES LABELS unit TIMEOUT 300)
if(MS_SANITIZE)
  # OpenMPI (under PETSc) and gmsh leave allocations behind at exit: suppressed (tests/tests.cmake);
  # with the fast unwinder the leak checks cost little, so every FEM test has them
  foreach(t fem_cli_quick test_fem)
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT ${MS_PETSC_ASAN_ENV})
  endforeach()
endif()
# Current sources: 2D conductors (vector potential), 3D coils (Biot-Savart + reduced potential)
ms_add_test(test_fem_coil SOURCES tests/unit/test_fem_coil.c TIMEOUT 300)
add_test(NAME validate_fem_coil COMMAND test_fem_coil)
set_tests_properties(validate_fem_coil PROPERTIES LABELS validate TIMEOUT 1800 ENVIRONMENT MS_COIL_VALIDATE=1)
# 3-D magnet block against the closed-form charge sheets on a fine mesh (test_fem_magnet's
# test_block_3d; the unit run is its coarse smoke version)
add_test(NAME validate_fem_magnet_3d COMMAND test_fem_magnet)
set_tests_properties(validate_fem_magnet_3d PROPERTIES LABELS validate TIMEOUT 3600
  ENVIRONMENT "MS_MAGNET3D_VALIDATE=1;MS_TEST_FILTER=test_block_3d")
if(MS_SANITIZE)
  # PETSc/OpenMPI and gmsh leave allocations behind at exit: suppressed, leaks checked (as test_fem)
  foreach(t test_fem_magnet test_fem_coil test_fem_polygon)
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT ${MS_PETSC_ASAN_ENV})
  endforeach()
endif()
