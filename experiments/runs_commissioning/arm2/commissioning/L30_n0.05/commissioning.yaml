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
    x: -5.537582048204111e-05
    y: -6.152568639074377e-05
    z: 0.0
    roll: 1.5706653290137942
    pitch: -3.331924496184113e-05
    yaw: 2.182373582330162e-09
  forearm:
    x: -0.6122291225052966
    y: 0.0006343685062287134
    z: 6.152568639074343e-05
    roll: 0.0002650210927518229
    pitch: 3.821508882611957e-05
    yaw: 0.0004215578285794387
  wrist_1:
    x: -0.5724155048753092
    y: 0.000353820691867008
    z: 0.16396152568639075
    roll: 0.0027727248645137976
    pitch: 0.000810543273639919
    yaw: 0.0006251680401491965
  wrist_2:
    x: -8.188040293399603e-05
    y: -0.11569970737690903
    z: 6.152568639074396e-05
    roll: 1.5707116712467581
    pitch: 0.0005686102426008053
    yaw: 0.00063349382629998
  wrist_3:
    x: -4.727387959635439e-05
    y: 0.0922
    z: -2.926230909703623e-07
    roll: 1.5696785605270411
    pitch: 3.1415929737974
    yaw: 3.141019711689187
  hash: calib_16060322282448903936
time_offset_s: 0.04631036063836229
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [2.089429751134703, 0.7639090031894993, 0.5034805731926343, 0.14744506985697092, -1.17102676818449,
    -1.3643545257623504]
  matrix:
  - [-0.2228963384072864, 0.6704923780903572, -0.7076419951128969, 2.089429751134703]
  - [-0.8011221953004167, 0.28761878878446967, 0.5248606105769367, 0.7639090031894993]
  - [0.5554461724790849, 0.6838972168834225, 0.4730371509907474, 0.5034805731926343]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.003107793944346884, -0.0001641402480333918, 0.048263991109973946, 0.12123674228484871, 0.16650254517022606,
    -0.21523406229853753]
  matrix:
  - [0.9632486091894832, 0.2220832799247468, 0.15109974742663532, -0.003107793944346884]
  - [-0.2020459019971449, 0.9697129634841852, -0.13723782983157076, -0.0001641402480333918]
  - [-0.17700161123754415, 0.10166506395308782, 0.9789456800000336, 0.048263991109973946]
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
  registration: [0.014953986768239018, 0.006197925738202195, 0.015647051664229195, 0.00031590242623405306,
    0.0003719635080174736, 0.0002908550172152562]
  marker: [0.003412800135258289, 0.002551560532829594, 0.004823279971032439, 0.0003743161571738376, 0.0002680266706081906,
    0.0005739622546025972]
  time_offset_ms: 0.0015838808897839067
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.007079765591894734, 0.0023193691726851595, 0.0, 0.0003110000087277065, 0.0, 0.00018203412444214786]
    forearm: [0.0035902592345340946, 0.0034115472453676104, 0.0023193691726851647, 0.00036898471437232463,
      0.0005066618971622239, 0.00020825805582592674]
    wrist_1: [0.006523068999904318, 0.00652432183264149, 0.0023193691726851643, 0.0004475299235709818,
      0.0007063158111943979, 0.00029159125066687306]
    wrist_2: [0.004620941043927657, 0.001987244486735037, 0.0023193691726851643, 0.000568631268968833,
      0.00029086952528337845, 0.0002295306195105735]
    wrist_3: [0.006343861099206931, 0.0, 0.0019872444867350394, 0.0008363894327645781, 0.00023798080395486296,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.04953800116585408
    orientation_deg: 0.0100126249102623
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 0.36597256495013375
      orientation_deg: 0.1604512037200101
      samples: 2832
    held_out:
      position_mm: 1.0448898660200552
      orientation_deg: 0.19913986400256767
      samples: 708
  after:
    in_sample:
      position_mm: 0.08572403082125381
      orientation_deg: 0.017326548661342922
      samples: 2832
    held_out:
      position_mm: 0.08860650408597323
      orientation_deg: 0.01735457810265177
      samples: 708
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 104.98050552486332
  max_condition: 1000.0
  kinematic_condition_number: 39.33621892568989
  noise_amplification_index: 1.2057061693768076
  singular_values: [3492.9884148215624, 3222.906832314235, 2535.9445808177206, 2165.9814596330866, 1643.3654762149226,
    1475.7309966709743, 1004.8682212242913, 927.2506681312749, 817.1871588495414, 755.6634476137463, 665.2088494013369,
    636.2055799142754, 552.280941790188, 538.7813269034191, 475.74303053818613, 413.46168855639877, 380.7294955532689,
    331.23050894052136, 309.08112104787824, 258.63780372811175, 223.27360848100136, 201.1122200504533,
    162.9471946830068, 148.9420414285959, 125.81254294289597, 117.5610067167416, 105.24860345316038, 89.72907954741298,
    75.32478945683077, 67.45152542730213, 33.27273380288964]
  kinematic_singular_values: [1865.6351166360794, 1179.006323690094, 824.9606480910184, 535.4429696334673,
    506.7721590842353, 465.4229787958904, 414.9070595729006, 371.53388119952723, 314.32634697184994, 251.8857939675667,
    165.41248270512438, 152.2792581367844, 145.78634934143471, 116.42789709500366, 104.08087836836225,
    95.0388665802524, 87.27970078510513, 47.42792183866104]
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
      dx: 0.9999999999999996
      dy: 0.24999999999999972
      dz: 0.0
      rx: 1.000000000000001
      ry: 0.0
      rz: 0.45305880028674755
    forearm:
      dx: 1.0
      dy: 0.7951464552946003
      dz: 0.24999999999999972
      rx: 0.9999999999999991
      ry: 0.9999999999999986
      rz: 0.3411690448278059
    wrist_1:
      dx: 1.0
      dy: 0.7676647032015416
      dz: 0.24999999999999986
      rx: 1.0000000000000007
      ry: 1.0000000000000007
      rz: 0.3236179395133728
    wrist_2:
      dx: 0.991008753863927
      dy: 0.5000000000000002
      dz: 0.24999999999999986
      rx: 0.9999999999999999
      ry: 0.3283343030120058
      rz: 0.5021162151966043
    wrist_3:
      dx: 0.9957675696067915
      dy: 0.0
      dz: 0.5000000000000006
      rx: 0.9999999999999992
      ry: 0.5021162151966034
      rz: 0.0
  unidentifiable_directions: ['shoulder dy 87 %, upper_arm dz 7 %, shoulder dz 6 %', 'upper_arm dz 33
      %, shoulder dz 31 %, shoulder dx 27 %', 'shoulder ry 37 %, shoulder rz 32 %, upper_arm ry 31 %',
    'shoulder ry 61 %, upper_arm ry 20 %, shoulder rz 18 %', 'shoulder dx 65 %, upper_arm dz 19 %, shoulder
      rx 5 %', 'shoulder rx 39 %, shoulder dz 21 %, upper_arm dy 16 %', 'forearm dz 26 %, wrist_2 dz 21
      %, wrist_1 dz 21 %', 'shoulder rx 37 %, upper_arm dz 20 %, shoulder dz 19 %', wrist_3 dy 94 %, 'forearm
      rz 53 %, upper_arm rz 14 %, shoulder rx 7 %', 'wrist_3 rz 83 %, wrist_2 dy 7 %, wrist_3 dz 7 %',
    'wrist_3 dz 39 %, wrist_2 dy 39 %, wrist_3 rz 12 %', 'wrist_1 rz 44 %, wrist_2 ry 33 %, forearm dz
      5 %', 'upper_arm rz 35 %, wrist_2 ry 22 %, wrist_1 dy 17 %', 'wrist_1 dz 50 %, wrist_2 dz 50 %',
    'wrist_3 ry 46 %, wrist_2 rz 46 %', 'shoulder rz 32 %, upper_arm ry 30 %, wrist_1 rz 7 %', 'forearm
      dz 32 %, upper_arm dy 27 %, upper_arm ry 13 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 23.591666666666583
  joint_ranges_deg: [302.33505199476974, 156.68591259145686, 131.33653535781906, 231.3892408124852, 94.88811162562573,
    235.34008895962077]
  rotation_deg: 48.01802804164978
  samples: 3540
  fitted: 2832
  held_out: 708
  tracker_samples: 3601
  outside_window: 61
  robot_time_s: [1000.2546433333333, 1029.74631]
  held_out_from_s: 1023.8479766666667
  notes: ['6 of 3601 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (6 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.046295684607947536
  seed_position_rms_mm: 0.9848231246655801
  iterations_before: 4
  iterations: 9
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.04953706508316523
    orientation_deg: 0.010012838747330116
