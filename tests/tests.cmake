# In a sanitizer tree every test program keeps the shared objects that its libraries dlclose
# (tests/asan_keep_modules.c), so that LeakSanitizer names OpenMPI's components in the leak
# reports and the suppressions of tests/lsan.supp match with the fast unwinder.
function(ms_keep_modules name)
  if(MS_SANITIZE)
    target_sources(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/asan_keep_modules.c)
    target_link_options(${name} PRIVATE -Wl,--export-dynamic-symbol=dlclose)
  endif()
endfunction()

# ms_add_test(NAME SOURCES a.c b.c [OBJECTS objlib...] [LABELS l...] [ARGS ...])
# A test executable links cmocka and either the given module object libraries (plus ms_core)
# or, with no OBJECTS, the whole static library and the verification library.
function(ms_add_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;OBJECTS;LABELS;ARGS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  # tests reach the modules' internals
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
  if(T_OBJECTS)
    set(objs "")
    foreach(o ms_core ${T_OBJECTS})
      list(APPEND objs $<TARGET_OBJECTS:${o}>)
    endforeach()
    target_sources(${name} PRIVATE ${objs})
    target_link_libraries(${name} PRIVATE ms_flags PkgConfig::CMOCKA)
  else()
    target_link_libraries(${name} PRIVATE magsep_verify magsep PkgConfig::CMOCKA)
  endif()
  ms_keep_modules(${name})
  add_test(NAME ${name} COMMAND ${name} ${T_ARGS} WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  # OMP_WAIT_POLICY=passive as `magsep` sets it (app/main.c): the loops of a few hundred particles
  # run on the team (numerics.parallel_min_particles 256), and libgomp's default spinning costs up
  # to a millisecond per loop when the partner thread has no free core (bench/README.md, "Small
  # cases on both cores"); test_energy took over 300 s instead of 3 s on the loaded machine
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
    ENVIRONMENT "MS_SOURCE_DIR=${PROJECT_SOURCE_DIR};MS_BINARY_DIR=${PROJECT_BINARY_DIR};MAGSEP=$<TARGET_FILE:magsep_cli>;OMP_WAIT_POLICY=passive")
endfunction()

# ASan build: tests that start PETSc (and so OpenMPI) check leaks with the suppressions of
# tests/lsan.supp, which name OpenMPI's components since they stay loaded (ms_keep_modules).
set(MS_PETSC_ASAN_ENV "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/lsan.supp:print_suppressions=0")

foreach(frag core cfg vtk exact field dem io cli api magnetic fluid fem capture analysis validate sweep regress security)
  if(EXISTS ${PROJECT_SOURCE_DIR}/tests/${frag}.cmake)
    include(${PROJECT_SOURCE_DIR}/tests/${frag}.cmake)
  endif()
endforeach()

# The Python package and the installed library (after cli.cmake: uses MS_BASH).
include(${PROJECT_SOURCE_DIR}/tests/python.cmake)
