# Scheduling hints for ctest -j (make test): ctest starts the tests in descending COST, and a fresh
# clone has no timings of its own (Testing/Temporary/CTestCostData.txt), so without these it
# starts them in the order they are declared and a long test declared late is the tail of the run.
# The values are seconds of `make test` on the 2-core CI machine at 3469030 (docs/reliability.md,
# "Test tiers and their time"); in the sanitizer tree scaled by the processor-time ratios of -O1
# and of the fast unwinder measured on the development machine. Only their order matters. Once a
# tree has run its tests, ctest's own timings take over.
if(MS_SANITIZE)
  set(ms_costs test_fem 30 test_fem_magnet 24 fuzz_mutate 22 test_fem_coil 15 test_checkpoint 12
    test_fluid_ns 12 test_input_limits 10 test_cluster 10 test_nearfield 8 test_mesh 6 test_rod_array_fem 6
    fem_cli_quick 5 test_fluid_tg 4 test_simd_paths 4 test_fem_polygon 4)
else()
  set(ms_costs cli_checkpoint 49 cli_help 23 cli_bad_cases_0 22 cli_bad_cases_1 19 cli_bad_cases_2 19
    cli_bad_cases_3 19 mpi_fluid 19 mpi_faults 17 test_fem_magnet 15 mpi_traj 15 cli_vtk_files 14 test_fem 13
    cli_nearfield_dem 13 test_nearfield 12 mpi_localmap 12 test_cluster 11 cli_determinism 11 test_fluid_ns 10
    python_install 9 mpi_dipole 9 mpi_cli 9 cli_report 9 cli_cylinder_ghost 9 test_checkpoint 8 cli_sweep 8
    cli_products 8 cli_inject 8 test_fem_coil 7 cli_rods 7 cli_restart_drag 7 cli_nearfield_cluster 7)
endif()
while(ms_costs)
  list(POP_FRONT ms_costs t c)
  if(TEST ${t})
    set_tests_properties(${t} PROPERTIES COST ${c})
  endif()
endwhile()
