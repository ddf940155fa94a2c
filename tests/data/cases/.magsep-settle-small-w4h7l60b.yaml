name: settle-small
seed: 7
domain:
  min: [0.0, 0.0, 0.0]
  max: [0.003, 0.0015, 0.004]
  periodic: [false, true, false]
gravity: [0.0, 0.0, -9.81]
fluid: {density: 0.0}
materials:
- {name: glass, density: 2500.0, youngs_modulus: 1.0e7, poisson_ratio: 0.25, restitution: 0.5,
  friction: 0.4, rolling_friction: 0.02}
- {name: steel, density: 7900.0, youngs_modulus: 2.0e11, poisson_ratio: 0.3, restitution: 0.5,
  friction: 0.4}
walls:
- type: box
  name: box
  material: steel
  min: [0.0, 0.0, 0.0]
  max: [0.003, 0.0015, 0.004]
  inside: true
- type: cylinder
  name: wire
  material: steel
  center: [0.0015, 0.00075, 0.0012]
  axis: [0.0, 1.0, 0.0]
  radius: 0.0004
particles:
- name: beads
  material: glass
  size: {distribution: normal, diameter: 0.0002, std: 2.0e-05, min: 0.00016, max: 0.00024}
  insert:
    region:
      type: box
      min: [0.0, 0.0, 0.0022]
      max: [0.003, 0.0015, 0.004]
    count: 40
    velocity: [0.0, 0.0, -0.3]
numerics: {dt: 1.25e-06, end_time: 0.00025}
output: {interval: 0.000125, stats_interval: 2.5e-05, checkpoint_every: 1000}
