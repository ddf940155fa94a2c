cmake_minimum_required(VERSION 3.22)
project(magsep VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MS_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(MS_OPENMP "Use OpenMP" ON)
option(MS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MS_VALIDATE "Heavy invariant checks" OFF)
option(MS_WARNINGS_AS_ERRORS "Treat warnings as errors" OFF)
option(MS_DISABLE_SIMD "Build without the AVX2 instantiations of the pair kernels (src/core/simd.h)" OFF)

find_package(PkgConfig REQUIRED)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)
# summary.json read back by magsep report and magsep sweep (app/json_read.c)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
find_library(MATH_LIB m)

# Common compile settings for every target of the project. No -ffast-math anywhere:
# -ffp-contract=off keeps results identical whether or not the compiler fuses multiply-adds.
add_library(ms_flags INTERFACE)
target_compile_options(ms_flags INTERFACE -Wall -Wextra -Wshadow -Wno-unused-parameter
  -ffp-contract=off -fno-math-errno)
target_compile_definitions(ms_flags INTERFACE _GNU_SOURCE)
if(MS_WARNINGS_AS_ERRORS)
  target_compile_options(ms_flags INTERFACE -Werror)
endif()
if(MS_VALIDATE)
  target_compile_definitions(ms_flags INTERFACE MS_VALIDATE=1)
endif()
if(MS_DISABLE_SIMD)
  target_compile_definitions(ms_flags INTERFACE MS_DISABLE_SIMD=1)
endif()
if(MS_SANITIZE)
  target_compile_options(ms_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(ms_flags INTERFACE -fsanitize=address,undefined)
endif()
if(NOT MS_OPENMP)
  target_compile_options(ms_flags INTERFACE -Wno-unknown-pragmas)
endif()
if(MS_OPENMP)
  find_package(OpenMP REQUIRED COMPONENTS C)
  target_link_libraries(ms_flags INTERFACE OpenMP::OpenMP_C)
  target_compile_definitions(ms_flags INTERFACE MS_HAVE_OPENMP=1)
endif()
# Everything sees the API (include/); each module sees its own src/ folders (src/sources.cmake),
# the tests all of src/ (tests/tests.cmake).
target_include_directories(ms_flags INTERFACE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(ms_flags INTERFACE PkgConfig::YAML PkgConfig::GSL ${MATH_LIB})

# Modules: one object library each, so that a module's tests can be built on their own.
include(src/sources.cmake)
include(src/parallel/parallel.cmake)

add_library(magsep STATIC ${MS_ALL_OBJECTS})
target_link_libraries(magsep PUBLIC ms_flags)
# the verification library (src/sources.cmake): reference problems and benchmarks, on top of magsep
add_library(magsep_verify STATIC ${MS_VERIFY_OBJECTS})
target_link_libraries(magsep_verify PUBLIC magsep)

add_executable(magsep_cli app/main.c app/commands.c app/validate_magnetic.c app/validate_nearfield.c app/validate_cluster.c app/validate_fluid.c app/fem_commands.c app/validate_capture.c app/validate_rods.c app/sweep.c
  app/report.c app/gnuplot.c app/json_read.c
  app/report_drum.c app/vtp_read.c)
set_target_properties(magsep_cli PROPERTIES OUTPUT_NAME magsep RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(magsep_cli PRIVATE magsep_verify magsep PkgConfig::JANSSON)

if(MS_TESTS)
  enable_testing()
  pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
  include(tests/tests.cmake)
  include(tests/mpi.cmake)
  include(tests/cost.cmake) # after every test is declared
endif()

include(cmake/install.cmake)
