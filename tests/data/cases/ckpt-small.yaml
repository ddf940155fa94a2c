# The checkpoint and restart tests (tests/cli/checkpoint.sh): a small HGMS cell with every member
# of a checkpoint set: the DEM state, a Navier-Stokes fluid state (coarse 2-D grid) and the
# analysis state with its CSV files. Analytic wire field (no FEM solve, so each run takes well
# under a second); 2000 steps, a checkpoint every 500, a snapshot every 1000.
name: ckpt-small
seed: 5
domain:
  min: [0.0, 0.0, 0.0]
  max: [1.4e-3, 1.0e-3, 1.6e-4]
  periodic: [false, false, true]
gravity: [0.0, 0.0, 0.0]
fluid:
  density: 1000.0
  viscosity: 1.0e-3
  solver: navier-stokes
  grid: {cells: [14, 10, 1]}
  boundaries:
    x_min: {type: inlet, velocity: [0.5, 0, 0]}
    x_max: outlet
    y_min: slip
    y_max: slip
  coupling: {interval: 10}
materials:
  - {name: steel, density: 7900.0, youngs_modulus: 2.0e11, poisson_ratio: 0.3, restitution: 0.5, friction: 0.3}
  - {name: magnetite, density: 5200.0, youngs_modulus: 1.0e7, poisson_ratio: 0.3, restitution: 0.3, friction: 0.3,
     susceptibility: 1.0, saturation_magnetisation: 4.8e5, magnetisation: saturating}
walls:
  - {type: cylinder, name: wire, material: steel, center: [5.0e-4, 5.0e-4, 8.0e-5], axis: [0, 0, 1], radius: 1.5e-4, magnetic: true}
particles:
  - name: feed
    material: magnetite
    size: {distribution: mono, diameter: 2.0e-5}
    insert:
      region: {type: box, min: [1.0e-4, 2.0e-4, 0.0], max: [2.5e-4, 8.0e-4, 1.6e-4]}
      rate: 3.0e5
      velocity: [0.5, 0, 0]
field:
  - {type: uniform, B: [0.1, 0, 0]}
  - {type: wire, center: [5.0e-4, 5.0e-4, 8.0e-5], axis: [0, 0, 1], radius: 1.5e-4, mu_r: 1000, Ms: 1.35e6}
magnetic:
  model: cyclic
  cutoff: 3
analysis:
  bond_distance: 0.1
numerics:
  dt: 2.0e-7
  end_time: 4.0e-4
output:
  interval: 2.0e-4
  stats_interval: 5.0e-5
  checkpoint_every: 500
