# ur10fd commissioning of a ur10 (python -m ur10fd.commission). robot.calibration=<this file> loads its kinematics block;
# registration = T_base_tracker, marker = T_tool0_marker, time_offset_s: the tracker's clock ahead of the robot's.
format: ur10fd-commissioning-1
robot: ur10
prior_kinematics_hash: nominal_d50d4ab55f85dc9f
prior_calibration: null
kinematics:
  shoulder:
    x: 0.0
    y: 0.0
    z: 0.1273
    roll: 0.0
    pitch: 0.0
    yaw: 0.0
  upper_arm:
    x: -0.0001153328419163155
    y: 0.00011848269693756253
    z: 0.0
    roll: 1.5705837385484953
    pitch: 0.00013013985655048685
    yaw: -1.3833102017122695e-08
  forearm:
    x: -0.6121290279618098
    y: -1.0717547888551923e-05
    z: -0.00011848269693756289
    roll: 0.0006855979541133016
    pitch: -0.0003595120716997236
    yaw: -0.00013682223767603606
  wrist_1:
    x: -0.572232840356361
    y: -0.00013792874481569883
    z: 0.16378151730306242
    roll: 0.0009000829764749819
    pitch: 0.00029395855850745294
    yaw: -0.00021550332377775854
  wrist_2:
    x: -0.000834055255800384
    y: -0.11563426381811213
    z: -0.00011848269693756224
    roll: 1.5705196491901698
    pitch: -0.0002106666491612293
    yaw: -0.00011910628156110707
  wrist_3:
    x: 0.0007021078789440503
    y: 0.0922
    z: -6.573618188785793e-05
    roll: 1.5708278781606635
    pitch: 3.1415926579341718
    yaw: 3.1418680381073427
  hash: calib_17732998826000341200
time_offset_s: 0.05587485493425743
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [0.8289949625342002, 1.2566246105281067, 0.4676198764160281, -1.4015293138302647, 1.7092617484289654,
    -1.422520053480013]
  matrix:
  - [-0.33928471246249137, -0.38317980294393683, 0.8591036738980286, 0.8289949625342002]
  - [-0.9144032378551541, -0.08002291902367555, -0.39681614260377585, 1.2566246105281067]
  - [0.2207999150571722, -0.920200831909413, -0.32323029942127873, 0.4676198764160281]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.06237437095731193, -0.020458756921403788, -0.009896253423454496, -0.635318978016601, -0.1038637204853596,
    -0.1968268422537727]
  matrix:
  - [0.9761569259749969, 0.21406045510805527, -0.0359969086169536, -0.06237437095731193]
  - [-0.15052839150492878, 0.7870420190688947, 0.5982525082027629, -0.020458756921403788]
  - [0.15639328381354453, -0.5785697726107807, 0.8004986939396754, -0.009896253423454496]
  - [0.0, 0.0, 0.0, 1.0]
frames:
  base: 'the controller''s base frame (ROS'' base, not base_link): where the kinematics block''s chain
    starts'
  tool0: the flange, where the kinematics block's chain ends
  tracker: the tracker's own frame, in which its file reports the marker
  marker: the frame the tracker measures, rigid on the flange
  model: T_tracker_marker(t) = inverse(registration) @ FK(q(t - time_offset_s)) @ marker, FK(q) = prod_i
    Origin_i Rz(q_i) of the kinematics block, q the encoders (actual_q)
clocks:
  robot: 'the joints'' log (log=): the controller''s timestamp; every robot time in this file'
  tracker: 'the tracker''s file (recording.pose_log): its own clock, time_offset_s ahead of the robot''s'
  time_offset_s: 'how far the tracker''s clock is ahead of the robot''s: a pose stamped t by the tracker
    was taken at robot time t - time_offset_s'
stderr:
  meaning: one sigma (Cramer-Rao at the noise below), registration and marker [x y z mm, rx ry rz deg]
    in their child frame, kinematics per origin [dx dy dz mm in its parent frame, rx ry rz deg in its
    own], 0 where held at the prior
  registration: [0.005168915912945988, 0.006964216362985175, 0.012343419756627607, 0.0002828862803192535,
    0.00045559792537527117, 0.00021287664452745875]
  marker: [0.0036976880505990802, 0.003884511388910063, 0.004236224173752106, 0.0006218516206126908, 0.0006049683926546713,
    0.0006136448682313322]
  time_offset_ms: 0.003979790860093835
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.005169919698599069, 0.0014720369505077748, 0.0, 0.00025681571894878156, 0.0, 0.00012363006205266618]
    forearm: [0.004651984265240747, 0.004039517889245172, 0.001472036950507775, 0.0005760927905113211,
      0.0004098689243041489, 0.00016081858451210998]
    wrist_1: [0.0060054396699775695, 0.0053056458900968525, 0.0014720369505077735, 0.0008644128628327903,
      0.0008691548996353034, 0.00021432131953254095]
    wrist_2: [0.005302278506222397, 0.0021418930560283835, 0.0014720369505077735, 0.0008363592721499544,
      0.0002179738491894596, 0.00037023775312948503]
    wrist_3: [0.003994217282819424, 0.0, 0.002141893056028384, 0.0006402221376837008, 0.0003684037750442739,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.20065375675358088
    orientation_deg: 0.0400199067407492
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 0.9773525463238428
      orientation_deg: 0.09819996968037827
      samples: 5712
    held_out:
      position_mm: 0.9487696975120313
      orientation_deg: 0.10700064853120414
      samples: 1428
  after:
    in_sample:
      position_mm: 0.34738528482206377
      orientation_deg: 0.06928518312467526
      samples: 5712
    held_out:
      position_mm: 0.34499065703856047
      orientation_deg: 0.06923634618058631
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 21.24877968939006
  max_condition: 1000.0
  kinematic_condition_number: 11.299231021415384
  noise_amplification_index: 4.413962848710699
  singular_values: [1005.3040722955176, 932.5162127612518, 714.1437302938436, 613.055164087488, 480.63224871379816,
    449.7885482036248, 424.7362506308426, 384.1774711581491, 377.73802878978717, 360.81003038887656, 322.1677705066349,
    279.1269910438045, 268.9661803950918, 238.79462692531035, 227.46114583198704, 206.77461736325577,
    197.02254986783845, 171.01613938333713, 157.87457193109032, 154.5686719345364, 145.17691691909698,
    136.1755790283221, 120.0695165713908, 108.35509286950548, 102.21726450174346, 97.23754917885594, 87.21464336137643,
    76.60793325815152, 64.88917712433982, 58.376048542449766, 47.311143839355914]
  kinematic_singular_values: [563.5422088723399, 524.9669987268513, 441.47441969175316, 367.41267456670255,
    329.44231688608255, 266.25751069612477, 230.4886685840155, 198.62998129140286, 185.96889494322542,
    163.49176136342047, 156.81245254254063, 146.2441380423619, 132.8577141274418, 125.11057301482734,
    99.9233786304376, 81.59203334399723, 60.91883727160872, 49.87438594752694]
  held_at_prior:
    shoulder: [dx, dy, dz, rx, ry, rz]
    upper_arm: [dz, ry]
    forearm: []
    wrist_1: []
    wrist_2: []
    wrist_3: [dy, rz]
  identifiable_share:
    shoulder:
      dx: 0.0
      dy: 0.0
      dz: 0.0
      rx: 0.0
      ry: 0.0
      rz: 0.0
    upper_arm:
      dx: 0.9999999999999983
      dy: 0.25000000000000044
      dz: 0.0
      rx: 0.9999999999999989
      ry: 0.0
      rz: 0.45305880028674705
    forearm:
      dx: 1.0000000000000002
      dy: 0.7951464552945988
      dz: 0.2500000000000005
      rx: 0.9999999999999996
      ry: 1.0
      rz: 0.34116904482780597
    wrist_1:
      dx: 0.999999999999999
      dy: 0.7676647032015411
      dz: 0.24999999999999964
      rx: 0.9999999999999996
      ry: 1.0000000000000009
      rz: 0.3236179395133735
    wrist_2:
      dx: 0.9910087538639265
      dy: 0.49999999999999944
      dz: 0.24999999999999964
      rx: 0.9999999999999997
      ry: 0.32833430301200667
      rz: 0.5021162151966038
    wrist_3:
      dx: 0.9957675696067922
      dy: 0.0
      dz: 0.49999999999999933
      rx: 0.9999999999999997
      ry: 0.5021162151966047
      rz: 0.0
  unidentifiable_directions: ['shoulder rz 47 %, upper_arm ry 46 %, shoulder ry 6 %', 'shoulder dy 40
      %, upper_arm dz 30 %, shoulder dz 29 %', 'shoulder rx 68 %, shoulder ry 26 %', 'shoulder dx 59 %,
      shoulder dy 22 %, shoulder dz 9 %', 'shoulder dx 39 %, shoulder dy 35 %, shoulder dz 14 %', 'wrist_3
      dy 19 %, shoulder ry 13 %, upper_arm dy 10 %', 'wrist_3 dy 29 %, forearm dz 26 %, wrist_1 dz 12
      %', 'wrist_3 dy 49 %, shoulder ry 16 %, shoulder rx 10 %', 'shoulder ry 25 %, forearm rz 23 %, upper_arm
      rz 12 %', 'upper_arm rz 22 %, wrist_1 dy 19 %, wrist_2 ry 15 %', wrist_3 rz 99 %, 'upper_arm dy
      46 %, forearm dz 26 %, wrist_3 dz 8 %', 'upper_arm rz 17 %, forearm rz 16 %, upper_arm dy 12 %',
    'wrist_1 rz 42 %, wrist_2 ry 42 %', 'shoulder rz 30 %, upper_arm ry 26 %, wrist_2 rz 16 %', 'wrist_2
      rz 30 %, wrist_3 ry 30 %, shoulder rz 15 %', 'wrist_1 dz 50 %, wrist_2 dz 50 %', 'upper_arm dz 27
      %, shoulder dz 24 %, wrist_3 dz 19 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 47.59166666666658
  joint_ranges_deg: [269.44487344448294, 209.55765186480173, 221.53469290649048, 133.26605407826023, 224.0808726312973,
    307.9639645874056]
  rotation_deg: 52.40110414456932
  samples: 7140
  fitted: 5712
  held_out: 1428
  tracker_samples: 7201
  outside_window: 61
  robot_time_s: [1000.2558700000001, 1059.7475366666665]
  held_out_from_s: 1047.8492033333332
  notes: ['7 of 7201 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (7 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.05579202307669443
  seed_position_rms_mm: 1.1100133406995099
  iterations_before: 3
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.20065162332088232
    orientation_deg: 0.0400203946753942
