ms_add_test(test_two_sphere SOURCES tests/unit/test_two_sphere.c OBJECTS ms_exact ms_two_sphere)
ms_add_test(test_multipole SOURCES tests/unit/test_multipole.c OBJECTS ms_exact ms_two_sphere)
ms_add_test(test_cluster SOURCES tests/unit/test_cluster.c OBJECTS ms_exact ms_two_sphere)
