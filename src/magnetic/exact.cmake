# The exact two-sphere series and the dense solve (module ms_two_sphere) are part of libmagsep: the
# near-field correction of the DEM path (src/magnetic/nearfield.c) builds its tables from them; the
# rest (ms_exact) is the verification library's.
ms_module(ms_two_sphere src/magnetic/two_sphere.c src/magnetic/two_sphere_unequal.c src/magnetic/dense.c)
ms_module(ms_exact src/magnetic/multipole.c src/magnetic/cluster.c src/magnetic/pair_model.c src/magnetic/pair_multi.c)
# LAPACK (Debian: OpenBLAS's) for the dense solves of the multipole references; GSL's LU otherwise.
find_package(LAPACK QUIET)
if(LAPACK_FOUND)
  target_compile_definitions(ms_two_sphere PRIVATE MS_HAVE_LAPACK=1) # dense.h: the same layout in both
  target_compile_definitions(ms_exact PRIVATE MS_HAVE_LAPACK=1)
  target_link_libraries(ms_flags INTERFACE LAPACK::LAPACK)
endif()
