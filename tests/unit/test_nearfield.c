// The near-field correction of the DEM magnetic path (magnetic.near_field, src/magnetic/nearfield.c;
// docs/magnetics.md, "The near-field correction in the DEM path"):
//   - the exact-pair table against the two-sphere series at points between its nodes;
//   - two spheres through the DEM path against the exact two-sphere solution (moments and forces,
//     field along, across and at 45 degrees, chi 1, 3, 10, L/d from contact to 6);
//   - 3- and 5-sphere chains through the DEM path against the study models of the verification
//     library (ms_cluster_pair_model, an independent dense implementation);
//   - nonlinear laws: equal to the linear correction at low field, none at saturation;
//   - threads 1 vs 2 bitwise (400 periodic particles, 10 steps with list rebuilds; linear and, for
//     pair-hybrid, saturating at the edge);
//   - the saturation edge: the cycles converge where the old on/off weight had no fixed point.
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef MS_HAVE_OPENMP
#include <omp.h>
#endif

#include "field/field.h"
#include "magnetic/magnetic_internal.h"
#include "magnetic/nearfield.h"
#include "magsep/cluster.h"
#include "magsep/magnetic.h"
#include "magsep/two_sphere.h"
#include "test_util.h"
#include "magnetic_world.h"

// ---------------------------------------------------------------------------------------------
// The table: cubic in log(L - 2 + g0), against the series at the midpoints between nodes.
static void test_table(void** state)
{
    (void)state;
    const double chis[] = {1.0, 3.0, 10.0};
    for (int a = 0; a < 3; a++) {
        mag_nf_table t;
        double t0 = ms_wtime();
        assert_int_equal(mag_nf_table_build(chis[a], 6.1, 0, &t), MS_OK);
        double tb = ms_wtime() - t0, worst[4] = {0, 0, 0, 0};
        for (int k = 1; k < t.nt - 2; k += 3) {
            double u = t.u0 + (k + 0.5) * t.du, L = 2.0 + u * u * u * u - 0.005; // u = (L - 2 + 0.005)^(1/4)
            if (L < 2.0 || L > 6.0) continue;
            ms_two_sphere s;
            ms_status st = ms_two_sphere_exact(chis[a], L, L < 2.02 ? 1e-8 : 1e-10, 0, &s);
            assert_true(st == MS_OK || (st == MS_ERR_NOT_CONVERGED && s.rel_change < 1e-6));
            double ex[4] = {s.A1_par, s.A1_perp, s.F_par, s.F_perp}, v[4];
            mag_nf_table_eval(&t, L, v);
            for (int q = 0; q < 4; q++) {
                double e = fabs(v[q] - ex[q]) / fabs(ex[q]);
                if (e > worst[q]) worst[q] = e;
            }
        }
        // contact is a node; overlap takes the contact value
        double vc[4], vo[4];
        mag_nf_table_eval(&t, 2.0, vc);
        mag_nf_table_eval(&t, 1.9, vo);
        for (int q = 0; q < 4; q++) assert_true(vc[q] == vo[q]);
        print_message("chi %g: table of %d nodes in %.2f s; worst relative error A_par %.2e A_perp %.2e F_par %.2e F_perp %.2e\n",
                      chis[a], t.nt, tb, worst[0], worst[1], worst[2], worst[3]);
        for (int q = 0; q < 4; q++) assert_true(worst[q] < 1e-4);
        mag_nf_table_free(&t);
    }
}

// ---------------------------------------------------------------------------------------------
// Two spheres through the DEM path: a = 1 m, H0 = 1 A/m, mu_f = 1 (forces in mu_f H0^2 a^2),
// sphere 1 at the origin side, sphere 2 at +L e_z, the field at angle alpha to e_z in the x-z plane.
typedef struct two_out { double F1[3], m1[3], m2[3]; } two_out;

static void two_dem(double chi, double L, double alpha, ms_near_field nf, int law, double Ms, double H, two_out* o)
{
    ms_material_def m = mat_magnetic(chi, Ms, law);
    ms_world* w = world_new(&m, 1, 30.0, NULL);
    int64_t id1, id2;
    double x1[3] = {0.1, -0.2, -0.5 * L + 0.3}, x2[3] = {0.1, -0.2, 0.5 * L + 0.3};
    assert_int_equal(ms_world_add_particle(w, x1, NULL, NULL, 1.0, 0, 0, &id1), MS_OK);
    assert_int_equal(ms_world_add_particle(w, x2, NULL, NULL, 1.0, 0, 0, &id2), MS_OK);
    double H0[3] = {H * sin(alpha), 0.0, H * cos(alpha)};
    ms_field* f = ms_field_uniform(H0);
    ms_magnetic_def md = md_exact_pair(8.0, nf);
    ms_magnetic* mag = NULL;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_OK);
    assert_int_equal(ms_world_step(w, 0), MS_OK);
    ms_particle_view v = ms_world_particles(w);
    size_t i = v.id[0] == id1 ? 0 : 1, j = 1 - i;
    for (int c = 0; c < 3; c++) {
        o->F1[c] = v.fmag[3 * i + c];
        o->m1[c] = v.moment[3 * i + c];
        o->m2[c] = v.moment[3 * j + c];
        ASSERT_ABS(v.fmag[3 * j + c], -v.fmag[3 * i + c], 1e-14 * fabs(v.fmag[3 * i + 2]) + 1e-300); // Newton
    }
    ms_world_destroy(&w);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&f);
}

/// Many pairs (or chains) in one world, each far beyond the cut-off of the others: sphere k of
/// group g at c_g + 2 Ld (k - (N - 1)/2) u_g, u_g = (sin alpha_g, 0, cos alpha_g), the field H0 e_z.
/// Out: forces and moments per group and sphere (F[g][k], m[g][k]).
#define NF_GMAX 64
typedef struct groups { int ng, N[NF_GMAX]; double Ld[NF_GMAX], al[NF_GMAX]; double F[NF_GMAX][5][3], m[NF_GMAX][5][3]; } groups;

static double gx(int g) { return 60.0 * g; }

static void groups_dem(groups* G, double chi, ms_near_field nf, double range_d, double cutoff)
{
    ms_material_def mt = mat_magnetic(chi, 0.0, MS_MAGNETISATION_LINEAR);
    ms_world_def def = ms_world_def_default();
    for (int c = 0; c < 3; c++) { def.lo[c] = -40.0; def.hi[c] = 40.0; def.gravity[c] = 0.0; }
    def.hi[0] = gx(G->ng) + 40.0;
    def.dt = 2e-6;
    def.nmaterials = 1; def.materials = &mt;
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    assert_non_null(w);
    int64_t ids[NF_GMAX][5];
    for (int g = 0; g < G->ng; g++)
        for (int k = 0; k < G->N[g]; k++) {
            const double s = 2.0 * G->Ld[g] * (k - 0.5 * (G->N[g] - 1));
            double x[3] = {gx(g) + s * sin(G->al[g]), 0.1, 0.3 + s * cos(G->al[g])};
            assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, 1.0, 0, 0, &ids[g][k]), MS_OK);
        }
    double H0[3] = {0.0, 0.0, 1.0};
    ms_field* f = ms_field_uniform(H0);
    ms_magnetic_def md = ms_magnetic_def_default();
    md.mu_f = 1.0;
    md.tol = 1e-13;
    md.max_cycles = 2000;
    md.cutoff = cutoff;
    md.near_field = nf;
    md.near_field_range = range_d;
    ms_magnetic* mag = NULL;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_OK);
    assert_int_equal(ms_world_step(w, 0), MS_OK);
    ms_particle_view v = ms_world_particles(w);
    for (size_t i = 0; i < v.n; i++)
        for (int g = 0; g < G->ng; g++)
            for (int k = 0; k < G->N[g]; k++)
                if (ids[g][k] == v.id[i])
                    for (int c = 0; c < 3; c++) { G->F[g][k][c] = v.fmag[3 * i + c]; G->m[g][k][c] = v.moment[3 * i + c]; }
    ms_world_destroy(&w);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&f);
}

static void test_two_spheres(void** state)
{
    (void)state;
    const double chis[] = {1.0, 3.0, 10.0};
    const double Lds[] = {1.0, 1.002, 1.01, 1.05, 1.1, 1.25, 1.5, 2.0, 2.5, 2.99, 3.5, 4.5, 6.0};
    const int nL = (int)(sizeof Lds / sizeof Lds[0]);
    const double alphas[] = {0.0, 0.5 * M_PI, 0.25 * M_PI};
    double worst = 0.0, worst_none = 0.0;
    static groups G, Gn;
    for (int a = 0; a < 3; a++) {
        G.ng = 0;
        for (int b = 0; b < nL; b++)
            for (int k = 0; k < 3; k++) { G.N[G.ng] = 2; G.Ld[G.ng] = Lds[b]; G.al[G.ng] = alphas[k]; G.ng++; }
        Gn = G;
        groups_dem(&G, chis[a], MS_NEAR_FIELD_PAIR, 3.0, 8.0);
        groups_dem(&Gn, chis[a], MS_NEAR_FIELD_NONE, 3.0, 8.0);
        ms_two_sphere s;
        for (int g = 0; g < G.ng; g++) {
            const double L = 2.0 * G.Ld[g], al = G.al[g];
            if (g % 3 == 0) { // one series per distance (three angles each)
                ms_status st = ms_two_sphere_exact(chis[a], L, 1e-9, 0, &s);
                assert_true(st == MS_OK || (st == MS_ERR_NOT_CONVERGED && s.rel_change < 1e-6));
            }
            double Fr, Ft;
            ms_two_sphere_angle(&s, L, al, &Fr, &Ft);
            // exact, sphere 0 (at -L/2 u): attraction Fr along +u; the couple turns the line towards
            // the field, which pushes sphere 0 along -t (t: the field's part across the line);
            // moments 4 pi (A_par (H.u) u + A_perp H_t)
            const double u[3] = {sin(al), 0.0, cos(al)}, t[3] = {-cos(al), 0.0, sin(al)};
            const double hu = cos(al), ht = sin(al);
            double Fex[3], mex[3];
            for (int c = 0; c < 3; c++) {
                Fex[c] = Fr * u[c] - Ft * t[c];
                mex[c] = 4 * M_PI * (s.A1_par * hu * u[c] + s.A1_perp * ht * t[c]);
            }
            const double fs = sqrt(Fr * Fr + Ft * Ft), msc = sqrt(mex[0] * mex[0] + mex[2] * mex[2]);
            for (int c = 0; c < 3; c++) {
                const double ef = fabs(G.F[g][0][c] - Fex[c]) / fs;
                const double em = fmax(fabs(G.m[g][0][c] - mex[c]), fabs(G.m[g][1][c] - mex[c])) / msc;
                const double en = fabs(Gn.F[g][0][c] - Fex[c]) / fs;
                ASSERT_ABS(G.F[g][1][c], -G.F[g][0][c], 1e-12 * fs); // Newton
                if (ef > 0.01 || em > 0.01)
                    print_message("chi %g L/d %g alpha %g: component %d F %g exact %g, m %g exact %g\n", chis[a], G.Ld[g], al, c,
                                  G.F[g][0][c], Fex[c], G.m[g][0][c], mex[c]);
                worst = fmax(worst, fmax(ef, em));
                worst_none = fmax(worst_none, en);
                assert_true(ef < 0.01);
                assert_true(em < 0.01);
            }
        }
    }
    print_message("two spheres, DEM path with near_field pair: worst error %.2e of the exact |F| or |m| (point dipoles: %.2f)\n",
                  worst, worst_none);
    assert_true(worst_none > 0.3); // the test sees what the correction corrects
}

// ---------------------------------------------------------------------------------------------
// Chains through the DEM path against the study models of the verification library (the same
// geometry given to ms_cluster_pair_model, range 10 radii = 5 diameters in both).
static void test_chains(void** state)
{
    (void)state;
    const int Ns[] = {3, 5};
    const double chis[] = {3.0, 10.0}, Lds[] = {1.0, 1.1, 1.5};
    const double alphas[] = {0.0, 0.5 * M_PI, 0.25 * M_PI};
    const ms_near_field kinds[] = {MS_NEAR_FIELD_PAIR, MS_NEAR_FIELD_PAIR_HYBRID};
    const int study[] = {MS_PAIR_MODEL_PAIR, MS_PAIR_MODEL_HYBRID};
    double worst[2] = {0, 0};
    static groups G;
    for (int kk = 0; kk < 2; kk++)
        for (int b = 0; b < 2; b++) {
            G.ng = 0;
            for (int a = 0; a < 2; a++)
                for (int c = 0; c < 3; c++)
                    for (int q = 0; q < 3; q++) { G.N[G.ng] = Ns[a]; G.Ld[G.ng] = Lds[c]; G.al[G.ng] = alphas[q]; G.ng++; }
            groups_dem(&G, chis[b], kinds[kk], 5.0, 12.0);
            for (int g = 0; g < G.ng; g++) {
                const int N = G.N[g];
                // the study's chain along e_z in the field R(-alpha) e_z; its results turned by R(alpha)
                const double ca = cos(G.al[g]), sa = sin(G.al[g]);
                ms_cluster_def d;
                memset(&d, 0, sizeof d);
                d.n = N;
                for (int k = 0; k < N; k++) {
                    d.x[k][2] = 2.0 * G.Ld[g] * (k - 0.5 * (N - 1));
                    d.radius[k] = 1.0; d.chi[k] = chis[b];
                }
                d.H0[0] = -sa; d.H0[2] = ca;
                ms_cluster_result r;
                assert_int_equal(ms_cluster_pair_model(&d, study[kk], 10.0, &r), MS_OK);
                for (int k = 0; k < N; k++) {
                    const double fx = r.F[k][0], fz = r.F[k][2], mx = r.m[k][0], mz = r.m[k][2];
                    r.F[k][0] = fx * ca + fz * sa; r.F[k][2] = -fx * sa + fz * ca;
                    r.m[k][0] = mx * ca + mz * sa; r.m[k][2] = -mx * sa + mz * ca;
                }
                double fs = 0.0, msc = 0.0;
                for (int k = 0; k < N; k++)
                    for (int z = 0; z < 3; z++) { fs = fmax(fs, fabs(r.F[k][z])); msc = fmax(msc, fabs(r.m[k][z])); }
                for (int k = 0; k < N; k++)
                    for (int z = 0; z < 3; z++) {
                        const double ef = fabs(G.F[g][k][z] - r.F[k][z]) / fs, em = fabs(G.m[g][k][z] - r.m[k][z]) / msc;
                        worst[kk] = fmax(worst[kk], fmax(ef, em));
                        if (ef > 1e-4 || em > 1e-4)
                            print_message("%s N %d chi %g L/d %g alpha %g sphere %d comp %d: F %g study %g, m %g study %g\n",
                                          ms_near_field_name(kinds[kk]), N, chis[b], G.Ld[g], G.al[g], k, z, G.F[g][k][z],
                                          r.F[k][z], G.m[g][k][z], r.m[k][z]);
                        assert_true(ef < 1e-4);
                        assert_true(em < 1e-4);
                    }
            }
        }
    print_message("chains through the DEM path vs the study models: worst difference pair %.2e, pair-hybrid %.2e "
                  "(of the chain's largest force or moment)\n", worst[0], worst[1]);
}

// ---------------------------------------------------------------------------------------------
// Nonlinear laws: the correction scaled by the differential susceptibility.
static void test_nonlinear(void** state)
{
    (void)state;
    const double chi = 3.0, Ms = 4.8e5, L = 2.1;
    const double al = 0.3;
    for (int law = MS_MAGNETISATION_SATURATING; law <= MS_MAGNETISATION_FROEHLICH_KENNELLY; law++) {
        // low field: as the linear law
        two_out lo, lin;
        const double Hlo = 1e-6 * Ms;
        two_dem(chi, L, al, MS_NEAR_FIELD_PAIR, law, Ms, Hlo, &lo);
        two_dem(chi, L, al, MS_NEAR_FIELD_PAIR, MS_MAGNETISATION_LINEAR, 0.0, Hlo, &lin);
        const double tl = law == MS_MAGNETISATION_SATURATING ? 1e-12 : 2e-5; // FK: the law itself is linear to O(chi H/Ms)
        for (int c = 0; c < 3; c++) {
            ASSERT_ABS(lo.F1[c], lin.F1[c], tl * fabs(lin.F1[2]));
            ASSERT_ABS(lo.m1[c], lin.m1[c], tl * fabs(lin.m1[2]));
        }
        // full saturation: the correction vanishes, the result is that of the point dipoles
        two_out hi, hin;
        const double Hhi = law == MS_MAGNETISATION_SATURATING ? 10.0 * Ms : 1e5 * Ms;
        two_dem(chi, L, al, MS_NEAR_FIELD_PAIR, law, Ms, Hhi, &hi);
        two_dem(chi, L, al, MS_NEAR_FIELD_NONE, law, Ms, Hhi, &hin);
        const double th = law == MS_MAGNETISATION_SATURATING ? 1e-12 : 1e-6;
        for (int c = 0; c < 3; c++) {
            ASSERT_ABS(hi.F1[c], hin.F1[c], th * fabs(hin.F1[2]));
            ASSERT_ABS(hi.m1[c], hin.m1[c], th * fabs(hin.m1[2]));
        }
        // in between (FK): the correction is partial, between none and the linear-law share
        if (law == MS_MAGNETISATION_FROEHLICH_KENNELLY) {
            two_out mid, midn;
            two_dem(chi, L, 0.0, MS_NEAR_FIELD_PAIR, law, Ms, 0.5 * Ms, &mid);
            two_dem(chi, L, 0.0, MS_NEAR_FIELD_NONE, law, Ms, 0.5 * Ms, &midn);
            print_message("FK at H0 = Ms/2: attraction %g with the correction, %g without\n", mid.F1[2], midn.F1[2]);
            assert_true(mid.F1[2] > midn.F1[2]);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The saturation edge (saturating law, chi 3, Ms 4.8e5 A/m: alone a sphere saturates at H0 = Ms/1.5):
// pairs of touching or nearly touching spheres (L/d 1, 1.05; field along and at 0.4 rad to the
// line) in a field H0 = (g z, 0, Hc + g x) that sweeps |H0| over 0.55 to 0.62 Ms along x, one pair
// every 0.0018 Ms. There the linear-law correction would take the moments above V Ms while the
// saturated moments' field is below saturation: with a weight that jumps from 1 to 0 at saturation
// the cycles have no fixed point and cycle for ever (period 3: V Ms, then above it, ...). The solve
// must converge in every step and no moment exceed V Ms.
static void test_saturation_edge(void** state)
{
    (void)state;
    const double chi = 3.0, Ms = 4.8e5, vms = 4.0 / 3.0 * M_PI * Ms;
    ms_material_def m = mat_magnetic(chi, Ms, MS_MAGNETISATION_SATURATING);
    ms_world* w = world_new(&m, 1, 320.0, NULL);
    const double Ls[] = {2.0, 2.1}, als[] = {0.0, 0.4};
    const int nx = 40;
    int row = 0;
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++, row++)
            for (int k = 0; k < nx; k++) {
                const double c[3] = {14.0 * (k - 0.5 * (nx - 1)), 14.0 * row - 21.0, 0.3};
                const double u[3] = {sin(als[b]), 0.0, cos(als[b])};
                double x1[3], x2[3];
                for (int q = 0; q < 3; q++) { x1[q] = c[q] - 0.5 * Ls[a] * u[q]; x2[q] = c[q] + 0.5 * Ls[a] * u[q]; }
                int64_t id;
                assert_int_equal(ms_world_add_particle(w, x1, NULL, NULL, 1.0, 0, 0, &id), MS_OK);
                assert_int_equal(ms_world_add_particle(w, x2, NULL, NULL, 1.0, 0, 0, &id), MS_OK);
            }
    const double g = 0.07 * Ms / (14.0 * nx);
    const double H0[3] = {0.0, 0.0, 0.585 * Ms}, G[9] = {0, 0, g, 0, 0, 0, g, 0, 0};
    ms_field* f = ms_field_gradient(H0, G);
    ms_magnetic_def md = ms_magnetic_def_default();
    md.model = MS_INTERACT_CYCLIC;
    md.mu_f = 1.0;
    md.cutoff = 3.0;
    md.rescue = false;
    md.near_field = MS_NEAR_FIELD_PAIR;
    ms_magnetic* mag = NULL;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_OK);
    double mmax = 0.0;
    for (int s = 0; s < 2; s++) {
        assert_int_equal(ms_world_step(w, 0), MS_OK);
        ms_particle_view v = ms_world_particles(w);
        for (size_t i = 0; i < v.n; i++) {
            const double* mi = &v.moment[3 * i];
            mmax = fmax(mmax, sqrt(mi[0] * mi[0] + mi[1] * mi[1] + mi[2] * mi[2]) / vms);
        }
    }
    ms_magnetic_stats st;
    ms_magnetic_stats_get(mag, &st);
    print_message("saturation edge: %lld of %lld steps not converged (last residual %.2e, %d cycles); largest |m| / (V Ms) "
                  "%.12f\n", (long long)st.nonconverged_steps, (long long)st.steps, st.residual, st.cycles, mmax);
    assert_int_equal(st.nonconverged_steps, 0);
    assert_true(mmax <= 1.0 + 1e-12);
    assert_true(mmax > 0.999); // the sweep reaches saturation
    ms_world_destroy(&w);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&f);
}

// ---------------------------------------------------------------------------------------------
// Threads: a periodic suspension of one material (radii 1 to 1.1e-4 m, a few non-magnetic
// particles), stepped with 1 and 2 threads, is bitwise the same.
static void run_threads(int threads, ms_near_field nf, bool saturating, double* out, size_t* nout)
{
#ifdef MS_HAVE_OPENMP
    omp_set_num_threads(threads);
#else
    (void)threads;
#endif
    // saturating: Ms 1.3e4 A/m against chi_eff |H0| = 1.25e4 A/m, so close pairs sit on the
    // saturation edge (the continuous weight's ramp)
    ms_material_def mats[2] = {saturating ? mat_magnetic(3.0, 1.3e4, MS_MAGNETISATION_SATURATING)
                                          : mat_magnetic(3.0, 0.0, MS_MAGNETISATION_LINEAR),
                               mat_magnetic(0.0, 0.0, MS_MAGNETISATION_LINEAR)};
    const double h = 1.5e-3;
    ms_world* w = world_new(mats, 2, h, (const bool[3]){true, true, true});
    gsl_rng* g = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(g, 7);
    const int n = 400;
    double* xs = malloc(sizeof(double) * 4 * n);
    int placed = 0;
    while (placed < n) {
        double x[3], r = 1e-4 * (1.0 + 0.1 * gsl_rng_uniform(g));
        for (int k = 0; k < 3; k++) x[k] = 2.0 * h * (gsl_rng_uniform(g) - 0.5);
        bool ok = true;
        for (int q = 0; q < placed && ok; q++) {
            double d2 = 0;
            for (int k = 0; k < 3; k++) { double d = x[k] - xs[4 * q + k]; d -= 2 * h * nearbyint(d / (2 * h)); d2 += d * d; }
            ok = d2 > (r + xs[4 * q + 3]) * (r + xs[4 * q + 3]) * 1.0001;
        }
        if (!ok) continue;
        for (int k = 0; k < 3; k++) xs[4 * placed + k] = x[k];
        xs[4 * placed + 3] = r;
        assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, r, placed % 9 == 4, 0, NULL), MS_OK);
        placed++;
    }
    free(xs);
    const double H0[3] = {1e3, 2e3, 8e3};
    ms_field* f = ms_field_uniform(H0);
    ms_magnetic_def md = ms_magnetic_def_default();
    md.near_field = nf;
    md.cutoff = 3.0;
    ms_magnetic* mag = NULL;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_OK);
    w->def.parallel_min_particles = 1;
    ms_par_reset();
    ms_particle_view v = ms_world_particles(w);
    double* vel = (double*)v.v;
    for (size_t i = 0; i < 3 * v.n; i++) vel[i] = 1.0 * (gsl_rng_uniform(g) - 0.5);
    gsl_rng_free(g);
    int64_t b0 = w->builds;
    assert_int_equal(ms_world_step(w, 10), MS_OK);
    assert_true(w->builds > b0 + 1);
    v = ms_world_particles(w);
    size_t k = 0;
    for (size_t i = 0; i < v.n; i++) {
        for (int q = 0; q < 3; q++) { out[k++] = v.moment[3 * i + q]; out[k++] = v.fmag[3 * i + q]; out[k++] = v.x[3 * i + q]; }
        out[k++] = (double)v.id[i];
    }
    *nout = k;
    assert_int_equal(ms_par_threads_used(MS_PAR_MAG_NEAR_FIELD), threads);
    assert_true(mag->nf != NULL);
    ms_world_destroy(&w);
    ms_magnetic_destroy(&mag);
    ms_field_destroy(&f);
#ifdef MS_HAVE_OPENMP
    omp_set_num_threads(2);
#endif
}

static void test_threads(void** state)
{
    (void)state;
#ifndef MS_HAVE_OPENMP
    skip();
#endif
    size_t cap = 400 * 10 + 16, na, nb;
    double* a = malloc(sizeof(double) * cap);
    double* b = malloc(sizeof(double) * cap);
    for (int nf = MS_NEAR_FIELD_PAIR; nf <= MS_NEAR_FIELD_PAIR_HYBRID + 1; nf++) { // the last: pair-hybrid, saturating
        const bool sat = nf > MS_NEAR_FIELD_PAIR_HYBRID;
        const ms_near_field k = sat ? MS_NEAR_FIELD_PAIR_HYBRID : (ms_near_field)nf;
        run_threads(1, k, sat, a, &na);
        run_threads(2, k, sat, b, &nb);
        assert_int_equal(na, nb);
        assert_memory_equal(a, b, sizeof(double) * na);
    }
    free(a); free(b);
}

// Bad definitions: unknown kind, range below one diameter, a model without a self-consistent solve.
static void test_bad_def(void** state)
{
    (void)state;
    ms_material_def m = mat_magnetic(3.0, 0.0, MS_MAGNETISATION_LINEAR);
    ms_world* w = world_new(&m, 1, 1.0, NULL);
    double x[3] = {0, 0, 0};
    assert_int_equal(ms_world_add_particle(w, x, NULL, NULL, 0.01, 0, 0, NULL), MS_OK);
    double H0[3] = {0, 0, 1};
    ms_field* f = ms_field_uniform(H0);
    ms_magnetic* mag = NULL;
    ms_magnetic_def md = ms_magnetic_def_default();
    md.near_field = (ms_near_field)7;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_ERR_INPUT);
    md = ms_magnetic_def_default();
    md.near_field = MS_NEAR_FIELD_PAIR;
    md.near_field_range = 0.5;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_ERR_INPUT);
    md.near_field_range = 3.0;
    md.model = MS_INTERACT_FIXED;
    assert_int_equal(ms_magnetic_attach(w, &md, f, &mag), MS_ERR_INPUT);
    ms_world_destroy(&w);
    ms_field_destroy(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_table),
        cmocka_unit_test(test_two_spheres),
        cmocka_unit_test(test_chains),
        cmocka_unit_test(test_nonlinear),
        cmocka_unit_test(test_saturation_edge),
        cmocka_unit_test(test_threads),
        cmocka_unit_test(test_bad_def),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
