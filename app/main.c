// magsep command-line entry point: dispatches to the subcommands in commands.c.
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "commands.h"
#include "fem_commands.h"
#include "magsep/magsep.h"
#include "report.h"
#include "sweep.h"

char** app_argv;

// OpenMP threads that spin while waiting for a descheduled partner make a run many times slower
// on a workstation whose cores are busy with other jobs. Unless the user chose a policy, run
// with passive waiting: libgomp reads OMP_WAIT_POLICY when it is loaded, so set it and start
// again (once). OMP_WAIT_POLICY=active gives the last few percent on a dedicated machine.
// Starting costs about 0.35 s (the loader resolves PETSc's and gmsh's libraries), so commands
// that compute nothing heavy (check, help, --version, a run whose case file is bad) skip it.
void app_passive_wait(void)
{
    if (!getenv("OMP_WAIT_POLICY") && !getenv("MAGSEP_REEXEC")) {
        setenv("OMP_WAIT_POLICY", "passive", 1);
        setenv("MAGSEP_REEXEC", "1", 1);
        execv("/proc/self/exe", app_argv);
        // exec failed: carry on with the default policy
    }
}

static bool under_mpi_launcher(void)
{
    return getenv("OMPI_COMM_WORLD_SIZE") || getenv("PMI_SIZE") || getenv("PMIX_RANK") || getenv("PMI_RANK");
}

// `magsep CMD ... --help` (or -h) anywhere after a known command: that command's usage, exit 0.
static int wants_help(int argc, char** argv)
{
    static const char* cmds[] = {"run", "check", "validate", "bench", "field", "sweep", "report", "help"};
    bool known = false;
    for (size_t k = 0; k < sizeof cmds / sizeof cmds[0]; k++) known = known || !strcmp(argv[1], cmds[k]);
    if (!known) return 0;
    for (int i = 2; i < argc; i++)
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) return 1;
    return 0;
}

int main(int argc, char** argv)
{
    app_argv = argv;
    const char* cmd = argc > 1 ? argv[1] : "";
    if (argc > 2 && wants_help(argc, argv)) {
        char* topic[1] = {argv[1]};
        return cmd_help(strcmp(argv[1], "help") ? 1 : 0, topic);
    }
    bool light = !strcmp(cmd, "check") || !strcmp(cmd, "help") || !strcmp(cmd, "--help") || !strcmp(cmd, "-h") ||
                 !strcmp(cmd, "--version") || !strcmp(cmd, "version") || argc < 2;
    // `run` restarts itself once its case file has been read (cmd_run); under an MPI launcher it
    // must happen before MPI starts, so here
    bool later = !strcmp(cmd, "run") && !under_mpi_launcher();
    if (!light && !later) app_passive_wait();
    // Under mpirun (or another MPI launcher) the run is distributed; a plain start stays serial.
    if (ms_parallel_init(&argc, &argv, false) != MS_OK) { fprintf(stderr, "magsep: error: %s\n", ms_last_error()); return 1; }
    if (argc < 2) return cmd_help(-1, NULL);
    const char* c = argv[1];
    if (!strcmp(c, "--version") || !strcmp(c, "version")) {
        printf("magsep %s\n", ms_version());
        return 0;
    }
    if (!strcmp(c, "run")) return cmd_run(argc - 2, argv + 2);
    if (!strcmp(c, "check")) return cmd_check(argc - 2, argv + 2);
    if (!strcmp(c, "validate")) return cmd_validate(argc - 2, argv + 2);
    if (!strcmp(c, "bench")) return cmd_bench(argc - 2, argv + 2);
    if (!strcmp(c, "field")) return cmd_field(argc - 2, argv + 2);
    if (!strcmp(c, "sweep")) return cmd_sweep(argc - 2, argv + 2);
    if (!strcmp(c, "report")) return cmd_report(argc - 2, argv + 2);
    if (!strcmp(c, "help") || !strcmp(c, "--help") || !strcmp(c, "-h")) return cmd_help(argc - 2, argv + 2);
    fprintf(stderr, "magsep: unknown command '%s' (allowed: run, check, field, sweep, report, validate, bench, help, --version)\n", c);
    return 2;
}
