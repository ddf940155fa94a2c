# Every kind of wall, for the test of walls.vtu (tests/cli/vtk_files.sh): a container box, a
# floor plane, a tilted plane, a solid box, a finite tilted rod and an infinite magnetic wire.
# A few beads fall for 200 steps; the geometry is what counts.
name: walls-small
seed: 3
domain:
  min: [0.0, 0.0, 0.0]           # m
  max: [0.003, 0.0015, 0.004]    # m
gravity: [0.0, 0.0, -9.81]       # m/s^2
materials:
  - {name: glass, density: 2500.0, youngs_modulus: 1.0e7, poisson_ratio: 0.25, restitution: 0.5, friction: 0.4}
  - {name: steel, density: 7900.0, youngs_modulus: 2.0e11, poisson_ratio: 0.3, restitution: 0.5, friction: 0.4}
walls:
  - {type: box, name: container, material: steel, min: [0.0, 0.0, 0.0], max: [0.003, 0.0015, 0.004], inside: true}
  - {type: plane, name: floor, material: steel, point: [0.0, 0.0, 0.0], normal: [0, 0, 1]}
  - {type: plane, name: ramp, material: steel, point: [0.0, 0.0, 0.0002], normal: [-0.5, 0, 1]}
  - {type: box, name: block, material: steel, min: [0.0002, 0.0002, 0.0018], max: [0.0008, 0.0009, 0.0025]}
  - {type: cylinder, name: rod, material: steel, center: [0.002, 0.00075, 0.0022], axis: [1, 1, 0.5], radius: 0.0002, length: 0.0008}
  - {type: cylinder, name: wire, material: steel, center: [0.0015, 0.00075, 0.0028], axis: [0, 1, 0], radius: 0.0003, magnetic: true}
particles:
  - name: beads
    material: glass
    size: {distribution: mono, diameter: 1.5e-4}
    insert:
      region: {type: box, min: [0.0, 0.0, 0.0034], max: [0.003, 0.0015, 0.004]}
      count: 20
      velocity: [0.0, 0.0, -0.3]
numerics:
  dt: 1.25e-6
  end_time: 2.5e-4
output:
  interval: 1.25e-4
