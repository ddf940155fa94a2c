# The Python package python/magsep (docs/python.md) and the installed C library (CMake install
# rules, magsep.pc). Label: python / install.
#   python_magsep    tests/python/test_magsep.py with PYTHONPATH=python: a tiny case run and
#                    everything loaded, compared with the files read independently
#   python_install   pip install ./python into a temporary prefix (no download), the same test
#   install_c        cmake --install into a temporary prefix, a C program built with pkg-config
add_test(NAME python_magsep COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/python/test_magsep.py
         WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
set_tests_properties(python_magsep PROPERTIES LABELS python TIMEOUT 600 SKIP_RETURN_CODE 77
  ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;MS_SOURCE_DIR=${PROJECT_SOURCE_DIR};MS_BINARY_DIR=${PROJECT_BINARY_DIR};MAGSEP=$<TARGET_FILE:magsep_cli>")
foreach(t python_install:python/install install_c:install/c_api)
  string(REPLACE ":" ";" nt ${t})
  list(GET nt 0 n)
  list(GET nt 1 script)
  add_test(NAME ${n} COMMAND ${MS_BASH} ${PROJECT_SOURCE_DIR}/tests/${script}.sh WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  set_tests_properties(${n} PROPERTIES LABELS python TIMEOUT 600 SKIP_RETURN_CODE 77
    ENVIRONMENT "MS_SOURCE_DIR=${PROJECT_SOURCE_DIR};MS_BINARY_DIR=${PROJECT_BINARY_DIR};MAGSEP=$<TARGET_FILE:magsep_cli>;MS_CMAKE=${CMAKE_COMMAND}")
endforeach()
