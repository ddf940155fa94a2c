# A small single-wire HGMS cell for the analysis and report tests (tests/cli/report.sh): water
# flows along x past a steel wire (axis z, periodic along it; mu_r 1000, Ms 1.35 MA/m: linear,
# unsaturated in 0.1 T) in a 0.1 T field along x (longitudinal configuration); analytic potential flow and analytic wire field, softened
# magnetite-like particles fed upstream with dipole interactions. In 3 ms about half the feed
# deposits, mostly upstream (theta = 0), a few downstream; the rest leave through x_max. ~5 s.
name: capture-small
seed: 11
domain:
  min: [0.0, 0.0, 0.0]
  max: [1.4e-3, 1.0e-3, 1.6e-4]
  periodic: [false, false, true]
gravity: [0.0, 0.0, 0.0]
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
    susceptibility: 1.0
    saturation_magnetisation: 4.8e5
    magnetisation: saturating
walls:
  - {type: cylinder, name: wire, material: steel, center: [7.0e-4, 5.0e-4, 8.0e-5], axis: [0, 0, 1], radius: 1.5e-4, magnetic: true}
particles:
  - name: feed
    material: magnetite
    size: {distribution: mono, diameter: 2.0e-5}
    insert:
      region: {type: box, min: [1.0e-4, 1.0e-4, 0.0], max: [3.0e-4, 9.0e-4, 1.6e-4]}
      rate: 2.0e5
      stop: 1.0e-3
      velocity: [0.5, 0, 0]
field:
  - {type: uniform, B: [0.1, 0, 0]}
  - {type: wire, center: [7.0e-4, 5.0e-4, 8.0e-5], axis: [0, 0, 1], radius: 1.5e-4, mu_r: 1000, Ms: 1.35e6}
magnetic:
  model: cyclic
  cutoff: 3
analysis:
  bond_distance: 0.1
numerics:
  dt: 2.0e-7
  end_time: 3.0e-3
output:
  interval: 5.0e-4
  stats_interval: 1.0e-4
