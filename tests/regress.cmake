# Regression tier (label: regress; in the default `ctest -LE validate` run): short cases whose key
# outputs are compared with the reference values and tolerances stored in tests/regress/NAME.json
# (tests/regress/README.md). tools/regress-update.sh regenerates the values on purpose.
#   regress_settle   DEM: 300 beads poured onto a wire (tests/data/cases/settle-small.yaml)
#   regress_chains   magnetic chains in a uniform field (chains-small.yaml, cut to 50 us)
#   regress_hgms     FEM field + Navier-Stokes + DEM + dipoles (hgms-small.yaml, cut to 0.2 ms)
#   regress_capture  capture on a single wire, analytic flow and field (capture-small.yaml, 2 ms)
find_program(MS_SYS_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT MS_SYS_PYTHON)
  message(STATUS "/usr/bin/python3 not found: the regress tests are not registered")
  return()
endif()
foreach(t settle chains hgms capture)
  add_test(NAME regress_${t}
           COMMAND ${MS_SYS_PYTHON} ${PROJECT_SOURCE_DIR}/tests/regress/regress.py check ${t}
                   --magsep $<TARGET_FILE:magsep_cli> --work ${PROJECT_BINARY_DIR}/regress-work)
  set_tests_properties(regress_${t} PROPERTIES LABELS regress TIMEOUT 300)
endforeach()
if(NOT MS_HAVE_PETSC)
  set_tests_properties(regress_hgms PROPERTIES DISABLED TRUE) # the Navier-Stokes solver needs PETSc
endif()
