# system2: calibrated by optics_twin.calibrate on 2026-12-15
# from beamlines/system2.yaml (physics sha256 43708a587019)
# to ../shared/reference/system2_zemax.npz [calibration part of split 20261214] (sha256 bf5e047e8bbc, absolute params),
# 283 samples fitted; fitted: poses, detector, surfaces, source, motion, readout (230 numbers).
# detector.readout.dof_slopes is an empirical size correction fitted to the data, not geometry.
# Units: lengths mm, angles degrees. See docs/calibration.md; the 'calibration' block is provenance.
name: system2
description: Fibre source, off-axis parabolic collimator, two plane and two cylindrical mirrors, camera.
source:
  type: point
  position: [-0.059654004626527125, 0.23180831253496212, 0.4290494213122359]
  direction: [-0.00015957832203787885, 0.14890763176553293, 0.9888510968476193]
  half_angle: [0.41525765644739787, 0.7472405841710265]
  profile: gaussian
  core_diameter: 0.0
elements:
- name: m1
  pose: {x: 0.02253649359265688, y: -0.24777709728039748, z: 99.61872860968701, tilt_x: -0.05142038925248735, tilt_y: 0.011038573837385678,
    tilt_z: -1.4035965217872054e-15}
  aperture:
    diameter: 12.7
    center: [0.0, 15.0]
  facing: -z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  type: collimating
  focal_length: 106.20978507969497
  motion:
    matrix: [[1.035303341418076, -0.0010553204113895648, -0.0008682432609659979, -0.0076374448142931236, 0.054424513417025415,
        -0.002869610773807314], [0.0025185664284698137, 0.13180282407571664, 0.001485183777191806, -0.17187666431117374, -0.02188315236532103,
        -0.07491040642008462], [0.004472999447947595, 0.016803763121922655, 0.8728167672220548, 0.1319100543482535, -0.10067770184262365,
        -0.4206967917491639], [-0.00024330989574960658, -0.03397214304265862, -0.0047192399821553216, 0.9757861167317654,
        0.0019618384520249423, 0.007829489822954845], [-0.0025278649358213725, -0.0002988214279110335, -8.376495986551371e-05,
        -0.0023227134970720837, 0.9973074009443684, 0.0018626146969077516], [4.577748967658583e-17, -4.276585610456388e-18,
        1.854268603865575e-17, -6.987750002141102e-17, 9.034017306248954e-17, 1.0]]
- name: m2
  pose: {x: 0.005651250229779739, y: 14.964505607450363, z: -0.07711206101951727, tilt_x: -19.955273221270133, tilt_y: -0.002348552909784406,
    tilt_z: 3.58562607794888e-15}
  aperture:
    diameter: 12.7
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  type: plane
  motion:
    matrix: [[1.0008321864195318, 0.0006789903223108142, -0.0009017290552796953, 0.0022657220713242065, 0.001079403611481935,
        -0.0001970111062946311], [-0.014430927163253905, 0.9940033716770076, 0.0070098272096269405, 0.1997198661650973, 0.11036327179735983,
        0.21867799576559258], [-0.03097989459622738, -0.016353882200937815, 1.0240457335387476, 0.5509256392218375, 0.31072479654160207,
        0.6033125785890733], [0.0005189777059264347, -0.0006296981858489414, -0.003444102802897029, 0.9207411237997999, -0.007262304272808858,
        -0.00943125253524086], [-3.4640622632625166e-05, 0.00016291655633730338, -0.00016748533636318097, -0.0019914364419703506,
        0.9869871129513534, -0.00013661659133546992], [9.973141412343865e-17, -9.748204314453868e-17, -4.479116104054267e-18,
        1.1023923436014307e-16, 5.44511784157958e-16, 1.000000000000001]]
- name: m3
  pose: {x: -0.01899416625031688, y: 35.928818454391056, z: 25.13959534433385, tilt_x: -20.06362792415615, tilt_y: 0.0053756303238271215,
    tilt_z: 8.16387076946124e-15}
  aperture:
    diameter: 12.7
    center: [0.0, 0.0]
  facing: -z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  type: plane
  motion:
    matrix: [[1.0026034545092881, 0.0007235181033662429, 0.0025061635633621027, 0.002019601925221315, -0.000722202176686141,
        -0.001101863832784167], [-0.00015524381346025093, 1.0131411465443005, -0.009324127048598245, 0.4131300412148269, -0.3779808566887799,
        0.049271017946893474], [0.009463780805966377, 0.03608139482908962, 0.9775752170295936, 1.1378464055699633, -1.0326077053413811,
        0.13947627740849894], [-0.00017258908324074395, -0.0019510993602234925, -0.002213351421750827, 0.9172743697743384,
        0.024247520165104484, 0.0016080988501074398], [1.7839969816397338e-05, 7.118238000016536e-05, 7.43008795696817e-06,
        0.000956348972913477, 0.9931726747608155, -0.0009558430994808316], [-2.388333502481144e-16, -2.522067886767039e-17,
        1.2221612786536125e-16, 1.645843828258282e-16, 1.1366947414691618e-16, 0.9999999999999983]]
- name: m4
  pose: {x: 0.007892281479326973, y: 35.887849701602484, z: -5.000211462726997, tilt_x: -44.913726347684005, tilt_y: 0.006305828517283002,
    tilt_z: 0.017859612585937237}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  type: cylindrical
  radius: 1062.5952497845274
  axis: y
  motion:
    matrix: [[1.0080429430183828, -0.006370815141317089, 0.004446164552828741, -0.006021218743016421, -0.020240216882636296,
        -0.0008845907863205118], [0.037568771389156125, 1.0278468747409226, 0.02045717895728022, 0.3897772922200069, -0.028783183555660754,
        0.05908893558655296], [0.03448703162788096, 0.050868365993008195, 1.027038264578238, 0.38164419596089877, -0.038934245630882006,
        0.03848635625527887], [-0.0019318224709412221, -0.006799832751758863, -0.005942642007309748, 0.9193086222465864, 0.0017574570960120198,
        -0.01242360724243025], [0.002175092159122979, 0.00045619860086902045, -0.00020273876361822513, -0.002112416696666558,
        0.9849654359135724, -0.00018453514063420499], [-0.006382039249653993, -0.003197774318677334, 6.698739481878427e-07,
        -0.015468242651037321, 0.04398204182201585, 0.95539651159989]]
- name: m5
  pose: {x: 0.004328766672195543, y: 241.6687846342007, z: -3.747926158909571, tilt_x: 44.99610700751221, tilt_y: -0.012358495845474434,
    tilt_z: 0.023798709201617363}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  type: cylindrical
  radius: 317.63881042025554
  axis: x
  motion:
    matrix: [[0.9799553635961556, 0.027785470318103772, 0.04307476580612263, -0.05973902186661595, 0.01660792763552168, 0.013091763264023728],
      [0.0010930962861593746, 0.9976754111723559, 0.01705091333589765, -0.006112776278864027, -0.05224823782376097, 0.079660518425602],
      [-0.026149120279206496, 0.03666530684263885, 1.056414284640549, 0.3569558457482869, 0.2181219215151433, -0.17736574852929005],
      [0.001138348644988952, -0.002070520547941994, -0.0036288084917128973, 0.9400801446839137, -0.023596748833772902, 0.026373319210912197],
      [0.0005670717774064628, -4.475221275746326e-05, -4.511910293969581e-06, -0.005910064992361758, 0.9617196957178696, 0.0107039441852105],
      [0.0004175577785274557, 0.00034450890022962055, 0.005242149819127288, 0.002729886787549446, 0.02307641780794804, 1.0099102154541648]]
detector:
  name: detector
  pose: {x: 0.03843818537354021, y: 242.07668660098136, z: 93.63334284428657, tilt_x: -0.010718007308581043, tilt_y: -0.004044349615789499,
    tilt_z: -0.01771881468170927}
  width: 20.0
  height: 10.0
  pixels: [2000, 1000]
  min_arrived_fraction: 0.05
  readout:
    scale: [1.0, 1.0, 0.9518058112646451, 0.9520186919364668]
    offset: [0.0, 0.0, 0.02829714803353904, -0.00440334327798195]
    dof_slopes:
      m1.x: [0.0, 0.0, -7.978086566925247e-05, 0.00020391766477797954]
      m1.y: [0.0, 0.0, 0.0005563554929367509, -0.0006550875466090367]
      m1.z: [0.0, 0.0, 0.000556680232500218, -0.0012888434598238758]
      m1.tilt_x: [0.0, 0.0, 0.0009167672273187007, -0.006234829069811508]
      m1.tilt_y: [0.0, 0.0, 0.004674623694223379, -0.0029929971835141846]
      m1.tilt_z: [0.0, 0.0, -0.007755909645105258, 0.013168323195273769]
      m2.x: [0.0, 0.0, 0.00032774628594552124, -8.016902086825062e-05]
      m2.y: [0.0, 0.0, 0.00044614270542823396, 0.0005515041903316454]
      m2.z: [0.0, 0.0, 0.0004934129322731333, -0.0003637554933128343]
      m2.tilt_x: [0.0, 0.0, -0.005964015196055276, -0.008230827359554783]
      m2.tilt_y: [0.0, 0.0, -0.007813153412155152, 0.0006886889636266929]
      m2.tilt_z: [0.0, 0.0, -0.007715241771374421, -0.0026142233534403574]
      m3.x: [0.0, 0.0, 0.00015708304930648001, 0.0003502285363841196]
      m3.y: [0.0, 0.0, 0.00021932736160275743, -6.891584782740393e-05]
      m3.z: [0.0, 0.0, -0.0009123621706190533, 0.0003028171928008084]
      m3.tilt_x: [0.0, 0.0, 0.0035550379611884327, -0.01416049271377996]
      m3.tilt_y: [0.0, 0.0, -0.002694541247620644, 0.0053652340408307676]
      m3.tilt_z: [0.0, 0.0, -0.0006560433067713199, -0.010697101639160985]
      m4.x: [0.0, 0.0, 0.00023606492262244963, 0.0002092587446555092]
      m4.y: [0.0, 0.0, 0.0006156509903636863, -0.0006087358872036226]
      m4.z: [0.0, 0.0, 0.0004486100671548681, -0.0004720659333738149]
      m4.tilt_x: [0.0, 0.0, -0.0027701411286387553, 0.0083220058298232]
      m4.tilt_y: [0.0, 0.0, -0.008010578860488496, 0.0010170364987244038]
      m4.tilt_z: [0.0, 0.0, 0.0038158197312663697, -0.0008871059173764213]
      m5.x: [0.0, 0.0, -0.00013859152230934833, -2.8542911591196462e-05]
      m5.y: [0.0, 0.0, -0.0003849097198274949, 0.00041293152504812044]
      m5.z: [0.0, 0.0, 0.0002419636077507248, 0.000218412224373394]
      m5.tilt_x: [0.0, 0.0, 0.0036138961293409296, -0.024418051719369793]
      m5.tilt_y: [0.0, 0.0, 0.0030910349760757336, 0.003771725632853471]
      m5.tilt_z: [0.0, 0.0, 0.0008609768580654809, -0.005015083553543021]
rays: 4096
calibration:
  from:
    file: beamlines/system2.yaml
    physics_sha256: 43708a587019ff2b60848801169c93fef61919d8f47e3f2275fb296c0ee5b44a
  data:
    file: ../shared/reference/system2_zemax.npz [calibration part of split 20261214]
    sha256: bf5e047e8bbc02a6f81990e6aa4ce1a8d60060cfe251d0a5e0ae4fc7398daf83
    convention: absolute
  split:
    holdout: 0.0
    seed: 0
    max_samples: null
    train_samples: 300
    fitted_samples: 283
    held_out_samples: 0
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
  held_out: null
  drawing_held_out: null
  train:
    samples: 300
    scored: 283
    mae:
      cx: 0.097688
      cy: 0.126575
      a: 0.012037
      b: 0.014119
    wmae_mean: 0.138288
    wmae_median: 0.015431
    within:
      '0.01': 0.236749
      '0.05': 0.685512
      '0.1': 0.724382
    beam_arrival_agreement: 0.943333
    lost_in_data: 17
    lost_in_data_and_model: 0
    lost_in_model_only: 0
  size_readout:
    fitted: linear in the DOFs (detector.readout.offset and dof_slopes for a, b)
    samples: 283
    mean_abs_size_residual_mm:
      before: 0.013642
      after: 0.013078
    geometry_only_held_out: null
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
  - surface.m4.radius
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
  - motion.m2[z,tilt_x]
  - motion.m2[tilt_z,tilt_x]
  - motion.m2[x,tilt_y]
  - motion.m2[y,tilt_y]
  - motion.m2[z,tilt_y]
  - motion.m2[tilt_z,tilt_y]
  - motion.m2[x,tilt_z]
  - motion.m2[y,tilt_z]
  - motion.m2[z,tilt_z]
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
  - motion.m3[z,tilt_x]
  - motion.m3[tilt_z,tilt_x]
  - motion.m3[x,tilt_y]
  - motion.m3[y,tilt_y]
  - motion.m3[z,tilt_y]
  - motion.m3[tilt_z,tilt_y]
  - motion.m3[x,tilt_z]
  - motion.m3[y,tilt_z]
  - motion.m3[z,tilt_z]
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
  - motion.m5[tilt_z,x]
  - motion.m5[x,y]
  - motion.m5[tilt_x,y]
  - motion.m5[tilt_z,y]
  - motion.m5[x,z]
  - motion.m5[tilt_x,z]
  - motion.m5[tilt_z,z]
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
  - readout.offset.b
  largest_changes:
    motion.m1[y,y]:
      drawing: 1.0
      fitted: 0.131803
      unit: '1'
    source.half_angle.2:
      drawing: 1.7
      fitted: 0.747241
      unit: deg
    motion.m1[tilt_x,y]:
      drawing: 0.0
      fitted: -0.033972
      unit: deg/mm
    source.half_angle.1:
      drawing: 0.573
      fitted: 0.415258
      unit: deg
    readout.offset.a:
      drawing: 0.0
      fitted: 0.027437
      unit: mm
    surface.m1.focal_length:
      drawing: 100.0
      fitted: 106.209785
      unit: mm
    motion.m3[z,tilt_x]:
      drawing: 0.0
      fitted: 1.137846
      unit: mm/deg
    motion.m3[z,tilt_y]:
      drawing: 0.0
      fitted: -1.032608
      unit: mm/deg
    readout.scale.a:
      drawing: 1.0
      fitted: 0.951806
      unit: '1'
    readout.scale.b:
      drawing: 1.0
      fitted: 0.952019
      unit: '1'
    motion.m1[z,z]:
      drawing: 1.0
      fitted: 0.872817
      unit: '1'
    motion.m2[z,tilt_z]:
      drawing: 0.0
      fitted: 0.603313
      unit: mm/deg
  date: '2026-12-15'
  command: ''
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
