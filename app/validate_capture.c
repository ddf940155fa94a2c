// `magsep validate capture`: capture radius Rc/a of a single saturated wire in the dilute limit
// (docs/models.md "Capture theory (single-wire HGMS)"), computed from particle trajectories by ms_capture_radius
// (src/verify/capture.c), next to the classic small- and large-Vm/V0 limits.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "magsep/magsep.h"
#include "magsep/verify.h"
#include "validate_capture.h"

const char* const APP_HELP_VALIDATE_CAPTURE =
    "  capture [--config longitudinal|transverse|both] [--K K] [--vm-v0 LIST] [--csv] [--plot FILE]\n"
    "            capture radius Rc/a of one saturated wire (K = Ms/(2 H0), 0 < K <= 1, default 1) from\n"
    "            trajectories of inertialess point particles (Stokes drag, potential flow, linear\n"
    "            moments), for each Vm/V0 of LIST (comma separated, default 0.001,0.01,...,10000),\n"
    "            against the limits Rc/a -> S(K) Vm/V0 (Vm/V0 -> 0) and (3 sqrt 3/4)(Vm/V0)^(1/3).\n"
    "            Default: both configurations. --csv: config,K,vm_over_v0,Rc_over_a.\n"
    "            --plot FILE: PNG of Rc/a against Vm/V0 with the limits (needs gnuplot).\n"
    "            --start X: start the trajectories X wire radii upstream (default automatic, >= 50):\n"
    "            Rc is then the half-width of the band at that line, as a DEM feed at x = -X a sees it.\n"
    "            --contact C: capture at r = C a, C = (a + b)/a for spheres of radius b (default 1).\n";

#define MAX_VM 64
static const char* const CONFIG_NAME[2] = {"longitudinal", "transverse"};

static int usage_error(const char* fmt, const char* what)
{
    fputs("magsep validate capture: ", stderr);
    fprintf(stderr, fmt, what);
    fputc('\n', stderr);
    return 2;
}

static int parse_number(const char* s, double* out)
{
    char* end;
    errno = 0;
    double x = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(x)) return 0;
    *out = x;
    return 1;
}

// Comma-separated list of Vm/V0 values in [1e-6, 1e8].
static int parse_list(const char* s, double* v, int* n)
{
    char buf[2048];
    if (strlen(s) >= sizeof buf) return usage_error("--vm-v0: list too long ('%s')", s);
    strcpy(buf, s);
    *n = 0;
    char* save = NULL;
    for (char* tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        double x;
        if (!parse_number(tok, &x) || !(x >= 1e-6 && x <= 1e8))
            return usage_error("--vm-v0: bad value '%s' (allowed: numbers in [1e-6, 1e8], comma separated)", tok);
        if (*n >= MAX_VM) return usage_error("--vm-v0: more than 64 values in '%s'", s);
        v[(*n)++] = x;
    }
    if (*n == 0) return usage_error("--vm-v0: no value in '%s' (allowed: numbers in [1e-6, 1e8], comma separated)", s);
    return 0;
}

typedef struct cap_row { int config; double vm, rc, phi; } cap_row;

static int plot(const char* file, double K, const cap_row* rows, int nrows, const int* configs, int nconf, double vmin,
                double vmax)
{
    char dat[] = "/tmp/magsep_capture_XXXXXX";
    int fd = mkstemp(dat);
    if (fd < 0) { fprintf(stderr, "magsep: cannot create a temporary file for the plot data\n"); return 1; }
    FILE* fp = fdopen(fd, "w");
    for (int c = 0; c < nconf; c++) {
        fprintf(fp, "# %s\n", CONFIG_NAME[configs[c]]);
        for (int k = 0; k < nrows; k++)
            if (rows[k].config == configs[c]) fprintf(fp, "%.10g %.10g\n", rows[k].vm, rows[k].rc);
        fprintf(fp, "\n\n");
    }
    fclose(fp);
    FILE* gp = popen("gnuplot 2>&1", "w");
    if (!gp) { fprintf(stderr, "magsep: cannot run gnuplot (install gnuplot-nox)\n"); remove(dat); return 1; }
    double x0 = vmin / 2, x1 = vmax * 2;
    fprintf(gp, "set terminal pngcairo size 900,640 font 'Sans,12' linewidth 1.5\nset output '%s'\n", file);
    fprintf(gp, "set logscale xy\nset format x '10^{%%L}'\nset format y '10^{%%L}'\nset grid lc rgb '#dddddd'\n");
    double ylo = INFINITY;
    for (int k = 0; k < nrows; k++) ylo = fmin(ylo, rows[k].rc);
    fprintf(gp, "set xrange [%g:%g]\nset yrange [%g:%g]\nset key top left spacing 1.2\n", x0, x1, ylo / 3,
            3 * ms_capture_large_coefficient() * cbrt(x1));
    fprintf(gp, "set xlabel 'V_m / V_0'\nset ylabel 'R_c / a'\n");
    fprintf(gp, "set title 'Single-wire capture radius, K = M_s/(2H_0) = %g (potential flow, Stokes drag, no inertia)'\n", K);
    fprintf(gp, "set samples 400\nC = %.15g\n", ms_capture_large_coefficient());
    const char* colour[2] = {"#1f77b4", "#d62728"};
    fprintf(gp, "plot C*x**(1./3) w l lc rgb 'black' dt 3 lw 1.5 t '(3{/Symbol \\326}3/4)(V_m/V_0)^{1/3}  (V_m/V_0 {/Symbol \\256} {/Symbol \\245})'");
    for (int c = 0; c < nconf; c++) {
        int cf = configs[c];
        double S = ms_capture_small_slope((ms_capture_config)cf, K, NULL);
        fprintf(gp, ", %.15g*x w l lc rgb '%s' dt 2 lw 1.2 t '%s, %.4g V_m/V_0  (V_m/V_0 {/Symbol \\256} 0)'", S, colour[cf],
                CONFIG_NAME[cf], S);
        fprintf(gp, ", '%s' index %d u 1:2 w lp lc rgb '%s' pt %d ps 1.1 lw 2 t '%s (trajectories)'", dat, c, colour[cf],
                cf ? 9 : 7, CONFIG_NAME[cf]);
    }
    fprintf(gp, "\n");
    int rc = pclose(gp);
    remove(dat);
    if (rc != 0) { fprintf(stderr, "magsep: gnuplot failed (exit %d); is gnuplot-nox installed?\n", rc); return 1; }
    return 0;
}

int app_validate_capture(int argc, char** argv)
{
    double K = 1.0, vms[MAX_VM] = {1e-3, 1e-2, 0.1, 1, 10, 100, 1e3, 1e4};
    int nvm = 8, configs[2] = {MS_CAPTURE_LONGITUDINAL, MS_CAPTURE_TRANSVERSE}, nconf = 2;
    bool csv = false;
    const char* plotfile = NULL;
    double start = 0.0, contact = 1.0;
    for (int i = 0; i < argc; i++) {
        const char* a = argv[i];
        const char* val = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--csv")) csv = true;
        else if (!strcmp(a, "--config")) {
            if (!val) return usage_error("%s needs a value (longitudinal, transverse or both)", a);
            i++;
            if (!strcmp(val, "longitudinal")) { configs[0] = MS_CAPTURE_LONGITUDINAL; nconf = 1; }
            else if (!strcmp(val, "transverse")) { configs[0] = MS_CAPTURE_TRANSVERSE; nconf = 1; }
            else if (!strcmp(val, "both")) { configs[0] = MS_CAPTURE_LONGITUDINAL; configs[1] = MS_CAPTURE_TRANSVERSE; nconf = 2; }
            else return usage_error("--config: bad value '%s' (allowed: longitudinal, transverse, both)", val);
        } else if (!strcmp(a, "--K")) {
            if (!val) return usage_error("%s needs a value (0 < K <= 1)", a);
            i++;
            if (!parse_number(val, &K) || !(K > 0 && K <= 1))
                return usage_error("--K: bad value '%s' (allowed: a number in (0, 1]; K = Ms/(2 H0) of a saturated wire)", val);
        } else if (!strcmp(a, "--vm-v0")) {
            if (!val) return usage_error("%s needs a comma-separated list of values", a);
            i++;
            if (parse_list(val, vms, &nvm) != 0) return 2;
        } else if (!strcmp(a, "--start")) {
            if (!val) return usage_error("%s needs a value (upstream start distance in wire radii)", a);
            i++;
            if (!parse_number(val, &start) || !(start >= 2))
                return usage_error("--start: bad value '%s' (allowed: a number >= 2, in wire radii; default: automatic, >= 50)", val);
        } else if (!strcmp(a, "--contact")) {
            if (!val) return usage_error("%s needs a value ((a + b)/a, >= 1)", a);
            i++;
            if (!parse_number(val, &contact) || !(contact >= 1))
                return usage_error("--contact: bad value '%s' (allowed: a number >= 1: capture radius (a + b)/a of a sphere of radius b)", val);
        } else if (!strcmp(a, "--plot")) {
            if (!val) return usage_error("%s needs a file name", a);
            plotfile = argv[++i];
        } else
            return usage_error("unknown option '%s' (allowed: --config C, --K K, --vm-v0 LIST, --start X, --contact C, --csv, --plot FILE)", a);
    }
    cap_row rows[2 * MAX_VM];
    int nrows = 0;
    double vmin = INFINITY, vmax = 0;
    if (csv) printf("config,K,vm_over_v0,Rc_over_a\n");
    else
        printf("Capture radius of a single saturated wire, K = Ms/(2 H0) = %g: trajectories of inertialess point\n"
               "particles (linear moments, Stokes drag) in the potential flow; limits S Vm/V0 (Vm/V0 -> 0) and\n"
               "C (Vm/V0)^(1/3) (Vm/V0 -> inf, C = 3 sqrt(3)/4 = %.6f). 'lands at': where the limiting particle\n"
               "meets the wire, degrees from the upstream stagnation point.\n\n"
               "%-13s %10s %12s %12s %12s %10s\n",
               K, ms_capture_large_coefficient(), "config", "Vm/V0", "Rc/a", "S Vm/V0", "C (Vm/V0)^1/3", "lands at");
    for (int c = 0; c < nconf; c++) {
        ms_capture_config cf = (ms_capture_config)configs[c];
        double S = ms_capture_small_slope(cf, K, NULL);
        for (int k = 0; k < nvm; k++) {
            ms_capture_def d = ms_capture_def_default();
            d.config = cf;
            d.K = K;
            d.vm_over_v0 = vms[k];
            d.start = start;
            d.contact = contact;
            double rc;
            ms_capture_info info;
            ms_status st = ms_capture_radius(&d, &rc, &info);
            if (st != MS_OK) {
                fflush(stdout);
                fprintf(stderr, "magsep validate capture: %s at Vm/V0 = %g: %s\n", CONFIG_NAME[cf], vms[k], ms_last_error());
                return 1;
            }
            if (info.bands != 1)
                fprintf(stderr, "magsep validate capture: %s, Vm/V0 = %g: %d separate captured bands (Rc/a sums them)\n",
                        CONFIG_NAME[cf], vms[k], info.bands);
            rows[nrows++] = (cap_row){cf, vms[k], rc, info.phi_edge_deg};
            vmin = fmin(vmin, vms[k]);
            vmax = fmax(vmax, vms[k]);
            if (csv) printf("%s,%.10g,%.10g,%.10g\n", CONFIG_NAME[cf], K, vms[k], rc);
            else
                printf("%-13s %10.4g %12.6g %12.6g %12.6g %10.1f\n", CONFIG_NAME[cf], vms[k], rc, S * vms[k],
                       ms_capture_large_coefficient() * cbrt(vms[k]), info.phi_edge_deg);
        }
    }
    if (!csv) {
        printf("\nS = %.6f (longitudinal), %.6f (transverse) at this K.\n",
               ms_capture_small_slope(MS_CAPTURE_LONGITUDINAL, K, NULL), ms_capture_small_slope(MS_CAPTURE_TRANSVERSE, K, NULL));
    }
    fflush(stdout);
    if (plotfile) {
        if (plot(plotfile, K, rows, nrows, configs, nconf, vmin, vmax) != 0) return 1;
        if (!csv) printf("plot written to %s\n", plotfile);
    }
    return 0;
}
