// Fluid output: VTK ImageData snapshots (.vti, cell data) in a ParaView series (.pvd), and the
// binary state for restarts.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "magsep/internal/fileio.h"
#include "fluid/fluid_internal.h"
#include "magsep/internal/vtk.h"
#include "magsep/parallel.h"

void fl_output_destroy(ms_fluid* f)
{
    vtk_series* s = f->series;
    vtk_series_destroy(&s);
    f->series = NULL;
}

// The particle force density at the cells (the mean of each component's two faces) of the
// rank's own cell layers, from the face source src kept on its slab (fluid_internal.h fl_slab;
// the whole grid unless distributed), 3 per cell in cell order; frc holds them.
static void cell_force(const ms_fluid* f, double* frc)
{
    const fl_grid* G = &f->gl;
    size_t q = 0;
    for (int k = 0; k < G->n[2]; k++)
        for (int j = 0; j < G->n[1]; j++)
            for (int i = 0; i < G->n[0]; i++, q++) {
                const size_t m = fl_idx(G, i, j, k);
                for (int c = 0; c < 3; c++) frc[3 * q + c] = c < G->dim ? 0.5 * (f->src[c][m] + f->src[c][m + G->st[c]]) : 0.0;
            }
}

// frc_all: the distributed fluid's cell forces gathered on rank 0 (NULL: from src here).
static ms_status write_vti(ms_fluid* f, const char* path, const double* frc_all)
{
    const fl_grid* G = &f->g;
    const int n0 = G->n[0], n1 = G->n[1], n2 = G->n[2];
    const size_t nc = (size_t)G->ncells;
    double* vel = ms_alloc(nc * 3 * sizeof(double));
    double* vor = ms_alloc(nc * 3 * sizeof(double));
    double* frc = ms_alloc(nc * 3 * sizeof(double));
    double* pr = ms_alloc(nc * sizeof(double));
    double* ep = ms_alloc(nc * sizeof(double));
    double* dv = ms_alloc(nc * sizeof(double));
    // k, epsilon and nu_t only with the turbulence model (they are written only then)
    const size_t ntb = f->turb ? nc : 1;
    double* tk = ms_alloc(ntb * sizeof(double));
    double* te = ms_alloc(ntb * sizeof(double));
    double* tn = ms_alloc(ntb * sizeof(double));
    uint8_t* so = ms_alloc(nc);
    ms_status st = MS_OK;
    if (!vel || !vor || !frc || !pr || !ep || !dv || !so || !tk || !te || !tn) { st = ms_error(MS_ERR_NOMEM, "fluid: out of memory (output)"); goto out; }
    const bool ns = f->def.solver == MS_FLUID_NAVIER_STOKES;
    size_t q = 0;
    for (int k = 0; k < n2; k++)
        for (int j = 0; j < n1; j++)
            for (int i = 0; i < n0; i++, q++) {
                size_t m = fl_idx(G, i, j, k);
                double x[3];
                fl_node_pos(G, 3, i, j, k, x);
                double u[3] = {0, 0, 0};
                if (ns) {
                    double d = 0;
                    for (int c = 0; c < G->dim; c++) {
                        u[c] = 0.5 * (f->u[c][m] + f->u[c][m + G->st[c]]);
                        d += (f->u[c][m + G->st[c]] - f->u[c][m]) / G->h[c];
                    }
                    dv[q] = d;
                    pr[q] = f->p[m];
                } else {
                    ms_fluid_velocity(f, x, u);
                    pr[q] = ms_fluid_pressure(f, x);
                    dv[q] = 0;
                }
                for (int c = 0; c < 3; c++) vel[3 * q + c] = u[c];
                ep[q] = f->eps[m];
                so[q] = f->solid_cell ? f->solid_cell[m] : 0;
                if (f->turb) {
                    tk[q] = fl_turb_k(f)[m];
                    te[q] = fl_turb_eps(f)[m];
                    tn[q] = f->nut ? f->nut[m] : 0;
                }
            }
    if (frc_all) memcpy(frc, frc_all, nc * 3 * sizeof(double));
    else cell_force(f, frc);
    // vorticity from the cell-centred velocity (central differences, one-sided at the edges)
    q = 0;
    for (int k = 0; k < n2; k++)
        for (int j = 0; j < n1; j++)
            for (int i = 0; i < n0; i++, q++) {
                double g[3][3] = {{0}}; // g[c][d] = du_c/dx_d
                int id[3] = {i, j, k};
                const size_t str[3] = {1, (size_t)n0, (size_t)n0 * (size_t)n1};
                for (int d = 0; d < G->dim; d++) {
                    int lo = id[d] > 0 ? id[d] - 1 : (G->per[d] ? G->n[d] - 1 : id[d]);
                    int hi = id[d] < G->n[d] - 1 ? id[d] + 1 : (G->per[d] ? 0 : id[d]);
                    size_t ql = q + (size_t)((ptrdiff_t)(lo - id[d]) * (ptrdiff_t)str[d]);
                    size_t qh = q + (size_t)((ptrdiff_t)(hi - id[d]) * (ptrdiff_t)str[d]);
                    double span = (G->per[d] ? 2.0 : (double)((id[d] < G->n[d] - 1) + (id[d] > 0))) * G->h[d];
                    if (span <= 0) continue;
                    for (int c = 0; c < 3; c++) g[c][d] = (vel[3 * qh + c] - vel[3 * ql + c]) / span;
                }
                vor[3 * q + 0] = g[2][1] - g[1][2];
                vor[3 * q + 1] = g[0][2] - g[2][0];
                vor[3 * q + 2] = g[1][0] - g[0][1];
            }
    {
        vtk_array a[11];
        int na = 0;
        a[na++] = (vtk_array){"velocity", VTK_F64, 3, vel};
        a[na++] = (vtk_array){"pressure", VTK_F64, 1, pr};
        a[na++] = (vtk_array){"void_fraction", VTK_F64, 1, ep};
        a[na++] = (vtk_array){"particle_force", VTK_F64, 3, frc};
        a[na++] = (vtk_array){"solid", VTK_U8, 1, so};
        a[na++] = (vtk_array){"vorticity", VTK_F64, 3, vor};
        if (ns) a[na++] = (vtk_array){"divergence", VTK_F64, 1, dv};
        if (f->turb) {
            a[na++] = (vtk_array){"k", VTK_F64, 1, tk};
            a[na++] = (vtk_array){"epsilon", VTK_F64, 1, te};
            a[na++] = (vtk_array){"nu_t", VTK_F64, 1, tn};
        }
        int ncell[3] = {n0, n1, G->dim == 3 ? n2 : 0};
        double org[3] = {G->lo[0], G->lo[1], G->dim == 3 ? G->lo[2] : 0.5 * (G->lo[2] + G->hi[2])};
        st = vtk_write_image(path, org, G->h, ncell, NULL, 0, a, na);
    }
out:
    ms_free(vel, 0); ms_free(vor, 0); ms_free(frc, 0); ms_free(pr, 0); ms_free(ep, 0); ms_free(dv, 0); ms_free(so, 0);
    ms_free(tk, 0); ms_free(te, 0); ms_free(tn, 0);
    return st;
}

ms_status ms_fluid_write(ms_fluid* f, const char* dir, double time, bool force)
{
    if (!f || f->def.solver == MS_FLUID_NONE) return MS_OK;
    if (!force) {
        if (!f->def.output) return MS_OK;
        if (f->def.output_interval > 0 && time < f->next_output - 1e-12 * fabs(time)) return MS_OK;
    }
    if (!f->series) {
        f->series = vtk_series_create();
        if (!f->series) return ms_error(MS_ERR_NOMEM, "out of memory");
    }
    char path[4400], rel[256];
    snprintf(path, sizeof path, "%s/fluid", dir);
    MS_TRY(core_mkdir_p(path));
    snprintf(rel, sizeof rel, "fluid/fluid_%06d.vti", f->out_index);
    snprintf(path, sizeof path, "%s/%s", dir, rel);
    // under mpirun every rank holds the same fluid (replicated, or gathered after each step) and
    // only rank 0's folder is the run's: the others keep the series' count, not the snapshot's
    // arrays (a rank's memory peak, docs/parallel.md "Memory per rank")
    // (the distributed fluid's particle forces come from the slabs: gathered onto rank 0 first)
    const bool root = ms_parallel_rank() == 0;
    double* frc_all = NULL;
    if (f->sl.on) {
        const size_t own = (size_t)f->gl.ncells * 3, all = root ? (size_t)f->g.ncells * 3 : 1;
        double* mine = ms_alloc(own * sizeof(double));
        frc_all = ms_alloc(all * sizeof(double));
        if (!mine || !frc_all) {
            if (mine) ms_free(mine, 0);
            if (frc_all) ms_free(frc_all, 0);
            return ms_error(MS_ERR_NOMEM, "fluid: out of memory (output)");
        }
        // the faces along the slab axis above the top layer are the upper neighbour's: their src
        // (with the semi-implicit drag less the impulse given, which each rank holds for its own
        // faces only) comes by the halo exchange, for these cell values only (a periodic axis
        // would wrap face 0 into the ghost layers that the fluid state holds as the whole grid's)
        const size_t pl = f->sl.plane;
        double* a = f->src[f->sl.ax];
        double* lo = a, *hi = a + (size_t)(f->gl.n[f->sl.ax] + f->gl.g[f->sl.ax]) * pl; // layers -1; n, n + 1
        double* keep = ms_alloc(3 * pl * sizeof(double));
        if (!keep) {
            ms_free(mine, 0);
            ms_free(frc_all, 0);
            return ms_error(MS_ERR_NOMEM, "fluid: out of memory (output)");
        }
        memcpy(keep, lo, pl * sizeof(double));
        memcpy(keep + pl, hi, 2 * pl * sizeof(double));
        fl_slab_exchange(f, a);
        cell_force(f, mine);
        memcpy(lo, keep, pl * sizeof(double));
        memcpy(hi, keep + pl, 2 * pl * sizeof(double));
        ms_free(keep, 0);
        ms_status st = fl_slab_gather_cells_root(f, mine, 3, frc_all);
        ms_free(mine, 0);
        if (st != MS_OK) { ms_free(frc_all, 0); return st; }
    }
    ms_status st = root ? write_vti(f, path, frc_all) : MS_OK;
    if (frc_all) ms_free(frc_all, 0);
    MS_TRY(st);
    MS_TRY(vtk_series_add(f->series, time, rel, 0));
    snprintf(path, sizeof path, "%s/fluid.pvd", dir);
    MS_TRY(vtk_series_write(f->series, path));
    f->out_index++;
    if (f->def.output_interval > 0) {
        if (!isfinite(f->next_output)) f->next_output = time;
        while (f->next_output <= time * (1 + 1e-12)) f->next_output += f->def.output_interval;
    }
    return MS_OK;
}

ms_status ms_fluid_series_restore(ms_fluid* f, const char* pvd_path)
{
    if (!f || f->def.solver == MS_FLUID_NONE) return MS_OK;
    if (!f->series) {
        f->series = vtk_series_create();
        if (!f->series) return ms_error(MS_ERR_NOMEM, "out of memory");
    }
    int next = 0;
    vtk_series_load_until(f->series, pvd_path, f->t, &next);
    if (next > f->out_index) f->out_index = next;
    return MS_OK;
}

// ---- restart state ---------------------------------------------------------------------------

static const char MAGIC[8] = {'M', 'S', 'F', 'L', 'U', 'I', 'D', '3'}; // 2: CRC-32 trailer (core_afile_commit_checked); 3: drag scheme

typedef struct fl_header {
    char magic[8];
    int32_t n[3], solver, turb, have_prev, semi, pad;
    double t, dt_prev, acc_time;
    int64_t step, out_index, next_couple;
    double next_output;
} fl_header;

// The arrays of the restart state, in file order (one list for saving and loading), each of
// the whole grid's size in the file. slab[k]: the array is kept on the rank's slab (f->gl, the
// whole grid unless distributed). NULL: a z component of a 2-D flow, which is not allocated
// and is zero (the file keeps its place).
enum { STATE_MAX = 24 };
static int state_arrays(ms_fluid* f, double* arr[STATE_MAX], bool slab[STATE_MAX])
{
    int na = 0;
#define ADD(a, s) (slab[na] = (s), arr[na++] = (a))
    ADD(f->eps, false);
    ADD(f->acc_vol, false);
    for (int c = 0; c < 3; c++) { ADD(f->src[c], true); ADD(f->acc_imp[c], false); }
    if (f->given[0]) // semi-implicit drag: the impulse already given
        for (int c = 0; c < 3; c++) ADD(f->given[c], true);
    if (f->def.solver == MS_FLUID_NAVIER_STOKES) {
        for (int c = 0; c < 3; c++) { ADD(f->u[c], false); ADD(f->nprev[c], true); }
        ADD(f->p, false);
        ADD(f->phi, true);
        if (f->turb) { ADD(fl_turb_k(f), false); ADD(fl_turb_eps(f), false); }
    }
#undef ADD
    return na;
}

// Write n zero doubles (the z components of a 2-D flow).
static bool write_zeros(core_afile* af, size_t n)
{
    static const double zero[1024];
    bool ok = true;
    for (size_t k = 0; k < n && ok; k += 1024) ok = core_afile_write(af, zero, sizeof(double) * (n - k < 1024 ? n - k : 1024));
    return ok;
}

ms_status ms_fluid_save(const ms_fluid* f, const char* path)
{
    if (!f) return MS_OK;
    // under mpirun every rank calls; rank 0 writes. With the distributed fluid the arrays kept
    // per slab are gathered onto rank 0 one at a time (collective: every rank takes part in
    // every gather, also when rank 0 cannot write)
    const bool root = ms_parallel_rank() == 0;
    if (!root && !f->sl.on) return MS_OK;
    const size_t N = f->g.size;
    double* arr[STATE_MAX];
    bool slab[STATE_MAX];
    int na = state_arrays((ms_fluid*)f, arr, slab);
    double* whole = NULL; // rank 0: a slab array gathered
    if (f->sl.on && root) whole = fl_alloc(&f->g);
    if (!root) {
        for (int k = 0; k < na; k++)
            if (slab[k] && arr[k]) fl_slab_gather_root(f, arr[k], NULL);
        return MS_OK;
    }
    core_afile af;
    ms_status st = f->sl.on && !whole ? MS_ERR_NOMEM : core_afile_open(&af, path);
    fl_header h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, MAGIC, 8);
    for (int a = 0; a < 3; a++) h.n[a] = f->g.n[a];
    h.solver = f->def.solver;
    h.turb = f->turb != NULL;
    h.have_prev = f->have_prev;
    h.semi = f->given[0] != NULL;
    h.next_couple = f->next_couple;
    h.t = f->t;
    h.dt_prev = f->dt_prev;
    h.acc_time = f->acc_time;
    h.step = f->step;
    h.out_index = f->out_index;
    h.next_output = f->next_output;
    bool ok = st == MS_OK && core_afile_write(&af, &h, sizeof h);
    for (int k = 0; k < na; k++) {
        const double* a = arr[k];
        if (a && slab[k] && f->sl.on) {
            // (2-D: its k = 1 block stays zero, as the whole grid's; without it rank 0 cannot
            // take part, and the others wait: an allocation failure is not a collective decision)
            if (whole) fl_slab_gather_root(f, a, whole);
            a = whole;
        }
        if (ok) ok = a ? core_afile_write(&af, a, sizeof(double) * N) : write_zeros(&af, N);
    }
    if (whole) fl_free(&whole);
    if (st != MS_OK) return st == MS_ERR_NOMEM ? ms_error(st, "fluid: out of memory (fluid state)") : st;
    return core_afile_commit_checked(&af); // (reports a failed write with its reason)
}

ms_status ms_fluid_load(ms_fluid* f, const char* path)
{
    if (!f) return MS_OK;
    unsigned char* buf = NULL;
    size_t len = 0;
    MS_TRY(core_read_checked(path, "fluid state", (size_t)1 << 42, &buf, &len, NULL));
    fl_header h;
    ms_status st = MS_OK;
    const size_t N = f->g.size;
    double* arr[STATE_MAX];
    bool slab[STATE_MAX];
    int na = state_arrays(f, arr, slab);
    if (len < sizeof h || (memcpy(&h, buf, sizeof h), memcmp(h.magic, MAGIC, 8) != 0))
        st = ms_error(MS_ERR_INPUT, "%s is not a magsep fluid state of this version", path);
    else if (h.n[0] != f->g.n[0] || h.n[1] != f->g.n[1] || h.n[2] != f->g.n[2] || h.solver != (int)f->def.solver ||
             h.turb != (f->turb != NULL))
        st = ms_error(MS_ERR_INPUT, "%s: the fluid state is of another grid or model (%d x %d x %d cells)", path, h.n[0], h.n[1], h.n[2]);
    else if (h.semi != (f->given[0] != NULL))
        st = ms_error(MS_ERR_INPUT, "%s: the fluid state was saved with fluid.coupling.drag_scheme: %s (this case: %s)", path,
                      h.semi ? "semi-implicit" : "explicit (or one-way)", f->given[0] ? "semi-implicit" : "explicit (or one-way)");
    else if (len - sizeof h != (size_t)na * N * sizeof(double))
        st = ms_error(MS_ERR_INPUT, "%s: corrupt fluid state: %zu bytes of arrays, expected %zu", path, len - sizeof h,
                      (size_t)na * N * sizeof(double));
    else if (!(isfinite(h.t) && h.t >= 0) || !(isfinite(h.dt_prev) && h.dt_prev >= 0) ||
             !(isfinite(h.acc_time) && h.acc_time >= 0) || h.step < 0 || h.next_couple < 0 || h.out_index < 0 || h.out_index > INT32_MAX ||
             isnan(h.next_output) || (h.have_prev != 0 && h.have_prev != 1))
        st = ms_error(MS_ERR_INPUT, "%s: corrupt fluid state: time %g s, previous dt %g s, step %lld or output index %lld "
                      "out of range", path, h.t, h.dt_prev, (long long)h.step, (long long)h.out_index);
    // (a slab array takes its slab's part of the whole grid's values: local q is the whole grid's
    // q + shift, fluid_internal.h fl_slab; a z component of a 2-D flow is skipped)
    const size_t NL = fl_sweep_size(f);
    for (int k = 0; k < na && st == MS_OK; k++) {
        const double* from = (const double*)(buf + sizeof h + (size_t)k * N * sizeof(double));
        if (!arr[k]) continue;
        if (slab[k] && f->sl.on) memcpy(arr[k], from + f->sl.shift, NL * sizeof(double));
        else memcpy(arr[k], from, N * sizeof(double));
    }
    ms_free(buf, len + CORE_TRAILER_BYTES);
    if (st != MS_OK) return st;
    f->t = h.t;
    f->dt_prev = h.dt_prev;
    f->have_prev = h.have_prev != 0;
    f->acc_time = h.acc_time;
    f->next_couple = h.next_couple;
    f->step = h.step;
    f->out_index = (int)h.out_index;
    f->next_output = h.next_output;
    f->eps_valid = true;
    cp_impulse_to_rank0(f, true); // the saved reactions are the sum over the ranks: rank 0 holds them
    return MS_OK;
}
