// Does the error of split-p-3b-rem alternate in sign with p only for neighbours on opposite sides?
// (docs/magnetics.md section 6a, "Why the mean of p = 2 and 3: an alternating tail, and where it
// stops alternating".) Three equal touching spheres: sphere 0 at the origin, sphere 1 at (2a, 0, 0),
// sphere 2 at 2a (cos g, sin g, 0), the bend angle g (180: a straight chain, 60: a touching
// triangle); the field along x, y and z in turn; chi from the command line. For every g and field
// the reference to contact (ms_cluster_contact, docs/magnetics.md 6d, to tol) against
// split-1/2/3-3b-rem (ms_cluster_pair_model): per sphere and p the error e_p = F_p - F_exact
// relative to the largest exact force; printed: the largest |e_p| over the spheres for p = 1, 2, 3,
// the mean of p = 2 and 3 and the Aitken step on p = 1, 2, 3 (per component), and the smallest
// e_2 . e_3 / (|e_2| |e_3|) over the spheres (-1: the errors of p = 2 and 3 opposite).
// Not part of the build:
//   gcc -O2 -Iinclude tools/split_bent_triplet.c build/libmagsep_verify.a build/libmagsep.a
//       $(pkg-config --libs gsl yaml-0.1) -llapack -lblas -lm -fopenmp -o /tmp/bent && /tmp/bent 10 1e-3 [bend angles...]
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "magsep/cluster.h"
#include "magsep/magsep.h"

static double norm3(const double* v) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

int main(int argc, char** argv)
{
    const double chi = argc > 1 ? atof(argv[1]) : 10.0;
    const double tol = argc > 2 ? atof(argv[2]) : 1e-4;
    if (!(chi > 0.0 && chi <= 100.0) || !(tol > 0.0 && tol < 1e-2)) {
        fprintf(stderr, "split_bent_triplet: chi %g (0..100), tol %g (0..1e-2)\n", chi, tol);
        return 1;
    }
    double angles[16] = {180, 165, 150, 135, 120, 105, 90, 75, 60};
    size_t na = 9;
    if (argc > 3) { // a list of bend angles instead of the default nine
        na = 0;
        for (int k = 3; k < argc && na < 16; k++) angles[na++] = atof(argv[k]);
    }
    for (size_t k = 0; k < na; k++)
        if (!(angles[k] >= 60.0 && angles[k] <= 180.0)) {
            fprintf(stderr, "split_bent_triplet: bend %g (allowed: 60 to 180 degrees)\n", angles[k]);
            return 1;
        }
    const char* fname = "xyz";
    printf("chi %g, tol %g; errors relative to the largest exact force of the triplet\n", chi, tol);
    printf("| bend | field | p = 1 | p = 2 | p = 3 | mean 2, 3 | Aitken 1, 2, 3 | min cos(e_2, e_3) | ref. change |\n");
    printf("|---:|:---|---:|---:|---:|---:|---:|---:|---:|\n");
    for (size_t ia = 0; ia < na; ia++)
        for (int f = 0; f < 3; f++) {
            const double g = angles[ia] * M_PI / 180.0;
            ms_cluster_def d;
            memset(&d, 0, sizeof d);
            d.n = 3;
            d.x[1][0] = 2.0;
            d.x[2][0] = 2.0 * cos(g);
            d.x[2][1] = 2.0 * sin(g);
            for (int i = 0; i < 3; i++) { d.radius[i] = 1.0; d.chi[i] = chi; }
            d.H0[f] = 1.0;
            ms_cluster_result ex, r[3];
            ms_status st = ms_cluster_contact(&d, tol, 0, &ex);
            if (st != MS_OK) { fprintf(stderr, "reference, bend %g field %c: %s\n", angles[ia], fname[f], ms_last_error()); return 1; }
            for (int p = 0; p < 3; p++)
                if (ms_cluster_pair_model(&d, MS_PAIR_MODEL_SPLIT1_3B_REM + p, 0.0, &r[p]) != MS_OK) {
                    fprintf(stderr, "split-%d-3b-rem: %s\n", p + 1, ms_last_error());
                    return 1;
                }
            double fs = 0.0;
            for (int i = 0; i < 3; i++) fs = fmax(fs, norm3(ex.F[i]));
            double emax[5] = {0}, cmin = 1.0;
            for (int i = 0; i < 3; i++) {
                double e[5][3];
                for (int c = 0; c < 3; c++) {
                    for (int p = 0; p < 3; p++) e[p][c] = r[p].F[i][c] - ex.F[i][c];
                    e[3][c] = 0.5 * (e[1][c] + e[2][c]);
                    const double x1 = r[0].F[i][c], x2 = r[1].F[i][c], x3 = r[2].F[i][c], d2 = x3 - 2.0 * x2 + x1;
                    e[4][c] = (fabs(d2) > 1e-12 * fs ? x3 - (x3 - x2) * (x3 - x2) / d2 : 0.5 * (x2 + x3)) - ex.F[i][c];
                }
                for (int k = 0; k < 5; k++) emax[k] = fmax(emax[k], norm3(e[k]) / fs);
                const double n2 = norm3(e[1]), n3 = norm3(e[2]);
                if (n2 > 1e-9 * fs && n3 > 1e-9 * fs)
                    cmin = fmin(cmin, (e[1][0] * e[2][0] + e[1][1] * e[2][1] + e[1][2] * e[2][2]) / (n2 * n3));
            }
            printf("| %g | %c | %.2f %% | %.2f %% | %.2f %% | %.2f %% | %.2f %% | %+.2f | %.1e |\n", angles[ia], fname[f],
                   100 * emax[0], 100 * emax[1], 100 * emax[2], 100 * emax[3], 100 * emax[4], cmin, ex.rel_change);
            fflush(stdout);
        }
    return 0;
}
