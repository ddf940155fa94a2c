# Thread-determinism case for tests/cli/determinism.sh: 1500 softened magnetite-like particles in
# an analytic potential flow past a saturated steel wire (axis z, periodic along it) in a 0.1 T
# field, cyclic dipole interactions, contacts with the wire and each other. The threshold
# numerics.parallel_min_particles is lowered to 1, so that every particle loop (contacts, walls,
# periodic ghosts, list build and history, integration, fluid drag, dipole cycles and forces)
# runs on all threads; 1500 particles give each thread of a team of 3 work in each loop (6
# blocks of 256, 3 chunks of the 512-particle schedule). 200 steps.
name: threads
seed: 5
domain:
  min: [0.0, 0.0, 0.0]
  max: [1.4e-3, 1.0e-3, 1.6e-4]
  periodic: [false, false, true]
gravity: [0.0, -9.81, 0.0]
fluid:
  density: 1000.0
  viscosity: 1.0e-3
  solver: analytic
  flow: {type: cylinder-potential, velocity: [0.5, 0, 0], wall: wire}
materials:
  - {name: steel, density: 7900.0, youngs_modulus: 2.0e11, poisson_ratio: 0.3, restitution: 0.5, friction: 0.3}
  - name: magnetite
    density: 5200.0
    youngs_modulus: 1.0e7
    poisson_ratio: 0.3
    restitution: 0.3
    friction: 0.3
    rolling_friction: 0.02
    susceptibility: 1.0
    saturation_magnetisation: 4.8e5
    magnetisation: saturating
walls:
  - {type: cylinder, name: wire, material: steel, center: [7.0e-4, 5.0e-4, 8.0e-5], axis: [0, 0, 1], radius: 1.5e-4, magnetic: true}
particles:
  - name: feed
    material: magnetite
    size: {distribution: normal, diameter: 2.0e-5, std: 2.0e-6, min: 1.6e-5, max: 2.4e-5}
    insert:
      region: {type: box, min: [4.0e-4, 1.5e-4, 0.0], max: [1.0e-3, 8.5e-4, 1.6e-4]}
      count: 1500
      velocity: [0.5, 0, 0]
field:
  - {type: uniform, B: [0.1, 0, 0]}
  - {type: wire, center: [7.0e-4, 5.0e-4, 8.0e-5], axis: [0, 0, 1], radius: 1.5e-4, mu_r: 1000, Ms: 1.35e6}
magnetic:
  model: cyclic
  cutoff: 3
numerics:
  dt: 1.5e-7
  end_time: 3.0e-5
  parallel_min_particles: 1
output:
  interval: 1.0e-5
  stats_interval: 5.0e-6
  checkpoint_every: 100
