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
