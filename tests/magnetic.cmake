# Magnetic module: closed forms, convergence control, periodic images, determinism (unit);
# chain formation in a uniform field (validate: a few seconds in Release, long in Debug).
ms_add_test(test_magnetic SOURCES tests/unit/test_magnetic.c)
ms_add_test(test_magnetic_chains SOURCES tests/verify/test_magnetic_chains.c LABELS "validate" TIMEOUT 1200)
ms_add_test(test_magnetic_case SOURCES tests/unit/test_magnetic_case.c)
ms_add_test(test_magnet_case SOURCES tests/unit/test_magnet_case.c)
ms_add_test(test_mag_pairs SOURCES tests/unit/test_mag_pairs.c)
# the vector kernels (AVX2) against the default-target / plain loops, bitwise (src/core/simd.h)
ms_add_test(test_simd_paths SOURCES tests/unit/test_simd_paths.c)
# the AVX2 rows of the magnetic pair sweeps against the scalar rows, bitwise (src/magnetic/pairs.c)
ms_add_test(test_mag_simd SOURCES tests/unit/test_mag_simd.c)
# the near-field correction (about 9 s of CPU; the timeout leaves room for a loaded machine)
ms_add_test(test_nearfield SOURCES tests/unit/test_nearfield.c TIMEOUT 600)
# the near-field correction of unequal pairs: the exact unequal series, the DEM path against it
ms_add_test(test_nearfield_unequal SOURCES tests/unit/test_nearfield_unequal.c TIMEOUT 600)
# its table between the nodes against the series (validate: ~2-5 s)
ms_add_test(test_nearfield_unequal_table SOURCES tests/unit/test_nearfield_unequal.c ARGS table LABELS "validate" TIMEOUT 600)
