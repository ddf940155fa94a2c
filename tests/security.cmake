# Hostile input (docs/reliability.md, "Refused input" and "No code execution from data").
#   test_input_limits  map grid overflow, special files, size limit, YAML nesting depth
#   cli_inject         no payload from a case, a run folder or the command line reaches gnuplot
ms_add_test(test_input_limits SOURCES tests/unit/test_input_limits.c)
if(MS_BASH)
  add_test(NAME cli_inject COMMAND ${MS_BASH} ${PROJECT_SOURCE_DIR}/tests/cli/inject.sh
           WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  set_tests_properties(cli_inject PROPERTIES LABELS cli TIMEOUT 300
    ENVIRONMENT "MS_SOURCE_DIR=${PROJECT_SOURCE_DIR};MS_BINARY_DIR=${PROJECT_BINARY_DIR};MAGSEP=$<TARGET_FILE:magsep_cli>")
endif()
# fuzz_mutate: a short mutation campaign (tests/fuzz/mutate.py; docs/reliability.md). Under the
# sanitizers where there are some: in a sanitizer tree its own binary (labels cli;unit, so that
# the ASan tree of `make test` runs it), in a plain tree build-asan/magsep when it exists at
# configure time (label cli); otherwise the plain binary, label validate.
find_program(MS_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(MS_PYTHON3)
  set(fuzz_bin $<TARGET_FILE:magsep_cli>)
  set(fuzz_labels validate)
  if(MS_SANITIZE)
    set(fuzz_labels "cli;unit")
  elseif(EXISTS ${PROJECT_SOURCE_DIR}/build-asan/magsep)
    set(fuzz_bin ${PROJECT_SOURCE_DIR}/build-asan/magsep)
    set(fuzz_labels cli)
  endif()
  add_test(NAME fuzz_mutate COMMAND ${MS_PYTHON3} ${PROJECT_SOURCE_DIR}/tests/fuzz/mutate.py --magsep ${fuzz_bin}
           --count 60 --seconds 60 --jobs 2 --seed 1 --work ${PROJECT_BINARY_DIR}/fuzz-work)
  set_tests_properties(fuzz_mutate PROPERTIES LABELS "${fuzz_labels}" TIMEOUT 300)
endif()
