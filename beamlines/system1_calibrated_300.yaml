# system1: calibrated by optics_twin.calibrate on 2026-12-14
# from beamlines/system1.yaml (physics sha256 ff2141563c32)
# to ../shared/reference/system1_zemax.npz [calibration part of split 20261214] (sha256 8e249e04b0f9, offsets params),
# 300 samples fitted; fitted: poses, detector, surfaces, source, motion, readout (109 numbers).
# detector.readout.dof_slopes is an empirical size correction fitted to the data, not geometry.
# Units: lengths mm, angles degrees. See docs/calibration.md; the 'calibration' block is provenance.
name: system1
description: Laser, fixed fold mirror, two concave mirrors (12 adjustable DOFs), 5.12 x 4.096 mm camera.
source:
  type: gaussian
  position: [-0.14576561455920223, -100.01104249486654, 0.00901708313742996]
  direction: [-0.0006802213927857791, 0.999999768541937, 1.4660466842712344e-05]
  waist: 1.155181691264174
  divergence: 0.008462570557858288
elements:
- name: fold
  pose: {x: 0.00013065666307654304, y: 0.0091150115294674, z: -0.009114944646128957, tilt_x: 44.99864105346416, tilt_y: -0.04115441283782901,
    tilt_z: -1.2174195073615825e-14}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: +z
  fixed: true
  type: plane
- name: m1
  pose: {x: 0.024931084487521484, y: -0.007875536598315441, z: 1499.0684829900451, tilt_x: -0.0038002393837233287, tilt_y: 1.9753159604060753,
    tilt_z: 3.7529445185659224e-15}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: -z
  adjust: {x: {range: [-1.0, 1.0]}, y: {range: [-1.0, 1.0]}, z: {range: [-1.0, 1.0]}, tilt_x: {range: [-0.5, 0.5]}, tilt_y: {
      range: [-0.5, 0.5]}, tilt_z: {range: [-0.5, 0.5]}}
  motion:
    matrix: [[0.9089509339428806, 0.0024757081229977995, 0.015128656660423678, 0.07335018081531763, 0.8993881126155353, 0.0003908026934684702],
      [-0.000568095163351868, 1.057656644026371, 0.008885316353976054, -0.15065308967609484, 0.007438621380550237, -0.001448141583441727],
      [0.08032104864470155, -0.07632698687422158, 0.9435438817446101, 1.2020650428250952, -2.091451001028142, -0.08754091298615124],
      [-5.671319560023571e-05, 0.010185748206927527, 0.0014542774395138347, 0.9823138799350207, 0.0007823435639646758, 0.0005020910240686246],
      [0.010503372639471199, -0.0007988010467312028, -0.0026670654699849734, -0.00625470280437249, 0.8584897146920186, 0.0006466856790090169],
      [-1.1795699837960488e-16, -3.8812188000260254e-16, -4.72862372336374e-16, -2.127669814617429e-15, -7.735088333865464e-16,
        1.0]]
  type: concave
  radius: 910.3718375455607
- name: m2
  pose: {x: -18.031378705778344, y: 0.003974529370715955, z: 1235.5805663291615, tilt_x: -0.00030317782212084776, tilt_y: -40.99911245014506,
    tilt_z: 1.5571433353691676e-14}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-1.0, 1.0]}, y: {range: [-1.0, 1.0]}, z: {range: [-1.0, 1.0]}, tilt_x: {range: [-0.5, 0.5]}, tilt_y: {
      range: [-0.5, 0.5]}, tilt_z: {range: [-0.5, 0.5]}}
  motion:
    matrix: [[0.9141448895926637, -0.0015941347102250052, -0.015758710547371643, 0.39460245268377814, 0.45385695887355876,
        -0.0076015354048442315], [-0.005846858123180956, 0.9709883766935743, -0.008037122507690375, -0.5474110921678896, -0.028937538051889197,
        -0.00023803086203303084], [-0.10073439955090575, 0.001734983197298486, 0.996084875545696, -0.0017039155222677075,
        0.6649410817841687, 0.009167472982191607], [-0.0004446543326732635, -0.0024585276254848755, 0.001689487877109301,
        1.0645808824419134, 0.0005952537564210146, 0.002420291636217935], [0.0012366370564584634, 0.00010222785310050813,
        -0.0004659597492974154, 0.007240135475972079, 1.0674244937602597, -0.0024652530732106586], [-1.233376641264076e-17,
        -9.821760549864934e-17, 1.2237718463546574e-16, -1.0686286504803094e-14, -1.3930384630238921e-15, 1.0000000000000064]]
  type: concave
  radius: 217.4474303073721
detector:
  name: detector
  pose: {x: -85.74905295144154, y: -9.791960621222013e-06, z: 1240.4292236254805, tilt_x: 0.098019435840281, tilt_y: 94.17723258342713,
    tilt_z: 0.09684502855227455}
  width: 5.12
  height: 4.096
  pixels: [1280, 1024]
  min_arrived_fraction: 0.05
  readout:
    scale: [1.0, 1.0, 1.499060147656816, 0.7105396883580474]
    offset: [0.0, 0.0, -0.01991766283832946, 0.025741770310429984]
    dof_slopes:
      m1.x: [0.0, 0.0, -1.7504660088571565e-05, 0.003821589155131233]
      m1.y: [0.0, 0.0, -0.0005612719420433794, -0.00039554572816831874]
      m1.z: [0.0, 0.0, -0.00016366959532754743, -0.0022001970327959384]
      m1.tilt_x: [0.0, 0.0, 0.007504381756043019, -0.03493594689843205]
      m1.tilt_y: [0.0, 0.0, -0.014999136561154612, -0.07583549739687127]
      m1.tilt_z: [0.0, 0.0, -0.0007787467723039822, 0.0012180892074720561]
      m2.x: [0.0, 0.0, -0.004921410946425057, 0.010230709743824062]
      m2.y: [0.0, 0.0, 0.0001673594794875058, -0.00029397746890363706]
      m2.z: [0.0, 0.0, -0.001208283216030041, -0.007520919322681365]
      m2.tilt_x: [0.0, 0.0, 0.0025909993548128675, 0.00045264590459973355]
      m2.tilt_y: [0.0, 0.0, -0.017344248748179074, 0.013484860772913549]
      m2.tilt_z: [0.0, 0.0, -7.34453385936085e-05, -2.3596243661860964e-05]
rays: 1024
calibration:
  from:
    file: beamlines/system1.yaml
    physics_sha256: ff2141563c32f0d33e1f0b7f9ee13d8702d891e998bd96d1a0accaac629e1091
  data:
    file: ../shared/reference/system1_zemax.npz [calibration part of split 20261214]
    sha256: 8e249e04b0f9e1f7b487f5f056e296d8d4aa5ee680ce2b1225f97d19ba35880f
    convention: offsets
  split:
    holdout: 0.0
    seed: 0
    max_samples: null
    train_samples: 300
    fitted_samples: 300
    held_out_samples: 0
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
  held_out: null
  drawing_held_out: null
  train:
    samples: 300
    scored: 299
    mae:
      cx: 0.014432
      cy: 0.009194
      a: 0.007154
      b: 0.019563
    wmae_mean: 0.03853
    wmae_median: 0.03511
    within:
      '0.01': 0.010033
      '0.05': 0.725753
      '0.1': 0.996656
    beam_arrival_agreement: 0.996667
    lost_in_data: 0
    lost_in_data_and_model: 0
    lost_in_model_only: 1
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
  - motion.m1[z,tilt_x]
  - motion.m1[tilt_z,tilt_x]
  - motion.m1[x,tilt_y]
  - motion.m1[y,tilt_y]
  - motion.m1[z,tilt_y]
  - motion.m1[tilt_z,tilt_y]
  - motion.m1[x,tilt_z]
  - motion.m1[y,tilt_z]
  - motion.m1[z,tilt_z]
  - motion.m1[tilt_z,tilt_z]
  - motion.m2[x,x]
  - motion.m2[tilt_x,x]
  - motion.m2[tilt_y,x]
  - motion.m2[tilt_z,x]
  - motion.m2[x,y]
  - motion.m2[tilt_x,y]
  - motion.m2[tilt_y,y]
  - motion.m2[tilt_z,y]
  - motion.m2[x,z]
  - motion.m2[tilt_x,z]
  - motion.m2[tilt_y,z]
  - motion.m2[tilt_z,z]
  - motion.m2[tilt_x,tilt_x]
  - motion.m2[tilt_y,tilt_x]
  - motion.m2[tilt_z,tilt_x]
  - motion.m2[tilt_x,tilt_y]
  - motion.m2[tilt_y,tilt_y]
  - motion.m2[tilt_z,tilt_y]
  - motion.m2[tilt_x,tilt_z]
  - motion.m2[tilt_y,tilt_z]
  - motion.m2[tilt_z,tilt_z]
  - readout.scale.a
  - readout.scale.b
  largest_changes:
    readout.scale.a:
      drawing: 1.0
      fitted: 1.49906
      unit: '1'
    readout.scale.b:
      drawing: 1.0
      fitted: 0.71054
      unit: '1'
    motion.m1[z,tilt_y]:
      drawing: 0.0
      fitted: -2.091451
      unit: mm/deg
    surface.m2.radius:
      drawing: 200.0
      fitted: 217.44743
      unit: mm
    source.divergence:
      drawing: 0.01154
      fitted: 0.008463
      unit: deg
    readout.offset.b:
      drawing: 0.0
      fitted: 0.027227
      unit: mm
    motion.m1[z,tilt_x]:
      drawing: 0.0
      fitted: 1.202065
      unit: mm/deg
    readout.offset.a:
      drawing: 0.0
      fitted: -0.018994
      unit: mm
    pose.m1.z:
      drawing: 1500.0
      fitted: 1499.068483
      unit: mm
    motion.m1[x,tilt_y]:
      drawing: 0.0
      fitted: 0.899388
      unit: mm/deg
    pose.detector.tilt_y:
      drawing: 94.0
      fitted: 94.177233
      unit: deg
    surface.m1.radius:
      drawing: 948.0
      fitted: 910.371838
      unit: mm
  date: '2026-12-14'
  command: ''
  size_readout:
    fitted: linear in the DOFs (detector.readout.offset and dof_slopes for a, b)
    samples: 299
    mean_abs_size_residual_mm:
      before: 0.013358
      after: 0.003051
    geometry_only_held_out: null
    command: python -m rl.transfer size-readout --system system1
    date: '2026-12-14'
