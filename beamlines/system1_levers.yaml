# system1 of "Action-Attentive Deep Reinforcement Learning for Autonomous Alignment of Beamlines",
# laid out from the first-order levers of the paper's Zemax samples (docs/beamlines.md, "system1 from
# its levers"), where system1.yaml is the drawing. Every number here follows from a lever:
#   m1.x / m1.tilt_y = -1/1000 rad/mm: m1's radius is 1000 mm; m2.tilt_y's 3.142 mm/deg (= 2 L) and
#   m2.tilt_x's 1.571 (= L at 45 degrees): the camera is 90 mm after m2, which meets the beam at 45
#   degrees; m1.y + m2.y = 1.000 in cy and m2.z = -1.000 in cx: the beam reaches m1 along y and m2
#   along z; m2.y = 1 - L / f_sagittal: m2's radius is 300 mm; m1's two tilt levers: 206.6 mm m1-m2.
# So the beam arrives along -y, m1 (R 1000) turns it by 90 degrees to -z, m2 (R 300) by 90 degrees to
# -x, and the camera, square to it, reads global -z as x and +y as y. The numbers below are those
# fitted to the training centres (within 0.002 mm and 0.003 degrees of the round ones).
#
# Units: lengths mm, angles degrees. Motors move each pose number in the global frame (Zemax's
# non-sequential object placement), tilts about x, then the new y, then the new z, about the vertex.
name: system1_levers
description: Laser, two concave mirrors at 45 degrees in crossed planes (12 adjustable DOFs), 5.12 x 4.096 mm camera; the layout the Zemax samples' levers give.
rays: 1024

# The beam: Gaussian in position and angle with its own size and divergence across x and across z (the
# phase space the synchrotron type describes; here a laser's), converging to its waist 6.76 m after the
# plane it is given on. Fitted to the training semi-axes (benchmarks/system1_levers.py); with it the
# spot's 2-sigma half-widths follow the data to 3.0 and 1.7 um held out, and no size slopes are needed.
source:
  type: synchrotron
  position: [0.012021, 200.0, -0.001449]
  direction: [-1.531e-05, -1.0, 7.0997e-05]
  up: [0, 0, 1]             # "vertical" = global z; "horizontal" = global x
  size: [0.045429, 1.814502]            # RMS, mm, at the waist
  divergence: [0.01318291, 0.00820600]  # RMS, degrees
  waist_after: 6760.066     # mm along the beam: the waist lies beyond m1, the beam converges

elements:
  - name: m1
    type: concave
    radius: 999.988
    pose: {x: 0, y: 0, z: 0, tilt_x: 44.998108, tilt_y: 0.000202}
    facing: -z
    aperture: {diameter: 25.4}
    adjust: &ranges
      x: [-1, 1]
      y: [-1, 1]
      z: [-1, 1]
      tilt_x: [-0.5, 0.5]
      tilt_y: [-0.5, 0.5]
      tilt_z: [-0.5, 0.5]

  - name: m2
    type: concave
    radius: 299.9955
    pose: {x: 0, y: 0, z: -206.621094, tilt_x: -0.000203, tilt_y: -45.000543}
    aperture: {diameter: 25.4}
    adjust: *ranges

detector:
  pose: {x: -90.018803, y: 0.001948, z: -206.622716, tilt_x: -177.293897, tilt_y: 89.997333, tilt_z: 177.293937}
  width: 5.12               # mm, along the sensor local x (global -z)
  height: 4.096             # mm, along local y (global +y)
  pixels: [1280, 1024]      # 4 um pixels
  readout:
    centre: chief_ray       # the data's cx, cy are the chief ray's (to 0.01 um); the centroid of this
                            # beam lies 5-11 um from it (coma of mm-wide beams on spheres at 45 degrees)

# What the numbers above were fitted on (the geometry: centres of all training samples; the beam: the
# semi-axes of the first 300 of them), so that `calibrate report` scores only the samples held out.
calibration:
  data:
    file: ../shared/reference/system1_zemax.npz
    sha256: f0dc07db738d9cafb2cf15a14d12004fc8983e4be92f3e56bc6fc4712b79997c
    convention: offsets
  split:
    holdout: 0.1
    seed: 0
    max_samples: null
