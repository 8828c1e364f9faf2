# system1 of "Action-Attentive Deep Reinforcement Learning for Autonomous Alignment of Beamlines",
# laid out from the first-order levers of the paper's Zemax samples (docs/beamlines.md, "system1 from its
# levers"); system1.yaml is the drawing. The beam arrives along -y, m1 (R ~1000) turns it by 90 degrees
# to -z, m2 (R ~300) by 90 degrees to -x, the camera ~90 mm on reads global -z as x and +y as y. Motors
# move the pose numbers in the global frame (Zemax's object placement), tilts x, new y, new z, about the
# vertex. Written by: python -m benchmarks.levers_layout data/reference/system1_zemax.npz --out beamlines/system1_levers.yaml --size-samples 1000
# Held out (285 samples, split 10 %, seed 0): centres 0.0008 / 0.0008, a 0.0032, b 0.0029, WMAE 0.0070 mm
name: system1_levers
description: Laser, two concave mirrors at 45 degrees in crossed planes (12 adjustable
  DOFs), 5.12 x 4.096 mm camera; the layout the Zemax samples' levers give.
rays: 1024
source:
  type: synchrotron
  position:
  - 0.01201768432266811
  - 200.0
  - -0.0014299508726675222
  direction:
  - -1.5309794153571014e-05
  - -1.0
  - 7.090423930807513e-05
  up:
  - 0.0
  - 0.0
  - 1.0
  size:
  - 0.04613697451619025
  - 1.8675272178879367
  divergence:
  - 0.0135361676023988
  - 0.008212187651419766
  waist_after: 6560.991475114355
elements:
- name: m1
  type: concave
  radius: 999.9880425731951
  pose:
    x: 0.0
    y: 0.0
    z: 0.0
    tilt_x: 44.99811040946997
    tilt_y: 0.0002020748704939634
    tilt_z: 0.0
  facing: -z
  aperture:
    diameter: 25.4
  adjust:
    x:
    - -1
    - 1
    y:
    - -1
    - 1
    z:
    - -1
    - 1
    tilt_x:
    - -0.5
    - 0.5
    tilt_y:
    - -0.5
    - 0.5
    tilt_z:
    - -0.5
    - 0.5
- name: m2
  type: concave
  radius: 299.99550575734
  pose:
    x: 0.0
    y: 0.0
    z: -206.6210934248768
    tilt_x: -0.00020284226974364835
    tilt_y: -45.00054314541355
    tilt_z: 0.0
  aperture:
    diameter: 25.4
  adjust:
    x:
    - -1
    - 1
    y:
    - -1
    - 1
    z:
    - -1
    - 1
    tilt_x:
    - -0.5
    - 0.5
    tilt_y:
    - -0.5
    - 0.5
    tilt_z:
    - -0.5
    - 0.5
detector:
  pose:
    x: -90.01880435554074
    y: 0.0019483753967730957
    z: -206.6227151712893
    tilt_x: -177.2933481575843
    tilt_y: 89.99733388566806
    tilt_z: 177.29338860830646
  width: 5.12
  height: 4.096
  pixels:
  - 1280
  - 1024
  readout:
    centre: chief_ray
calibration:
  data:
    file: data/reference/system1_zemax.npz
    sha256: f0dc07db738d9cafb2cf15a14d12004fc8983e4be92f3e56bc6fc4712b79997c
    convention: offsets
  split:
    holdout: 0.1
    seed: 0
    max_samples: null
