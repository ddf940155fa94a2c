# Magnetic module: induced moments, dipole interactions, magnetic forces (include/magsep/magnetic.h),
# and the case-file reader of the `field:` and `magnetic:` sections (src/case/case_magnetic.c).
ms_module(ms_magnetic src/magnetic/dipole.c src/magnetic/mutual.c src/magnetic/active.c src/magnetic/pairs.c src/magnetic/force.c
  src/magnetic/backend.c src/magnetic/nearfield.c src/magnetic/nearfield_unequal.c)
ms_module(ms_case_magnetic src/case/case_magnetic.c src/case/case_rods.c src/case/case_magnet.c)
