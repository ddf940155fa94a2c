// magsep validate two-sphere / magsep bench dipole (app/validate_magnetic.c).
// Exit codes: 0 success, 1 the check failed (or the run failed), 2 bad usage.
#ifndef MS_APP_VALIDATE_MAGNETIC_H
#define MS_APP_VALIDATE_MAGNETIC_H

/// `magsep validate two-sphere [--chi X] [--csv] [--plot FILE]`; argv[0] is the first option.
int validate_two_sphere(int argc, char** argv);

/// `magsep bench dipole [--n N] [--phi PHI] [--cutoff C] [--chi X] [--threads T] [--taper W]
/// [--model M] [--steps S] [--repeats R] [--verbose]`; argv[0] is the first option.
int bench_dipole(int argc, char** argv);

/// `magsep validate chain [--n N] [--chi X] [--csv]` (app/validate_nearfield.c).
int validate_chain(int argc, char** argv);

/// n spheres of radius 1 at (0, 0, z[i]) in a uniform field H0 = 1 along z (or x when
/// perpendicular), mu_f = 1, magsep's default interaction model with tol 1e-12 and the given
/// cut-off (diameters), one force evaluation through the DEM code path: the magnetic force along
/// z on each (Fz, may be NULL) and the moment along the field / (4 pi) (A1, may be NULL).
#include "magsep/base.h"
ms_status app_dem_line(int n, const double* z, double chi, int perpendicular, double cutoff, double* Fz, double* A1);

/// Parse the value of option opt as a number in [lo, hi]; prints the error and returns 0 if not.
int app_parse_double(const char* opt, const char* val, double lo, double hi, double* out);

/// `magsep validate wall-image [--chi X] [--mu-wall M] [--csv]` (app/validate_nearfield.c).
int validate_wall_image(int argc, char** argv);

/// One sphere of radius 1 at the origin, a plane z = h of relative permeability mu_wall (INFINITY
/// allowed) with the image term on, field H0 = 1 normal (z) or tangential (x), mu_f = 1: the
/// magnetic force along z (towards the plane) and the moment along the field / (4 pi).
ms_status app_dem_wall(double h, double chi, double mu_wall, int tangential, double* Fn, double* A1);

/// Help texts for `magsep help validate` / `magsep help bench` (one entry each).
extern const char* const VALIDATE_TWO_SPHERE_HELP;
extern const char* const VALIDATE_CHAIN_HELP;
extern const char* const VALIDATE_WALL_IMAGE_HELP;
extern const char* const BENCH_DIPOLE_HELP;

/// `magsep validate cluster [--n N] [--chi X] [--samples S] [--seed K] [--gap G] [--csv]`
/// (app/validate_cluster.c).
int validate_cluster(int argc, char** argv);
extern const char* const VALIDATE_CLUSTER_HELP;
/// `magsep validate unequal-pair [--ratio R] [--chi X] [--csv]` (app/validate_cluster.c): the
/// near-field correction's mean-radius treatment of unequal pairs against the exact solution.
int validate_unequal_pair(int argc, char** argv);
extern const char* const VALIDATE_UNEQUAL_PAIR_HELP;

/// The spheres of d in d's uniform field, mu_f = 1, magsep's default interaction model with tol
/// 1e-12 and the cut-off cutoff (diameters; <= 0: one that makes every pair interact), one force
/// evaluation through the DEM code path: the magnetic force and the moment of each sphere (the
/// materials: one per distinct chi of d), with the near-field correction nf (magnetic.near_field).
#include "magsep/cluster.h"
#include "magsep/magnetic.h"
ms_status app_dem_cluster(const ms_cluster_def* d, double cutoff, ms_near_field nf, double (*F)[3], double (*m)[3]);
/// magnetic.near_field_range (diameters) of app_dem_cluster's runs: option --near-field-range of
/// validate chain and cluster (default 3, the module's default).
extern double app_near_field_range;
/// Parse --near-field-range's value v into app_near_field_range; prints the error and returns 0 if bad.
int app_parse_near_field_range(const char* cmd, const char* v);
/// app_dem_cluster with the unequal-pair options of the near-field correction (one material per
/// distinct chi): mean_radius = magnetic.near_field_unequal: mean_radius, ratio_max =
/// magnetic.near_field_ratio_max.
ms_status app_dem_cluster_nf(const ms_cluster_def* d, double cutoff, ms_near_field nf, bool mean_radius, double ratio_max,
                             double (*F)[3], double (*m)[3]);

/// Option --model of validate cluster / chain: default (-1: the DEM code path), dipole, pair,
/// pair-local (the MS_PAIR_MODEL_* of cluster.h). Prints the error and returns 0 if bad.
int app_parse_study_model(const char* cmd, const char* v, int* kind);

#endif
