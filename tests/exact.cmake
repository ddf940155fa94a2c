ms_add_test(test_two_sphere SOURCES tests/unit/test_two_sphere.c OBJECTS ms_exact)
ms_add_test(test_multipole SOURCES tests/unit/test_multipole.c OBJECTS ms_exact)
