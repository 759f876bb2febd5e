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
    x: -4.5292975637766397e-05
    y: -5.707478231960045e-05
    z: 0.0
    roll: 1.570670989340518
    pitch: -3.471198563541438e-05
    yaw: 2.1753559610546785e-09
  forearm:
    x: -0.6122281834985375
    y: 0.0006355026358388154
    z: 5.7074782319601145e-05
    roll: 0.00025536973909553356
    pitch: 4.598966569005055e-05
    yaw: 0.0004236454647571788
  wrist_1:
    x: -0.572421570055479
    y: 0.00035379981373750123
    z: 0.16395707478231958
    roll: 0.002769791930118867
    pitch: 0.0008011979828999099
    yaw: 0.0006272287884784594
  wrist_2:
    x: -8.89156918405822e-05
    y: -0.11569759114903529
    z: 5.7074782319602006e-05
    roll: 1.5706874576500758
    pitch: 0.0005681819611503089
    yaw: 0.0006363758276340927
  wrist_3:
    x: -4.7461887689364145e-05
    y: 0.0922
    z: -2.4088509647149385e-06
    roll: 1.5696801090069
    pitch: 3.1415929731200847
    yaw: 3.141020130462128
  hash: calib_9611033110113155008
time_offset_s: 0.04630696031479926
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [2.089436107085611, 0.7638941062364933, 0.5034776161611161, 0.14743552892994474, -1.1710353259871,
    -1.3643549677808653]
  matrix:
  - [-0.2229023872794939, 0.6704934946916096, -0.7076390317961092, 2.089436107085611]
  - [-0.8011156011577418, 0.2876205555962221, 0.5248697072418929, 0.7638941062364933]
  - [0.5554532557531486, 0.6838953791149291, 0.4730314905991721, 0.5034776161611161]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.0031122709607322935, -0.00016668107600276957, 0.04825529272131793, 0.12125672781603374, 0.16652417990516152,
    -0.2152285411508016]
  matrix:
  - [0.9632462425177752, 0.22208044157358403, 0.1511190052437776, -0.0031122709607322935]
  - [-0.20203717271147417, 0.9697117621883576, -0.13725916769492774, -0.00016668107600276957]
  - [-0.17702445344680745, 0.10168272097083278, 0.9789397157832689, 0.04825529272131793]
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
  registration: [0.012873796319637277, 0.011084477051828738, 0.012294630030558685, 0.0003023143656147713,
    0.00036188483849250176, 0.0003746282396893769]
  marker: [0.004110666432136469, 0.0035533905856579085, 0.007518323382179233, 0.0006477588519223568, 0.000578706051213968,
    0.0010429682112243286]
  time_offset_ms: 0.003491325670052397
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.007567458956347943, 0.0024114959906156434, 0.0, 0.0004521146525565256, 0.0, 0.00023830839206867715]
    forearm: [0.004924175090104907, 0.004897684390130922, 0.002411495990615643, 0.0004605574242781044,
      0.000577446961715918, 0.00025714159635466206]
    wrist_1: [0.004965539597009454, 0.006203510942082952, 0.002411495990615649, 0.0007198318003992406,
      0.0008693368853096076, 0.0003768455911296934]
    wrist_2: [0.007833489937739652, 0.0028568963814424417, 0.002411495990615649, 0.0010784242998935168,
      0.0003772333048596997, 0.0003726463332274765]
    wrist_3: [0.007876244600101561, 0.0, 0.0028568963814424447, 0.0011553029658943658, 0.000375636277803233,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.20073427059207266
    orientation_deg: 0.03993257055883198
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 0.6533742969267092
      orientation_deg: 0.2106676190878041
      samples: 5712
    held_out:
      position_mm: 1.0078567204007443
      orientation_deg: 0.24593800845680786
      samples: 1428
  after:
    in_sample:
      position_mm: 0.3475246757966914
      orientation_deg: 0.06913398103798024
      samples: 5712
    held_out:
      position_mm: 0.3465594288552992
      orientation_deg: 0.0687800432217151
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 32.59794148226887
  max_condition: 1000.0
  kinematic_condition_number: 15.83834678830006
  noise_amplification_index: 2.5589564593513265
  singular_values: [1175.094828828445, 1160.872393176336, 728.8433887184694, 687.7258441263133, 639.0709575468879,
    479.2625953567333, 409.77006233604277, 403.2768888503384, 352.0963559592991, 304.1304756123737, 295.9958031910622,
    251.825448627821, 246.7446127254035, 228.0964953539132, 206.3885454801354, 195.18286392373662, 184.74016046983132,
    172.00943731825905, 158.65501265317548, 135.39049352706616, 114.6468504011647, 102.51945629405262,
    101.1891285847, 97.68889780440604, 94.55726041586334, 79.91580389550126, 72.7145909811542, 62.20366906976307,
    51.46558082946269, 41.593012340379545, 36.04812989395723]
  kinematic_singular_values: [641.9224906640259, 582.6979063244695, 447.20809815544453, 356.00847335407457,
    249.9736129935126, 214.34509553316371, 198.1173092103015, 192.22892869417998, 163.40798299506602,
    149.25295343699833, 140.05464680277908, 120.11475631427864, 97.98946017653815, 92.20442354482151,
    78.47235429484945, 71.90975024990442, 48.749173364545754, 40.52963981936677]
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
      dx: 0.9999999999999997
      dy: 0.24999999999999928
      dz: 0.0
      rx: 1.0000000000000009
      ry: 0.0
      rz: 0.45305880028674744
    forearm:
      dx: 1.0000000000000004
      dy: 0.7951464552945993
      dz: 0.24999999999999908
      rx: 1.0000000000000004
      ry: 1.0000000000000004
      rz: 0.34116904482780686
    wrist_1:
      dx: 0.9999999999999999
      dy: 0.7676647032015413
      dz: 0.2500000000000003
      rx: 0.9999999999999996
      ry: 0.9999999999999997
      rz: 0.3236179395133725
    wrist_2:
      dx: 0.9910087538639276
      dy: 0.4999999999999998
      dz: 0.2500000000000003
      rx: 1.0
      ry: 0.3283343030120066
      rz: 0.5021162151966043
    wrist_3:
      dx: 0.9957675696067918
      dy: 0.0
      dz: 0.5000000000000003
      rx: 0.9999999999999999
      ry: 0.5021162151966037
      rz: 0.0
  unidentifiable_directions: ['shoulder rz 32 %, upper_arm ry 32 %, shoulder ry 27 %', 'shoulder dz 36
      %, upper_arm dz 34 %, shoulder dx 26 %', 'shoulder ry 57 %, shoulder rz 19 %, upper_arm ry 16 %',
    'shoulder dx 64 %, shoulder dz 16 %, upper_arm dz 13 %', 'shoulder dy 86 %, shoulder dx 10 %', wrist_3
      dy 95 %, 'forearm dz 35 %, wrist_1 dz 24 %, wrist_2 dz 24 %', 'shoulder rx 74 %, shoulder ry 14
      %', 'upper_arm dy 21 %, forearm rz 17 %, forearm dz 15 %', 'upper_arm rz 29 %, forearm rz 19 %,
      forearm dy 11 %', 'wrist_1 rz 20 %, wrist_1 dy 20 %, forearm rz 17 %', 'wrist_2 dy 28 %, wrist_3
      dz 28 %, upper_arm dy 23 %', 'wrist_3 rz 50 %, wrist_3 ry 24 %, wrist_2 rz 24 %', 'wrist_3 rz 42
      %, wrist_3 ry 16 %, wrist_2 rz 16 %', 'upper_arm ry 36 %, shoulder rz 33 %, wrist_1 rz 12 %', 'wrist_2
      ry 38 %, wrist_1 rz 25 %, wrist_3 ry 10 %', 'wrist_1 dz 50 %, wrist_2 dz 50 %', 'upper_arm dz 44
      %, shoulder dz 40 %, upper_arm ry 5 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 47.59166666666658
  joint_ranges_deg: [306.4690898573116, 198.93305785002994, 220.47387368225168, 237.11467170180475, 114.80848494747654,
    255.56674888183824]
  rotation_deg: 54.70903934549175
  samples: 7140
  fitted: 5712
  held_out: 1428
  tracker_samples: 7201
  outside_window: 61
  robot_time_s: [1000.2546433333333, 1059.74631]
  held_out_from_s: 1047.8479766666667
  notes: ['6 of 7201 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (6 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.04621829526004834
  seed_position_rms_mm: 0.8974942243567654
  iterations_before: 4
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.20073078868035577
    orientation_deg: 0.0399333662341393
