// The per-step cost of the near-field correction on a polydisperse suspension (docs/validation.md,
// "Near-field correction: unequal spheres"): n spheres of log-normal radii (median 1 m, sigma S,
// clipped to a ratio of 3) placed at random without overlap in a periodic cube at volume fraction
// phi, chi 3, a uniform field, mu_f = 1; S steps of the DEM world (magnetic step each) with
// near_field none, pair with the exact unequal tables and pair with the mean-radius model (the
// equal pair's code path for every pair). Prints the processor time per step of each. Not part of the build:
//   gcc -O2 -D_GNU_SOURCE -Iinclude -Isrc bench/nearfield_unequal_cost.c build/libmagsep.a \
//       -lgsl -llapack -lblas -lm -fopenmp -o /tmp/nfu_cost && /tmp/nfu_cost 3000 0.25 0.2 10
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "magsep/field.h"
#include "magsep/magnetic.h"
#include "magsep/magsep.h"

static double run(int n, const double* x, const double* rad, double box, int mode, int steps, double* setup)
{
    ms_material_def mt;
    memset(&mt, 0, sizeof mt);
    snprintf(mt.name, sizeof mt.name, "mag");
    mt.density = 5000; mt.youngs_modulus = 1e7; mt.poisson_ratio = 0.3; mt.restitution = 0.5; mt.friction = 0.5;
    mt.chi = 3.0; mt.magnetisation_law = MS_MAGNETISATION_LINEAR;
    ms_world_def def = ms_world_def_default();
    for (int c = 0; c < 3; c++) { def.lo[c] = 0.0; def.hi[c] = box; def.periodic[c] = true; def.gravity[c] = 0.0; }
    def.dt = 1e-4;
    def.nmaterials = 1; def.materials = &mt;
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    for (int i = 0; i < n; i++) {
        int64_t id;
        ms_world_add_particle(w, &x[3 * i], NULL, NULL, rad[i], 0, 0, &id);
    }
    double H0[3] = {0.0, 0.0, 1.0};
    ms_field* f = ms_field_uniform(H0);
    ms_magnetic_def md = ms_magnetic_def_default();
    md.mu_f = 1.0;
    md.cutoff = 4.0;
    md.near_field = mode == 0 ? MS_NEAR_FIELD_NONE : MS_NEAR_FIELD_PAIR;
    md.near_field_mean_radius = mode == 2;
    ms_magnetic* mag = NULL;
    ms_magnetic_attach(w, &md, f, &mag);
    double t0 = ms_wtime();
    if (ms_world_step(w, 0) != MS_OK) { fprintf(stderr, "step: %s\n", ms_last_error()); exit(1); }
    *setup = ms_wtime() - t0;
    const clock_t c0 = clock(); // processor time: robust on a loaded machine (run with OMP_NUM_THREADS=1)
    for (int s = 0; s < steps; s++)
        if (ms_world_step(w, 1) != MS_OK) { fprintf(stderr, "step: %s\n", ms_last_error()); exit(1); }
    double t = (double)(clock() - c0) / CLOCKS_PER_SEC / steps;
    ms_world_destroy(&w);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&f);
    return t;
}

int main(int argc, char** argv)
{
    const int n = argc > 1 ? atoi(argv[1]) : 3000, steps = argc > 4 ? atoi(argv[4]) : 10;
    const double sigma = argc > 2 ? atof(argv[2]) : 0.25, phi = argc > 3 ? atof(argv[3]) : 0.2;
    gsl_rng* r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 7);
    double* rad = malloc(sizeof(double) * n);
    double* x = malloc(sizeof(double) * 3 * n);
    double vol = 0.0;
    for (int i = 0; i < n; i++) {
        double a;
        do a = exp(sigma * gsl_ran_ugaussian(r)); while (a < 1.0 / sqrt(3.0) || a > sqrt(3.0));
        rad[i] = a;
        vol += 4.0 / 3.0 * M_PI * a * a * a;
    }
    const double box = cbrt(vol / phi);
    for (int i = 0; i < n; i++) {
        for (int tries = 0;; tries++) {
            for (int c = 0; c < 3; c++) x[3 * i + c] = box * gsl_rng_uniform(r);
            int ok = 1;
            for (int j = 0; j < i && ok; j++) {
                double d2 = 0.0;
                for (int c = 0; c < 3; c++) {
                    double d = x[3 * i + c] - x[3 * j + c];
                    d -= box * round(d / box);
                    d2 += d * d;
                }
                const double s = rad[i] + rad[j];
                ok = d2 >= s * s;
            }
            if (ok) break;
            if (tries > 100000) { fprintf(stderr, "cannot place\n"); return 1; }
        }
    }
    static const char* const NAME[] = {"none", "pair (exact unequal tables)", "pair (mean radius)"};
    for (int mode = 0; mode < 3; mode++) {
        double setup;
        const double t = run(n, x, rad, box, mode, steps, &setup);
        printf("%-30s %8.2f ms of processor time per step (first step, with the tables: %.2f s)\n", NAME[mode], 1e3 * t, setup);
    }
    return 0;
}
