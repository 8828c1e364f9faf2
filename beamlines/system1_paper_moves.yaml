# system1 as the paper's published code moves it (github.com/sygogo/alignment_beamlines_rl, BeamEnv.step):
# an action adds its raw numbers to the DOFs, so one unit of action moves a position 1 mm and a tilt 1 degree.
# Everything else is beamlines/system1.yaml: same physics, same ranges; only the tilts' step differs (1 degree,
# twice system1.yaml's half-range step of 0.5 degree; the positions' step is 1 mm in both). The environment of
# results/table1_system1_paper_network (with checkpoints/surrogates/system1_zemax_paper.pt and `--travel 3`).
#
# Units: lengths mm, angles degrees. Geometry: see beamlines/system1.yaml and docs/beamlines.md.
name: system1_paper_moves
description: system1 with the paper's moves (1 mm and 1 degree per unit of action), for its Table 1.
rays: 1024                # worst state error 0.11 um vs 2^17 rays (benchmarks/ray_convergence.py)

source:
  type: gaussian
  position: [0, -100, 0]
  direction: [0, 1, 0]
  waist: 1.0              # 1/e^2 radius, mm
  divergence: 0.01154     # 1/e^2 half-angle, degrees: 0.201 mrad = 632.8 nm / (pi * 1.0 mm), a HeNe

elements:
  - name: fold
    type: plane
    pose: {x: 0, y: 0, z: 0, tilt_x: 45}
    aperture: {diameter: 25.4}
    fixed: true

  - name: m1
    type: concave
    radius: 948.0
    pose: {x: 0, y: 0, z: 1500, tilt_y: 2}
    facing: -z
    aperture: {diameter: 25.4}
    adjust: &ranges
      x: [-1, 1]
      y: [-1, 1]
      z: [-1, 1]
      tilt_x: {range: [-0.5, 0.5], step: 1.0}
      tilt_y: {range: [-0.5, 0.5], step: 1.0}
      tilt_z: {range: [-0.5, 0.5], step: 1.0}

  - name: m2
    type: concave
    radius: 200.0
    pose: {x: -18.485466, y: 0, z: 1235.645527, tilt_y: -41}
    aperture: {diameter: 25.4}
    adjust: *ranges

detector:
  pose: {x: -85.821039, y: 0, z: 1240.354089, tilt_y: 94}   # 67.5 mm from m2; rotated 180 deg about y so sensor x is global -z
  width: 5.12               # mm, along the sensor local x (global ~ -z here)
  height: 4.096             # mm, along local y (global y)
  pixels: [1280, 1024]      # 4 um pixels
