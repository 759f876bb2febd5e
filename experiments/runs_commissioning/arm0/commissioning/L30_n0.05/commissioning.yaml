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
    x: 0.00013023439321794794
    y: -0.00014776906278081306
    z: 0.0
    roll: 1.5686725967506034
    pitch: -0.00018082089047210157
    yaw: 1.920074515553691e-07
  forearm:
    x: -0.6118724957684183
    y: -0.00010509523800764707
    z: 0.00014776906278081206
    roll: -0.001201770370108707
    pitch: -0.00024634620972486084
    yaw: 0.00011665083486478039
  wrist_1:
    x: -0.5734048804363739
    y: -0.0005515646457753071
    z: 0.1640477690627808
    roll: 0.00046761412456089126
    pitch: 0.00018919463172831317
    yaw: -0.00019911340188677473
  wrist_2:
    x: -1.4577258311424897e-05
    y: -0.11564967607923236
    z: 0.00014776906278081227
    roll: 1.5671236814361833
    pitch: -0.005010333227566244
    yaw: -0.000188270430032863
  wrist_3:
    x: -0.00019343946357019712
    y: 0.0922
    z: -5.032392076763329e-05
    roll: 1.5774784318626611
    pitch: 3.1416093325440664
    yaw: 3.1465847503635542
  hash: calib_9554547400331180858
time_offset_s: 0.038118353867618394
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [-1.4624828107100325, -0.3487403435329543, 0.683143994695521, -0.4698715567539592, 2.2503589226760243,
    1.916145246574806]
  matrix:
  - [-0.939914510314471, -0.3297607484916799, -0.08842263315755584, -1.4624828107100325]
  - [-0.13985693031154653, 0.1356292690270233, 0.9808387943118009, -0.3487403435329543]
  - [-0.311449437861332, 0.934271133096492, -0.17359924400312884, 0.683143994695521]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.029179772793946894, 0.026293835400749282, -0.023780869034544374, 0.05110669098657687, -0.1943841769297691,
    -0.05022597298022384]
  matrix:
  - [0.9799180521154207, 0.044918036532607564, -0.19427552890772198, -0.029179772793946894]
  - [-0.0548168878024923, 0.9974418979803683, -0.04587776111548222, 0.026293835400749282]
  - [0.19171781333503857, 0.05560602617860434, 0.9798735887361469, -0.023780869034544374]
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
  registration: [0.003008732188256813, 0.005112829634161957, 0.014224948740581417, 0.00020666263422669228,
    0.0005307660961533331, 0.0001599091484030787]
  marker: [0.0018918096954454566, 0.0016836277064050627, 0.0027937498076214613, 0.00025710330731469383,
    0.00024808027271669674, 0.00034106451286106967]
  time_offset_ms: 0.002052992585382579
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0045676583734306515, 0.0017382007863197063, 0.0, 0.0001953087034735195, 0.0, 7.123086613784928e-05]
    forearm: [0.002591576015050425, 0.00260276842170335, 0.001738200786319706, 0.00026807160797580044,
      0.0003372272724605768, 9.482875358221351e-05]
    wrist_1: [0.0037679467601949563, 0.0034379197384945396, 0.0017382007863197089, 0.00034367401862130337,
      0.0003938526665600258, 9.814262136959877e-05]
    wrist_2: [0.002744306111325355, 0.0012261678415750794, 0.0017382007863197089, 0.0003758707690171523,
      0.00010217584942121993, 0.00014541405221597524]
    wrist_3: [0.002613371647568906, 0.0, 0.0012261678415750785, 0.00027577679975184394, 0.0001461219721838888,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.05008971286293344
    orientation_deg: 0.00986887402215706
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 0.9404837508973015
      orientation_deg: 0.6676908087900332
      samples: 2832
    held_out:
      position_mm: 1.5338054715733662
      orientation_deg: 0.8399451940043019
      samples: 708
  after:
    in_sample:
      position_mm: 0.08667875142789544
      orientation_deg: 0.017077792024119937
      samples: 2832
    held_out:
      position_mm: 0.08670315072745863
      orientation_deg: 0.017453696366495148
      samples: 708
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 55.26473625080926
  max_condition: 1000.0
  kinematic_condition_number: 15.171316101329758
  noise_amplification_index: 7.053621586115737
  singular_values: [2808.047081311277, 2624.4027653329345, 2042.968686910579, 1979.0250527289002, 1502.2029522066528,
    1375.1784205427136, 1177.9714066300255, 973.0830961337787, 892.2967310189716, 819.9988572534136, 791.510454559441,
    657.9695535296786, 621.0445574084026, 558.707995884988, 510.30003401578136, 479.5765594654038, 451.8396798722974,
    391.93321608840165, 370.7758242567687, 344.9283030409744, 302.50948455848516, 277.53554626721086,
    248.6974889409298, 222.02239525884914, 188.26607295663948, 175.56073271060282, 162.59609265605252,
    150.43663593877997, 140.71428329088957, 115.0474731483775, 50.810829324642945]
  kinematic_singular_values: [1623.5238435847357, 1055.4311298412706, 979.9596056365783, 729.3469106114023,
    599.2823717823156, 568.0996854253199, 495.15145135535084, 424.5488267148491, 356.0873913356641, 331.2280391501876,
    326.56652241815357, 275.93532503982476, 211.74442608897058, 190.85511605591321, 167.1714568557603,
    153.5756101453135, 133.30597611416954, 107.01272274212484]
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
      dy: 0.24999999999999975
      dz: 0.0
      rx: 0.9999999999999996
      ry: 0.0
      rz: 0.4530588002867481
    forearm:
      dx: 0.9999999999999984
      dy: 0.7951464552945992
      dz: 0.24999999999999992
      rx: 1.0000000000000002
      ry: 1.0000000000000002
      rz: 0.34116904482780586
    wrist_1:
      dx: 0.9999999999999993
      dy: 0.767664703201541
      dz: 0.24999999999999947
      rx: 0.9999999999999996
      ry: 1.0000000000000007
      rz: 0.3236179395133725
    wrist_2:
      dx: 0.9910087538639265
      dy: 0.4999999999999992
      dz: 0.24999999999999947
      rx: 1.0
      ry: 0.3283343030120063
      rz: 0.5021162151966031
    wrist_3:
      dx: 0.995767569606791
      dy: 0.0
      dz: 0.49999999999999856
      rx: 1.0000000000000004
      ry: 0.5021162151966031
      rz: 0.0
  unidentifiable_directions: ['upper_arm ry 47 %, shoulder rz 46 %, shoulder rx 7 %', 'shoulder ry 94
      %, shoulder rx 5 %', 'shoulder dz 41 %, upper_arm dz 40 %, shoulder dx 19 %', 'shoulder dx 78 %,
      shoulder dz 9 %, upper_arm dz 9 %', shoulder dy 94 %, 'shoulder rx 31 %, wrist_3 dy 20 %, upper_arm
      dy 14 %', 'upper_arm rz 33 %, shoulder rx 23 %, forearm rz 19 %', 'shoulder rx 28 %, wrist_3 dy
      18 %, upper_arm rz 17 %', 'wrist_3 dy 53 %, upper_arm dy 9 %, upper_arm ry 9 %', 'forearm dz 20
      %, shoulder rz 15 %, upper_arm ry 11 %', wrist_3 rz 97 %, 'wrist_3 dz 36 %, wrist_2 dy 36 %, forearm
      rz 7 %', 'forearm rz 23 %, wrist_2 ry 18 %, shoulder rz 14 %', 'wrist_2 ry 30 %, wrist_1 rz 30 %,
      wrist_3 ry 20 %', 'forearm dz 42 %, upper_arm dy 41 %, shoulder rz 7 %', 'wrist_1 dz 50 %, wrist_2
      dz 50 %', 'wrist_3 ry 23 %, wrist_2 rz 23 %, wrist_1 rz 22 %', 'upper_arm dz 43 %, shoulder dz 42
      %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 23.591666666666583
  joint_ranges_deg: [289.0345302057865, 162.914418726345, 153.64837621876592, 212.38301768028487, 187.5886220425216,
    285.92428926072455]
  rotation_deg: 44.105838605375766
  samples: 3540
  fitted: 2832
  held_out: 708
  tracker_samples: 3601
  outside_window: 61
  robot_time_s: [1000.2547866666667, 1029.7464533333332]
  held_out_from_s: 1023.8481199999999
  notes: ['5 of 3601 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (5 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.038289940830532616
  seed_position_rms_mm: 2.7203553333568826
  iterations_before: 4
  iterations: 8
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.050086771466904934
    orientation_deg: 0.009869547840806354
