# Each module fragment defines an OBJECT library and appends $<TARGET_OBJECTS:...> to MS_ALL_OBJECTS.
#
# API boundaries (docs/architecture.md, "Public and internal headers"): every target sees
# include/ (the public API and the documented internal API, include/magsep/internal/) through
# ms_flags, and, privately, only the src/ folders it may read: the folders of its own sources and
# those listed with ms_module_reads() below. Each target gets a folder of its own,
# build/private/<target>/, holding one link per readable src/ folder, so that "dem/world.h"
# resolves in the modules that may read the DEM's internals and fails to compile elsewhere.
# Objects are compiled with hidden visibility: only the functions marked MS_API are exported
# (test ms_exports checks that each is declared under include/magsep/).
set(MS_ALL_OBJECTS "")
# ms_module_reads(TARGET folder...): TARGET may include the private headers of src/<folder>/.
# May come before or after the ms_module() call that creates TARGET.
function(ms_module_reads name)
  set_property(GLOBAL APPEND PROPERTY MS_READS_${name} ${ARGN})
  if(TARGET ${name})
    ms_module_links_(${name} ${ARGN})
  endif()
endfunction()
function(ms_module_links_ name)
  foreach(m ${ARGN})
    if(NOT IS_DIRECTORY ${PROJECT_SOURCE_DIR}/src/${m})
      message(FATAL_ERROR "ms_module_reads(${name}): no folder src/${m}")
    endif()
    if(NOT EXISTS ${PROJECT_BINARY_DIR}/private/${name}/${m})
      file(CREATE_LINK ${PROJECT_SOURCE_DIR}/src/${m} ${PROJECT_BINARY_DIR}/private/${name}/${m} SYMBOLIC)
    endif()
  endforeach()
endfunction()
macro(ms_module name)
  add_library(${name} OBJECT ${ARGN})
  target_link_libraries(${name} PUBLIC ms_flags)
  set_target_properties(${name} PROPERTIES C_VISIBILITY_PRESET hidden)
  file(REMOVE_RECURSE ${PROJECT_BINARY_DIR}/private/${name})
  file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/private/${name})
  target_include_directories(${name} PRIVATE ${PROJECT_BINARY_DIR}/private/${name})
  foreach(ms_src_ ${ARGN})
    if(ms_src_ MATCHES "^src/([^/]+)/")
      ms_module_links_(${name} ${CMAKE_MATCH_1})
    endif()
  endforeach()
  get_property(ms_reads_ GLOBAL PROPERTY MS_READS_${name})
  ms_module_links_(${name} ${ms_reads_})
  list(APPEND MS_ALL_OBJECTS $<TARGET_OBJECTS:${name}>)
endmacro()

# The other modules' private headers each module reads (beyond its own folder): the layers below
# it only (docs/architecture.md, "Modules and dependencies"). dem/world.h reads core and shape,
# fluid/fluid_internal.h shape, magnetic/magnetic_internal.h dem and field.
ms_module_reads(ms_dem core shape)
ms_module_reads(ms_fluid core shape)
ms_module_reads(ms_fem core)
ms_module_reads(ms_magnetic core shape dem field)
ms_module_reads(ms_parallel core shape dem field)
ms_module_reads(ms_coupling core shape dem fluid)
ms_module_reads(ms_analysis shape)
ms_module_reads(ms_run_analysis core shape dem analysis format)
ms_module_reads(ms_products core shape dem)
ms_module_reads(ms_case_fem field format)
ms_module_reads(ms_case_fluid format)
ms_module_reads(ms_case_magnetic field format)
ms_module_reads(ms_io core shape dem field format analysis)

ms_module(ms_core src/core/core.c src/core/fileio.c src/core/textbuf.c src/core/simd.c)
foreach(frag src/shape/shape.cmake src/format/cfg.cmake src/format/vtk.cmake src/magnetic/exact.cmake src/field/field.cmake
             src/dem/dem.cmake src/verify/verify.cmake src/run/run.cmake src/magnetic/magnetic.cmake
             src/fluid/fluid.cmake src/coupling/coupling.cmake src/field/fem.cmake
             src/analysis/analysis.cmake)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${frag})
    include(${PROJECT_SOURCE_DIR}/${frag})
  endif()
endforeach()


# The verification library libmagsep_verify (include/magsep/verify.h, two_sphere.h, multipole.h, cluster.h;
# docs/architecture.md "The verification library"): reference problems, closed forms and
# benchmarks, built on libmagsep; libmagsep never calls into it (test ms_core_independent).
ms_module(ms_verify_magnetic src/magnetic/bench.c)
ms_module(ms_verify_fluid src/fluid/validate.c)
ms_module_reads(ms_verify_magnetic core shape dem field)
ms_module_reads(ms_verify_fluid core shape)
set(MS_VERIFY_OBJECTS "")
foreach(m ms_verify ms_exact ms_verify_magnetic ms_verify_fluid)
  list(REMOVE_ITEM MS_ALL_OBJECTS $<TARGET_OBJECTS:${m}>)
  list(APPEND MS_VERIFY_OBJECTS $<TARGET_OBJECTS:${m}>)
endforeach()
