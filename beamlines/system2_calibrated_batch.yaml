# system2: calibrated by optics_twin.calibrate on 2026-12-24
# from beamlines/system2.yaml (physics sha256 43708a587019)
# to data/reference/system2_zemax.npz (sha256 4411847f6bec, absolute params),
# rows 464-3185 of the data file only (one batch of measurements): 2376 samples fitted; fitted: poses, detector, surfaces, source, motion, readout (230 numbers).
# Held-out (261 samples): mean WMAE 0.0276 mm (0.0284 without the size readout's dof_slopes); the drawing: 0.8108 mm.
# detector.readout.dof_slopes is an empirical size correction fitted to the data, not geometry.
# The mirrors' clear apertures and the sensor's size are fitted to where the data lost the beam (calibration.apertures holds the drawing's).
# detector.min_arrived_fraction 0.94 is fitted: below it the camera reports the beam lost (held out: 1.0 of the data's losses caught, 0.0188 of its spots called lost).
# Units: lengths mm, angles degrees. See docs/calibration.md; the 'calibration' block is provenance.
name: system2
description: Fibre source, off-axis parabolic collimator, two plane and two cylindrical mirrors, camera.
source:
  position: [-0.0008677531729942569, 0.1500535610307087, 1.1412896581882503]
  direction: [2.977717133472246e-05, 0.1472370470155919, 0.989101233999558]
  type: point
  half_angle: [0.44734160969865255, 0.6629596776986079]
  profile: gaussian
  core_diameter: 0.0
elements:
- name: m1
  pose: {x: 0.008304014225935642, y: -0.18056752071687776, z: 98.96474627690574, tilt_x: -0.03798435884809715, tilt_y: -0.0007675732569648887,
    tilt_z: 2.5991902776932045e-15}
  aperture:
    diameter: 12.7
    center: [0.0, 15.0]
  facing: -z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  motion:
    matrix: [[1.0180625056633732, -0.000553357353847896, -0.00016215059144755934, 0.0007522002752867157, 0.0340807953180579,
        0.0037337415092253876], [0.0016253014024510326, 0.11134872300499499, 0.007194942262606179, -0.0011345362415200243,
        -0.056503199308210975, 0.021547668093185257], [-0.002690138838565856, -0.007284993387040754, 0.9095030905747139, 0.5404833462250527,
        0.022694573409919507, 0.017817732591441676], [0.00022247609653765774, -0.030665832037541873, -0.004111886223165829,
        0.9267126412508772, 0.013786712813651772, -0.005762619814833669], [-0.002260565471666501, -0.0001464247335722233,
        -8.925218776028013e-06, 0.00017623290098867585, 0.9960337690900873, 0.0010517152149514609], [-6.278847297788522e-16,
        -1.2586498794584873e-17, -2.2400674409508193e-17, -3.724780923533753e-15, 1.230650652526836e-15, 1.000000000000003]]
  type: collimating
  focal_length: 103.98129532208277
- name: m2
  pose: {x: 0.0005615426481101468, y: 14.650620410485242, z: -0.4401151991156826, tilt_x: -19.962568281645463, tilt_y: -0.0005758433804786482,
    tilt_z: -2.7404609099726065e-14}
  aperture:
    diameter: 12.587
    center: [-0.4352, -1.2134]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  motion:
    matrix: [[1.0006649193972603, 0.0003419288186971003, 0.0005667417875510908, 0.002897620311195955, 0.0033157315101345316,
        -0.0019135739720250653], [-0.005348726110587752, 1.0055188744056842, 0.01712931156806542, 0.4268062344469931, 0.008423475459722414,
        -0.017323747668457304], [-0.016532099000738345, 0.014149871235734818, 1.042387735538305, 1.1729484288812326, 0.02964869078595169,
        -0.039997427514461226], [0.0003423511713698311, -0.00197130228981715, -0.005493267996469388, 0.898305459150486, -0.002635729851376408,
        0.0014439250242297176], [1.0192806837319e-05, 1.2754896275653813e-05, -1.3869992088049968e-05, 5.43908683604829e-05,
        0.9927041218600726, -0.00036298275670195563], [-2.7316877485862975e-16, -2.3834666300342823e-16, 1.3746811247858927e-16,
        5.6936854054453274e-15, -3.911825695138364e-15, 0.9999999999999992]]
  type: plane
- name: m3
  pose: {x: 0.002283138120372105, y: 36.25249366678784, z: 25.51252144633603, tilt_x: -20.035096310645844, tilt_y: 0.0015280324732238454,
    tilt_z: 1.6418312139502164e-14}
  aperture:
    diameter: 12.8578
    center: [0.6731, 0.7174]
  facing: -z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  motion:
    matrix: [[0.9989191448768333, -0.0024357745704005106, 0.0031530083635022384, 0.0047975537912177315, 0.005104524239838717,
        0.00014316400474859425], [-0.0007303050016317275, 1.0071102651198565, 0.01333662695883805, 0.33283872301937883, 0.04097226222453136,
        -0.03903932210551786], [-0.0028597832197119165, 0.023724124677275568, 1.0478430249012614, 0.9208929676439994, 0.1284457253266219,
        -0.11672463098254762], [9.246512569738936e-05, -0.0022355827982045782, -0.005733081630139904, 0.9101935736811656,
        -0.004698085892552942, 0.0032006329976510916], [1.7227813763342806e-05, -6.735780768491517e-07, -8.218987349398983e-06,
        -1.880595747288389e-05, 0.9972711031399919, 0.00013356340203718377], [6.792531141909577e-16, 5.113897249047938e-16,
        -6.40219441350909e-17, -1.3696258325104695e-15, 3.867339801054227e-15, 0.9999999999999977]]
  type: plane
- name: m4
  pose: {x: -0.003195176059957569, y: 35.974862020325865, z: -4.918073858884814, tilt_x: -44.96556693429845, tilt_y: -0.001047895124809994,
    tilt_z: 0.016642260868531714}
  aperture:
    diameter: 25.4
    center: [-0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  motion:
    matrix: [[1.0197592946464495, -0.0005978768054451898, 0.0022143174705596793, 0.0046381694528842225, -0.003846904841380334,
        0.007725795156717059], [-0.007089494184809735, 1.0281768280810875, 0.023847025790594393, 0.40454922370166674, -0.09351844683194867,
        -0.045773819713854046], [0.013327462516019737, 0.02912853598260062, 1.0352782858340965, 0.4077707280404806, -0.06131884297865243,
        -0.0755511128446385], [-0.00030905009503655155, -0.009267972587565395, -0.009318578440795738, 0.9101171232816724,
        0.0045215976639936565, 0.003786837564261219], [0.002668010159990466, -1.397488109638262e-05, -0.00015703378468487402,
        -0.00011886166300842461, 1.0015810618116434, 0.0007365625667144682], [-0.006696472051929339, -0.001190209075488006,
        -0.0003370994143399096, -0.008283188331145308, 0.010188242062865482, 0.9519626939155993]]
  type: cylindrical
  radius: 1068.5336880512682
  axis: y
- name: m5
  pose: {x: -0.0008605187547176898, y: 241.88953356519417, z: -3.4396723940108984, tilt_x: 44.980749405772436, tilt_y: -0.006776011509263085,
    tilt_z: 0.030880595950645063}
  aperture:
    width: 25.4
    height: 25.3091
    center: [0.0, 0.094]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  motion:
    matrix: [[1.0195901473181346, -0.029302087934807392, -0.014855291543369578, -0.0574191522362443, 0.06130571774472957,
        0.05214071322977828], [0.002149880734758143, 1.001944965047726, 0.023251036032502906, 0.007951939354227966, -0.0072715757573705644,
        0.004262527996906533], [-0.007218515499845705, -0.0016940831907556809, 1.0186846667960419, 0.02183008702688457, 0.052619480503729124,
        0.07994148919057122], [0.0009001432317003009, 0.0007045098243448417, -0.006868359419767536, 0.9929512801146878, -0.005962841677770288,
        -0.002627854018218754], [0.0004416318646734031, 0.0003793177366059041, 9.22714233069372e-05, -0.002628053652133967,
        0.9887301777780366, 0.005639725088565959], [0.013282367443484487, 0.00020022309787133958, 0.004918945176153662, -0.0437584843670076,
        0.0003394246730166653, 1.0456501085394758]]
  type: cylindrical
  radius: 317.4362410901313
  axis: x
detector:
  name: detector
  pose: {x: -0.00814805985729688, y: 241.7831626403408, z: 90.89483027691746, tilt_x: 0.00909950448276716, tilt_y: 0.025615212900147184,
    tilt_z: -0.045553459139936636}
  width: 19.8263
  height: 10.0
  pixels: [2000, 1000]
  min_arrived_fraction: 0.94
  readout:
    scale: [1.0, 1.0, 0.8107781012006378, 1.1070472283198736]
    offset: [0.0, 0.0, 0.09596354534233544, -0.017074114612502092]
    dof_slopes:
      m1.x: [0.0, 0.0, -8.481753156191349e-05, 8.041838128706801e-05]
      m1.y: [0.0, 0.0, -6.349274383247414e-05, 7.35917580425744e-05]
      m1.z: [0.0, 0.0, 0.0002834223412378003, -0.00048214661209122517]
      m1.tilt_x: [0.0, 0.0, 0.01042675301473846, -0.011343154631296853]
      m1.tilt_y: [0.0, 0.0, -0.0020795247907804382, 0.0025910164998929805]
      m1.tilt_z: [0.0, 0.0, 0.0004726629172761988, -0.0007679759345448155]
      m2.x: [0.0, 0.0, -7.505066437702066e-05, 4.372682549692333e-05]
      m2.y: [0.0, 0.0, 0.00021134619486079428, -6.923747055311279e-06]
      m2.z: [0.0, 0.0, 0.0003849369654698533, -0.00025068621923223053]
      m2.tilt_x: [0.0, 0.0, 0.0005210476958759322, -0.000954232451257367]
      m2.tilt_y: [0.0, 0.0, -0.0016233380129480072, -1.29534015823428e-05]
      m2.tilt_z: [0.0, 0.0, 0.002449187778744299, -0.0014936662353434381]
      m3.x: [0.0, 0.0, -2.3650131772480323e-05, 7.517156219790489e-05]
      m3.y: [0.0, 0.0, -0.00021265495110190242, -8.709176277574777e-05]
      m3.z: [0.0, 0.0, -0.0003991557547214895, 0.00020810928300302796]
      m3.tilt_x: [0.0, 0.0, -0.0009060536525316059, -0.0007044166522684225]
      m3.tilt_y: [0.0, 0.0, -0.0018687040752000661, -2.4565822546508126e-05]
      m3.tilt_z: [0.0, 0.0, 0.0012891880394984736, -0.0003535693363055766]
      m4.x: [0.0, 0.0, 9.667339861235777e-07, -9.915493405898879e-05]
      m4.y: [0.0, 0.0, 0.00022937471739279457, -0.00040596987874403994]
      m4.z: [0.0, 0.0, 0.00022907116720461963, -0.0005589162861389546]
      m4.tilt_x: [0.0, 0.0, 0.0012634176061376155, -0.0009646420467924015]
      m4.tilt_y: [0.0, 0.0, 0.0008676904581987318, -0.0007893992313593662]
      m4.tilt_z: [0.0, 0.0, 0.0016707374858258596, 3.756370903995696e-05]
      m5.x: [0.0, 0.0, -8.64790006882652e-06, -0.00011034941673676208]
      m5.y: [0.0, 0.0, -0.00027235250013588817, 7.752941481836608e-05]
      m5.z: [0.0, 0.0, 0.00024536948066515324, 0.00020248260663715124]
      m5.tilt_x: [0.0, 0.0, -0.00028186876489363845, -0.0005438550380568937]
      m5.tilt_y: [0.0, 0.0, 3.280593288725194e-05, -0.0006457760863569825]
      m5.tilt_z: [0.0, 0.0, -0.0007573457552714028, 0.0009545971233409627]
rays: 4096
calibration:
  from:
    file: beamlines/system2.yaml
    physics_sha256: 43708a587019ff2b60848801169c93fef61919d8f47e3f2275fb296c0ee5b44a
  data:
    file: data/reference/system2_zemax.npz
    sha256: 4411847f6bec9a7f084345a17d5fceb7db553e5fa7622bc8ba803484a343a34b
    convention: absolute
  split:
    holdout: 0.1
    seed: 0
    max_samples: null
    rows: [464, 3186]
    train_samples: 2450
    fitted_samples: 2376
    held_out_samples: 272
  fitted:
    groups:
    - poses
    - detector
    - surfaces
    - source
    - motion
    - readout
    parameters: 230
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
    samples: 272
    scored: 261
    mae:
      cx: 0.014162
      cy: 0.006251
      a: 0.009532
      b: 0.007837
    wmae_mean: 0.027575
    wmae_median: 0.007064
    within:
      '0.01': 0.670498
      '0.05': 0.885057
      '0.1': 0.931034
    beam_arrival_agreement: 0.981618
    lost_in_data: 6
    lost_in_data_and_model: 6
    lost_in_model_only: 5
  drawing_held_out:
    samples: 272
    scored: 263
    mae:
      cx: 0.065946
      cy: 1.268948
      a: 0.038728
      b: 0.104607
    wmae_mean: 0.810781
    wmae_median: 0.785743
    within:
      '0.01': 0.0
      '0.05': 0.0
      '0.1': 0.003802
    beam_arrival_agreement: 0.977941
    lost_in_data: 6
    lost_in_data_and_model: 3
    lost_in_model_only: 3
  train:
    samples: 2450
    scored: 2376
    mae:
      cx: 0.011198
      cy: 0.006543
      a: 0.0098
      b: 0.007862
    wmae_mean: 0.026533
    wmae_median: 0.006701
    within:
      '0.01': 0.727273
      '0.05': 0.895202
      '0.1': 0.939394
    beam_arrival_agreement: 0.978776
    lost_in_data: 74
    lost_in_data_and_model: 22
    lost_in_model_only: 0
  size_readout:
    fitted: linear in the DOFs (detector.readout.offset and dof_slopes for a, b)
    samples: 2376
    mean_abs_size_residual_mm:
      before: 0.009296
      after: 0.008831
    geometry_only_held_out:
      samples: 272
      scored: 261
      mae:
        cx: 0.014162
        cy: 0.006251
        a: 0.010079
        b: 0.008068
      wmae_mean: 0.028353
      wmae_median: 0.008369
      within:
        '0.01': 0.624521
        '0.05': 0.89272
        '0.1': 0.931034
      beam_arrival_agreement: 0.981618
      lost_in_data: 6
      lost_in_data_and_model: 6
      lost_in_model_only: 5
  not_determined_by_data:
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
  - pose.m3.x
  - pose.m3.y
  - pose.m3.z
  - pose.m3.tilt_x
  - pose.m3.tilt_y
  - pose.m3.tilt_z
  - pose.m4.x
  - pose.m4.y
  - pose.m4.z
  - pose.m4.tilt_x
  - pose.m4.tilt_y
  - pose.m4.tilt_z
  - pose.m5.x
  - pose.m5.y
  - pose.m5.z
  - pose.m5.tilt_x
  - pose.m5.tilt_y
  - pose.m5.tilt_z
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
  - motion.m1[tilt_x,x]
  - motion.m1[tilt_y,x]
  - motion.m1[tilt_z,x]
  - motion.m1[tilt_x,y]
  - motion.m1[tilt_y,y]
  - motion.m1[tilt_z,y]
  - motion.m1[tilt_x,z]
  - motion.m1[tilt_y,z]
  - motion.m1[tilt_z,z]
  - motion.m1[x,tilt_x]
  - motion.m1[y,tilt_x]
  - motion.m1[tilt_x,tilt_x]
  - motion.m1[tilt_y,tilt_x]
  - motion.m1[tilt_z,tilt_x]
  - motion.m1[x,tilt_y]
  - motion.m1[y,tilt_y]
  - motion.m1[tilt_x,tilt_y]
  - motion.m1[tilt_y,tilt_y]
  - motion.m1[tilt_z,tilt_y]
  - motion.m1[x,tilt_z]
  - motion.m1[y,tilt_z]
  - motion.m1[tilt_x,tilt_z]
  - motion.m1[tilt_y,tilt_z]
  - motion.m1[tilt_z,tilt_z]
  - motion.m2[x,x]
  - motion.m2[y,x]
  - motion.m2[tilt_z,x]
  - motion.m2[x,y]
  - motion.m2[y,y]
  - motion.m2[tilt_z,y]
  - motion.m2[x,z]
  - motion.m2[y,z]
  - motion.m2[tilt_z,z]
  - motion.m2[x,tilt_x]
  - motion.m2[y,tilt_x]
  - motion.m2[tilt_z,tilt_x]
  - motion.m2[x,tilt_y]
  - motion.m2[y,tilt_y]
  - motion.m2[tilt_z,tilt_y]
  - motion.m2[x,tilt_z]
  - motion.m2[y,tilt_z]
  - motion.m2[tilt_z,tilt_z]
  - motion.m3[x,x]
  - motion.m3[y,x]
  - motion.m3[tilt_z,x]
  - motion.m3[x,y]
  - motion.m3[y,y]
  - motion.m3[tilt_z,y]
  - motion.m3[x,z]
  - motion.m3[y,z]
  - motion.m3[tilt_z,z]
  - motion.m3[x,tilt_x]
  - motion.m3[y,tilt_x]
  - motion.m3[tilt_z,tilt_x]
  - motion.m3[x,tilt_y]
  - motion.m3[y,tilt_y]
  - motion.m3[tilt_z,tilt_y]
  - motion.m3[x,tilt_z]
  - motion.m3[y,tilt_z]
  - motion.m3[tilt_z,tilt_z]
  - motion.m4[x,x]
  - motion.m4[y,x]
  - motion.m4[z,x]
  - motion.m4[tilt_z,x]
  - motion.m4[x,y]
  - motion.m4[y,y]
  - motion.m4[z,y]
  - motion.m4[tilt_z,y]
  - motion.m4[x,z]
  - motion.m4[y,z]
  - motion.m4[z,z]
  - motion.m4[tilt_z,z]
  - motion.m4[x,tilt_x]
  - motion.m4[y,tilt_x]
  - motion.m4[z,tilt_x]
  - motion.m4[tilt_z,tilt_x]
  - motion.m4[x,tilt_y]
  - motion.m4[y,tilt_y]
  - motion.m4[z,tilt_y]
  - motion.m4[tilt_z,tilt_y]
  - motion.m4[x,tilt_z]
  - motion.m4[y,tilt_z]
  - motion.m4[z,tilt_z]
  - motion.m4[tilt_z,tilt_z]
  - motion.m5[x,x]
  - motion.m5[tilt_x,x]
  - motion.m5[x,y]
  - motion.m5[tilt_x,y]
  - motion.m5[x,z]
  - motion.m5[tilt_x,z]
  - motion.m5[x,tilt_x]
  - motion.m5[y,tilt_x]
  - motion.m5[z,tilt_x]
  - motion.m5[tilt_x,tilt_x]
  - motion.m5[tilt_z,tilt_x]
  - motion.m5[x,tilt_y]
  - motion.m5[y,tilt_y]
  - motion.m5[z,tilt_y]
  - motion.m5[tilt_x,tilt_y]
  - motion.m5[tilt_z,tilt_y]
  - motion.m5[x,tilt_z]
  - motion.m5[y,tilt_z]
  - motion.m5[z,tilt_z]
  - motion.m5[tilt_x,tilt_z]
  - motion.m5[tilt_z,tilt_z]
  - readout.scale.a
  - readout.offset.a
  - readout.scale.b
  largest_changes:
    readout.offset.a:
      drawing: 0.0
      fitted: 0.095065
      unit: mm
    source.half_angle.2:
      drawing: 1.7
      fitted: 0.66296
      unit: deg
    motion.m1[y,y]:
      drawing: 1.0
      fitted: 0.111349
      unit: '1'
    readout.scale.a:
      drawing: 1.0
      fitted: 0.810778
      unit: '1'
    pose.detector.z:
      drawing: 94.0
      fitted: 90.89483
      unit: mm
    readout.scale.b:
      drawing: 1.0
      fitted: 1.107047
      unit: '1'
    motion.m1[tilt_x,y]:
      drawing: 0.0
      fitted: -0.030666
      unit: deg/mm
    source.half_angle.1:
      drawing: 0.573
      fitted: 0.447342
      unit: deg
    motion.m2[z,tilt_x]:
      drawing: 0.0
      fitted: 1.172948
      unit: mm/deg
    source.position.z:
      drawing: 0.0
      fitted: 1.14129
      unit: mm
    pose.m1.z:
      drawing: 100.0
      fitted: 98.964746
      unit: mm
    motion.m3[z,tilt_x]:
      drawing: 0.0
      fitted: 0.920893
      unit: mm/deg
  date: '2026-12-24'
  command: python -m optics_twin.calibrate fit beamlines/system2.yaml --data data/reference/system2_zemax.npz --rows 464:3186
    --out runs/system2_batch_geometry.yaml
  motor_zero:
    m1.x: 0.0
    m1.y: 0.0
    m1.z: 100.0
    m1.tilt_x: 0.0
    m1.tilt_y: 0.0
    m1.tilt_z: 0.0
    m2.x: 0.0
    m2.y: 15.0
    m2.z: 0.0
    m2.tilt_x: -20.0
    m2.tilt_y: 0.0
    m2.tilt_z: 0.0
    m3.x: 0.0
    m3.y: 35.9
    m3.z: 25.0
    m3.tilt_x: -20.0
    m3.tilt_y: 0.0
    m3.tilt_z: 0.0
    m4.x: 0.0
    m4.y: 35.9
    m4.z: -5.0
    m4.tilt_x: -45.0
    m4.tilt_y: 0.0
    m4.tilt_z: 0.0
    m5.x: 0.0
    m5.y: 241.9
    m5.z: -4.0
    m5.tilt_x: 45.0
    m5.tilt_y: 0.0
    m5.tilt_z: 0.0
  seconds: 184.3
  lost_threshold:
    min_arrived_fraction: 0.94
    max_false: 0.02
    fitted:
      lost: 74
      caught: 0.9459
      'false': 0.0189
    held_out:
      lost: 6
      caught: 1.0
      'false': 0.0188
    command: python -m optics_twin.calibrate apertures beamlines/system2_calibrated_batch.yaml --data data/reference/system2_zemax.npz
      --out runs/system2_calibrated_batch.yaml --shape m5=rectangle
    date: '2026-12-24'
  apertures:
    drawing:
      m1:
        diameter: 12.7
        center: [0.0, 15.0]
      m2:
        diameter: 12.7
        center: [0.0, 0.0]
      m3:
        diameter: 12.7
        center: [0.0, 0.0]
      m4:
        diameter: 25.4
        center: [0.0, 0.0]
      m5:
        width: 25.4
        height: 25.4
        center: [0.0, 0.0]
      detector:
        width: 20.0
        height: 10.0
    shapes:
      m5: rectangle
    settings:
      rays: 1024
      steps: 300
      softness_mm: 0.05
      fraction: 0.9
    objective: 0.20342
    seconds: 407.3
    command: python -m optics_twin.calibrate apertures beamlines/system2_calibrated_batch.yaml --data data/reference/system2_zemax.npz
      --out runs/system2_calibrated_batch.yaml --shape m5=rectangle
    date: '2026-12-24'
