# system1 of "Action-Attentive Deep Reinforcement Learning for Autonomous Alignment of Beamlines",
# laid out from the first-order levers of the paper's Zemax samples (docs/beamlines.md, "system1 from its
# levers"); system1.yaml is the drawing. The beam arrives along -y, m1 (R ~1000) turns it by 90 degrees
# to -z, m2 (R ~300) by 90 degrees to -x, the camera ~90 mm on reads global -z as x and +y as y. Motors
# move the pose numbers in the global frame (Zemax's object placement), tilts x, new y, new z, about the
# vertex. Written by: python -m benchmarks.levers_layout data/reference/system1_zemax.npz --out beamlines/system1_levers_300.yaml --transfer-part 300
# Held out (2559 samples, rl.transfer's machine part, split 20261214): centres 0.0010 / 0.0009, a 0.0037, b 0.0035, WMAE 0.0081 mm
name: system1_levers
description: Laser, two concave mirrors at 45 degrees in crossed planes (12 adjustable
  DOFs), 5.12 x 4.096 mm camera; the layout the Zemax samples' levers give.
rays: 1024
source:
  type: synchrotron
  position:
  - 0.011345827235728578
  - 200.0
  - -0.000140420350313998
  direction:
  - -1.8106769884487734e-05
  - -1.0
  - 6.733753421443692e-05
  up:
  - 0.0
  - 0.0
  - 1.0
  size:
  - 0.00675709674263807
  - 1.814716486088166
  divergence:
  - 0.013217430401894744
  - 0.008195986300881008
  waist_after: 6831.986650855902
elements:
- name: m1
  type: concave
  radius: 999.9872872674927
  pose:
    x: 0.0
    y: 0.0
    z: 0.0
    tilt_x: 44.99817535930834
    tilt_y: 2.4967557717759426e-05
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
  radius: 299.9944710587853
  pose:
    x: 0.0
    y: 0.0
    z: -206.62141942413453
    tilt_x: -0.0003379320571836914
    tilt_y: -45.00072092512239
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
    x: -90.0190935383121
    y: 0.0018804595336769224
    z: -206.62338420286383
    tilt_x: 99.18863594829918
    tilt_y: 89.99784787625627
    tilt_z: -99.1886802012804
  width: 5.12
  height: 4.096
  pixels:
  - 1280
  - 1024
  readout:
    centre: chief_ray
calibration:
  data:
    file: data/reference/system1_zemax.npz [calibration part of split 20261214]
    sha256: 8e249e04b0f9e1f7b487f5f056e296d8d4aa5ee680ce2b1225f97d19ba35880f
    convention: offsets
  split:
    holdout: 0.0
    seed: 0
    max_samples: null
    train_samples: 300
