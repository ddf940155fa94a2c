# Single-wire HGMS in the gap of an iron-yoke electromagnet: the field is no longer a given uniform
# B0 but comes from a coil of 6000 ampere-turns around a C-shaped soft-iron yoke (nonlinear
# Froehlich-Kennelly B-H law), solved by the FEM with the vector potential (docs/fem.md section
# 1b). The wire, the flow and the feed are those of single-wire-parallel.yaml. See
# electromagnet-2d.md.
name: electromagnet-2d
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
fem:                                  # the applied field: a C-core electromagnet, 2-D cross-section
  dimension: 2
  order: 2
  domain: {min: [-4.0e-2, -6.0e-2], max: [4.8e-2, 3.0e-2], boundary: dirichlet}   # a = A_z/mu0 = 0: the flux stays inside
  B0: [0.0, 0.0, 0.0]                 # no applied field: the coil drives the yoke
  materials:
    - {name: steel, mu_r: 1000, Ms: 1.35e6}                     # the wire: saturating stainless steel (A/m)
    - {name: iron, froehlich_kennelly: {Ms: 1.6e6, chi0: 2000}}  # the yoke: soft iron, mu0 Ms = 2.0 T
  bodies:
    - {type: cylinder, name: wire, material: steel, center: [3.0e-3, 2.5e-3], radius: 5.0e-4, h: 3.0e-5}
    # the yoke: two legs (their faces 12 mm apart are the poles; the channel runs between them
    # along x) and a bar that closes them below
    - {type: box, name: left-leg, material: iron, center: [-7.0e-3, -7.5e-3], size: [1.0e-2, 3.5e-2], h: 1.0e-3}
    - {type: box, name: right-leg, material: iron, center: [1.5e-2, -7.5e-3], size: [1.0e-2, 3.5e-2], h: 1.0e-3}
    - {type: box, name: bar, material: iron, center: [4.0e-3, -3.0e-2], size: [3.2e-2, 1.0e-2], h: 1.0e-3}
    # the coil around the bar, its two winding cross-sections: 20 A x 300 turns each way (+z below
    # the bar, -z above it: the flux runs along -x in the bar and +x across the gap)
    - {type: box, name: coil-in, center: [4.0e-3, -4.05e-2], size: [1.0e-2, 9.0e-3], current: 20, turns: 300, h: 1.5e-3}
    - {type: box, name: coil-out, center: [4.0e-3, -1.95e-2], size: [1.0e-2, 9.0e-3], current: -20, turns: 300, h: 1.5e-3}
  mesh: {h_max: 2.0e-3, h_body: 3.0e-5, refine: {min: [0.0, 0.0], max: [8.0e-3, 5.0e-3], h: 2.5e-4}}
  map: {origin: [0.0, 0.0], spacing: [2.0e-5, 2.0e-5], cells: [400, 250], outside: clamp}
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
