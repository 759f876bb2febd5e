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
    x: 0.00012980151637518062
    y: -0.0001465979895901989
    z: 0.0
    roll: 1.5686783487300076
    pitch: -0.00018193460245588972
    yaw: 1.9266682117696093e-07
  forearm:
    x: -0.6118705577949112
    y: -0.0001063440768245627
    z: 0.00014659798959019946
    roll: -0.0012018172431827092
    pitch: -0.0002495497921545705
    yaw: 0.0001170021884807033
  wrist_1:
    x: -0.5734067605424245
    y: -0.0005548879010133755
    z: 0.1640465979895902
    roll: 0.00046728981938701914
    pitch: 0.00018786704750160796
    yaw: -0.00020066621892266852
  wrist_2:
    x: -1.4109165527897644e-05
    y: -0.11565086171364079
    z: 0.00014659798959020033
    roll: 1.5671266030910287
    pitch: -0.005010931266009308
    yaw: -0.00018988328648793422
  wrist_3:
    x: -0.00019201084476520408
    y: 0.0922
    z: -4.913828635920615e-05
    roll: 1.5774839577193058
    pitch: 3.141609348767938
    yaw: 3.146585477335218
  hash: calib_4751673241675968365
time_offset_s: 0.038119617078165656
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [-1.462486708515325, -0.348726552271355, 0.6831318876911681, -0.46986205405436854, 2.2503541100903397,
    1.9161418011009075]
  matrix:
  - [-0.9399151952931816, -0.3297612118117902, -0.08841362361875693, -1.462486708515325]
  - [-0.1398480051467655, 0.13563042937670197, 0.9808399064493458, -0.348726552271355]
  - [-0.3114513784099369, 0.9342708011125636, -0.1735975491619601, 0.6831318876911681]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.029178100641289464, 0.026293710444840013, -0.023783270411318082, 0.05110492505153788, -0.1943835837258824,
    -0.05022598674024554]
  matrix:
  - [0.9799181656380439, 0.044918239566093976, -0.19427490936004904, -0.029178100641289464]
  - [-0.05481671892300386, 0.9974419871315292, -0.04587602460569981, 0.026293710444840013]
  - [0.19171728137830618, 0.05560426297856497, 0.9798737928731034, -0.023783270411318082]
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
  registration: [0.0005355019267478242, 0.0005398829564153962, 0.0008357456086859294, 2.0048094939968188e-05,
    3.487062005809791e-05, 2.2489138153081752e-05]
  marker: [0.00033865189352473265, 0.00032292217465046467, 0.00039326827186536, 5.658191142809402e-05,
    5.8539041901464994e-05, 6.560712204814852e-05]
  time_offset_ms: 0.00036999647421346503
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0004371890954358984, 0.00017816902364015152, 0.0, 2.5894805785353385e-05, 0.0, 1.2846626379388943e-05]
    forearm: [0.0005214868608088928, 0.00044849474315190516, 0.0001781690236401514, 5.102949478569316e-05,
      5.623021471302958e-05, 1.7638638158675243e-05]
    wrist_1: [0.0006227447841021885, 0.0005371052573859646, 0.0001781690236401521, 7.839471570694005e-05,
      8.443670886956534e-05, 2.1702494518544962e-05]
    wrist_2: [0.0004542500749113827, 0.0002036245001548264, 0.0001781690236401521, 7.604837350638587e-05,
      2.200889647746528e-05, 3.2806370747795485e-05]
    wrist_3: [0.00038585905195470416, 0.0, 0.00020362450015482626, 6.585939510509904e-05, 3.2629182330048976e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.02004646995590878
    orientation_deg: 0.003996146510783407
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 1.482998755232071
      orientation_deg: 0.6819588718812432
      samples: 5712
    held_out:
      position_mm: 1.5886144320187408
      orientation_deg: 0.6521197291202668
      samples: 1428
  after:
    in_sample:
      position_mm: 0.03470579762861099
      orientation_deg: 0.006918397750401554
      samples: 5712
    held_out:
      position_mm: 0.0340083787196897
      orientation_deg: 0.006931932754241242
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 18.404171967865313
  max_condition: 1000.0
  kinematic_condition_number: 11.426054991107097
  noise_amplification_index: 45.484316488205565
  singular_values: [9502.559735797882, 9302.631427888391, 6615.171922471985, 6467.202306807619, 5539.284179691375,
    4676.640564015629, 4432.212118046936, 3564.5543538469874, 3458.23314548556, 3344.5724065777536, 3034.118789339956,
    2834.635716512183, 2645.5591500471246, 2615.021041662015, 2457.796871543622, 2115.61200361796, 1953.1238239200698,
    1752.9402310644964, 1716.276255242247, 1568.2881833053384, 1479.9965392731401, 1375.7705123190872,
    1261.5629893581845, 1132.950031856265, 1031.2836422428575, 962.5259720774433, 943.8753705639018, 789.0021272706211,
    742.5833070644202, 639.4737755284642, 516.3263934063358]
  kinematic_singular_values: [5938.192779331566, 5341.142134861194, 4661.693059657169, 3992.893934439918,
    3663.5477739464736, 2515.499298556951, 2423.627548193034, 2000.6014778683186, 1835.11403197061, 1605.999252249939,
    1588.6836585754706, 1402.7380400858804, 1352.2746975403052, 1294.3457212309606, 1188.100424279217,
    760.0828200498244, 647.9288516371923, 519.7063014271561]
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
      dx: 1.0000000000000004
      dy: 0.25000000000000017
      dz: 0.0
      rx: 0.9999999999999992
      ry: 0.0
      rz: 0.4530588002867472
    forearm:
      dx: 1.0000000000000004
      dy: 0.7951464552945994
      dz: 0.25000000000000033
      rx: 1.0000000000000009
      ry: 1.0000000000000013
      rz: 0.34116904482780724
    wrist_1:
      dx: 0.9999999999999982
      dy: 0.7676647032015413
      dz: 0.24999999999999958
      rx: 1.0000000000000004
      ry: 0.9999999999999998
      rz: 0.32361793951337275
    wrist_2:
      dx: 0.9910087538639267
      dy: 0.5000000000000007
      dz: 0.24999999999999958
      rx: 1.0000000000000009
      ry: 0.32833430301200656
      rz: 0.5021162151966038
    wrist_3:
      dx: 0.995767569606791
      dy: 0.0
      dz: 0.5000000000000003
      rx: 1.0000000000000002
      ry: 0.5021162151966035
      rz: 0.0
  unidentifiable_directions: ['upper_arm ry 35 %, shoulder rz 34 %, shoulder dy 28 %', 'shoulder dy 70
      %, shoulder rz 14 %, upper_arm ry 13 %', shoulder dx 99 %, 'shoulder dz 50 %, upper_arm dz 45 %',
    'shoulder ry 93 %, shoulder rx 6 %', 'forearm dz 31 %, wrist_2 dz 19 %, wrist_1 dz 19 %', 'shoulder
      rx 36 %, upper_arm dy 23 %, upper_arm rz 6 %', 'shoulder rx 33 %, wrist_3 dy 18 %, shoulder dz 9
      %', 'wrist_3 dy 81 %, shoulder rx 7 %', 'forearm rz 60 %, upper_arm rz 18 %, forearm dy 7 %', 'upper_arm
      rz 25 %, upper_arm dz 13 %, shoulder dz 11 %', 'wrist_3 dz 41 %, wrist_2 dy 41 %, wrist_2 ry 7 %',
    'wrist_1 rz 38 %, wrist_2 ry 29 %, upper_arm ry 8 %', 'shoulder rz 27 %, upper_arm ry 25 %, wrist_3
      rz 14 %', 'wrist_3 rz 69 %, shoulder rz 10 %, upper_arm ry 9 %', 'wrist_3 ry 37 %, wrist_2 rz 37
      %, forearm dz 8 %', 'wrist_1 dz 50 %, wrist_2 dz 50 %', 'upper_arm dy 23 %, forearm dz 22 %, upper_arm
      dz 18 %']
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
  seed_time_offset_s: 0.03757065147682925
  seed_position_rms_mm: 2.63532403803485
  iterations_before: 3
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.020046059512815097
    orientation_deg: 0.003996240101585471
