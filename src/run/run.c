// The run driver: steps the world to the end time and writes the output folder:
//   particles/particles_NNNNNN.vtp + particles.pvd   (ParaView series)
//   timeseries.csv                                   (one row per stats interval)
//   summary.json                                     (at the end, also after a failure)
//   checkpoint.bin                                   (restart point)
//   case.yaml                                        (the case that was run)
//   fluid/fluid_NNNNNN.vti + fluid.pvd, fluid_state.bin (with a fluid solver)
//   field/fem.vtu, field/field_map.vti               (with a `fem:` section)
//   capture.csv, aggregates.csv, buildup.csv, aggregate_sizes.csv, deposit.csv (src/run/run_analysis.c)
// Every file is written atomically (temporary file, then rename), except timeseries.csv, which
// grows as the run goes (docs/case-format.md, "Output"): its start (the header, or after a
// restart the earlier rows up to the checkpoint) is written atomically, then each row is
// appended with one write(2) of the complete line and the file is synced at every checkpoint,
// so a run killed at any moment leaves whole rows only. A restart keeps the rows up to its
// checkpoint's step and drops any written after it (ts_load_until).
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

#ifdef MS_HAVE_OPENMP
#include <omp.h>
#endif

#include "magsep/internal/fileio.h"
#include "field/field.h"
#include "case/case_magnetic.h"
#include "run/run_analysis.h"
#include "run/run_output.h"
#include "run/run_ckpt.h"
#include "run/run_par.h"
#include "magsep/parallel.h"
#include "magsep/internal/vtk.h"
#include "magsep/fem.h"
#include "magsep/magnetic.h"
#include "magsep/io.h"

static volatile sig_atomic_t interrupted;
void ms_run_interrupt(void) { interrupted = 1; }

// ---------------------------------------------------------------------------------------------
// The time series: rows collected in memory until the output folder exists (the header, or the
// rows of the run a restart continues), then the live file, appended to row by row (and still
// kept in memory for the checkpoint manifest).
typedef struct ts_rows { char* buf; size_t len, cap; int fd; } ts_rows;

static ms_status ts_append(ts_rows* t, const char* line)
{
    size_t l = strlen(line);
    if (t->fd >= 0) { // one write of the whole line: a killed run never leaves half a row
        ssize_t n = write(t->fd, line, l);
        if (n != (ssize_t)l) return ms_error(MS_ERR_IO, "appending to timeseries.csv failed: %s", n < 0 ? strerror(errno) : "short write");
    }
    // the rows are also kept: a checkpoint set records the length and checksum of the file's
    // rows up to it (checkpoint.manifest; the live file only grows past them)
    if (t->len + l + 1 > t->cap) {
        size_t nc = (t->cap ? 2 * t->cap : 65536) + l;
        char* nb = ms_realloc(t->buf, t->cap, nc);
        if (!nb) return ms_error(MS_ERR_NOMEM, "out of memory (time series)");
        t->buf = nb; t->cap = nc;
    }
    memcpy(t->buf + t->len, line, l + 1);
    t->len += l;
    return MS_OK;
}

static const char* TS_HEADER =
    "step,time,particles,inserted,removed,kinetic_energy,rotational_energy,elastic_energy,contacts,"
    "wall_contacts,max_overlap,momentum_x,momentum_y,momentum_z,list_builds\n";

static const char* TS_HEADER_MAG = ",magnetic_pairs,magnetic_cycles,magnetic_residual,magnetic_nonconverged_steps,max_moment,magnetic_outside\n";

// The columns: the DEM's, then the magnetic module's and the fluid's when they are on.
static ms_status ts_header(ts_rows* t, const ms_magnetic* mag, const ms_fluid* fl)
{
    char h[2048];
    int k = snprintf(h, sizeof h, "%.*s", (int)strlen(TS_HEADER) - 1, TS_HEADER);
    if (mag) k += snprintf(h + k, sizeof h - (size_t)k, "%.*s", (int)strlen(TS_HEADER_MAG) - 1, TS_HEADER_MAG);
    if (fl) k += snprintf(h + k, sizeof h - (size_t)k, "%s", ms_fluid_stats_header());
    snprintf(h + k, sizeof h - (size_t)k, "\n");
    return ts_append(t, h);
}

static ms_status ts_row(ts_rows* t, ms_world* w, const ms_magnetic* mag, const ms_fluid* fl)
{
    ms_world_stats s;
    ms_world_stats_get(w, &s);
    char line[2048];
    int k = snprintf(line, sizeof line, "%lld,%.9e,%zu,%lld,%lld,%.9e,%.9e,%.9e,%zu,%zu,%.6e,%.9e,%.9e,%.9e,%lld",
                     (long long)s.step, s.time, s.particles, (long long)s.inserted, (long long)s.removed, s.kinetic_energy,
                     s.rotational_energy, s.elastic_energy, s.contacts, s.wall_contacts, s.max_overlap, s.momentum[0],
                     s.momentum[1], s.momentum[2], (long long)s.list_builds);
    if (mag) {
        ms_magnetic_stats ms;
        ms_magnetic_stats_get(mag, &ms);
        k += snprintf(line + k, sizeof line - (size_t)k, ",%zu,%d,%.3e,%lld,%.6e,%zu", ms.pairs, ms.cycles, ms.residual,
                      (long long)ms.nonconverged_steps, ms.max_moment, ms.outside);
    }
    if (fl && k < (int)sizeof line) k += ms_fluid_stats_row(fl, line + k, sizeof line - (size_t)k);
    return ts_append(t, strcat(line, "\n"));
}

static ms_status write_text(const char* path, const char* text, size_t len)
{
    core_afile af;
    MS_TRY(core_afile_open(&af, path));
    if (!core_afile_write(&af, text, len)) {
        int e = af.err;
        core_afile_abort(&af);
        return ms_error(MS_ERR_IO, "writing %s failed: %s", path, strerror(e)); // e.g. ENOSPC: the disk is full
    }
    return core_afile_commit(&af);
}

// Write the rows collected so far to DIR/timeseries.csv (atomically) and append from then on.
static ms_status ts_open(ts_rows* t, const char* dir)
{
    char path[4400];
    snprintf(path, sizeof path, "%s/timeseries.csv", dir);
    MS_TRY(write_text(path, t->buf ? t->buf : "", t->len));
    t->fd = open(path, O_WRONLY | O_APPEND | O_CLOEXEC);
    if (t->fd < 0) return ms_error(MS_ERR_IO, "cannot open %s for appending: %s", path, strerror(errno));
    return MS_OK;
}

// Push the appended rows to the disk (at checkpoints and at the end).
static ms_status ts_sync(ts_rows* t)
{
    if (t->fd >= 0 && fsync(t->fd) != 0 && errno != EINVAL) return ms_error(MS_ERR_IO, "syncing timeseries.csv failed: %s", strerror(errno));
    return MS_OK;
}

static ms_status ts_close(ts_rows* t)
{
    ms_status st = ts_sync(t);
    if (t->fd >= 0 && close(t->fd) != 0 && st == MS_OK) st = ms_error(MS_ERR_IO, "closing timeseries.csv failed: %s", strerror(errno));
    t->fd = -1;
    return st;
}

// Keep the rows of an earlier time series up to (and including) step `last`.
static ms_status ts_load_until(ts_rows* t, const char* path, int64_t last, const ms_magnetic* mag, const ms_fluid* fl)
{
    char* text;
    if (core_read_file(path, &text, NULL) != MS_OK) return ts_header(t, mag, fl);
    char* save = NULL;
    bool first = true;
    ms_status st = MS_OK; // the text is freed on every path
    for (char* line = strtok_r(text, "\n", &save); line && st == MS_OK; line = strtok_r(NULL, "\n", &save)) {
        if (first) { first = false; st = ts_header(t, mag, fl); continue; }
        if (strtoll(line, NULL, 10) > last) break;
        st = ts_append(t, line);
        if (st == MS_OK) st = ts_append(t, "\n");
    }
    ms_free(text, 0);
    if (st == MS_OK && first) st = ts_header(t, mag, fl);
    return st;
}

// ---------------------------------------------------------------------------------------------
int run_snapshot_arrays(const ms_particle_view* pv, bool magnetic, vtk_array out[RUN_NARRAYS])
{
    const ms_particle_view v = *pv;
    const vtk_array a[RUN_NARRAYS] = {
        {"id", VTK_I64, 1, v.id},
        {"radius", VTK_F64, 1, v.radius},
        {"velocity", VTK_F64, 3, v.v},
        {"angular_velocity", VTK_F64, 3, v.w},
        {"force", VTK_F64, 3, v.f},
        {"set", VTK_I32, 1, v.set},
        {"material", VTK_I32, 1, v.material},
        {"moment", VTK_F64, 3, v.moment},
        {"field", VTK_F64, 3, v.hloc},
        {"magnetic_force", VTK_F64, 3, v.fmag},
    };
    memcpy(out, a, sizeof a);
    return RUN_NARRAYS - (magnetic ? 0 : 3);
}

ms_status run_series_append(vtk_series* series, double t, const char* rel, const char* dir)
{
    char path[4400];
    MS_TRY(vtk_series_add(series, t, rel, 0));
    snprintf(path, sizeof path, "%s/particles.pvd", dir);
    return vtk_series_write(series, path);
}

// A snapshot; serial runs add the `capture` state of the analysis (when it is on) and, as field
// data, the names that the `material` and `set` arrays index (docs/case-format.md, "Output").
static ms_status write_snapshot(ms_world* w, const ms_case* c, const run_ana* ana, const char* dir, int index,
                                vtk_series* series, bool magnetic)
{
    if (run_par_pieces(w)) return run_par_snapshot(w, index, series, dir, magnetic); // one piece per rank
    ms_particle_view v = ms_world_particles(w);
    char rel[256], path[4400];
    snprintf(rel, sizeof rel, "particles/particles_%06d.vtp", index);
    snprintf(path, sizeof path, "%s/%s", dir, rel);
    vtk_array a[RUN_NARRAYS + 1];
    int na = run_snapshot_arrays(&v, magnetic, a);
    const int8_t* cap = run_ana_particle_state(ana);
    if (cap) a[na++] = (vtk_array){"capture", VTK_U8, 1, cap};
    const int nm = c->world.nmaterials, ns = c->world.nsets;
    const char** names = ms_alloc(((size_t)nm + (size_t)ns + 1) * sizeof *names);
    if (!names) return ms_error(MS_ERR_NOMEM, "out of memory (snapshot)");
    for (int i = 0; i < nm; i++) names[i] = c->world.materials[i].name;
    for (int i = 0; i < ns; i++) names[nm + i] = c->world.sets[i].name;
    const vtk_strings fd[2] = {{"material_names", nm, names}, {"set_names", ns, names + nm}};
    ms_status st = vtk_write_points_fd(path, v.n, v.x, a, na, fd, 2);
    ms_free(names, ((size_t)nm + (size_t)ns + 1) * sizeof *names);
    MS_TRY(st);
    return run_series_append(series, ms_world_time(w), rel, dir);
}

// Final particle state as CSV (for plots and quick checks without a VTK reader).
static ms_status write_particles_csv(ms_world* w, const char* dir)
{
    char path[4400];
    snprintf(path, sizeof path, "%s/particles_final.csv", dir);
    ms_gathered* g = NULL;
    ms_particle_view v;
    MS_TRY(ms_parallel_gather(w, &g, &v)); // under MPI: every particle on rank 0, in id order
    core_afile af;
    ms_status st = core_afile_open(&af, path);
    if (st != MS_OK) { ms_parallel_gather_free(&g); return st; }
    fprintf(af.fp, "id,set,x,y,z,radius,vx,vy,vz,fx,fy,fz\n");
    for (size_t i = 0; i < v.n; i++)
        fprintf(af.fp, "%lld,%d,%.9e,%.9e,%.9e,%.6e,%.6e,%.6e,%.6e,%.6e,%.6e,%.6e\n", (long long)v.id[i], v.set[i], v.x[3 * i],
                v.x[3 * i + 1], v.x[3 * i + 2], v.radius[i], v.v[3 * i], v.v[3 * i + 1], v.v[3 * i + 2], v.f[3 * i],
                v.f[3 * i + 1], v.f[3 * i + 2]);
    ms_parallel_gather_free(&g);
    return core_afile_commit(&af);
}

static void json_escape(FILE* fp, const char* s)
{
    fputc('"', fp);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') fprintf(fp, "\\%c", c);
        else if (c == '\n') fputs("\\n", fp);
        else if (c < 0x20) fprintf(fp, "\\u%04x", c);
        else fputc(c, fp);
    }
    fputc('"', fp);
}

// Where the wall time of a run went (summary.json "timing"; bench/README.md).
typedef struct run_timing {
    double step;     // in the coupled step: DEM (contacts, walls, integration, lists) + magnetics + fluid
    double analysis; // capture / buildup / aggregate analysis
    double output;   // snapshots, time series, checkpoints
} run_timing;

// JSON has no inf or nan: printf's "inf", "-inf", "nan", "-nan" outside strings become null
// (a blown-up run's summary stays valid JSON). out holds at least 2 strlen(s) + 1 bytes.
static void json_finite(const char* s, char* out)
{
    bool str = false;
    char* o = out;
    for (const char* p = s; *p;) {
        if (str) {
            if (*p == '\\' && p[1]) { *o++ = *p++; *o++ = *p++; continue; }
            if (*p == '"') str = false;
            *o++ = *p++;
            continue;
        }
        if (*p == '"') { str = true; *o++ = *p++; continue; }
        const char* q = p + (*p == '-' || *p == '+');
        if ((!strncmp(q, "inf", 3) || !strncmp(q, "nan", 3)) && (p == s || !isalnum((unsigned char)p[-1]))) {
            q += 3;
            while (isalnum((unsigned char)*q)) q++; // "infinity"
            memcpy(o, "null", 4);
            o += 4;
            p = q;
            continue;
        }
        *o++ = *p++;
    }
    *o = '\0';
}

// summary.json "overlap": the run's largest overlaps and the first contact past the warning
// threshold (docs/models.md "Overlap warning").
static void summary_overlap(FILE* fp, const ms_case* c, const ms_world* w)
{
    ms_overlap_stats o;
    ms_world_overlap_get(w, &o);
    fprintf(fp, ",\n  \"overlap\": {\"max\": %.6g, \"max_particle\": %.6g, \"max_wall\": %.6g, \"warning_threshold\": %.6g, "
                "\"warned\": %s", o.max_particle > o.max_wall ? o.max_particle : o.max_wall, o.max_particle, o.max_wall,
            o.threshold, o.warned ? "true" : "false");
    if (o.warned) {
        fprintf(fp, ", \"first\": {\"step\": %lld, \"time\": %.9g, \"overlap\": %.6g", (long long)o.step, o.time, o.overlap);
        if (o.material[0] >= 0) {
            fprintf(fp, ", \"ids\": [%lld, %lld], \"materials\": [", (long long)o.id[0], (long long)o.id[1]);
            json_escape(fp, c->world.materials[o.material[0]].name);
            fputs(", ", fp);
            json_escape(fp, c->world.materials[o.material[1]].name);
            fputs("], \"wall\": ", fp);
            if (o.wall >= 0) json_escape(fp, c->world.walls[o.wall].name);
            else fputs("null", fp);
        }
        fputs("}", fp);
    }
    fputs("}", fp);
}

// summary.json "warning_messages": the texts of the run's first warnings (the count is "warnings").
static void summary_warnings(FILE* fp)
{
    fputs(",\n  \"warning_messages\": [", fp);
    const char* sep = "\n    ";
    for (int64_t k = 0; k < ms_log_warning_count() && k < MS_LOG_KEPT; k++) {
        const char* m = ms_log_warning_message(k);
        if (!m) continue;
        fputs(sep, fp);
        json_escape(fp, m);
        sep = ",\n    ";
    }
    fputs(sep[0] == ',' ? "\n  ]" : "]", fp);
}

// What the run's modules keep (bytes through the allocation hooks, docs/architecture.md "Memory"),
// measured around their creation in run_attach.
typedef struct run_memory {
    int64_t fem;         // the FEM result (mesh, solution, sampled map grid)
    int64_t fluid;       // the fluid module (its grid arrays)
    const ms_field* map; // the applied field, whose map coefficients are counted at the end
} run_memory;

// Peak and current resident memory of this process, bytes (/proc/self/status VmHWM, VmRSS;
// getrusage's ru_maxrss where there is no /proc).
static void process_rss(double* peak, double* now)
{
    *peak = *now = 0;
    FILE* f = fopen("/proc/self/status", "r");
    if (f) {
        char line[256];
        while (fgets(line, sizeof line, f)) {
            long long kb;
            if (sscanf(line, "VmHWM: %lld kB", &kb) == 1) *peak = 1024.0 * (double)kb;
            else if (sscanf(line, "VmRSS: %lld kB", &kb) == 1) *now = 1024.0 * (double)kb;
        }
        fclose(f);
    }
    if (*peak == 0) {
        struct rusage ru;
        if (getrusage(RUSAGE_SELF, &ru) == 0) *peak = 1024.0 * (double)ru.ru_maxrss;
    }
}

// summary.json "memory": per rank, rank 0's value and the largest over the ranks (collective:
// every rank writes its summary, docs/parallel.md "Memory per rank").
static void summary_memory(FILE* fp, const ms_world* w, const run_memory* mem)
{
    enum { NQ = 7 };
    static const char* name[NQ] = {"peak_rss_bytes", "rss_bytes", "peak_allocated_bytes", "field_map_bytes", "fem_bytes", "fluid_bytes",
                                   "field_map_bytes_sent"};
    double v[NQ], mx[NQ];
    process_rss(&v[0], &v[1]);
    v[2] = (double)ms_bytes_peak();
    v[3] = mem ? (double)field_map_bytes(mem->map) : 0;
    v[4] = mem ? (double)mem->fem : 0;
    v[5] = mem ? (double)mem->fluid : 0;
    ms_parallel_stats ps;
    if (w) ms_parallel_stats_get(w, &ps);
    else memset(&ps, 0, sizeof ps);
    v[6] = ps.bytes_map;
    memcpy(mx, v, sizeof v);
    ms_parallel_reduce(mx, NQ, 1);
    fprintf(fp, ",\n  \"memory\": {\"ranks\": %d, \"field_map_moves\": %lld", ms_parallel_size(), (long long)ps.map_moves);
    for (int q = 0; q < NQ; q++) fprintf(fp, ", \"%s\": {\"rank0\": %.0f, \"max\": %.0f}", name[q], v[q], mx[q]);
    fputs("}", fp);
}

static ms_status write_summary(const char* dir, const ms_case* c, ms_world* w, ms_status status, const char* msg,
                               double wall, int64_t steps_run, int threads, double t_rayleigh, const ms_magnetic* mag,
                               const ms_fluid* fl, const ms_fem_stats* fem, const run_ana* ana, const run_timing* tm,
                               const run_memory* mem)
{
    char path[4400];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    char* text = NULL;
    size_t tlen = 0;
    FILE* fp = open_memstream(&text, &tlen); // written in memory, then made valid JSON (json_finite)
    if (!fp) return ms_error(MS_ERR_NOMEM, "out of memory (summary.json)");
    ms_world_stats s;
    memset(&s, 0, sizeof s);
    if (w) ms_world_stats_get(w, &s);
    fprintf(fp, "{\n  \"magsep_version\": \"%s\",\n  \"case\": ", ms_version());
    json_escape(fp, c->name);
    fprintf(fp, ",\n  \"source\": ");
    json_escape(fp, c->source);
    fprintf(fp, ",\n  \"status\": \"%s\",\n  \"message\": ", status == MS_OK ? "completed" : (status == MS_ERR_INTERRUPTED ? "interrupted" : "failed"));
    json_escape(fp, msg ? msg : "");
    double ps = wall > 0 ? (double)steps_run * (double)s.particles / wall : 0;
    fprintf(fp, ",\n  \"steps\": %lld,\n  \"simulated_time\": %.9g,\n  \"end_time\": %.9g,\n  \"dt\": %.9g,\n"
                "  \"rayleigh_time\": %.9g,\n  \"threads\": %d,\n  \"wall_time_s\": %.3f,\n"
                "  \"particle_steps_per_s\": %.4g,\n  \"particles\": %zu,\n  \"inserted\": %lld,\n  \"removed\": %lld,\n"
                "  \"contacts\": %zu,\n  \"wall_contacts\": %zu,\n  \"kinetic_energy\": %.9g,\n  \"max_overlap\": %.6g,\n"
                "  \"list_builds\": %lld,\n  \"warnings\": %lld,\n  \"peak_memory_bytes\": %lld",
            (long long)s.step, s.time, c->end_time, c->world.dt, t_rayleigh, threads, wall, ps, s.particles,
            (long long)s.inserted, (long long)s.removed, s.contacts, s.wall_contacts, s.kinetic_energy, s.max_overlap,
            (long long)s.list_builds, (long long)ms_log_warning_count(), (long long)ms_bytes_peak());
    if (w) summary_overlap(fp, c, w);
    summary_warnings(fp);
    if (mag) {
        ms_magnetic_stats m;
        ms_magnetic_stats_get(mag, &m);
        fprintf(fp, ",\n  \"magnetic\": {\"model\": \"%s\", \"pairs\": %zu, \"steps\": %lld, \"total_cycles\": %lld, "
                    "\"nonconverged_steps\": %lld, \"diverged_steps\": %lld, \"rescued_steps\": %lld, \"outside\": %zu, "
                    "\"outside_total\": %lld, \"outside_max\": %zu, \"outside_steps\": %lld, "
                    "\"max_moment\": %.6g, \"seconds\": %.3f, \"interaction_steps\": %lld, \"interaction_every\": %d, "
                    "\"interaction_change_max\": %.6g, \"field_evaluations\": %lld}",
                ms_interaction_model_name(c->magnetic->def.model), m.pairs, (long long)m.steps, (long long)m.total_cycles,
                (long long)m.nonconverged_steps, (long long)m.diverged_steps, (long long)m.rescued_steps, m.outside,
                (long long)m.outside_total, m.outside_max, (long long)m.outside_steps, m.max_moment, m.seconds,
                (long long)m.interaction_steps, m.interaction_every, m.interaction_change_max, (long long)m.field_evaluations);
    }
    if (fl) {
        ms_fluid_stats f;
        ms_fluid_stats_get(fl, &f);
        fprintf(fp, ",\n  \"fluid\": {\"cells\": %lld, \"steps\": %lld, \"time\": %.9g, \"max_velocity\": %.6g, "
                    "\"max_divergence\": %.3e, \"pressure_iterations_total\": %lld, \"pressure_seconds\": %.3f, "
                    "\"step_seconds\": %.3f, \"min_void_fraction\": %.6g, \"coupling_force\": [%.6e, %.6e, %.6e]}",
                (long long)f.cells, (long long)f.steps, f.time, f.max_velocity, f.max_divergence,
                (long long)f.pressure_iterations_total, f.pressure_seconds, f.step_seconds, f.min_void_fraction,
                f.coupling_force[0], f.coupling_force[1], f.coupling_force[2]);
    }
    if (fem) {
        const ms_fem_stats* f = fem;
        fprintf(fp, ",\n  \"fem\": {\"dofs\": %lld, \"elements\": %lld, \"linear_iterations\": %d, "
                    "\"nonlinear_iterations\": %d, \"residual_final\": %.3e, \"seconds\": %.3f}",
                (long long)f->dofs, (long long)f->elements, f->linear_iterations, f->nonlinear_iterations, f->residual_final,
                f->t_mesh + f->t_assembly + f->t_solve + f->t_sampling);
    }
    run_ana_summary(ana, fp);
    summary_memory(fp, w, mem);
    { // the thread-use record of the parallel loops (docs/parallel.md "Thread use record"): the
      // largest team each region ran on, 1 = serial; regions that did not run are left out
        fprintf(fp, ",\n  \"parallel\": {\"min_particles\": %zu, \"region_threads_used\": {", c->world.parallel_min_particles);
        const char* sep = "";
        for (int r = 0; r < MS_PAR_NREGIONS; r++) {
            int used = ms_par_threads_used((ms_par_region)r);
            if (!used) continue;
            fprintf(fp, "%s\"%s\": %d", sep, ms_par_region_name((ms_par_region)r), used);
            sep = ", ";
        }
        fprintf(fp, "}}");
    }
    { // the step's share by module; "dem" is the rest: contacts, walls, integration, neighbour lists
        double tmag = 0, tfl = 0, tfem = 0;
        if (mag) { ms_magnetic_stats m; ms_magnetic_stats_get(mag, &m); tmag = m.seconds; }
        if (fl) { ms_fluid_stats f; ms_fluid_stats_get(fl, &f); tfl = f.step_seconds; }
        if (fem) tfem = fem->t_mesh + fem->t_assembly + fem->t_solve + fem->t_sampling;
        fprintf(fp, ",\n  \"timing\": {\"wall_s\": %.3f, \"dem_s\": %.3f, \"magnetics_s\": %.3f, \"fluid_s\": %.3f, "
                    "\"field_s\": %.3f, \"analysis_s\": %.3f, \"output_s\": %.3f}",
                wall, fmax(0.0, tm->step - tmag - tfl), tmag, tfl, tfem, tm->analysis, tm->output);
    }
    fprintf(fp, "\n}\n");
    // text is open_memstream's buffer: the C library allocates it, so free() releases it
    if (fclose(fp) != 0 || !text) {
        free(text); // alloc-ok: open_memstream
        return ms_error(MS_ERR_NOMEM, "out of memory (summary.json)");
    }
    const size_t ncl = 2 * strlen(text) + 1;
    char* clean = ms_alloc(ncl);
    if (!clean) {
        free(text); // alloc-ok: open_memstream
        return ms_error(MS_ERR_NOMEM, "out of memory (summary.json)");
    }
    json_finite(text, clean);
    free(text); // alloc-ok: open_memstream
    ms_status st = write_text(path, clean, strlen(clean));
    ms_free(clean, ncl);
    return st;
}

// One checkpoint set (src/run/run_ckpt.h): keep the current complete set as the previous one,
// write the members, then the manifest that makes them one unit.

static ms_status write_checkpoint_set(ms_world* w, ms_fluid* fl, run_ana* ana, ts_rows* rows, const char* dir,
                                      bool* current)
{
    char path[4400];
    const bool root = ms_parallel_rank() == 0; // under MPI rank 0 writes the folder
    ms_status st = root ? run_ckpt_rotate(dir, *current) : MS_OK;
    st = ms_parallel_agree(st, false);
    snprintf(path, sizeof path, "%s/checkpoint.bin", dir);
    if (st == MS_OK) st = ms_world_save(w, path); // collective under MPI
    snprintf(path, sizeof path, "%s/fluid_state.bin", dir);
    if (st == MS_OK && fl) ms_fluid_gather_state(fl); // collective (numerics.distributed_fluid)
    if (st == MS_OK) st = ms_fluid_save(fl, path); // rank 0 writes (collective with numerics.distributed_fluid); no-op without a fluid solver
    if (st == MS_OK) st = ts_sync(rows); // the live file holds exactly rows->buf now
    if (st == MS_OK) st = run_ana_write(ana, dir, true);
    if (st == MS_OK && root) {
        run_ckpt_set set = {0, 0, {"checkpoint.bin"}, {"timeseries.csv"}, {rows->buf}, {rows->len}};
        set.nbin = 1;
        set.ntext = 1;
        if (fl) set.bin[set.nbin++] = "fluid_state.bin";
        if (ana) set.bin[set.nbin++] = "analysis_state.bin";
        set.ntext += run_ana_texts(ana, set.text + 1, set.tbuf + 1, set.tlen + 1);
        st = run_ckpt_commit(dir, ms_world_step_count(w), ms_world_time(w), &set);
    }
    *current = st == MS_OK;
    return st;
}

static void on_signal(int sig) { (void)sig; interrupted = 1; }

static void progress_line(ms_world* w, int64_t total, double t0, int64_t step0, bool final)
{
    double el = ms_wtime() - t0;
    int64_t st = ms_world_step_count(w);
    double rate = el > 0 ? (double)(st - step0) / el : 0;
    double eta = rate > 0 ? (double)(total - st) / rate : 0;
    ms_particle_view v = ms_world_particles(w);
    int h = (int)(eta / 3600), m = (int)(fmod(eta, 3600) / 60), s = (int)fmod(eta, 60);
    fprintf(stderr, "\r  step %lld/%lld  t = %.4g s  particles %zu  %.0f steps/s  ETA %02d:%02d:%02d %s",
            (long long)st, (long long)total, ms_world_time(w), v.n, rate, h, m, s, final ? "\n" : "   ");
    fflush(stderr);
}

static void hms(char* b, size_t n, double sec)
{
    long t = (long)(sec + 0.5);
    snprintf(b, n, "%02ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
}

// Progress for a log file (stderr not a terminal: batch jobs, SLURM logs): whole lines, one
// every RUN_LOG_SECONDS of wall time or RUN_LOG_PERCENT of the steps, whichever comes first.
enum { RUN_LOG_SECONDS = 10, RUN_LOG_PERCENT = 5 };

static void progress_log(ms_world* w, int64_t total, double t0, int64_t step0)
{
    double el = ms_wtime() - t0;
    int64_t st = ms_world_step_count(w);
    double rate = el > 0 ? (double)(st - step0) / el : 0;
    double eta = rate > 0 ? (double)(total - st) / rate : 0;
    char e1[32], e2[32];
    hms(e1, sizeof e1, el);
    hms(e2, sizeof e2, eta);
    fprintf(stderr, "magsep: step %lld/%lld (%.0f%%)  t = %.6g s  particles %zu  %.0f steps/s  elapsed %s  ETA %s\n",
            (long long)st, (long long)total, total > 0 ? 100.0 * (double)st / (double)total : 100.0, ms_world_time(w),
            ms_world_particles(w).n, rate, e1, e2);
    fflush(stderr);
}

// ---- the run, step by step --------------------------------------------------------------------
// ms_run opens the world, attaches the modules, starts (fresh or from a checkpoint), writes the
// run's inputs, then steps with its outputs and writes the summary; run_free releases everything.

typedef struct run_state {
    const ms_case* c;
    const ms_run_opts* o;
    const char* dir; // the output folder (under mpirun: see run_par_begin)
    int threads;
    ms_world* w;
    ms_magnetic* mag;
    ms_fluid* fl;
    ms_fem_result* fem; // the FEM solution: released once its files are written (run_write_fem; fem_stats kept)
    ms_fem_stats fem_stats;
    bool have_fem;
    ms_field* fem_map;
    vtk_series* series;
    ts_rows rows;
    run_ana* ana;
    int snap_index;
    char ck_fluid[4400], ck_ana[4400];
    bool ck_current; // the folder's current checkpoint set is complete (src/run/run_ckpt.h)
    bool ck_build;   // a checkpoint set was written at this step: the build after it is due
    int64_t total;   // step count at end_time
    double t_r;      // Rayleigh time of the smallest particle (s)
    int64_t stats_every, snap_every, ckpt_every; // output schedule in steps
    bool tty, logp;  // progress on a terminal, or as lines for a log file
    double t0, last_prog;
    run_timing tm;
    run_memory mem;
    int64_t step0;
    int64_t log_bucket; // RUN_LOG_PERCENT slices of the steps of this run already reported
} run_state;

// The world and the output folder. Everything that can fail because of the input happens before
// anything is written.
static ms_status run_open(run_state* s)
{
    const ms_run_opts* o = s->o;
    ms_status st;
    s->w = ms_world_create(&s->c->world, &st);
    if (!s->w) return st;
    st = run_par_begin(s->w, s->c, o->outdir, &s->dir); // under mpirun: distributed; rank 0 writes the folder
    if (st == MS_OK && ms_parallel_rank() == 0) { // the output folder: this run's alone (src/run/run_ckpt.h)
        if (o->restart_dir) run_ckpt_clean_tmp(o->outdir);
        else if (o->check_dir) st = run_dir_prepare(o->outdir, o->overwrite);
    }
    st = ms_parallel_agree(st, true);
    if (st != MS_OK) { ms_world_destroy(&s->w); run_par_end(); }
    return st;
}

static ms_status run_write_fem(run_state* s, bool part);

// The FEM field (solved, and its files written, before the other modules take their memory), the
// magnetic and the fluid module.
static ms_status run_attach(run_state* s)
{
    const ms_case* c = s->c;
    if (c->fem) {
        ms_log(MS_LOG_INFO, "solving the FEM field (%s) ...", c->fem->dim == 2 ? "2-D cross-section" : "3-D");
        // under MPI with numerics.local_field_map each rank samples its share of the map grid's
        // lines (rank 0 writes field_map.csv from them all) and builds only its part of the map,
        // at the first decomposition (docs/parallel.md "The field map under MPI")
        const bool part = c->local_field_map && ms_parallel_size() > 1 && c->magnetic && c->magnetic->enabled;
        ms_fem_def d = *c->fem;
        if (part) d.map.defer = 1;
        int64_t b0 = ms_bytes_allocated();
        ms_status st = ms_fem_solve(&d, &s->fem);
        s->mem.fem = ms_bytes_allocated() - b0;
        if (st == MS_OK && !part) st = ms_fem_result_field(s->fem, &s->fem_map);
        if (st != MS_OK) return st;
        const ms_fem_stats* fs = ms_fem_result_stats(s->fem);
        s->fem_stats = *fs;
        s->have_fem = true;
        ms_log(MS_LOG_INFO, "FEM field: %lld unknowns, %d linear iterations, %d nonlinear iterations, %.2f s",
               (long long)fs->dofs, fs->linear_iterations, fs->nonlinear_iterations,
               fs->t_mesh + fs->t_assembly + fs->t_solve + fs->t_sampling);
        MS_TRY(run_write_fem(s, part));
        if (part) {
            char path[4400];
            if (ms_parallel_rank() == 0) snprintf(path, sizeof path, "%s/field/field_map.csv", s->dir);
            MS_TRY(ms_parallel_fem_map(s->w, &s->fem, ms_parallel_rank() == 0 ? path : NULL, &s->fem_map)); // (frees the result)
        }
    }
    if (c->magnetic && c->magnetic->enabled) {
        ms_field* f = s->fem_map ? s->fem_map : c->magnetic->field;
        s->mem.map = f;
        MS_TRY(ms_magnetic_attach(s->w, &c->magnetic->def, f, &s->mag));
        // under MPI each rank keeps the part of a field map its particles read (docs/parallel.md)
        if (c->local_field_map) MS_TRY(ms_parallel_local_field(s->w, f));
    }
    int64_t b0 = ms_bytes_allocated();
    ms_status st = ms_fluid_attach(s->w, &c->fluid, &s->fl); // NULL for `fluid.solver: none`
    s->mem.fluid = ms_bytes_allocated() - b0;
    return st;
}

// A restart: world, time series, fluid state and snapshot list from the checkpoint set in
// o->restart_dir (src/run/run_ckpt.h).
static ms_status run_restart(run_state* s)
{
    const char* rdir = s->o->restart_dir;
    ms_world* w = s->w;
    char path[4400], mpath[4400];
    snprintf(path, sizeof path, "%s/checkpoint.bin", rdir);
    snprintf(mpath, sizeof mpath, "%s/checkpoint.manifest", rdir);
    if (access(path, F_OK) != 0 && access(mpath, F_OK) != 0)
        return ms_error(MS_ERR_INPUT, "cannot restart: %s does not exist (run the case with output.checkpoint_every, or to its end, first)", path);
    int64_t ck_step = 0;
    ms_status st = run_ckpt_select(rdir, path, s->ck_fluid, s->ck_ana, &ck_step, &s->ck_current);
    if (st == MS_OK) st = ms_world_load(w, path);
    if (st == MS_OK && ms_world_step_count(w) != ck_step)
        st = ms_error(MS_ERR_INPUT, "cannot restart: %s is at step %lld, its checkpoint manifest at step %lld", path,
                      (long long)ms_world_step_count(w), (long long)ck_step);
    if (st != MS_OK) return st;
    if (ms_world_time(w) > s->c->end_time * (1 + 1e-12))
        return ms_error(MS_ERR_INPUT, "cannot restart: the checkpoint is at t = %.9g s, after numerics.end_time = %.9g s of the case", ms_world_time(w), s->c->end_time);
    int64_t at = ms_world_step_count(w);
    snprintf(path, sizeof path, "%s/timeseries.csv", rdir);
    st = ts_load_until(&s->rows, path, at, s->mag, s->fl);
    if (st == MS_OK && s->fl) {
        if (!s->ck_fluid[0]) st = ms_error(MS_ERR_INPUT, "cannot restart from %s with a fluid solver: its checkpoint set has no fluid state", rdir);
        else st = ms_fluid_load(s->fl, s->ck_fluid);
        snprintf(path, sizeof path, "%s/fluid.pvd", rdir);
        if (st == MS_OK) st = ms_fluid_series_restore(s->fl, path);
    }
    if (st != MS_OK) return st;
    MS_TRY(ms_world_checkpoint_build(w)); // as the uninterrupted run after writing the checkpoint
    snprintf(path, sizeof path, "%s/particles.pvd", rdir);
    vtk_series_load_until(s->series, path, ms_world_time(w), &s->snap_index);
    ms_log(MS_LOG_INFO, "restarting from %s at step %lld (t = %.6g s)", path, (long long)at, ms_world_time(w));
    return MS_OK;
}

// The state at the start (a restart, or insertion at t = 0), the analyses and the steps to run.
static ms_status run_start(run_state* s)
{
    const ms_case* c = s->c;
    ms_world* w = s->w;
    if (s->o->restart_dir) MS_TRY(run_restart(s));
    else {
        ms_status st = ts_header(&s->rows, s->mag, s->fl);
        if (st == MS_OK) st = ms_world_step(w, 0); // insertion at t = 0 and the first force evaluation
        if (st != MS_OK) return st;
    }
    MS_TRY(run_ana_begin(c, w, s->o->restart_dir, s->ck_ana, &s->ana)); // capture, buildup, aggregates (NULL: off)
    // Steps left, counted in time so that a restart with another dt ends at end_time.
    s->total = ms_world_step_count(w) + (int64_t)ceil((c->end_time - ms_world_time(w)) / c->world.dt - 1e-6); // (time is a sum of steps: allow its rounding)
    return MS_OK;
}

// What the run was given, into the output folder: the time series file, walls, the ParaView
// script, the case text and the FEM field.
static ms_status run_write_inputs(run_state* s)
{
    const ms_case* c = s->c;
    const char* dir = s->dir;
    char path[4400];
    ms_status st = core_mkdir_p(dir);
    snprintf(path, sizeof path, "%s/particles", dir);
    if (st == MS_OK && c->output.vtk) st = core_mkdir_p(path);
    if (st == MS_OK) st = ts_open(&s->rows, dir);
    vtk_set_compression(c->output.compress); // every VTK file of this run (`output.compress`)
    if (st == MS_OK && c->output.vtk && c->world.nwalls > 0) {
        snprintf(path, sizeof path, "%s/walls.vtu", dir);
        st = run_walls_write(c, path);
    }
    if (st == MS_OK && c->output.vtk) {
        snprintf(path, sizeof path, "%s/view.py", dir);
        st = run_view_script(c, path, s->mag != NULL, s->ana != NULL && !run_par_pieces(s->w));
    }
    if (st == MS_OK && c->text) {
        snprintf(path, sizeof path, "%s/case.yaml", dir);
        st = write_text(path, c->text, strlen(c->text));
    }
    return st;
}

// The FEM field's files (field/fem.vtu, field/field_map.csv), written as soon as it is solved;
// then the FEM mesh, solution and samples are released (the run reads its map), before the fluid
// and the particles take their memory: the start-up peak of a rank holds the map, not the FEM
// result besides it (docs/parallel.md "Memory per rank"). With `part` (the map sampled by parts,
// ms_parallel_fem_map, which writes field_map.csv) rank 0 writes fem.vtu here.
static ms_status run_write_fem(run_state* s, bool part)
{
    const char* dir = s->dir;
    char path[4400];
    ms_status st = MS_OK;
    if (!part || ms_parallel_rank() == 0) {
        vtk_set_compression(s->c->output.compress); // (as every VTK file of the run: `output.compress`)
        snprintf(path, sizeof path, "%s/field", dir);
        st = core_mkdir_p(path);
        snprintf(path, sizeof path, "%s/field/fem.vtu", dir);
        if (st == MS_OK) st = ms_fem_write_vtu(s->fem, path);
        snprintf(path, sizeof path, "%s/field/field_map.csv", dir);
        if (st == MS_OK && !part) st = ms_fem_write_map_csv(s->fem, path);
    }
    if (!part) ms_fem_result_destroy(&s->fem);
    return ms_parallel_agree(st, true); // a rank that failed to write stops them all
}

// The time-step warning and the output schedule in steps.
static void run_schedule(run_state* s)
{
    const ms_case* c = s->c;
    const double dt = c->world.dt;
    s->t_r = ms_world_rayleigh_time(s->w);
    if (dt > 0.2 * s->t_r)
        ms_log(MS_LOG_WARN, "numerics.dt = %.3g s is %.0f%% of the Rayleigh time %.3g s of the smallest particle "
                            "(keep it below 20%%: contacts may be inaccurate or unstable)", dt, 100 * dt / s->t_r, s->t_r);
    const double snap_dt = c->output.interval;
    const double stats_dt = c->output.stats_interval > 0 ? c->output.stats_interval : c->end_time / 100;
    s->stats_every = (int64_t)fmax(1.0, llround(stats_dt / dt));
    s->snap_every = snap_dt > 0 ? (int64_t)fmax(1.0, llround(snap_dt / dt)) : s->total;
    if (s->snap_every <= 0) s->snap_every = 1;
    s->ckpt_every = c->output.checkpoint_every > 0 ? c->output.checkpoint_every : 0;
}

// The clocks, the watchdog and (not on a restart) the rows and files of the initial state.
static ms_status run_initial(run_state* s)
{
    const ms_case* c = s->c;
    const ms_run_opts* o = s->o;
    ms_world* w = s->w;
    s->tty = o->progress && !o->quiet && isatty(2);
    s->logp = o->progress && !o->quiet && !s->tty; // progress lines for a log file
    s->t0 = s->last_prog = ms_wtime();
    s->step0 = ms_world_step_count(w);
    run_par_watchdog(c->watchdog); // under MPI with > 1 rank: end the job if no step completes for this long
    if (o->restart_dir) return MS_OK;
    ms_status st = ts_row(&s->rows, w, s->mag, s->fl);
    if (st == MS_OK) st = run_ana_row(s->ana, w, true);
    if (st == MS_OK && c->output.vtk) st = write_snapshot(w, c, s->ana, s->dir, s->snap_index++, s->series, s->mag != NULL);
    if (st == MS_OK && c->output.vtk) st = ms_fluid_write(s->fl, s->dir, ms_world_time(w), true);
    return st;
}

// The step count at which the next chunk of steps stops: the next output, shorter chunks for
// progress reports and MPI agreement (chunks do not change the results).
static int64_t run_next_stop(const run_state* s, int64_t now)
{
    int64_t next = s->total;
    int64_t cand[3] = {(now / s->stats_every + 1) * s->stats_every, (now / s->snap_every + 1) * s->snap_every,
                       s->ckpt_every ? (now / s->ckpt_every + 1) * s->ckpt_every : s->total};
    for (int k = 0; k < 3; k++) if (cand[k] < next) next = cand[k];
    if ((s->tty || s->logp) && next - now > 50) next = now + 50; // (chunks do not change the results)
    if (ms_parallel_active() && next - now > RUN_PAR_AGREE_STEPS) next = now + RUN_PAR_AGREE_STEPS;
    return next;
}

// The files due at step now: snapshot (particles and fluid), then the checkpoint set.
static ms_status run_outputs(run_state* s, int64_t now, bool last)
{
    const ms_case* c = s->c;
    ms_world* w = s->w;
    ms_status st = MS_OK;
    if (c->output.vtk && (now % s->snap_every == 0 || last)) {
        st = write_snapshot(w, c, s->ana, s->dir, s->snap_index++, s->series, s->mag != NULL);
        if (st == MS_OK) st = ms_fluid_write(s->fl, s->dir, ms_world_time(w), last);
    }
    if (st == MS_OK && ((s->ckpt_every && now % s->ckpt_every == 0) || last)) {
        st = write_checkpoint_set(w, s->fl, s->ana, &s->rows, s->dir, &s->ck_current);
        s->ck_build = true; // the build after it: once every rank agrees that the set was written (run_loop)
    }
    return st;
}

static void run_progress(run_state* s, int64_t now, bool last)
{
    if (s->tty && (ms_wtime() - s->last_prog > 0.5 || last)) {
        progress_line(s->w, s->total, s->t0, s->step0, last);
        s->last_prog = ms_wtime();
    }
    if (s->logp) {
        int64_t b = s->total > s->step0 ? (now - s->step0) * (100 / RUN_LOG_PERCENT) / (s->total - s->step0) : 0;
        if (b > s->log_bucket || ms_wtime() - s->last_prog >= RUN_LOG_SECONDS || last) {
            progress_log(s->w, s->total, s->t0, s->step0);
            s->last_prog = ms_wtime();
            s->log_bucket = b;
        }
    }
}

// Steps in chunks up to the next output, with the rows, files and progress due after each.
static ms_status run_loop(run_state* s)
{
    const ms_case* c = s->c;
    ms_world* w = s->w;
    ms_status st = MS_OK;
    while (st == MS_OK && ms_world_step_count(w) < s->total) {
        st = run_par_agree(MS_OK, interrupted, ms_world_step_count(w)); // under MPI: a signal on any rank stops all
        if (st != MS_OK) break;
        int64_t now = ms_world_step_count(w);
        int64_t next = run_next_stop(s, now);
        double ta = ms_wtime();
        st = ms_fluid_world_step(s->fl, w, next - now); // ms_world_step() without a fluid solver
        double tb = ms_wtime();
        s->tm.step += tb - ta;
        now = ms_world_step_count(w);
        st = run_par_agree(st, false, now); // an error on one rank ends every rank's loop here
        if (st != MS_OK) break;
        run_par_watchdog(c->watchdog); // steps completed: re-arm
        bool last = now >= s->total;
        if (now % s->stats_every == 0 || last) st = ts_row(&s->rows, w, s->mag, s->fl);
        if (st == MS_OK && (now % s->stats_every == 0 || now % s->snap_every == 0 || last))
            st = run_ana_row(s->ana, w, now % s->snap_every == 0 || last);
        double tc = ms_wtime();
        s->tm.analysis += tc - tb;
        if (st == MS_OK) st = run_outputs(s, now, last);
        st = run_par_agree(st, false, now); // (an output error on rank 0, e.g. a full disk, ends all ranks)
        if (st == MS_OK && s->ck_build && !last) st = ms_world_checkpoint_build(w); // collective under MPI; the restarted run builds here too
        s->ck_build = false;
        run_par_watchdog(c->watchdog);
        s->tm.output += ms_wtime() - tc;
        run_progress(s, now, last);
    }
    return st;
}

// The closing files (time series, analyses, summary.json, particles.csv), also after a failure,
// whose message is kept; returns the run's status.
static ms_status run_finish(run_state* s, ms_status st)
{
    ms_world* w = s->w;
    const char* msg = st != MS_OK ? ms_last_error() : NULL;
    char saved[2048];
    snprintf(saved, sizeof saved, "%s", msg ? msg : "");
    if (s->tty) fputc('\n', stderr);
    ms_status s2 = ts_close(&s->rows);
    ms_status s5 = run_ana_final(s->ana, w, s->dir);
    ms_status s3 = write_summary(s->dir, s->c, w, st, saved, ms_wtime() - s->t0, ms_world_step_count(w) - s->step0, s->threads, s->t_r,
                                 s->mag, s->fl, s->have_fem ? &s->fem_stats : NULL, s->ana, &s->tm, &s->mem);
    ms_status s4 = write_particles_csv(w, s->dir);
    if (st == MS_OK) st = s2 != MS_OK ? s2 : (s3 != MS_OK ? s3 : (s4 != MS_OK ? s4 : s5));
    if (saved[0]) ms_error(st, "%s", saved);
    return st;
}

// Stepping with the signal handlers of an interruptible run in place.
static ms_status run_steps(run_state* s)
{
    run_schedule(s);
    void (*old_int)(int) = signal(SIGINT, on_signal);
    void (*old_term)(int) = signal(SIGTERM, on_signal);
    interrupted = 0;
    ms_status st = run_initial(s);
    if (st == MS_OK) st = run_loop(s);
    st = run_finish(s, st);
    run_par_watchdog(0);
    signal(SIGINT, old_int);
    signal(SIGTERM, old_term);
    return st;
}

static void run_free(run_state* s)
{
    vtk_set_compression(false);
    if (s->rows.fd >= 0) close(s->rows.fd);
    ms_free(s->rows.buf, s->rows.cap);
    run_ana_free(&s->ana);
    vtk_series_destroy(&s->series);
    ms_world_destroy(&s->w); // frees the attached fluid and magnetic module too (it owns them)
    ms_fluid_destroy(&s->fl);
    ms_magnetic_destroy(&s->mag);
    ms_field_destroy(&s->fem_map);
    ms_fem_result_destroy(&s->fem);
    run_par_end();
}

ms_status ms_run(const ms_case* c, const ms_run_opts* o)
{
    run_state s = {.c = c, .o = o, .dir = o->outdir, .threads = 1, .rows = {NULL, 0, 0, -1}};
#ifdef MS_HAVE_OPENMP
    if (o->threads > 0) omp_set_num_threads(o->threads);
    s.threads = omp_get_max_threads();
#endif
    if (o->quiet) ms_log_set_level(MS_LOG_WARN);
    ms_par_reset(); // summary.json "parallel" records this run only
    ms_status st = run_open(&s);
    if (st != MS_OK) return st;
    st = run_attach(&s);
    if (st == MS_OK) {
        s.series = vtk_series_create();
        st = run_start(&s);
    }
    if (st == MS_OK) st = run_write_inputs(&s);
    if (st == MS_OK) st = run_steps(&s);
    run_free(&s);
    return st;
}
