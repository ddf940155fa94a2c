# Single-wire HGMS, transverse configuration: water flows along x past a saturating
# stainless-steel wire (radius 0.5 mm, axis z) in an applied field along y, across the flow.
# Magnetite-like (strongly magnetic, saturating) particles of 12-30 um are fed at the inlet; they
# are captured on the wire's field-facing faces (top and bottom, 90 degrees from the upstream
# stagnation point) and build up deposits that agglomerate through induced-dipole interactions.
# See examples/single-wire-transverse.md for what to expect, run times and variants
# (weakly magnetic hematite-like feed, analytic field, analytic flow, other interaction models).
name: single-wire-transverse
seed: 1
domain:
  min: [0.0, 0.0, 0.0]                # m
  max: [8.0e-3, 5.0e-3, 4.0e-4]       # m: 16 x 10 wire radii, 20 mean particle diameters thick
  periodic: [false, false, true]      # periodic along the wire
gravity: [0.0, -9.81, 0.0]            # m/s^2: horizontal channel, horizontal wire
fluid:
  density: 1000.0                     # kg/m^3, water
  viscosity: 1.0e-3                   # Pa s
  solver: navier-stokes               # or: analytic (with flow: below) for fast studies
  # flow: {type: cylinder-potential, velocity: [0.05, 0, 0], wall: wire}
  grid: {cells: [128, 80, 1]}         # 62.5 um cells; nz = 1: 2-D flow in the cross-section
  boundaries:
    x_min: {type: inlet, velocity: [0.05, 0.0, 0.0], ramp_time: 0.002}   # V0 = 5 cm/s
    x_max: outlet
    y_min: slip
    y_max: slip
  coupling: {interval: 25, drag: schiller-naumann, voidage: di-felice, smoothing: 6.0e-5}
materials:
  - {name: steel, preset: stainless-steel}
  - name: magnetite                   # chi 3, Ms 4.8e5 A/m, saturating (preset)
    preset: magnetite
    youngs_modulus: 2.0e7             # Pa, softened (see docs/models.md) for dt = 1.0e-7 s
    restitution: 0.3
  # weakly magnetic feed instead: {name: hematite, preset: hematite, youngs_modulus: 2.0e7}
walls:
  - {type: cylinder, name: wire, material: steel, center: [3.0e-3, 2.5e-3, 2.0e-4], axis: [0, 0, 1],
     radius: 5.0e-4, magnetic: true}
particles:
  - name: feed
    material: magnetite
    size: {distribution: lognormal, diameter: 2.0e-5, sigma: 0.25, min: 1.2e-5, max: 3.0e-5}
    insert:
      # feed concentration: rate x mean particle volume / (V0 x inlet area) = 1e5/s x 4.8e-15 m^3
      # (the mean of the clipped lognormal; 4.2e-15 at the median diameter) /
      # (0.05 m/s x 4e-3 m x 4e-4 m) ~ 0.6 % by volume
      region: {type: box, min: [5.0e-5, 5.0e-4, 0.0], max: [3.0e-4, 4.5e-3, 4.0e-4]}
      rate: 1.0e5                     # particles per second: 20000 over 0.2 s
      stop: 0.2
      velocity: [0.05, 0.0, 0.0]
fem:                                  # the applied field, solved by FEM in the wire's cross-section
  dimension: 2
  order: 2
  domain: {min: [-1.2e-2, -1.0e-2], max: [2.0e-2, 1.5e-2], boundary: dirichlet}
  B0: [0.0, 0.5, 0.0]                 # T, across the flow
  materials:
    - {name: steel, mu_r: 1000, Ms: 1.35e6}   # saturating stainless steel (A/m)
  bodies:
    - {type: cylinder, name: wire, material: steel, center: [3.0e-3, 2.5e-3], radius: 5.0e-4}
  mesh: {h_max: 1.0e-3, h_body: 3.0e-5}
  map: {origin: [0.0, 0.0], spacing: [2.0e-5, 2.0e-5], cells: [400, 250], outside: clamp}
# Analytic field instead of fem: (remove the fem: section):
# field:
#   - {type: uniform, B: [0.0, 0.5, 0.0]}
#   - {type: wire, center: [3.0e-3, 2.5e-3, 2.0e-4], axis: [0, 0, 1], radius: 5.0e-4, mu_r: 1000, Ms: 1.35e6}
magnetic:
  model: cyclic                       # none | fixed | multi | cyclic | selfconsistent
  cutoff: 3                           # particle diameters
  taper: 0.5
analysis:
  bond_distance: 0.1                  # aggregates: gap below 0.1 diameters counts as a bond
numerics:
  dt: 1.0e-7                          # s, below 20 % of the Rayleigh time of the smallest particle
  end_time: 0.3                       # s
output:
  interval: 0.005                     # s between snapshots
  stats_interval: 0.001               # s between time-series rows
  checkpoint_every: 200000            # steps
