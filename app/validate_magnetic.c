// `magsep validate two-sphere`: the force between two identical magnetisable spheres in a
// uniform field, exact (multipole re-expansion, docs/magnetics.md "Two-sphere multipole solution") against the
// dipole models (docs/magnetics.md "Two-sphere closed forms of the dipole models"). The fixed and multi-dipole columns are the closed forms; the cyclic column is
// computed by the DEM code path: a world with the two particles, the magnetic module attached
// with model cyclic, one force evaluation, fmag read back (units a = H0 = mu_f = 1, so the force
// comes out in mu_f H0^2 a^2). It must equal the self-consistent dipole closed form.
//
// `magsep bench dipole`: ms_magnetic_bench (src/magnetic/bench.c).
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "magsep/field.h"
#include "magsep/two_sphere.h"
#include "magsep/magsep.h"
#include "magsep/magnetic.h"
#include "magsep/verify.h"
#include "validate_magnetic.h"

const char* const VALIDATE_TWO_SPHERE_HELP =
    "  two-sphere [--chi X] [--csv] [--plot FILE]\n"
    "            force between two spheres in a uniform field, L/d = 1 .. 6, field along and across the\n"
    "            line of centres: exact multipole series vs the fixed, multi and cyclic dipole models\n"
    "            (cyclic through the DEM code path); chi 1, 3 and 10 unless --chi; forces in mu_f H0^2 a^2,\n"
    "            + = attraction. --csv: chi,L_over_d,field,F_exact,F_fixed,F_multi,F_cyclic.\n"
    "            --plot FILE: PNG of force and relative error against L/d (needs gnuplot).\n";

const char* const BENCH_DIPOLE_HELP =
    "  dipole [--n N] [--phi PHI] [--cutoff C] [--chi X] [--threads T] [--taper W] [--model M]\n"
    "         [--near-field K] [--separate-force] [--quadratic-predictor] [--single] [--active-set] [--steps S] [--repeats R] [--verbose]\n"
    "      N spheres (default 100000) at volume fraction PHI (0.1) in a periodic box and a uniform field,\n"
    "      chi X (1), cut-off C diameters (4), model M (cyclic; or selfconsistent), tol 1e-6, warm start;\n"
    "      every step moves the particles by 2e-4 d through the DEM integrator. Minimum of R (3) runs of\n"
    "      S (20) steps. Prints: dipole n=N pairs_per_particle=X cycles_per_step=C ns_per_pair=Y\n"
    "      particle_steps_per_s=Z digest=H (ns_per_pair: the whole magnetic step per interacting pair;\n"
    "      digest: a hash of the final particle state, equal when the trajectories are bitwise equal).\n"
    "      --near-field K: magnetic.near_field none (default), pair or pair-hybrid (range 3 d).\n"
    "      --separate-force: magnetic.fused_force false (the forces by their own sweep after the cycles).\n"
    "      --quadratic-predictor: magnetic.predictor quadratic (the warm start extrapolated from three steps, not two).\n"
    "      --single: magnetic.precision single (the pair sweeps in single precision).\n"
    "      --active-set: magnetic.active_set true (sparse cycles once few particles still change).\n";

static const double LD[] = {1.0, 1.05, 1.1, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0};
#define NLD ((int)(sizeof LD / sizeof LD[0]))

int app_parse_double(const char* opt, const char* val, double lo, double hi, double* out)
{
    if (!val) { fprintf(stderr, "magsep: option %s needs a value\n", opt); return 0; }
    char* end;
    errno = 0;
    double x = strtod(val, &end);
    if (errno || *end || end == val || !(x >= lo && x <= hi)) {
        fprintf(stderr, "magsep: option %s: bad value '%s' (allowed: a number in [%g, %g])\n", opt, val, lo, hi);
        return 0;
    }
    *out = x;
    return 1;
}

static int parse_int(const char* opt, const char* val, long lo, long hi, long* out)
{
    double x;
    if (!app_parse_double(opt, val, (double)lo, (double)hi, &x)) return 0;
    if (x != floor(x)) { fprintf(stderr, "magsep: option %s: '%s' is not an integer\n", opt, val); return 0; }
    *out = (long)x;
    return 1;
}

/// Force on sphere 1 towards sphere 2 (+ = attraction) through the DEM code path, in units of
/// mu_f H0^2 a^2: a = 1 m, H0 = 1 A/m, mu_f = 1 H/m; model cyclic (the default), cut-off 8 d so
/// that every L/d of the table interacts.
static ms_status dem_two_sphere(double chi, double L, int perpendicular, double* F)
{
    const double z[2] = {-0.5 * L, 0.5 * L};
    double Fz[2];
    MS_TRY(app_dem_line(2, z, chi, perpendicular, 8.0, Fz, NULL));
    *F = Fz[0]; // sphere 1 is below sphere 2: +z is towards it
    return MS_OK;
}

typedef struct row { double chi, ld; int perp; double exact, fixed, multi, cyclic, sc; } row;

static int plot(const char* file, const row* rows, int nrows, const double* chis, int nchi)
{
    char dat[] = "/tmp/magsep_two_sphere_XXXXXX";
    int fd = mkstemp(dat);
    if (fd < 0) { fprintf(stderr, "magsep: cannot create a temporary file for the plot data\n"); return 1; }
    FILE* fp = fdopen(fd, "w");
    // one block per (chi, field): L/d, |F| of exact, fixed, multi, cyclic, then relative errors in %
    for (int c = 0; c < nchi; c++)
        for (int p = 0; p < 2; p++) {
            fprintf(fp, "# chi %g %s\n", chis[c], p ? "perpendicular" : "parallel");
            for (int k = 0; k < nrows; k++) {
                const row* r = &rows[k];
                if (r->chi != chis[c] || r->perp != p) continue;
                fprintf(fp, "%g %.10g %.10g %.10g %.10g %.6g %.6g %.6g\n", r->ld, fabs(r->exact), fabs(r->fixed), fabs(r->multi),
                        fabs(r->cyclic), 100 * (r->fixed / r->exact - 1), 100 * (r->multi / r->exact - 1),
                        100 * (r->cyclic / r->exact - 1));
            }
            fprintf(fp, "\n\n");
        }
    fclose(fp);
    FILE* gp = popen("gnuplot 2>&1", "w");
    if (!gp) { fprintf(stderr, "magsep: cannot run gnuplot (install gnuplot-nox)\n"); remove(dat); return 1; }
    const int W = 1300, H = 560 * nchi;
    fprintf(gp, "set terminal pngcairo size %d,%d font 'Sans,12' linewidth 1.5\n", W, H);
    fprintf(gp, "set output '%s'\n", file);
    fprintf(gp, "set multiplot\n");
    // log L/d: the interesting range lies near contact
    fprintf(gp, "set grid lc rgb '#dddddd'\nset key top right spacing 1.1\nset logscale x\nset xrange [0.97:6.3]\n"
                "set xtics (1, 1.1, 1.25, 1.5, 2, 2.5, 3, 4, 5, 6)\n");
    fprintf(gp, "set style line 1 lc rgb 'black' lw 2 pt 7 ps 0.8\n"
                "set style line 2 lc rgb '#1f77b4' lw 1.5 dt 2 pt 5 ps 0.8\n"
                "set style line 3 lc rgb '#2ca02c' lw 1.5 dt 4 pt 9 ps 0.9\n"
                "set style line 4 lc rgb '#d62728' lw 1.5 dt 1 pt 13 ps 0.9\n");
    const double fh = 1.0 / nchi; // height of one chi band
    for (int c = 0; c < nchi; c++)
        for (int p = 0; p < 2; p++) {
            int blk = 2 * c + p;
            double x0 = 0.5 * p, ytop = 1.0 - c * fh;
            // force panel (upper 60% of the band), error panel (lower 40%)
            fprintf(gp, "set origin %g,%g\nset size 0.5,%g\n", x0, ytop - 0.58 * fh, 0.58 * fh);
            fprintf(gp, "set lmargin 11\nset rmargin 3\nset tmargin 2.5\nset bmargin 0.5\n");
            fprintf(gp, "set logscale y\nset format y '10^{%%L}'\nset format x ''\nunset xlabel\n");
            fprintf(gp, "set ylabel '%s force  [{/Symbol m}_f H_0^2 a^2]'\n", p ? "repulsive" : "attractive");
            fprintf(gp, "set title '{/Symbol c} = %g, field %s the line of centres' font 'Sans,13'\n", chis[c],
                    p ? "across" : "along");
            fprintf(gp, "plot '%s' index %d u 1:2 w lp ls 1 t 'exact (multipoles)', '' index %d u 1:3 w lp ls 2 t 'fixed dipole', "
                        "'' index %d u 1:4 w lp ls 3 t 'multi-dipole (1 correction)', '' index %d u 1:5 w lp ls 4 t 'cyclic (DEM path)'\n",
                    dat, blk, blk, blk, blk);
            fprintf(gp, "set origin %g,%g\nset size 0.5,%g\n", x0, ytop - fh, 0.42 * fh);
            fprintf(gp, "set tmargin 0.5\nset bmargin 3.5\nunset title\nunset logscale y\nset format y '%%g'\nset format x '%%g'\n");
            fprintf(gp, "set xlabel 'L/d (centre distance / diameter)'\nset ylabel 'error vs exact  [%%]'\n");
            fprintf(gp, "plot 0 w l lc rgb 'black' lw 1 notitle, '%s' index %d u 1:6 w lp ls 2 notitle, '' index %d u 1:7 w lp ls 3 notitle, "
                        "'' index %d u 1:8 w lp ls 4 notitle\n", dat, blk, blk, blk);
        }
    fprintf(gp, "unset multiplot\n");
    int rc = pclose(gp);
    remove(dat);
    if (rc != 0) { fprintf(stderr, "magsep: gnuplot failed (exit %d); is gnuplot-nox installed?\n", rc); return 1; }
    return 0;
}

int validate_two_sphere(int argc, char** argv)
{
    double chis[3] = {1.0, 3.0, 10.0};
    int nchi = 3;
    int csv = 0;
    const char* plotfile = NULL;
    for (int i = 0; i < argc; i++) {
        const char* a = argv[i];
        if (!strcmp(a, "--chi")) {
            if (!app_parse_double(a, i + 1 < argc ? argv[i + 1] : NULL, 1e-6, 1e9, &chis[0])) return 2;
            nchi = 1;
            i++;
        } else if (!strcmp(a, "--csv")) csv = 1;
        else if (!strcmp(a, "--plot")) {
            if (i + 1 >= argc) { fprintf(stderr, "magsep validate two-sphere: --plot needs a file name\n"); return 2; }
            plotfile = argv[++i];
        } else {
            fprintf(stderr, "magsep validate two-sphere: unknown option '%s' (allowed: --chi X, --csv, --plot FILE)\n", a);
            return 2;
        }
    }
    row rows[3 * NLD * 2];
    int nrows = 0, bad = 0;
    double worst = 0.0;
    for (int c = 0; c < nchi; c++)
        for (int k = 0; k < NLD; k++) {
            const double L = 2.0 * LD[k];
            ms_two_sphere ex;
            ms_status st = ms_two_sphere_exact(chis[c], L, LD[k] < 1.01 ? 1e-8 : 1e-10, 0, &ex);
            if (st == MS_ERR_NOT_CONVERGED) {
                // touching spheres of very high chi: the series converges only algebraically and the
                // parallel force diverges for chi -> infinity; report no exact value there
                fprintf(stderr, "magsep: note: exact series at chi = %g, L/d = %g not converged (%s); F_exact = nan\n",
                        chis[c], LD[k], ms_last_error());
                ex.F_par = ex.F_perp = NAN;
            } else if (st != MS_OK) {
                fprintf(stderr, "magsep: exact series at chi = %g, L/d = %g: %s\n", chis[c], LD[k], ms_last_error());
                return 1;
            }
            for (int p = 0; p < 2; p++) {
                row* r = &rows[nrows++];
                r->chi = chis[c]; r->ld = LD[k]; r->perp = p;
                r->exact = p ? ex.F_perp : ex.F_par;
                r->fixed = ms_two_sphere_dipole_force(MS_DIPOLE_FIXED, chis[c], L, p);
                r->multi = ms_two_sphere_dipole_force(MS_DIPOLE_MULTI, chis[c], L, p);
                r->sc = ms_two_sphere_dipole_force(MS_DIPOLE_SELFCONSISTENT, chis[c], L, p);
                st = dem_two_sphere(chis[c], L, p, &r->cyclic);
                if (st != MS_OK) { fprintf(stderr, "magsep: DEM two-sphere run failed: %s\n", ms_last_error()); return 1; }
                double e = fabs(r->cyclic - r->sc) / fabs(r->sc);
                if (e > worst) worst = e;
                if (!(e < 1e-9)) bad++;
            }
        }
    if (csv) {
        printf("chi,L_over_d,field,F_exact,F_fixed,F_multi,F_cyclic\n");
        for (int k = 0; k < nrows; k++) {
            const row* r = &rows[k];
            printf("%g,%g,%s,%.10g,%.10g,%.10g,%.10g\n", r->chi, r->ld, r->perp ? "perpendicular" : "parallel", r->exact,
                   r->fixed, r->multi, r->cyclic);
        }
    } else {
        printf("Two identical spheres in a uniform field: force along the line of centres, units mu_f H0^2 a^2,\n"
               "+ = attraction. exact: multipole re-expansion (docs/magnetics.md); fixed, multi: dipole closed forms;\n"
               "cyclic: the DEM code path (model cyclic, tol 1e-12, cut-off 8 d). Errors relative to exact.\n");
        for (int c = 0; c < nchi; c++)
            for (int p = 0; p < 2; p++) {
                printf("\nchi = %g, field %s the line of centres\n", chis[c], p ? "across" : "along");
                printf("  L/d      F_exact       F_fixed   err%%      F_multi   err%%     F_cyclic   err%%\n");
                for (int k = 0; k < nrows; k++) {
                    const row* r = &rows[k];
                    if (r->chi != chis[c] || r->perp != p) continue;
                    printf("  %-5g %11.5g  %11.5g %7.2f  %11.5g %7.2f  %11.5g %7.2f\n", r->ld, r->exact, r->fixed,
                           100 * (r->fixed / r->exact - 1), r->multi, 100 * (r->multi / r->exact - 1), r->cyclic,
                           100 * (r->cyclic / r->exact - 1));
                }
            }
        printf("\ncyclic (DEM path) vs the self-consistent dipole closed form: largest relative difference %.2e (%s)\n", worst,
               bad ? "FAILED, limit 1e-9" : "ok, limit 1e-9");
    }
    if (bad) {
        fprintf(stderr, "magsep: validate two-sphere: the DEM cyclic force differs from the self-consistent closed form "
                        "by %.3g (limit 1e-9) in %d cases\n", worst, bad);
        return 1;
    }
    if (plotfile) {
        if (plot(plotfile, rows, nrows, chis, nchi) != 0) return 1;
        if (!csv) printf("plot written to %s\n", plotfile);
    }
    return 0;
}

int bench_dipole(int argc, char** argv)
{
    ms_dipole_bench_def d;
    memset(&d, 0, sizeof d);
    int verbose = 0;
    for (int i = 0; i < argc; i++) {
        const char* a = argv[i];
        const char* v = i + 1 < argc ? argv[i + 1] : NULL;
        long l;
        if (!strcmp(a, "--n")) { if (!parse_int(a, v, 2, 100000000, &l)) return 2; d.n = l; i++; }
        else if (!strcmp(a, "--phi")) { if (!app_parse_double(a, v, 1e-6, 0.4, &d.phi)) return 2; i++; }
        else if (!strcmp(a, "--cutoff")) { if (!app_parse_double(a, v, 1.0, 100.0, &d.cutoff)) return 2; i++; }
        else if (!strcmp(a, "--chi")) { if (!app_parse_double(a, v, 1e-9, 1e9, &d.chi)) return 2; i++; }
        else if (!strcmp(a, "--threads")) { if (!parse_int(a, v, 1, 4096, &l)) return 2; d.threads = (int)l; i++; }
        else if (!strcmp(a, "--taper")) { if (!app_parse_double(a, v, 0.0, 10.0, &d.taper)) return 2; i++; }
        else if (!strcmp(a, "--steps")) { if (!parse_int(a, v, 1, 1000000, &l)) return 2; d.steps = (int)l; i++; }
        else if (!strcmp(a, "--repeats")) { if (!parse_int(a, v, 1, 1000, &l)) return 2; d.repeats = (int)l; i++; }
        else if (!strcmp(a, "--model")) {
            if (!v) { fprintf(stderr, "magsep: option --model needs a value\n"); return 2; }
            if (!strcmp(v, "cyclic")) d.model = MS_INTERACT_CYCLIC;
            else if (!strcmp(v, "selfconsistent")) d.model = MS_INTERACT_SELFCONSISTENT;
            else if (!strcmp(v, "multi")) d.model = MS_INTERACT_MULTI;
            else if (!strcmp(v, "fixed")) d.model = MS_INTERACT_FIXED;
            else { fprintf(stderr, "magsep bench dipole: --model '%s' (allowed: cyclic, selfconsistent, multi, fixed)\n", v); return 2; }
            i++;
        } else if (!strcmp(a, "--near-field")) {
            if (!v) { fprintf(stderr, "magsep: option --near-field needs a value\n"); return 2; }
            int k = -1;
            for (int q = 0; ms_near_field_names[q]; q++) if (!strcmp(v, ms_near_field_names[q])) k = q;
            if (k < 0) { fprintf(stderr, "magsep bench dipole: --near-field '%s' (allowed: none, pair, pair-hybrid)\n", v); return 2; }
            d.near_field = (ms_near_field)k;
            i++;
        } else if (!strcmp(a, "--separate-force")) d.separate_force = true;
        else if (!strcmp(a, "--quadratic-predictor")) d.quadratic_predictor = true;
        else if (!strcmp(a, "--single")) d.single_precision = true;
        else if (!strcmp(a, "--active-set")) d.active_set = true;
        else if (!strcmp(a, "--verbose")) verbose = 1;
        else {
            fprintf(stderr, "magsep bench dipole: unknown option '%s' (allowed: --n, --phi, --cutoff, --chi, --threads, "
                            "--taper, --model, --near-field, --separate-force, --quadratic-predictor, --single, --active-set, --steps, --repeats, --verbose)\n", a);
            return 2;
        }
    }
    if (d.taper > 0 && d.taper >= (d.cutoff > 0 ? d.cutoff : 4.0)) { fprintf(stderr, "magsep bench dipole: --taper must be below the cut-off\n"); return 2; }
    ms_dipole_bench_result r;
    if (ms_magnetic_bench(&d, &r) != MS_OK) { fprintf(stderr, "magsep: error: %s\n", ms_last_error()); return 1; }
    if (ms_parallel_rank() > 0) return 0; // under mpirun rank 0 reports
    printf("dipole n=%lld pairs_per_particle=%.2f cycles_per_step=%.2f ns_per_pair=%.2f particle_steps_per_s=%.4g",
           (long long)r.n, r.pairs_per_particle, r.cycles_per_step, r.ns_per_pair, r.particle_steps_per_s);
    if (r.ranks > 1) printf(" ranks=%d bytes_per_step=%.4g bytes_per_particle_step=%.4g", r.ranks, r.bytes_per_step, r.bytes_per_step / (double)r.n);
    else printf(" digest=%016llx", (unsigned long long)r.digest);
    printf("\n");
    if (verbose)
        fprintf(stderr, "  threads=%d box=%.4g m  per pair: tensor+first cycle %.2f ns, further cycle %.2f ns, force %.2f ns; "
                        "whole DEM step %.4g particle steps/s; list rebuilds %lld; fused last cycles: %lld made, %lld used, "
                        "in %lld steps; sparse cycles %lld, %.1f particles recomputed each, %lld blocks kept\n", r.threads, r.box, r.ns_per_pair_tensor,
                r.ns_per_pair_cycle, r.ns_per_pair_force, r.dem_particle_steps_per_s, (long long)r.list_builds,
                (long long)r.fused_made, (long long)r.fused_used, (long long)r.solves,
                (long long)r.sparse_passes, r.sparse_touched, (long long)r.sparse_skipped);
    return 0;
}
