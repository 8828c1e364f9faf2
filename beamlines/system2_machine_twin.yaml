# system2: calibrated by optics_twin.calibrate on 2026-12-15
# from beamlines/system2.yaml (physics sha256 43708a587019)
# to ../shared/reference/system2_zemax.npz [machine part of split 20261214] (sha256 784fb35738f7, absolute params),
# 2848 samples fitted; fitted: poses, detector, surfaces, source, motion, readout (230 numbers).
# Held-out (319 samples): mean WMAE 0.1407 mm (0.1417 without the size readout's dof_slopes); the drawing: 0.8237 mm.
# detector.readout.dof_slopes is an empirical size correction fitted to the data, not geometry.
# Units: lengths mm, angles degrees. See docs/calibration.md; the 'calibration' block is provenance.
name: system2
description: Fibre source, off-axis parabolic collimator, two plane and two cylindrical mirrors, camera.
source:
  type: point
  position: [0.9917298457740391, -0.30256180999145155, 1.7496768451446212]
  direction: [-0.0028902089260240075, 0.1477576656498212, 0.9890193723755262]
  half_angle: [0.42044832000099774, 0.6848220032183715]
  profile: gaussian
  core_diameter: 0.0
elements:
- name: m1
  pose: {x: 0.28320888880041695, y: -0.47182856658794137, z: 98.58168300963528, tilt_x: -0.05201029898157958, tilt_y: -0.11074943077118898,
    tilt_z: 1.269250621768475e-14}
  aperture:
    diameter: 12.7
    center: [0.0, 15.0]
  facing: -z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  type: collimating
  focal_length: 103.19290205975342
  motion:
    matrix: [[0.9534356836080786, 0.02309216750072925, 0.0728611866398425, 0.008831921600638268, 0.13483531007755198, 0.08883191478689514],
      [-0.003882644811763841, 0.11883608303624627, 0.02023949987457041, 0.04335950019187179, -0.0019810855767425197, 0.12247940880447766],
      [-0.0044851381772146376, -0.003194788887008615, 0.912458514647107, 0.5108951326275813, 0.060956357808982155, 0.10418130907341167],
      [-0.0010622275116147005, -0.03248322211422606, -0.007358295839746477, 0.9173601590969432, 0.01005009156504097, -0.03050425719537433],
      [-0.01696850267588032, 0.006393477066492301, 0.020961895737875606, -0.004278408265226181, 1.0203330914362672, 0.02479816454137039],
      [1.4022443922619256e-16, -7.351703236818705e-17, -6.022423576559555e-18, -4.1395013851164564e-15, -7.008963367616223e-16,
        1.0000000000000007]]
- name: m2
  pose: {x: 0.004071009000674772, y: 14.686149195461118, z: -0.5687348196732449, tilt_x: -20.048786264098325, tilt_y: -0.04250366148836848,
    tilt_z: -6.450016121004591e-15}
  aperture:
    diameter: 12.7
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  type: plane
  motion:
    matrix: [[1.0054248862724156, 0.008215011294678958, -0.004234810998360244, 0.012934376099262597, -0.00596491872854136,
        0.006864223482204243], [0.002883859260924179, 0.9974027915723589, 0.015010095032277172, 0.35280392071633937, -0.0681754839685898,
        0.01144206333445895], [-0.011488372985806069, 0.0014482481037653863, 1.0308965060745723, 0.9197155500288777, -0.14887383394204032,
        0.04300999669360017], [0.00021394627063500628, -0.0017800864681454666, -0.0054063759090924755, 0.9060920696497571,
        0.009454485460742706, 0.0006360408241333666], [-1.1176932996838976e-05, -0.0002703658649189329, -0.0007317067027014265,
        -0.008144945326087586, 0.9919833790063803, -7.891215117270965e-05], [3.1002019567483246e-16, 4.013071741007781e-16,
        1.1251229230778776e-16, 1.2910812546202024e-16, 1.1825254283278797e-15, 1.0000000000000016]]
- name: m3
  pose: {x: -0.02245875259938268, y: 36.23887795049376, z: 25.689048675554368, tilt_x: -20.108314529056308, tilt_y: -0.15409815979032096,
    tilt_z: 2.4307066112191493e-14}
  aperture:
    diameter: 12.7
    center: [0.0, 0.0]
  facing: -z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  type: plane
  motion:
    matrix: [[1.0039378680097233, -0.0012290421433821801, 0.006826325438540053, -0.0042333060675921455, 0.002374195940814198,
        -0.004208904480223469], [-0.00301707123145657, 1.0127650502970944, 0.01651788867287303, 0.394476421593507, 0.05877216449740941,
        -0.005942963498678455], [-0.007413129451542583, 0.01573976990341244, 1.0212415922422702, 1.0268898982108017, 0.1409420395155779,
        0.0034252203110594964], [0.0002551425273010506, -0.0022313419337557923, -0.0054906198148002424, 0.91243790191745,
        0.0017908594661513431, 0.00032201799421267434], [2.604630506863818e-06, -0.00019924297773066545, -0.0005619994538152622,
        -0.0069489981640642896, 0.9983874985417063, -0.00021586569981984049], [-5.964264806795821e-16, -1.6495254592473222e-16,
        3.179581019447649e-16, 5.975509497133637e-16, 8.154678068127028e-16, 1.0000000000000002]]
- name: m4
  pose: {x: -0.024036103722231885, y: 36.089911910997124, z: -4.803742237996447, tilt_x: -44.852059357025695, tilt_y: 0.07244301242152915,
    tilt_z: -0.008655632432168719}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  type: cylindrical
  radius: 1100.0877460799265
  axis: y
  motion:
    matrix: [[1.0168336950925123, 0.02289177814258117, 0.00809138962547831, 0.005442338878040394, 0.011924455399933823, 0.008166779614376214],
      [0.0015706412615073394, 1.0246921386658805, -0.006289862460114245, 0.4086101939313271, -0.0796335706093181, -0.08825015498024757],
      [-0.00012862015022820563, 0.02282052199387835, 1.0445927954159098, 0.41717355677649454, -0.029914170068027383, -0.11348936473149968],
      [0.00013337165734088815, -0.008902138619267365, -0.008752106048404727, 0.9137113044543759, 0.010563132521446892, 0.005793780418912358],
      [0.004476811395188057, -0.001625355305646075, -0.000885423868389444, -0.00682420393221999, 1.0025386604093163, 0.00022957423110580097],
      [-0.0006103912865541248, -0.011618597992342229, 0.00037755825037058847, 0.017211570920192282, -0.010979760469087335,
        0.8715017202651838]]
- name: m5
  pose: {x: -0.03709445189430542, y: 241.6873677432934, z: -3.078413889755419, tilt_x: 44.930827631550144, tilt_y: -0.2932572151841247,
    tilt_z: 0.023798992927195492}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  type: cylindrical
  radius: 315.8621692671441
  axis: x
  motion:
    matrix: [[0.948417562493403, 0.0168870926432749, -0.0635786923219729, -0.0859510660240958, 0.022787407666769767, -0.047639411568490005],
      [0.004579830157370251, 1.005315128903869, 0.012071636068113003, 0.04839200386452094, -0.025416888985206578, 0.042009061804520235],
      [0.001719623206598568, 0.002511562362360326, 0.9929942942148164, -0.08576848283952795, 0.13455420094496862, 0.03444966769765839],
      [0.0024004540919576557, 0.0016499794283772284, -0.009541047701482473, 1.0155514495133917, -0.016201780922566723, 0.013024042270241558],
      [0.000483245041428809, 0.00044062861799186047, -0.0003850937633501383, 0.00017017732691063532, 0.9955017129241311, 0.0017980620074330139],
      [0.010057924374587572, -0.0027000683968470057, 0.007028801493042717, -0.0080847510139249, -0.055277744810460064, 0.9990123797034725]]
detector:
  name: detector
  pose: {x: 0.14224252778671473, y: 241.99010713386593, z: 90.99058164625889, tilt_x: -0.0064976823111267575, tilt_y: 0.016547825162060714,
    tilt_z: -0.15925800822895642}
  width: 20.0
  height: 10.0
  pixels: [2000, 1000]
  min_arrived_fraction: 0.05
  readout:
    scale: [1.0, 1.0, 0.8485301701021677, 1.0696471524742859]
    offset: [0.0, 0.0, 0.094484236895298, -0.017770832364936373]
    dof_slopes:
      m1.x: [0.0, 0.0, -8.903867781523448e-05, 2.418176694796639e-06]
      m1.y: [0.0, 0.0, 0.00014721948355166998, -0.00020549171521733135]
      m1.z: [0.0, 0.0, 0.0003197240907351165, -0.0006530982076289836]
      m1.tilt_x: [0.0, 0.0, 0.009323591429454577, -0.011036193487585529]
      m1.tilt_y: [0.0, 0.0, -0.0011938918680379554, 0.0016035872701690309]
      m1.tilt_z: [0.0, 0.0, 0.002828466875328871, -0.003445657170865788]
      m2.x: [0.0, 0.0, -9.396467457423879e-05, -5.9996477489409035e-05]
      m2.y: [0.0, 0.0, 0.00022201734009304346, -2.0493538219923445e-05]
      m2.z: [0.0, 0.0, 0.0003872379613588091, -0.00025825696174308583]
      m2.tilt_x: [0.0, 0.0, 0.0017191228011858275, -0.0017487331517623932]
      m2.tilt_y: [0.0, 0.0, 0.0006755134134043424, -0.0005584774270601615]
      m2.tilt_z: [0.0, 0.0, 0.0011006179177228217, -0.0014741520974655305]
      m3.x: [0.0, 0.0, -2.4241345601824743e-05, 4.977199383792183e-05]
      m3.y: [0.0, 0.0, -0.0002591317941723232, -6.416235680446019e-05]
      m3.z: [0.0, 0.0, -0.0003944986223849406, 0.00025014624695147807]
      m3.tilt_x: [0.0, 0.0, -0.001819855232617941, -0.001909811873754017]
      m3.tilt_y: [0.0, 0.0, -0.002151882346468441, 0.0010908582483078594]
      m3.tilt_z: [0.0, 0.0, 0.001475936750837189, -4.750716894188501e-05]
      m4.x: [0.0, 0.0, -3.847220585920248e-05, -1.5675584887309122e-05]
      m4.y: [0.0, 0.0, 0.00029710335861909195, -0.0004236169552603768]
      m4.z: [0.0, 0.0, 0.00034230781609959093, -0.0004932162740683346]
      m4.tilt_x: [0.0, 0.0, 0.0010933383066761403, -0.0022627839051886016]
      m4.tilt_y: [0.0, 0.0, 0.0002752666847249624, -0.0004887195119223025]
      m4.tilt_z: [0.0, 0.0, 0.0022749253137213615, -0.0014821480918987163]
      m5.x: [0.0, 0.0, 5.468209055613145e-05, -0.00034399438298325045]
      m5.y: [0.0, 0.0, -0.00021551080427499432, 1.9985725954088597e-05]
      m5.z: [0.0, 0.0, 0.00023564388668420453, 0.00024735349970129116]
      m5.tilt_x: [0.0, 0.0, -0.0003559136734018626, 0.0015570948134531193]
      m5.tilt_y: [0.0, 0.0, -0.0002670703266112577, -0.002887175921558892]
      m5.tilt_z: [0.0, 0.0, 0.0013595962639225184, 0.0028812419303034264]
rays: 4096
calibration:
  from:
    file: beamlines/system2.yaml
    physics_sha256: 43708a587019ff2b60848801169c93fef61919d8f47e3f2275fb296c0ee5b44a
  data:
    file: ../shared/reference/system2_zemax.npz [machine part of split 20261214]
    sha256: 784fb35738f786a730b100f844977aec42166f1dd646f54c34caf5981a246054
    convention: absolute
  split:
    holdout: 0.1
    seed: 0
    max_samples: null
    train_samples: 2995
    fitted_samples: 2848
    held_out_samples: 333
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
    samples: 333
    scored: 319
    mae:
      cx: 0.077583
      cy: 0.154719
      a: 0.011359
      b: 0.013205
    wmae_mean: 0.140715
    wmae_median: 0.011125
    within:
      '0.01': 0.429467
      '0.05': 0.705329
      '0.1': 0.739812
    beam_arrival_agreement: 0.957958
    lost_in_data: 14
    lost_in_data_and_model: 0
    lost_in_model_only: 0
  drawing_held_out:
    samples: 333
    scored: 316
    mae:
      cx: 0.118981
      cy: 1.24246
      a: 0.042143
      b: 0.100826
    wmae_mean: 0.82369
    wmae_median: 0.804498
    within:
      '0.01': 0.0
      '0.05': 0.009494
      '0.1': 0.03481
    beam_arrival_agreement: 0.957958
    lost_in_data: 14
    lost_in_data_and_model: 3
    lost_in_model_only: 3
  train:
    samples: 2995
    scored: 2845
    mae:
      cx: 0.082101
      cy: 0.124625
      a: 0.011865
      b: 0.01396
    wmae_mean: 0.129188
    wmae_median: 0.011
    within:
      '0.01': 0.448506
      '0.05': 0.685062
      '0.1': 0.723374
    beam_arrival_agreement: 0.955927
    lost_in_data: 147
    lost_in_data_and_model: 18
    lost_in_model_only: 3
  size_readout:
    fitted: linear in the DOFs (detector.readout.offset and dof_slopes for a, b)
    samples: 2845
    mean_abs_size_residual_mm:
      before: 0.01334
      after: 0.012912
    geometry_only_held_out:
      samples: 333
      scored: 319
      mae:
        cx: 0.077583
        cy: 0.154719
        a: 0.012102
        b: 0.013409
      wmae_mean: 0.141662
      wmae_median: 0.012889
      within:
        '0.01': 0.38558
        '0.05': 0.705329
        '0.1': 0.736677
      beam_arrival_agreement: 0.957958
      lost_in_data: 14
      lost_in_data_and_model: 0
      lost_in_model_only: 0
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
  - readout.scale.b
  largest_changes:
    readout.offset.a:
      drawing: 0.0
      fitted: 0.093588
      unit: mm
    source.half_angle.2:
      drawing: 1.7
      fitted: 0.684822
      unit: deg
    motion.m1[y,y]:
      drawing: 1.0
      fitted: 0.118836
      unit: '1'
    readout.scale.a:
      drawing: 1.0
      fitted: 0.84853
      unit: '1'
    pose.detector.z:
      drawing: 94.0
      fitted: 90.990582
      unit: mm
    source.position.z:
      drawing: 0.0
      fitted: 1.749677
      unit: mm
    motion.m1[tilt_x,y]:
      drawing: 0.0
      fitted: -0.032483
      unit: deg/mm
    source.half_angle.1:
      drawing: 0.573
      fitted: 0.420448
      unit: deg
    pose.m5.tilt_y:
      drawing: 0.0
      fitted: -0.293257
      unit: deg
    pose.m1.z:
      drawing: 100.0
      fitted: 98.581683
      unit: mm
    readout.scale.b:
      drawing: 1.0
      fitted: 1.069647
      unit: '1'
    surface.m4.radius:
      drawing: 1034.0
      fitted: 1100.087746
      unit: mm
  date: '2026-12-15'
  command: python -m rl.transfer machine-twin --system system2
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
