# system1: calibrated by optics_twin.calibrate on 2026-12-14
# from beamlines/system1.yaml (physics sha256 ff2141563c32)
# to ../shared/reference/system1_zemax.npz (sha256 f0dc07db738d, offsets params),
# 2572 samples fitted; fitted: poses, detector, surfaces, source, motion, readout (109 numbers).
# Held-out (285 samples): mean WMAE 0.0144 mm (0.0321 without the size readout's dof_slopes); the drawing: 0.1937 mm.
# detector.readout.dof_slopes is an empirical size correction fitted to the data, not geometry.
# Units: lengths mm, angles degrees. See docs/calibration.md; the 'calibration' block is provenance.
name: system1
description: Laser, fixed fold mirror, two concave mirrors (12 adjustable DOFs), 5.12 x 4.096 mm camera.
source:
  type: gaussian
  position: [-0.022791768444566884, -100.02522654762627, 0.01968066177160893]
  direction: [5.950274342145412e-05, 0.9999999982263399, -2.596861142961445e-06]
  waist: 1.2637247510700473
  divergence: 0.009006191665354497
elements:
- name: fold
  pose: {x: -0.00023413659585597995, y: 0.01970075699206944, z: -0.01970071716795489, tilt_x: 45.000106507912434, tilt_y: 0.004888714968003593,
    tilt_z: -1.0035507300795237e-15}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: +z
  fixed: true
  type: plane
- name: m1
  pose: {x: 0.04103527536284315, y: -0.019121339013868234, z: 1499.1595756873517, tilt_x: -0.001299340644128076, tilt_y: 1.996460851781784,
    tilt_z: 5.377495599123488e-17}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: -z
  adjust: {x: {range: [-1.0, 1.0]}, y: {range: [-1.0, 1.0]}, z: {range: [-1.0, 1.0]}, tilt_x: {range: [-0.5, 0.5]}, tilt_y: {
      range: [-0.5, 0.5]}, tilt_z: {range: [-0.5, 0.5]}}
  motion:
    matrix: [[0.901123305326332, 0.004875155306279851, 0.011249490194001538, 0.14826279682773877, 0.6391743070499655, -0.004223236091103142],
      [-0.0011774317410826712, 1.048410906124225, 0.008693793001784375, -0.1844694557137926, 0.011134657278031987, 0.0006501323040557977],
      [0.26536999491106145, -0.04258666912204555, 0.8037748836505025, 2.6992595994836455, -3.6983107801621027, -0.12730241332383882],
      [-0.00011096471351651387, 0.006648660853709464, 0.0013652202378257408, 0.9462761836302571, 0.0013845858221337409, 0.00012643537196693262],
      [0.014737703004806986, -0.0004637040437861032, -0.00201820211549078, -0.010709554988912354, 0.7868116377837521, 0.00012070453973052706],
      [-3.0941792032968976e-16, 3.902698593362133e-16, 2.853757238359853e-17, -2.763369625137294e-15, -1.6159005022016917e-15,
        1.0000000000000004]]
  type: concave
  radius: 894.6840243339914
- name: m2
  pose: {x: -18.654739631315227, y: 0.01467711686937379, z: 1235.6423114101874, tilt_x: -0.0038384190420747625, tilt_y: -41.00740853479769,
    tilt_z: -4.95951103496753e-14}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-1.0, 1.0]}, y: {range: [-1.0, 1.0]}, z: {range: [-1.0, 1.0]}, tilt_x: {range: [-0.5, 0.5]}, tilt_y: {
      range: [-0.5, 0.5]}, tilt_z: {range: [-0.5, 0.5]}}
  motion:
    matrix: [[0.8743709140660751, -0.014932616717658553, 0.02412621465736424, 0.11377317692447386, 0.16223692377354074, -0.02304400647910139],
      [0.002528141138396303, 1.036169524273597, -0.011805226854051647, -0.5801000931659273, -0.033167967447340185, -0.01113743648149937],
      [-0.04254744199974607, 0.0007491171716757148, 0.9920691511147248, -0.016675447717608996, 0.6166766961811951, -0.01287572231003535],
      [-0.00020460948092926263, -0.006028491507289963, 0.0019299836314577094, 1.072214394452249, 0.004494023365954178, -0.004214072410903163],
      [-0.0006839992258155425, -0.0001441373849781949, 0.00020350945499727, 0.009832444536447375, 1.083362033064903, 0.0043925366875491355],
      [3.4377456117342417e-16, 2.1878989405338163e-18, -1.138707357011978e-16, 2.0553227481733586e-14, 1.461870264718244e-14,
        1.0000000000000122]]
  type: concave
  radius: 235.02517321015347
detector:
  name: detector
  pose: {x: -85.42899154187876, y: 0.0007855369303890066, z: 1240.3622363004731, tilt_x: 0.17625303330613118, tilt_y: 95.21093055572518,
    tilt_z: 0.16690047486041182}
  width: 5.12
  height: 4.096
  pixels: [1280, 1024]
  min_arrived_fraction: 0.05
  readout:
    scale: [1.0, 1.0, 1.6557147879791476, 0.5010794797108539]
    offset: [0.0, 0.0, -0.0337407275239941, 0.041304065555078054]
    dof_slopes:
      m1.x: [0.0, 0.0, 0.0001501139035603195, 0.003906617985600756]
      m1.y: [0.0, 0.0, -8.34522587594955e-05, 8.734598295242665e-05]
      m1.z: [0.0, 0.0, 0.0006604084773071105, -0.002279293908348018]
      m1.tilt_x: [0.0, 0.0, 0.005802257198784982, -0.03229499533641859]
      m1.tilt_y: [0.0, 0.0, -0.009163693384581539, -0.07076156959111635]
      m1.tilt_z: [0.0, 0.0, -0.00020533671160009233, 0.00018529738403470008]
      m2.x: [0.0, 0.0, -0.004252865053752259, 0.00962654910371191]
      m2.y: [0.0, 0.0, 6.253375196636316e-06, -1.9163249064926834e-05]
      m2.z: [0.0, 0.0, 0.0005426042699639188, -0.00681594558433987]
      m2.tilt_x: [0.0, 0.0, 0.0005482137468929549, -0.00040490815154356084]
      m2.tilt_y: [0.0, 0.0, -0.013187091954316412, 0.0120237469985192]
      m2.tilt_z: [0.0, 0.0, -0.00018510391803503476, -6.23408318915028e-05]
rays: 1024
calibration:
  from:
    file: beamlines/system1.yaml
    physics_sha256: ff2141563c32f0d33e1f0b7f9ee13d8702d891e998bd96d1a0accaac629e1091
  data:
    file: ../shared/reference/system1_zemax.npz
    sha256: f0dc07db738d9cafb2cf15a14d12004fc8983e4be92f3e56bc6fc4712b79997c
    convention: offsets
  split:
    holdout: 0.1
    seed: 0
    max_samples: null
    train_samples: 2574
    fitted_samples: 2572
    held_out_samples: 286
  fitted:
    groups:
    - poses
    - detector
    - surfaces
    - source
    - motion
    - readout
    parameters: 109
    rays: 512
  settings:
    residual_scale: 0.01
    lost_residual: 0.5
    prior_weight: 1.0
    restarts: 3
    restart_spread: 1.0
    restart_samples: 400
    restart_iterations: 8
    iterations: 40
    seed: 0
  prior_widths:
    translation: 1.0
    tilt: 0.2
    relative: 0.05
    motion: 0.2
    motion_lever: 1.0
    motion_wobble: 0.02
    size_offset: 0.02
  held_out:
    samples: 286
    scored: 285
    mae:
      cx: 0.008864
      cy: 0.007814
      a: 0.003878
      b: 0.002154
    wmae_mean: 0.014371
    wmae_median: 0.010146
    within:
      '0.01': 0.494737
      '0.05': 0.975439
      '0.1': 1.0
    beam_arrival_agreement: 1.0
    lost_in_data: 1
    lost_in_data_and_model: 1
    lost_in_model_only: 0
  drawing_held_out:
    samples: 286
    scored: 284
    mae:
      cx: 0.222719
      cy: 0.102719
      a: 0.008966
      b: 0.022023
    wmae_mean: 0.193708
    wmae_median: 0.187305
    within:
      '0.01': 0.0
      '0.05': 0.03169
      '0.1': 0.130282
    beam_arrival_agreement: 0.993007
    lost_in_data: 1
    lost_in_data_and_model: 0
    lost_in_model_only: 1
  train:
    samples: 2574
    scored: 2568
    mae:
      cx: 0.009726
      cy: 0.008468
      a: 0.006164
      b: 0.018942
    wmae_mean: 0.034203
    wmae_median: 0.030253
    within:
      '0.01': 0.022586
      '0.05': 0.819704
      '0.1': 0.994548
    beam_arrival_agreement: 0.997669
    lost_in_data: 2
    lost_in_data_and_model: 0
    lost_in_model_only: 4
  not_determined_by_data:
  - pose.fold.x
  - pose.fold.y
  - pose.fold.z
  - pose.fold.tilt_x
  - pose.fold.tilt_y
  - pose.fold.tilt_z
  - pose.m1.x
  - pose.m1.y
  - pose.m1.z
  - pose.m1.tilt_x
  - pose.m1.tilt_y
  - pose.m1.tilt_z
  - pose.m2.x
  - pose.m2.y
  - pose.m2.z
  - pose.m2.tilt_x
  - pose.m2.tilt_y
  - pose.m2.tilt_z
  - pose.detector.x
  - pose.detector.y
  - pose.detector.z
  - pose.detector.tilt_x
  - pose.detector.tilt_y
  - pose.detector.tilt_z
  - source.position.x
  - source.position.y
  - source.position.z
  - source.direction.e1
  - source.direction.e2
  - source.divergence
  - motion.m1[x,x]
  - motion.m1[y,x]
  - motion.m1[z,x]
  - motion.m1[tilt_x,x]
  - motion.m1[tilt_y,x]
  - motion.m1[tilt_z,x]
  - motion.m1[x,y]
  - motion.m1[y,y]
  - motion.m1[z,y]
  - motion.m1[tilt_x,y]
  - motion.m1[tilt_y,y]
  - motion.m1[tilt_z,y]
  - motion.m1[x,z]
  - motion.m1[y,z]
  - motion.m1[z,z]
  - motion.m1[tilt_x,z]
  - motion.m1[tilt_y,z]
  - motion.m1[tilt_z,z]
  - motion.m1[x,tilt_x]
  - motion.m1[y,tilt_x]
  - motion.m1[tilt_z,tilt_x]
  - motion.m1[x,tilt_y]
  - motion.m1[y,tilt_y]
  - motion.m1[tilt_z,tilt_y]
  - motion.m1[x,tilt_z]
  - motion.m1[y,tilt_z]
  - motion.m1[tilt_z,tilt_z]
  - motion.m2[tilt_x,x]
  - motion.m2[tilt_y,x]
  - motion.m2[tilt_z,x]
  - motion.m2[tilt_x,y]
  - motion.m2[tilt_y,y]
  - motion.m2[tilt_z,y]
  - motion.m2[tilt_x,z]
  - motion.m2[tilt_y,z]
  - motion.m2[tilt_z,z]
  - motion.m2[tilt_y,tilt_x]
  - motion.m2[tilt_z,tilt_x]
  - motion.m2[tilt_x,tilt_y]
  - motion.m2[tilt_z,tilt_y]
  - motion.m2[tilt_z,tilt_z]
  - readout.scale.a
  - readout.scale.b
  largest_changes:
    readout.scale.b:
      drawing: 1.0
      fitted: 0.501079
      unit: '1'
    readout.scale.a:
      drawing: 1.0
      fitted: 1.655715
      unit: '1'
    pose.detector.tilt_y:
      drawing: 94.0
      fitted: 95.210931
      unit: deg
    motion.m1[z,tilt_y]:
      drawing: 0.0
      fitted: -3.698311
      unit: mm/deg
    surface.m2.radius:
      drawing: 200.0
      fitted: 235.025173
      unit: mm
    motion.m1[z,tilt_x]:
      drawing: 0.0
      fitted: 2.69926
      unit: mm/deg
    readout.offset.b:
      drawing: 0.0
      fitted: 0.043574
      unit: mm
    readout.offset.a:
      drawing: 0.0
      fitted: -0.033398
      unit: mm
    motion.m1[z,x]:
      drawing: 0.0
      fitted: 0.26537
      unit: '1'
    source.divergence:
      drawing: 0.01154
      fitted: 0.009006
      unit: deg
    source.waist:
      drawing: 1.0
      fitted: 1.263725
      unit: mm
    surface.m1.radius:
      drawing: 948.0
      fitted: 894.684024
      unit: mm
  date: '2026-12-14'
  command: python -m optics_twin.calibrate beamlines/system1.yaml --data ../shared/reference/system1_zemax.npz --out beamlines/system1_calibrated.yaml
    --json runs/calib/system1.json
  seconds: 557.3
  size_readout:
    fitted: linear in the DOFs (detector.readout.offset and dof_slopes for a, b)
    samples: 2568
    mean_abs_size_residual_mm:
      before: 0.012553
      after: 0.003326
    geometry_only_held_out:
      samples: 286
      scored: 285
      mae:
        cx: 0.008864
        cy: 0.007814
        a: 0.005977
        b: 0.017744
      wmae_mean: 0.032061
      wmae_median: 0.026495
      within:
        '0.01': 0.024561
        '0.05': 0.835088
        '0.1': 0.996491
      beam_arrival_agreement: 1.0
      lost_in_data: 1
      lost_in_data_and_model: 1
      lost_in_model_only: 0
    command: python -m optics_twin.calibrate size-readout beamlines/system1_calibrated.yaml --data ../shared/reference/system1_zemax.npz
      --out beamlines/system1_calibrated.yaml
    date: '2026-12-14'
