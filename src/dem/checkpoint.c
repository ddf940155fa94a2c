// Checkpoints: the complete dynamic state in a versioned binary file, written atomically.
// A run restarted from a checkpoint continues bit for bit as the uninterrupted run, because the
// driver forces a neighbour-list rebuild right after every checkpoint in both cases.
#include <stdio.h>
#include <string.h>

#include "core/fileio.h"
#include "dem/world.h"

#define CK_MAGIC "MAGSEPCK"
#define CK_VERSION 2u

typedef struct ck_header {
    char magic[8];
    uint32_t version, pad;
    int32_t nmat, nsets, nwalls, nuser_walls;
    uint64_t n, npairs_hist, nwall_hist;
    double time, skin, rmax;
    int64_t step, next_id, removed, inserted, builds;
    uint64_t fingerprint; // domain, walls and particle sets of the case
} ck_header;

static uint64_t fnv(uint64_t h, const void* data, size_t n)
{
    const unsigned char* p = data;
    for (size_t k = 0; k < n; k++) { h ^= p[k]; h *= 1099511628211ULL; }
    return h;
}

// What a restart must not change: the domain, the walls and the particle sets (by name).
static uint64_t case_fingerprint(const ms_world* w)
{
    uint64_t h = 1469598103934665603ULL;
    h = fnv(h, w->def.lo, sizeof w->def.lo);
    h = fnv(h, w->def.hi, sizeof w->def.hi);
    h = fnv(h, w->def.periodic, sizeof w->def.periodic);
    for (int k = 0; k < w->nuser_walls; k++) {
        const ms_wall_def* d = &w->user_walls[k];
        h = fnv(h, &d->type, sizeof d->type);
        h = fnv(h, d->point, sizeof d->point); h = fnv(h, d->normal, sizeof d->normal);
        h = fnv(h, d->lo, sizeof d->lo); h = fnv(h, d->hi, sizeof d->hi);
        h = fnv(h, d->center, sizeof d->center); h = fnv(h, d->axis, sizeof d->axis);
        h = fnv(h, &d->radius, sizeof d->radius); h = fnv(h, &d->length, sizeof d->length);
        h = fnv(h, &d->inside, sizeof d->inside);
    }
    for (int k = 0; k < w->nsets; k++) h = fnv(h, w->sets[k].name, strlen(w->sets[k].name) + 1);
    return h;
}

#define W_ARR(ptr, bytes) do { if ((bytes) > 0 && fwrite((ptr), 1, (bytes), fp) != (bytes)) goto fail; } while (0)
#define R_ARR(ptr, bytes) do { if ((bytes) > 0 && fread((ptr), 1, (bytes), fp) != (bytes)) goto fail; } while (0)

static int nz3(const double* h) { return h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0; }

ms_status ms_world_save(const ms_world* w, const char* path)
{
    return w->ops->save(w, path); // ordered mode: gathered on rank 0 in id order
}

/// Write the checkpoint of world w with the particles p. rec != NULL: the history records
/// (npair particle records, then nwall wall records) instead of the world's lists.
ms_status dem_checkpoint_write(const ms_world* w, const dem_particles* p, const dem_hist_rec* rec, size_t npair,
                               size_t nwall, const char* path)
{
    const dem_pairs* P = &w->pairs;
    const dem_wall_pairs* W = &w->wpairs;
    ck_header h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, CK_MAGIC, 8);
    h.version = CK_VERSION;
    h.nmat = w->nmat; h.nsets = w->nsets; h.nwalls = w->nwalls; h.nuser_walls = w->nuser_walls;
    h.n = p->n;
    size_t nb = w->n_built < p->n ? w->n_built : p->n;
    if (rec) { h.npairs_hist = npair; h.nwall_hist = nwall; }
    else if (w->pending_hist) { h.npairs_hist = w->npending_hist; h.nwall_hist = w->npending_whist; }
    else {
        for (size_t i = 0; i < nb && P->npairs; i++)
            for (int64_t k = P->start[i]; k < P->start[i + 1]; k++) h.npairs_hist += nz3(&P->hist[3 * k]);
        for (size_t i = 0; i < nb && W->npairs; i++)
            for (int64_t k = W->start[i]; k < W->start[i + 1]; k++) h.nwall_hist += nz3(&W->hist[3 * k]);
    }
    h.time = w->time; h.skin = w->skin; h.rmax = w->rmax;
    h.step = w->step; h.next_id = w->next_id; h.removed = w->removed; h.inserted = w->inserted; h.builds = w->builds;
    h.fingerprint = case_fingerprint(w);

    core_afile af;
    MS_TRY(core_afile_open(&af, path));
    FILE* fp = af.fp;
    size_t n = p->n;
    W_ARR(&h, sizeof h);
    W_ARR(w->set_state, sizeof(dem_set_state) * (size_t)w->nsets);
    if (gsl_rng_fwrite(fp, w->rng) != 0) goto fail;
    W_ARR(p->x, 24 * n); W_ARR(p->v, 24 * n); W_ARR(p->w, 24 * n); W_ARR(p->f, 24 * n); W_ARR(p->t, 24 * n);
    W_ARR(p->radius, 8 * n); W_ARR(p->mass, 8 * n); W_ARR(p->inv_mass, 8 * n); W_ARR(p->inv_inertia, 8 * n);
    W_ARR(p->material, 4 * n); W_ARR(p->set, 4 * n); W_ARR(p->id, 8 * n); W_ARR(p->flags, n);
    W_ARR(p->moment, 24 * n); W_ARR(p->hloc, 24 * n); W_ARR(p->fmag, 24 * n);
    if (rec) {
        W_ARR(rec, sizeof(dem_hist_rec) * (npair + nwall));
    } else if (w->pending_hist) {
        W_ARR(w->pending_hist, sizeof(dem_hist_rec) * (w->npending_hist + w->npending_whist));
    } else {
        for (size_t i = 0; i < nb && P->npairs; i++)
            for (int64_t k = P->start[i]; k < P->start[i + 1]; k++)
                if (nz3(&P->hist[3 * k])) {
                    dem_hist_rec r = {p->id[i], P->jid[k], {P->hist[3 * k], P->hist[3 * k + 1], P->hist[3 * k + 2]}};
                    W_ARR(&r, sizeof r);
                }
        for (size_t i = 0; i < nb && W->npairs; i++)
            for (int64_t k = W->start[i]; k < W->start[i + 1]; k++)
                if (nz3(&W->hist[3 * k])) {
                    dem_hist_rec r = {p->id[i], W->wall[k], {W->hist[3 * k], W->hist[3 * k + 1], W->hist[3 * k + 2]}};
                    W_ARR(&r, sizeof r);
                }
    }
    return core_afile_commit(&af);
fail:
    core_afile_abort(&af);
    return ms_error(MS_ERR_IO, "writing checkpoint %s failed", path);
}

ms_status ms_world_load(ms_world* w, const char* path)
{
    FILE* fp = fopen(path, "rb");
    if (!fp) return ms_error(MS_ERR_IO, "cannot open checkpoint %s", path);
    ck_header h;
    dem_particles* p = &w->p;
    if (fread(&h, sizeof h, 1, fp) != 1 || memcmp(h.magic, CK_MAGIC, 8) != 0) {
        fclose(fp);
        return ms_error(MS_ERR_IO, "%s is not a magsep checkpoint", path);
    }
    if (h.version != CK_VERSION) {
        fclose(fp);
        return ms_error(MS_ERR_IO, "%s: checkpoint version %u, this magsep reads version %u", path, h.version, CK_VERSION);
    }
    if (h.nmat != w->nmat || h.nsets != w->nsets || h.nuser_walls != w->nuser_walls) {
        fclose(fp);
        return ms_error(MS_ERR_INPUT, "%s: the checkpoint was written for a case with %d materials, %d particle sets and %d walls; "
                        "this case has %d, %d and %d", path, h.nmat, h.nsets, h.nuser_walls, w->nmat, w->nsets, w->nuser_walls);
    }
    if (h.fingerprint != case_fingerprint(w)) {
        fclose(fp);
        return ms_error(MS_ERR_INPUT, "%s was written for a case with another domain, other walls or other particle sets; "
                        "a restart may change numerics, output and material properties only", path);
    }
    size_t n = (size_t)h.n;
    ms_status st = dem_particles_reserve(p, n + 1);
    if (st != MS_OK) { fclose(fp); return st; }
    p->n = n; p->ng = 0;
    R_ARR(w->set_state, sizeof(dem_set_state) * (size_t)w->nsets);
    if (gsl_rng_fread(fp, w->rng) != 0) goto fail;
    R_ARR(p->x, 24 * n); R_ARR(p->v, 24 * n); R_ARR(p->w, 24 * n); R_ARR(p->f, 24 * n); R_ARR(p->t, 24 * n);
    R_ARR(p->radius, 8 * n); R_ARR(p->mass, 8 * n); R_ARR(p->inv_mass, 8 * n); R_ARR(p->inv_inertia, 8 * n);
    R_ARR(p->material, 4 * n); R_ARR(p->set, 4 * n); R_ARR(p->id, 8 * n); R_ARR(p->flags, n);
    R_ARR(p->moment, 24 * n); R_ARR(p->hloc, 24 * n); R_ARR(p->fmag, 24 * n);
    {
        size_t nh = (size_t)(h.npairs_hist + h.nwall_hist);
        ms_free(w->pending_hist, 0);
        w->pending_hist = ms_alloc(sizeof(dem_hist_rec) * (nh + 1));
        if (!w->pending_hist) { fclose(fp); return ms_error(MS_ERR_NOMEM, "out of memory reading %s", path); }
        R_ARR(w->pending_hist, sizeof(dem_hist_rec) * nh);
        w->npending_hist = (size_t)h.npairs_hist;
        w->npending_whist = (size_t)h.nwall_hist;
    }
    fclose(fp);
    w->time = h.time; w->skin = h.skin; w->rmax = h.rmax; w->step = h.step;
    w->next_id = h.next_id; w->removed = h.removed; w->inserted = h.inserted; w->builds = h.builds;
    w->n_built = 0;
    w->pairs.npairs = 0;
    w->wpairs.npairs = 0;
    w->need_rebuild = true;
    w->lists_valid = false;
    for (size_t i = 0; i < n; i++)
        if (p->material[i] < 0 || p->material[i] >= w->nmat) return ms_error(MS_ERR_IO, "%s: corrupt particle data", path);
    if (w->rank != 0) { // distributed (rank is 0 when serial): rank 0 holds the particles until the first rebuild
        p->n = 0;
        w->npending_hist = w->npending_whist = 0;
        w->removed = 0; // a total over the ranks
    }
    return MS_OK;
fail:
    fclose(fp);
    return ms_error(MS_ERR_IO, "%s: truncated or unreadable checkpoint", path);
}
