# Single-wire HGMS with the applied field read from a COMSOL export (examples/fieldmaps/
# wire-comsol.txt: Results > Export > Data of a 2-D model with the wire, regular grid, mf.Bx and
# mf.By in T, lengths in mm). The export includes the wire, so it holds the wire's own B inside
# it (about 1 T); the map's `inside: slurry` (the default) replaces the grid points inside the
# magnetic wall `wire` by the slurry field continued from outside, so that the force is right up
# to the wire's surface. `magsep check` prints what the map holds. See single-wire-comsol.md.
name: single-wire-comsol
seed: 1
domain:
  min: [0.0, 0.0, 0.0]                # m: inside the map's extent [0, 4] x [0, 3] mm
  max: [4.0e-3, 3.0e-3, 2.0e-4]
  periodic: [false, false, true]      # periodic along the wire
gravity: [0.0, -9.81, 0.0]            # m/s^2
fluid:
  density: 1000.0                     # kg/m^3, water
  viscosity: 1.0e-3                   # Pa s
  solver: analytic
  flow: {type: cylinder-potential, velocity: [0.05, 0, 0], wall: wire}
materials:
  - {name: steel, preset: stainless-steel}
  - name: magnetite
    preset: magnetite
    youngs_modulus: 2.0e7             # Pa, softened (docs/models.md) for dt = 1.0e-7 s
    restitution: 0.3
walls:
  - {type: cylinder, name: wire, material: steel, center: [1.5e-3, 1.5e-3, 1.0e-4], axis: [0, 0, 1],
     radius: 5.0e-4, magnetic: true}
particles:
  - name: feed
    material: magnetite
    size: {distribution: lognormal, diameter: 2.0e-5, sigma: 0.25, min: 1.2e-5, max: 3.0e-5}
    insert:
      region: {type: box, min: [5.0e-5, 5.0e-4, 0.0], max: [3.0e-4, 2.5e-3, 2.0e-4]}
      rate: 2.0e4                     # particles per second
      stop: 0.05
      velocity: [0.05, 0.0, 0.0]
field:
  - type: map
    file: fieldmaps/wire-comsol.txt   # relative to this file
    outside: clamp                    # the domain lies inside the map; clamp for safety
    inside: slurry                    # the default: continue the slurry field into the wire
magnetic:
  model: cyclic
  cutoff: 3                           # particle diameters
  taper: 0.5
numerics:
  dt: 1.0e-7                          # s
  end_time: 0.05                      # s
output:
  interval: 0.005                     # s between snapshots
  stats_interval: 0.001               # s between time-series rows
