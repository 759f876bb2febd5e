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
    x: 0.00012918880788519217
    y: -0.00014643954367633418
    z: 0.0
    roll: 1.5686781543929194
    pitch: -0.00018217182422241993
    yaw: 1.9293573791280156e-07
  forearm:
    x: -0.6118726583360556
    y: -0.0001071249677745161
    z: 0.00014643954367633407
    roll: -0.0012047596545507293
    pitch: -0.0002469392234848706
    yaw: 0.00011676029987726641
  wrist_1:
    x: -0.573406018215136
    y: -0.0005563058706649019
    z: 0.16404643954367631
    roll: 0.00047361686584874454
    pitch: 0.00018284343300370122
    yaw: -0.00020171900144543632
  wrist_2:
    x: -1.2563966027274582e-05
    y: -0.1156504699148607
    z: 0.00014643954367633122
    roll: 1.567121047774154
    pitch: -0.005015086468744001
    yaw: -0.00019109269872594645
  wrist_3:
    x: -0.00019246668749888039
    y: 0.0922
    z: -4.9530085139293255e-05
    roll: 1.577486820067991
    pitch: 3.141609369663841
    yaw: 3.1465895876660457
  hash: calib_2704363914648082508
time_offset_s: 0.03811951974633686
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [-1.4624849998361469, -0.34872845204527075, 0.6831328289640246, -0.46986159216272544, 2.250354434721045,
    1.9161436494695223]
  matrix:
  - [-0.9399155320848506, -0.32976001658147636, -0.08841450112870206, -1.4624849998361469]
  - [-0.1398484286753508, 0.135629648146068, 0.9808399540907834, -0.34872845204527075]
  - [-0.31145017184565493, 0.9342713363942831, -0.1735968330625694, 0.6831328289640246]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.029178995952811773, 0.026294522665020397, -0.023782616708311513, 0.05110817249974932, -0.19438449614653885,
    -0.05022598953648212]
  matrix:
  - [0.9799179899219347, 0.044917899169381784, -0.19427587436829274, -0.029178995952811773]
  - [-0.05481705342093134, 0.9974418217650098, -0.045879220223815305, 0.026294522665020397]
  - [0.1917180838669169, 0.055607504244551666, 0.9798734519263649, -0.023782616708311513]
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
  registration: [0.001346914754592617, 0.001357891327033296, 0.00210328590749439, 5.043500597974757e-05,
    8.779033048597275e-05, 5.6581041054391006e-05]
  marker: [0.000851579142467224, 0.000812014647600889, 0.0009888915676529659, 0.00014297045539905323,
    0.00014792572704369573, 0.0001657697033343469]
  time_offset_ms: 0.0009313920208808052
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0010992918871352974, 0.0004487006007182114, 0.0, 6.51522945890884e-05, 0.0, 3.239252456755228e-05]
    forearm: [0.0013115854761663777, 0.0011281196271028296, 0.0004487006007182125, 0.00012857327247312985,
      0.00014167922035901096, 4.4478164232182016e-05]
    wrist_1: [0.0015660557594845094, 0.0013516617650001365, 0.0004487006007182119, 0.00019788072714318705,
      0.00021305922691330144, 5.481265251561399e-05]
    wrist_2: [0.001142544263021295, 0.0005121050556096683, 0.0004487006007182119, 0.00019211907886645905,
      5.559326623035242e-05, 8.287543927503878e-05]
    wrist_3: [0.0009705434827238066, 0.0, 0.0005121050556096681, 0.0001664149283130358, 8.242966088498776e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.05040106622938493
    orientation_deg: 0.01009894342032031
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 1.486007683414619
      orientation_deg: 0.6824081178774918
      samples: 5712
    held_out:
      position_mm: 1.5917857980585146
      orientation_deg: 0.6527327359664956
      samples: 1428
  after:
    in_sample:
      position_mm: 0.08725771712778121
      orientation_deg: 0.017483970823239405
      samples: 5712
    held_out:
      position_mm: 0.08673156965743974
      orientation_deg: 0.017337494034529007
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 18.470343895872357
  max_condition: 1000.0
  kinematic_condition_number: 11.467557912356074
  noise_amplification_index: 17.959802094349552
  singular_values: [3779.3098096943713, 3699.8355337362214, 2631.029893809607, 2572.1476709462677, 2203.0014690314088,
    1859.9950684425671, 1762.7605649534692, 1417.478599122835, 1375.1504459260098, 1329.8371744017297,
    1206.2340975770328, 1126.7300685761563, 1051.365639857215, 1039.6210039991017, 977.2138595775219,
    839.6117093413123, 773.4968552548287, 696.0499201770795, 680.4852096163414, 622.0765974965727, 587.2478551455953,
    546.9882866829367, 499.6971269188735, 450.2167998836311, 408.2017748883235, 381.2225144443587, 374.60303721079174,
    312.39070605301475, 294.0911183434569, 253.43204056782614, 204.61502130119783]
  kinematic_singular_values: [2361.801699579699, 2124.1227887612213, 1853.7241689239145, 1587.8360052246144,
    1456.250963246079, 1000.3306563634658, 962.4567300605423, 795.3194955774304, 728.7732986876123, 636.0781996112675,
    629.1313880372911, 557.6989143082438, 536.4795555223928, 513.6610640974221, 470.5563466685547, 300.98838097811785,
    256.7725719836117, 205.9550706114074]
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
      dx: 1.0000000000000002
      dy: 0.2500000000000002
      dz: 0.0
      rx: 1.0000000000000016
      ry: 0.0
      rz: 0.45305880028674694
    forearm:
      dx: 1.0000000000000007
      dy: 0.7951464552945995
      dz: 0.25000000000000006
      rx: 0.9999999999999999
      ry: 1.0000000000000018
      rz: 0.3411690448278064
    wrist_1:
      dx: 1.0000000000000009
      dy: 0.7676647032015408
      dz: 0.24999999999999956
      rx: 0.9999999999999996
      ry: 1.0000000000000002
      rz: 0.32361793951337203
    wrist_2:
      dx: 0.9910087538639283
      dy: 0.5
      dz: 0.24999999999999956
      rx: 1.0
      ry: 0.3283343030120064
      rz: 0.5021162151966038
    wrist_3:
      dx: 0.995767569606793
      dy: 0.0
      dz: 0.49999999999999956
      rx: 1.000000000000001
      ry: 0.5021162151966039
      rz: 0.0
  unidentifiable_directions: ['shoulder rz 44 %, upper_arm ry 42 %, shoulder rx 12 %', 'upper_arm dz 49
      %, shoulder dz 46 %', shoulder ry 95 %, 'shoulder dy 81 %, shoulder dx 11 %', 'upper_arm dy 32 %,
      wrist_2 dz 24 %, wrist_1 dz 24 %', 'shoulder rx 74 %, upper_arm ry 6 %, shoulder rz 5 %', 'shoulder
      dx 85 %, shoulder dy 12 %', 'forearm dz 19 %, upper_arm rz 19 %, upper_arm dy 11 %', wrist_3 dy
      94 %, 'wrist_3 dz 28 %, wrist_2 dy 28 %, wrist_1 rz 12 %', 'forearm rz 27 %, wrist_1 rz 25 %, wrist_3
      dz 13 %', wrist_3 rz 87 %, 'forearm rz 23 %, upper_arm rz 18 %, forearm dz 14 %', 'wrist_2 ry 46
      %, wrist_1 rz 19 %, forearm dz 8 %', 'wrist_2 rz 48 %, wrist_3 ry 48 %', 'wrist_1 dz 50 %, wrist_2
      dz 50 %', 'upper_arm ry 37 %, shoulder rz 35 %, shoulder dz 8 %', 'shoulder dz 33 %, upper_arm dz
      32 %, upper_arm ry 10 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 47.59166666666658
  joint_ranges_deg: [311.7882702732691, 202.944841691044, 158.44529173884925, 215.75361207529838, 214.63472577560444,
    288.50269589910033]
  rotation_deg: 53.716497767076184
  samples: 7140
  fitted: 5712
  held_out: 1428
  tracker_samples: 7201
  outside_window: 61
  robot_time_s: [1000.2547866666667, 1059.7464533333332]
  held_out_from_s: 1047.8481199999999
  notes: ['5 of 7201 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (5 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.03756933962787563
  seed_position_rms_mm: 2.641529548380078
  iterations_before: 3
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.05040043894109388
    orientation_deg: 0.010099086611543004
