# Benchmark (bench/README.md): the parallel single-wire example with 100000 particles placed at
# t = 0 upstream of the wire (2.6 % by volume), run for 250 steps: the cost per step of a
# 1e5-particle coupled run (FEM field, Navier-Stokes, contacts, cyclic dipoles), split by module
# in summary.json "timing". Run: magsep run bench/cases/parallel-100k.yaml --threads 2
name: parallel-100k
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
      region: {type: box, min: [5.0e-5, 5.0e-4, 0.0], max: [2.5e-3, 4.5e-3, 4.0e-4]}
      count: 100000
      velocity: [0.05, 0.0, 0.0]
fem:                                  # the applied field, solved by FEM in the wire's cross-section
  dimension: 2
  order: 2
  domain: {min: [-1.2e-2, -1.0e-2], max: [2.0e-2, 1.5e-2], boundary: dirichlet}
  B0: [0.5, 0.0, 0.0]                 # T, along the flow
  materials:
    - {name: steel, mu_r: 1000, Ms: 1.35e6}   # saturating stainless steel (A/m)
  bodies:
    - {type: cylinder, name: wire, material: steel, center: [3.0e-3, 2.5e-3], radius: 5.0e-4}
  mesh: {h_max: 1.0e-3, h_body: 3.0e-5}
  map: {origin: [0.0, 0.0], spacing: [2.0e-5, 2.0e-5], cells: [400, 250], outside: clamp}
# Analytic field instead of fem: (remove the fem: section):
# field:
#   - {type: uniform, B: [0.5, 0.0, 0.0]}
#   - {type: wire, center: [3.0e-3, 2.5e-3, 2.0e-4], axis: [0, 0, 1], radius: 5.0e-4, mu_r: 1000, Ms: 1.35e6}
magnetic:
  model: cyclic                       # none | fixed | multi | cyclic | selfconsistent
  cutoff: 3                           # particle diameters
  taper: 0.5
analysis:
  bond_distance: 0.1                  # aggregates: gap below 0.1 diameters counts as a bond
numerics:
  dt: 1.0e-7                          # s, below 20 % of the Rayleigh time of the smallest particle
  end_time: 2.5e-5                    # s: 250 steps
output:
  interval: 1.25e-5                   # s between snapshots
  stats_interval: 5.0e-6              # s between time-series rows
  checkpoint_every: 200000            # steps
