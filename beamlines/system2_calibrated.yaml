# system2: calibrated by optics_twin.calibrate on 2026-12-14
# from beamlines/system2.yaml (physics sha256 43708a587019)
# to ../shared/reference/system2_zemax.npz (sha256 4411847f6bec, absolute params),
# 3104 samples fitted; fitted: poses, detector, surfaces, source, motion, readout (230 numbers).
# Held-out (346 samples): mean WMAE 0.1466 mm (0.1474 without the size readout's dof_slopes); the drawing: 0.8032 mm.
# detector.readout.dof_slopes is an empirical size correction fitted to the data, not geometry.
# Units: lengths mm, angles degrees. See docs/calibration.md; the 'calibration' block is provenance.
name: system2
description: Fibre source, off-axis parabolic collimator, two plane and two cylindrical mirrors, camera.
source:
  type: point
  position: [0.01991724740684903, 0.13735233701610555, 0.9694152281226591]
  direction: [8.83441444118883e-05, 0.1472639514998393, 0.9890972251421825]
  half_angle: [0.4342392299635524, 0.6782407588912357]
  profile: gaussian
  core_diameter: 0.0
elements:
- name: m1
  pose: {x: 0.00952689120666005, y: -0.1865187140146169, z: 99.12759214411741, tilt_x: -0.03887022508839347, tilt_y: -0.0024792316259837754,
    tilt_z: 5.425146177040978e-15}
  aperture:
    diameter: 12.7
    center: [0.0, 15.0]
  facing: -z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  motion:
    matrix: [[1.0204698598262028, -0.0004478399969399247, -0.0008118302919281432, -0.007143890038451229, 0.04393883962292672,
        -0.00026497146859304183], [-8.069630195584728e-05, 0.13275164446229593, 0.009791634017797028, 0.026743522103325756,
        -0.029909976967145955, 0.07807422971735363], [-0.0038755273887589024, 0.00214772739342526, 0.9263132835386595, 0.5406987318500026,
        -0.013057744495536915, 0.04412783939851083], [0.0003508467766565237, -0.03569919596314224, -0.004307699576410539,
        0.917577180549428, 0.006463065438551379, -0.01972926388347432], [-0.0021149927796463943, -0.00011811966948766545,
        -0.00020816429998660052, -0.0010498081155180512, 0.995816763433147, 0.000352419949333432], [1.5946104667103776e-16,
        -4.388141974006334e-17, 6.862471476279245e-17, -1.0661331293246838e-15, 7.390228594963575e-18, 1.0000000000000004]]
  type: collimating
  focal_length: 104.45825603607261
- name: m2
  pose: {x: -0.0026578582028202826, y: 14.56262230161366, z: -0.44753266772133343, tilt_x: -19.960857019087687, tilt_y: 0.00019021927146038143,
    tilt_z: 1.323482306634172e-15}
  aperture:
    diameter: 12.7
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  motion:
    matrix: [[1.007905781685035, 0.007193664189693166, -0.0006919785982586852, 0.021035062872438105, -0.005674211798479455,
        -0.0024876838818248485], [0.0024209160565488003, 1.0039624282775268, 0.018459405291471716, 0.3590848274156597, -0.07035484531168693,
        -0.03339840754575271], [-0.017156609162870047, 0.010133087848008144, 1.0356846365255656, 0.9816395547147493, -0.13812164564563958,
        -0.08700049263205394], [0.00031379045667809187, -0.0019444162119690446, -0.005503949223265834, 0.9001619394800916,
        0.0010226561541135846, 0.0034872752009510025], [-1.6099273726030174e-05, 3.1102936841432645e-05, 6.347550148453028e-05,
        0.0008134769222593466, 0.9919576804432373, -0.00022195274843641563], [-1.2900966050714543e-16, -8.730692382111499e-16,
        -4.714416834484582e-16, -3.666663307152337e-15, 5.133460359471466e-16, 0.9999999999999978]]
  type: plane
- name: m3
  pose: {x: 0.0006832278865899114, y: 36.36004929270228, z: 25.532422982566775, tilt_x: -20.0339485875584, tilt_y: 0.0005623143948279643,
    tilt_z: 5.344038407456571e-14}
  aperture:
    diameter: 12.7
    center: [0.0, 0.0]
  facing: -z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  motion:
    matrix: [[1.0036100966928003, -0.0017152968330764137, 0.017720898189915145, 0.0035293641533541264, 0.0010382983405737341,
        -0.0009964104848539628], [-0.004720583598817188, 1.0111110502729654, 0.015095507188689537, 0.3784664884814201, 0.012194415213746576,
        0.003936839145588656], [-0.00625934808615931, 0.02006120850758932, 1.0363235020526111, 1.0255626712154216, 0.037756438489846965,
        0.038157942207885265], [0.0001624445486783981, -0.00228922771574272, -0.005709581389490805, 0.907983713370504, -0.003422455693213786,
        0.00022518445330643657], [8.879516073142629e-06, 4.638763446102286e-05, 8.106113541930666e-05, 0.000901264992017843,
        0.9972427758533106, -0.00019312214554642666], [-3.7602742998179086e-16, 5.929915447559257e-17, -1.76629794922928e-16,
        3.5347405999918107e-15, -8.424652938831535e-16, 1.000000000000003]]
  type: plane
- name: m4
  pose: {x: 0.002228962031535768, y: 35.999385384514866, z: -4.893582488913462, tilt_x: -44.96651186756972, tilt_y: 0.001584892248043994,
    tilt_z: -0.05749099393422306}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  motion:
    matrix: [[1.026217267808553, -0.0011805109966752717, 0.002440080580859599, 0.013189445321298439, 0.019224590157410633,
        0.003933427971842647], [0.0050728900263093185, 1.0246454848675781, 0.0003390929704140872, 0.427000769046087, -0.04976370950859999,
        -0.08695603408075216], [0.001778920097223838, 0.031904314947582384, 1.047701767502331, 0.38821747402459905, -0.007273440643707464,
        -0.1255452898870952], [-0.0003699812055869742, -0.009448565709068631, -0.009227974151495571, 0.9092105069057643, 0.0017288511081572774,
        0.005960851810732697], [0.003221287183623869, 0.00022592834424286758, -5.891349496257461e-05, 0.00038965095239704053,
        1.0013565407773928, 0.001020765269467089], [-0.007001440418878339, -0.010407635149707923, 0.0003756650914865509, -0.009763152135034902,
        0.013284023195746142, 0.8714474331338364]]
  type: cylindrical
  radius: 1085.1730042518232
  axis: y
- name: m5
  pose: {x: 0.008532663101881569, y: 241.90671656691194, z: -3.531637767186424, tilt_x: 44.98311134397276, tilt_y: -0.023701965618510814,
    tilt_z: -0.054763620872632306}
  aperture:
    diameter: 25.4
    center: [0.0, 0.0]
  facing: +z
  adjust: {x: {range: [-2.0, 2.0]}, y: {range: [-2.0, 2.0]}, z: {range: [-2.0, 2.0]}, tilt_x: {range: [-0.1, 0.1]}, tilt_y: {
      range: [-0.1, 0.1]}, tilt_z: {range: [-0.1, 0.1]}}
  motion:
    matrix: [[0.949659931906872, 0.03488644870330574, -0.051456761352868446, -0.07374880886660676, 0.05140445573171291, -0.06870056869225913],
      [0.0002317604747851639, 0.9966868434599971, 0.028186515783176103, 0.024144816524307746, -0.01910787248267858, 0.03876993720829244],
      [-0.019756150182051218, -0.0005929083354195082, 1.0148505654351736, -0.04190117418160098, 0.08404972676195402, 0.07314327887690385],
      [0.0011947959758463597, -0.0008801598229256698, -0.005542592000753583, 1.0028369688028178, -0.011040472884159372, 0.008691315217126945],
      [0.00048247864109602414, 0.0006775573936465722, -0.00024763080229065447, -0.004148865294645767, 0.988712804013075, 0.004459981391401912],
      [0.014621116507295948, -0.002915273671359829, 0.008459908232730682, 0.03562039454878532, -0.02539477077095009, 1.0181470793756568]]
  type: cylindrical
  radius: 317.25311255120545
  axis: x
detector:
  name: detector
  pose: {x: -0.034406551306655, y: 241.7633066785814, z: 90.64402079973549, tilt_x: -0.009143101571344708, tilt_y: 0.10187458328079874,
    tilt_z: -0.09234799046737964}
  width: 20.0
  height: 10.0
  pixels: [2000, 1000]
  min_arrived_fraction: 0.05
  readout:
    scale: [1.0, 1.0, 0.8217787563146897, 1.06312416372666]
    offset: [0.0, 0.0, 0.09593025371793097, -0.01585359422255334]
    dof_slopes:
      m1.x: [0.0, 0.0, -5.989004031556349e-05, 6.717952307637813e-05]
      m1.y: [0.0, 0.0, 0.00022440401803485918, -0.0002884647557837806]
      m1.z: [0.0, 0.0, 0.00030157856981758823, -0.0005768980613077952]
      m1.tilt_x: [0.0, 0.0, 0.011396026348524527, -0.01398500659683812]
      m1.tilt_y: [0.0, 0.0, -0.002208178367855617, 0.0028603174723539648]
      m1.tilt_z: [0.0, 0.0, 0.0016416679937899, -0.0016046782489294875]
      m2.x: [0.0, 0.0, -6.414812018393652e-05, 3.578314656819239e-05]
      m2.y: [0.0, 0.0, 0.00025822304506800106, 1.3507784823329827e-05]
      m2.z: [0.0, 0.0, 0.00037034977773071085, -0.0002401136103952611]
      m2.tilt_x: [0.0, 0.0, 0.0006976524428948161, -0.0015338821425100481]
      m2.tilt_y: [0.0, 0.0, 0.0011267992738410034, -0.0010922564135421415]
      m2.tilt_z: [0.0, 0.0, 0.0012188454650907778, -0.00031958615011871624]
      m3.x: [0.0, 0.0, -2.295798694317029e-05, -1.1110012503719355e-07]
      m3.y: [0.0, 0.0, -0.00024807242294167615, -0.00013053908623578464]
      m3.z: [0.0, 0.0, -0.0003474479170499783, 0.0002528481788024137]
      m3.tilt_x: [0.0, 0.0, -0.000171950759552296, -0.001315916256775981]
      m3.tilt_y: [0.0, 0.0, -0.002671592968312126, -0.00013221552597200776]
      m3.tilt_z: [0.0, 0.0, 0.001275320457988391, -0.0010398707295799785]
      m4.x: [0.0, 0.0, 8.83536036203821e-06, -4.565711501913785e-05]
      m4.y: [0.0, 0.0, 0.00029502008058301997, -0.000415270281952248]
      m4.z: [0.0, 0.0, 0.00032161289747574567, -0.0005425205743522927]
      m4.tilt_x: [0.0, 0.0, -0.0008854785352205368, -0.0012066230213035325]
      m4.tilt_y: [0.0, 0.0, 5.7791753083912514e-05, 0.0010498512453171597]
      m4.tilt_z: [0.0, 0.0, 0.0017386874094534903, -0.0007952398468532522]
      m5.x: [0.0, 0.0, 2.813122410036718e-05, -0.000245232993224286]
      m5.y: [0.0, 0.0, -0.00027152337820822014, 6.166112209006648e-05]
      m5.z: [0.0, 0.0, 0.00021962011541307213, 0.00020922012292116886]
      m5.tilt_x: [0.0, 0.0, -0.0006789229623788152, -0.0006895757960972447]
      m5.tilt_y: [0.0, 0.0, 0.00041109254775562276, -0.0019692002803242746]
      m5.tilt_z: [0.0, 0.0, 0.002153375358497153, 0.002425042626395255]
rays: 4096
calibration:
  from:
    file: beamlines/system2.yaml
    physics_sha256: 43708a587019ff2b60848801169c93fef61919d8f47e3f2275fb296c0ee5b44a
  data:
    file: ../shared/reference/system2_zemax.npz
    sha256: 4411847f6bec9a7f084345a17d5fceb7db553e5fa7622bc8ba803484a343a34b
    convention: absolute
  split:
    holdout: 0.1
    seed: 0
    max_samples: null
    train_samples: 3265
    fitted_samples: 3104
    held_out_samples: 363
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
    samples: 363
    scored: 346
    mae:
      cx: 0.085587
      cy: 0.154408
      a: 0.011768
      b: 0.014855
    wmae_mean: 0.14662
    wmae_median: 0.010905
    within:
      '0.01': 0.462428
      '0.05': 0.682081
      '0.1': 0.713873
    beam_arrival_agreement: 0.961433
    lost_in_data: 17
    lost_in_data_and_model: 3
    lost_in_model_only: 0
  drawing_held_out:
    samples: 363
    scored: 338
    mae:
      cx: 0.123743
      cy: 1.193843
      a: 0.039347
      b: 0.105045
    wmae_mean: 0.803184
    wmae_median: 0.773473
    within:
      '0.01': 0.0
      '0.05': 0.0
      '0.1': 0.023669
    beam_arrival_agreement: 0.931129
    lost_in_data: 17
    lost_in_data_and_model: 0
    lost_in_model_only: 8
  train:
    samples: 3265
    scored: 3099
    mae:
      cx: 0.082641
      cy: 0.124226
      a: 0.012247
      b: 0.013313
    wmae_mean: 0.128994
    wmae_median: 0.011656
    within:
      '0.01': 0.417877
      '0.05': 0.688932
      '0.1': 0.730236
    beam_arrival_agreement: 0.956202
    lost_in_data: 161
    lost_in_data_and_model: 23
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
  - readout.scale.b
  largest_changes:
    readout.offset.a:
      drawing: 0.0
      fitted: 0.095019
      unit: mm
    source.half_angle.2:
      drawing: 1.7
      fitted: 0.678241
      unit: deg
    motion.m1[y,y]:
      drawing: 1.0
      fitted: 0.132752
      unit: '1'
    readout.scale.a:
      drawing: 1.0
      fitted: 0.821779
      unit: '1'
    pose.detector.z:
      drawing: 94.0
      fitted: 90.644021
      unit: mm
    motion.m1[tilt_x,y]:
      drawing: 0.0
      fitted: -0.035699
      unit: deg/mm
    source.half_angle.1:
      drawing: 0.573
      fitted: 0.434239
      unit: deg
    readout.scale.b:
      drawing: 1.0
      fitted: 1.063124
      unit: '1'
    motion.m3[z,tilt_x]:
      drawing: 0.0
      fitted: 1.025563
      unit: mm/deg
    motion.m2[z,tilt_x]:
      drawing: 0.0
      fitted: 0.98164
      unit: mm/deg
    source.position.z:
      drawing: 0.0
      fitted: 0.969415
      unit: mm
    surface.m4.radius:
      drawing: 1034.0
      fitted: 1085.173004
      unit: mm
  date: '2026-12-14'
  command: python -m optics_twin.calibrate beamlines/system2.yaml --data ../shared/reference/system2_zemax.npz --out beamlines/system2_calibrated.yaml
    --json runs/calib/system2.json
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
  seconds: 908.2
  size_readout:
    fitted: linear in the DOFs (detector.readout.offset and dof_slopes for a, b)
    samples: 3099
    mean_abs_size_residual_mm:
      before: 0.01278
      after: 0.012355
    geometry_only_held_out:
      samples: 363
      scored: 346
      mae:
        cx: 0.085587
        cy: 0.154408
        a: 0.012475
        b: 0.014913
      wmae_mean: 0.147386
      wmae_median: 0.012034
      within:
        '0.01': 0.387283
        '0.05': 0.682081
        '0.1': 0.713873
      beam_arrival_agreement: 0.961433
      lost_in_data: 17
      lost_in_data_and_model: 3
      lost_in_model_only: 0
    command: python -m optics_twin.calibrate size-readout beamlines/system2_calibrated.yaml --data ../shared/reference/system2_zemax.npz
      --out beamlines/system2_calibrated.yaml
    date: '2026-12-14'
