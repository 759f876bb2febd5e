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
    x: -0.00011919636742148076
    y: 0.00012504147990633507
    z: 0.0
    roll: 1.5707421322616681
    pitch: -0.0005914540565657606
    yaw: 1.6026788731988053e-08
  forearm:
    x: -0.6121937949961237
    y: 0.0002125312997047091
    z: -0.00012504147990633459
    roll: -0.0006324549246453758
    pitch: -0.00020754541554380806
    yaw: 0.0007215888299217629
  wrist_1:
    x: -0.5707509313541911
    y: 0.00037580683335166997
    z: 0.16377495852009366
    roll: 0.000534386525212352
    pitch: 8.905626684124913e-05
    yaw: 0.0009366212071569016
  wrist_2:
    x: -0.00018564812944368744
    y: -0.11579014758561955
    z: -0.00012504147990633253
    roll: 1.565959130408772
    pitch: 0.0009992938477792624
    yaw: 0.000955660000470738
  wrist_3:
    x: -1.5419219681583124e-06
    y: 0.0922
    z: 9.01475856195459e-05
    roll: 1.5686886453812274
    pitch: 3.14159370439965
    yaw: 3.140595530045312
  hash: calib_2663488030470430721
time_offset_s: 0.08035094661054303
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [-0.021312627278507152, -2.1390521852860926, 0.5744127966538366, -1.3114468985735133, -0.24839180348791173,
    1.1378925711513492]
  matrix:
  - [0.47874700016595567, -0.5127270982668082, -0.7126796142271763, -0.021312627278507152]
  - [0.7630769733931697, -0.15843702242321617, 0.6265869792796402, -2.1390521852860926]
  - [-0.4341829597176948, -0.8438060396966611, 0.3153989931217576, 0.5744127966538366]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [0.0042937073462148015, -0.025866071679011282, 0.05648583216699394, -0.07549637997420633, -0.46331195331896685,
    0.7881304344787017]
  matrix:
  - [0.6105921851131423, -0.6658563004651867, -0.42873368261611206, 0.0042937073462148015]
  - [0.698449575601514, 0.7079471093304283, -0.10478110866351334, -0.025866071679011282]
  - [0.37328993265399363, -0.23547033257186573, 0.8973340229021028, 0.05648583216699394]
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
  registration: [0.0010534691949385503, 0.0014417658943602885, 0.0013979682854851452, 3.601408417640665e-05,
    4.309410579334182e-05, 3.379746086109414e-05]
  marker: [0.0005841335474443816, 0.0005420079260868121, 0.0006255396251478536, 0.0001037395641551766,
    0.00010121709952610883, 0.00010781302977954277]
  time_offset_ms: 0.0006576797364938817
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0006748394876626025, 0.00016412483254936834, 0.0, 5.080503519131782e-05, 0.0, 2.0490293508643837e-05]
    forearm: [0.0006842872869166782, 0.0006042306660530767, 0.00016412483254936832, 6.596489919853545e-05,
      6.17821389091452e-05, 2.3851730454882354e-05]
    wrist_1: [0.0005700205348434732, 0.0005792844344437186, 0.00016412483254936834, 9.677295449745007e-05,
      0.00010205817754408915, 3.3513328752522745e-05]
    wrist_2: [0.0006782419802743401, 0.00029616947588491843, 0.00016412483254936834, 0.00011223643443695994,
      3.4142789702091384e-05, 5.446283337551742e-05]
    wrist_3: [0.0006248249660983687, 0.0, 0.0002961694758849184, 0.00011029535890801755, 5.5191364657535356e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.04982697519875319
    orientation_deg: 0.010018801434756615
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 1.611803254854542
      orientation_deg: 0.3497045460232172
      samples: 11472
    held_out:
      position_mm: 1.5453728489203127
      orientation_deg: 0.2838632616188288
      samples: 2868
  after:
    in_sample:
      position_mm: 0.08628341625234634
      orientation_deg: 0.017349165452758223
      samples: 11472
    held_out:
      position_mm: 0.08728524866677322
      orientation_deg: 0.017408867592111334
      samples: 2868
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 14.738116940548906
  max_condition: 1000.0
  kinematic_condition_number: 8.58295725931248
  noise_amplification_index: 48.96100435264552
  singular_values: [6085.964497085389, 5661.121075058937, 4322.525030803455, 3616.1780081872107, 3376.562450522472,
    2676.4739789966893, 2391.692929000973, 2171.1141430421376, 2001.9921336787806, 1898.4937776465463,
    1808.8144664471513, 1756.4282663036474, 1677.0064935338132, 1593.3344623109156, 1549.635969154972,
    1440.7248523353526, 1315.803162806424, 1140.1528989688247, 1114.9817271317843, 1015.8584380011343,
    938.0705005677746, 822.6345126506054, 762.1670430111905, 663.1382934965418, 597.5025389489335, 564.0873186949932,
    552.8251760230353, 545.3252042630959, 514.7351313569769, 444.90582987905526, 412.94044019566064]
  kinematic_singular_values: [3606.817912033776, 3186.602011732104, 2963.4194566470087, 2384.534752419034,
    2038.8693047747129, 1710.98706720883, 1623.101418389721, 1579.1278177963397, 1305.4685318681477, 1159.612614383274,
    1018.2755027320752, 915.8443148923915, 861.7108605504311, 816.0625828904494, 692.1605722090912, 559.3379376019533,
    523.6978414432554, 420.23020773176876]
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
      dx: 0.9999999999999994
      dy: 0.2500000000000001
      dz: 0.0
      rx: 1.0000000000000013
      ry: 0.0
      rz: 0.45305880028674744
    forearm:
      dx: 0.9999999999999984
      dy: 0.7951464552945996
      dz: 0.2499999999999999
      rx: 0.9999999999999993
      ry: 1.0000000000000004
      rz: 0.3411690448278062
    wrist_1:
      dx: 0.9999999999999999
      dy: 0.7676647032015416
      dz: 0.24999999999999994
      rx: 0.9999999999999998
      ry: 0.9999999999999998
      rz: 0.32361793951337237
    wrist_2:
      dx: 0.9910087538639264
      dy: 0.4999999999999998
      dz: 0.24999999999999994
      rx: 1.0
      ry: 0.3283343030120063
      rz: 0.5021162151966049
    wrist_3:
      dx: 0.9957675696067911
      dy: 0.0
      dz: 0.4999999999999996
      rx: 1.0
      ry: 0.5021162151966025
      rz: 0.0
  unidentifiable_directions: ['shoulder rz 42 %, upper_arm ry 41 %, shoulder rx 15 %', 'shoulder dz 38
      %, upper_arm dz 36 %, shoulder dx 21 %', 'shoulder dx 69 %, shoulder dz 13 %, upper_arm dz 12 %',
    'shoulder rx 83 %, shoulder rz 9 %, upper_arm ry 7 %', 'shoulder dy 87 %, shoulder dx 11 %', 'shoulder
      ry 74 %, forearm rz 6 %', 'wrist_3 dz 27 %, wrist_2 dy 27 %, forearm rz 16 %', 'forearm rz 35 %,
      wrist_3 dy 16 %, shoulder ry 12 %', 'wrist_3 dy 81 %, forearm rz 6 %', 'wrist_3 rz 57 %, upper_arm
      rz 15 %, wrist_2 ry 8 %', 'wrist_3 rz 41 %, upper_arm rz 23 %, wrist_2 ry 9 %', 'upper_arm dy 48
      %, wrist_2 dz 16 %, wrist_1 dz 16 %', 'wrist_3 ry 27 %, wrist_2 rz 27 %, shoulder dz 6 %', 'forearm
      dz 34 %, wrist_1 rz 9 %, wrist_2 ry 9 %', 'upper_arm dz 25 %, shoulder dz 24 %, forearm dz 21 %',
    'wrist_3 ry 14 %, wrist_2 rz 14 %, upper_arm ry 13 %', 'wrist_1 dz 50 %, wrist_2 dz 50 %', 'wrist_1
      rz 27 %, upper_arm ry 22 %, shoulder rz 22 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 95.5916666666667
  joint_ranges_deg: [305.61400359806635, 237.66021755741923, 246.63148087397371, 225.40370016057767, 224.13629984235055,
    322.7520403880165]
  rotation_deg: 51.4144285989857
  samples: 14340
  fitted: 11472
  held_out: 2868
  tracker_samples: 14401
  outside_window: 61
  robot_time_s: [1000.2553499999999, 1119.7470166666667]
  held_out_from_s: 1095.8486833333334
  notes: ['10 of 14401 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (10 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.0803822805889632
  seed_position_rms_mm: 1.8024552697934357
  iterations_before: 4
  iterations: 6
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.049826402276555014
    orientation_deg: 0.010018932291195362
