// The magnetic set-up of the magnetic-module tests (test_magnetic, test_nearfield): a magnetic
// material (5000 kg/m^3, E 1e7 Pa, nu 0.3, restitution and friction 0.5, the given chi, Ms [A/m]
// and law) and a world in [-h, h]^3 [m] (periodic flags optional) with no gravity.
#ifndef MS_TEST_MAGNETIC_WORLD_H
#define MS_TEST_MAGNETIC_WORLD_H

#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "magsep/dem.h"
#include "magsep/magnetic.h"
#include "test_util.h"

static inline ms_material_def mat_magnetic(double chi, double Ms, int law)
{
    ms_material_def m;
    memset(&m, 0, sizeof m);
    snprintf(m.name, sizeof m.name, "mag");
    m.density = 5000; m.youngs_modulus = 1e7; m.poisson_ratio = 0.3; m.restitution = 0.5; m.friction = 0.5;
    m.chi = chi; m.Ms = Ms; m.magnetisation_law = law;
    return m;
}

/// World in [-h, h]^3 (periodic flags optional, NULL: none) with the given materials; no gravity.
static inline ms_world* world_new(const ms_material_def* mats, int nmat, double h, const bool* periodic)
{
    ms_world_def def = ms_world_def_default();
    for (int c = 0; c < 3; c++) {
        def.lo[c] = -h; def.hi[c] = h;
        def.periodic[c] = periodic ? periodic[c] : false;
        def.gravity[c] = 0.0;
    }
    def.dt = 2e-6; // below 0.2 Rayleigh times of the 0.1 mm spheres used here
    def.nmaterials = nmat; def.materials = mats;
    ms_status st;
    ms_world* w = ms_world_create(&def, &st);
    assert_non_null(w);
    return w;
}

/// The dipole model of the comparisons with the exact pair (test_nearfield, test_nearfield_unequal):
/// cyclic, mu_f 1 (forces in units of H^2 a^2), converged to 1e-13, every pair within cutoff
/// diameters, the near-field correction nf.
static inline ms_magnetic_def md_exact_pair(double cutoff, ms_near_field nf)
{
    ms_magnetic_def md = ms_magnetic_def_default();
    md.model = MS_INTERACT_CYCLIC;
    md.mu_f = 1.0;
    md.tol = 1e-13;
    md.max_cycles = 1000;
    md.cutoff = cutoff;
    md.near_field = nf;
    return md;
}

#endif
