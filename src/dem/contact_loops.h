// The contact loops of src/dem/contact.c, instantiated once per contact model: contact.c
// defines CONTACT_EVAL (the model's force evaluation, a contact_eval) and CONTACT_LOOP(name)
// (the names of this instantiation) and includes this file; it defines CONTACT_LOOP(half)
// (half lists, serial mode) and CONTACT_LOOP(full) (full lists, ordered mode).
// Not a header of its own: it uses contact.c's static kernels (pair_contact, walls_of).

// ---------------------------------------------------------------------------------------------
// Half-list driver (serial mode).

// Each pair once, into its slots; the forces on i as the first member of its pairs are summed
// here, in row order.
static void CONTACT_LOOP(half_pairs)(ms_world* w, dem_contact_sums* s)
{
    const contact_in K = contact_in_of(w);
    dem_pairs* P = &w->pairs;
    const size_t n = w->p.n;
    const double* restrict rad = K.rad; const double* restrict om = K.om;
    const int64_t* restrict start = P->start; const int64_t* restrict jj = P->j;
    double* restrict hist = P->hist; double* restrict fp = P->fpair; double* restrict up = P->upair;
    uint8_t* restrict touch = P->touch;
    const bool roll = K.roll;
    double* restrict rj = P->rpair_j;
    double* restrict f = w->p.f; double* restrict t = w->p.t;
    const bool pc = w->def.particle_contacts; // off: particles pass through each other (walls still act)
    size_t contacts = 0;
    double maxov = 0.0;
#pragma omp parallel for schedule(dynamic, 512) reduction(+ : contacts) reduction(max : maxov) if (DEM_PAR(w, n))
    for (size_t i = 0; i < n; i++) {
        MS_PAR_NOTE(DEM_PAIR_FORCES, i == 0);
        double Fi0 = 0, Fi1 = 0, Fi2 = 0, Ui0 = 0, Ui1 = 0, Ui2 = 0, Ri0 = 0, Ri1 = 0, Ri2 = 0;
        for (int64_t k = start[i]; k < start[i + 1]; k++) {
            size_t j = (size_t)jj[k];
            double d[3], rs;
            double dist2 = separation(&K, i, j, d, &rs);
            double* F = &fp[3 * k];
            double* U = &up[3 * k];
            if (dist2 >= rs * rs || !pc) {
                if (touch[k]) { // contact just ended: clear the slots once
                    F[0] = F[1] = F[2] = 0.0; U[0] = U[1] = U[2] = 0.0;
                    hist[3 * k] = hist[3 * k + 1] = hist[3 * k + 2] = 0.0;
                    if (roll) { rj[3 * k] = rj[3 * k + 1] = rj[3 * k + 2] = 0.0; }
                    touch[k] = 0;
                }
                continue;
            }
            touch[k] = 1;
            const dem_pair_coef* c;
            double fn = pair_contact(&K, CONTACT_EVAL, i, j, d, dist2, rs, &hist[3 * k], F, U, &c, &maxov, &contacts);
            Fi0 += F[0]; Fi1 += F[1]; Fi2 += F[2];
            Ui0 += U[0]; Ui1 += U[1]; Ui2 += U[2];
            if (roll) {
                double tr[3];
                rolling_torque(c->mu_roll, fn, rad[i], &om[3 * i], tr);
                Ri0 += tr[0]; Ri1 += tr[1]; Ri2 += tr[2];
                rolling_torque(c->mu_roll, fn, rad[j], &om[3 * j], &rj[3 * k]);
            }
        }
        f[3 * i] += Fi0; f[3 * i + 1] += Fi1; f[3 * i + 2] += Fi2;
        t[3 * i] += rad[i] * Ui0 + Ri0; t[3 * i + 1] += rad[i] * Ui1 + Ri1; t[3 * i + 2] += rad[i] * Ui2 + Ri2;
    }
    s->contacts = contacts;
    s->max_overlap = maxov;
}

// Gather the pair forces of each index as second member and add the wall contacts, per
// particle in a fixed order; then fold the ghost forces into their owners, in ghost order.
static void CONTACT_LOOP(half_gather)(ms_world* w, dem_contact_sums* s)
{
    const contact_in K = contact_in_of(w);
    dem_particles* p = &w->p;
    dem_pairs* P = &w->pairs;
    const size_t n = p->n, m = p->n + p->ng;
    double* restrict f = p->f; double* restrict t = p->t;
    const double* restrict rad = p->radius;
    const double* restrict fp = P->fpair; const double* restrict up = P->upair;
    const int64_t* restrict ts = P->tstart; const int64_t* restrict tp = P->tpair;
    const uint8_t* restrict touch = P->touch;
    const bool roll = w->any_rolling;
    const double* restrict rj = P->rpair_j;
    double maxov = 0.0;
    size_t wc = 0;
#pragma omp parallel for schedule(static) reduction(max : maxov) reduction(+ : wc) if (DEM_PAR(w, m))
    for (size_t i = 0; i < m; i++) {
        MS_PAR_NOTE(DEM_GATHER, i == 0);
        double F[3] = {0, 0, 0}, U[3] = {0, 0, 0}, R[3] = {0, 0, 0};
        // (the first-member sums were added by the pair loop)
        for (int64_t q = ts[i]; q < ts[i + 1]; q++) {
            int64_t k = tp[q];
            if (!touch[k]) continue; // its slots are zero
            F[0] -= fp[3 * k]; F[1] -= fp[3 * k + 1]; F[2] -= fp[3 * k + 2];
            add3(U, &up[3 * k]);
            if (roll) add3(R, &rj[3 * k]);
        }
        if (i < n) walls_of(&K, CONTACT_EVAL, i, F, U, R, &maxov, &wc);
        f[3 * i] += F[0]; f[3 * i + 1] += F[1]; f[3 * i + 2] += F[2];
        t[3 * i] += rad[i] * U[0] + R[0];
        t[3 * i + 1] += rad[i] * U[1] + R[1];
        t[3 * i + 2] += rad[i] * U[2] + R[2];
    }
    if (maxov > s->max_overlap) s->max_overlap = maxov;
    s->wall_contacts = wc;
    for (size_t gi = n; gi < m; gi++) {
        size_t src = (size_t)p->ghost_src[gi];
        for (int c = 0; c < 3; c++) { p->f[3 * src + c] += p->f[3 * gi + c]; p->t[3 * src + c] += p->t[3 * gi + c]; }
    }
}

// ---------------------------------------------------------------------------------------------
// Full-list driver (ordered mode, src/dem/ordered.c): each owned particle's contacts from its
// own side in partner-id order, then its walls in wall order. The spring in w->oc.hist is i's
// own (directed) copy. Ghost rows get no forces: their owners compute them.
static void CONTACT_LOOP(full)(ms_world* w, dem_contact_sums* s)
{
    const contact_in K = contact_in_of(w);
    const dem_full_list* L = &w->oc;
    const size_t n = w->p.n;
    const double* restrict rad = K.rad; const double* restrict om = K.om;
    const bool roll = K.roll;
    const bool pc = w->def.particle_contacts;
    double* restrict f = w->p.f; double* restrict t = w->p.t;
    size_t contacts = 0, wc = 0;
    double maxov = 0.0, wmax = 0.0;
#pragma omp parallel for schedule(dynamic, 512) reduction(+ : contacts, wc) reduction(max : maxov, wmax) if (DEM_PAR(w, n))
    for (size_t i = 0; i < n; i++) {
        MS_PAR_NOTE(DEM_ORDERED_CONTACTS, i == 0);
        double F[3] = {0, 0, 0}, U[3] = {0, 0, 0}, R[3] = {0, 0, 0};
        for (int64_t k = L->start[i]; k < L->start[i + 1]; k++) {
            size_t j = (size_t)L->j[k];
            double* xi = &L->hist[3 * k];
            double d[3], rs;
            double dist2 = separation(&K, i, j, d, &rs);
            if (dist2 >= rs * rs || !pc) { xi[0] = xi[1] = xi[2] = 0.0; continue; }
            const dem_pair_coef* c;
            double Fp[3], Up[3];
            double fn = pair_contact(&K, CONTACT_EVAL, i, j, d, dist2, rs, xi, Fp, Up, &c, &maxov, &contacts);
            add3(F, Fp);
            add3(U, Up);
            if (roll) {
                double tr[3];
                rolling_torque(c->mu_roll, fn, rad[i], &om[3 * i], tr);
                add3(R, tr);
            }
        }
        walls_of(&K, CONTACT_EVAL, i, F, U, R, &wmax, &wc);
        f[3 * i] += F[0]; f[3 * i + 1] += F[1]; f[3 * i + 2] += F[2];
        t[3 * i] += rad[i] * U[0] + R[0]; t[3 * i + 1] += rad[i] * U[1] + R[1]; t[3 * i + 2] += rad[i] * U[2] + R[2];
    }
    s->max_overlap = wmax > maxov ? wmax : maxov;
    s->contacts = contacts;
    s->wall_contacts = wc;
}

static void CONTACT_LOOP(half)(ms_world* w, dem_contact_sums* s)
{
    CONTACT_LOOP(half_pairs)(w, s);
    CONTACT_LOOP(half_gather)(w, s);
}

#undef CONTACT_EVAL
#undef CONTACT_LOOP
