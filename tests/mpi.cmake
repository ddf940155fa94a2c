# Distributed-run tests (label mpi): tests/mpi/mpi.sh runs tests/mpi/test_mpi.c under
# mpirun --oversubscribe with 1, 2 and 4 ranks and compares the results.
if(NOT MS_MPI OR NOT MPIEXEC_EXECUTABLE)
  return()
endif()
add_executable(test_mpi tests/mpi/test_mpi.c)
target_link_libraries(test_mpi PRIVATE magsep_verify magsep)
target_include_directories(test_mpi PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
find_program(MS_BASH_MPI bash)
foreach(t traj dipole columns checkpoint cli restart fluid fluid3d fem placement localmap faults sample determinism)
  add_test(NAME mpi_${t} COMMAND ${MS_BASH_MPI} ${PROJECT_SOURCE_DIR}/tests/mpi/mpi.sh ${t}
           WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  set_tests_properties(mpi_${t} PROPERTIES LABELS mpi TIMEOUT 600 RUN_SERIAL TRUE
    ENVIRONMENT "MS_SOURCE_DIR=${PROJECT_SOURCE_DIR};MS_BINARY_DIR=${PROJECT_BINARY_DIR};TEST_MPI=$<TARGET_FILE:test_mpi>;MPIEXEC=${MPIEXEC_EXECUTABLE};MAGSEP=$<TARGET_FILE:magsep_cli>")
endforeach()
