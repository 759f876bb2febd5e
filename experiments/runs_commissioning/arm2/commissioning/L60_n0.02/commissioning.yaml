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
    x: -4.8804366243512496e-05
    y: -5.974020755796678e-05
    z: 0.0
    roll: 1.5706688639833097
    pitch: -3.0773380277106e-05
    yaw: 1.9612307888862942e-09
  forearm:
    x: -0.612227501843371
    y: 0.0006332916802413572
    z: 5.9740207557967396e-05
    roll: 0.00026153506180966315
    pitch: 4.0643274291542845e-05
    yaw: 0.0004183531974314672
  wrist_1:
    x: -0.5724244586721693
    y: 0.00035211812869795687
    z: 0.16395974020755796
    roll: 0.002765588510474571
    pitch: 0.0008025023728475497
    yaw: 0.0006209747703562077
  wrist_2:
    x: -8.197419400514012e-05
    y: -0.11569978931716988
    z: 5.9740207557966786e-05
    roll: 1.5707175938617963
    pitch: 0.0005714666941446467
    yaw: 0.0006293269906145791
  wrist_3:
    x: -4.8200874660364196e-05
    y: 0.0922
    z: -2.1068283011174665e-07
    roll: 1.5696977552488474
    pitch: 3.141592969915747
    yaw: 3.1410167677235004
  hash: calib_17541299103787645334
time_offset_s: 0.04630994901404853
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [2.0894340207895965, 0.7638981956523617, 0.5034796366569783, 0.14744051342126335, -1.1710278174311721,
    -1.3643574399107656]
  matrix:
  - [-0.22289929783755272, 0.6704944978302965, -0.7076390544640849, 2.0894340207895965]
  - [-0.8011202907928597, 0.2876168588458693, 0.5248645750930409, 0.7638981956523617]
  - [0.5554477317475413, 0.6838959503366964, 0.47303715119383327, 0.5034796366569783]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.003109173586879474, -0.00016410277361682512, 0.048261599086914034, 0.121240490450973, 0.1665011673192621,
    -0.21523230096690388]
  matrix:
  - [0.9632492122690071, 0.22208178257375844, 0.1510981036016005, -0.003109173586879474]
  - [-0.20204395047292864, 0.9697128879351803, -0.1372412366954808, -0.00016410277361682512]
  - [-0.1770005568929966, 0.10166905537711012, 0.9789454561099381, 0.048261599086914034]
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
  registration: [0.0012847406638899195, 0.001105803080499835, 0.0012265769871682192, 3.017172341589337e-05,
    3.612270191166908e-05, 3.737947870409829e-05]
  marker: [0.0004093019943544869, 0.0003539907572872465, 0.0007494297210852485, 6.51240831698473e-05,
    5.8200402497329986e-05, 0.0001047953909204867]
  time_offset_ms: 0.0003482651381061445
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0007542480459187762, 0.00024037233191031996, 0.0, 4.51161920366021e-05, 0.0, 2.3846319628221614e-05]
    forearm: [0.000490328081954528, 0.0004887930781970369, 0.00024037233191031966, 4.608990909461595e-05,
      5.779986732392702e-05, 2.580625744224631e-05]
    wrist_1: [0.0004947521591781207, 0.0006201409218441455, 0.00024037233191032047, 7.2312187824356e-05,
      8.726133378717135e-05, 3.785446079124973e-05]
    wrist_2: [0.0007811665480317915, 0.00028477611205488765, 0.00024037233191032047, 0.00010835638507652858,
      3.790383765744886e-05, 3.7428736127561964e-05]
    wrist_3: [0.0007848836890439703, 0.0, 0.00028477611205488765, 0.00011614433456063408, 3.7733886554301806e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.019983027885970252
    orientation_deg: 0.004017265125323707
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 0.5533370716775168
      orientation_deg: 0.19902257064801987
      samples: 5712
    held_out:
      position_mm: 0.9434678779586319
      orientation_deg: 0.23528637585088574
      samples: 1428
  after:
    in_sample:
      position_mm: 0.03459596244838877
      orientation_deg: 0.00695495971797713
      samples: 5712
    held_out:
      position_mm: 0.03477972969903679
      orientation_deg: 0.0069688939912321045
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 32.8469694160876
  max_condition: 1000.0
  kinematic_condition_number: 15.98417759973471
  noise_amplification_index: 25.235014721713593
  singular_values: [11803.388268938637, 11660.76149823028, 7321.335995810799, 6907.882898748571, 6419.239291292554,
    4814.369734874858, 4115.988381476302, 4049.2178145674084, 3535.4939025451185, 3052.3064033667933,
    2969.7041166041777, 2528.1050148961044, 2473.5817595240032, 2282.651827453428, 2063.254435169021,
    1949.00154479755, 1843.434940681022, 1722.8184559563883, 1585.9620710472707, 1351.5080013508334, 1146.5966386576388,
    1021.3541144708254, 1011.4389732857318, 973.9654831017219, 945.1665871368326, 796.2693757954863, 726.6049013215502,
    621.619834307332, 515.0148419941003, 413.7525685528102, 359.34481867778163]
  kinematic_singular_values: [6447.393174186905, 5849.7502429705155, 4491.405519493285, 3575.1684062235495,
    2507.1998421588564, 2151.5488540152064, 1981.8109802516417, 1914.435513851184, 1634.9600253726185,
    1487.9766751604948, 1404.365044428896, 1202.8815909267905, 978.9300077873427, 922.4216668428925, 784.0045750618286,
    716.6836847887495, 485.3974052086382, 403.3609570437901]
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
      dy: 0.25000000000000006
      dz: 0.0
      rx: 0.9999999999999992
      ry: 0.0
      rz: 0.45305880028674794
    forearm:
      dx: 0.9999999999999989
      dy: 0.7951464552945992
      dz: 0.24999999999999992
      rx: 1.0000000000000007
      ry: 0.9999999999999991
      rz: 0.3411690448278068
    wrist_1:
      dx: 1.0
      dy: 0.7676647032015413
      dz: 0.2500000000000005
      rx: 1.000000000000001
      ry: 0.9999999999999994
      rz: 0.3236179395133726
    wrist_2:
      dx: 0.9910087538639264
      dy: 0.5000000000000008
      dz: 0.2500000000000005
      rx: 0.9999999999999988
      ry: 0.3283343030120062
      rz: 0.5021162151966045
    wrist_3:
      dx: 0.9957675696067914
      dy: 0.0
      dz: 0.5000000000000003
      rx: 1.0000000000000009
      ry: 0.5021162151966037
      rz: 0.0
  unidentifiable_directions: ['upper_arm ry 37 %, shoulder rz 37 %, shoulder ry 17 %', 'shoulder ry 42
      %, upper_arm dz 16 %, shoulder dz 16 %', 'shoulder ry 27 %, shoulder dz 24 %, upper_arm dz 24 %',
    'shoulder dy 70 %, shoulder dx 29 %', 'shoulder dx 55 %, shoulder dy 24 %, upper_arm dz 11 %', 'upper_arm
      dy 21 %, wrist_3 dy 19 %, shoulder rx 13 %', 'shoulder rx 69 %, shoulder ry 11 %', 'wrist_3 dy 29
      %, forearm dz 27 %, wrist_1 dz 8 %', 'upper_arm rz 42 %, forearm dy 16 %, wrist_1 dy 16 %', 'wrist_3
      dy 43 %, wrist_3 dz 17 %, wrist_2 dy 17 %', 'forearm rz 58 %, upper_arm rz 10 %, wrist_2 ry 7 %',
    'wrist_2 ry 24 %, wrist_1 rz 23 %, shoulder rz 11 %', 'wrist_3 dz 24 %, wrist_2 dy 24 %, upper_arm
      dy 12 %', wrist_3 rz 95 %, 'shoulder rz 23 %, upper_arm ry 22 %, wrist_3 ry 18 %', 'wrist_2 rz 18
      %, wrist_3 ry 18 %, upper_arm dy 15 %', 'wrist_2 dz 50 %, wrist_1 dz 50 %', 'shoulder dz 35 %, upper_arm
      dz 34 %, wrist_1 rz 7 %']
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
  seed_time_offset_s: 0.04620598634538147
  seed_position_rms_mm: 0.8471037634262385
  iterations_before: 4
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.019981940452219477
    orientation_deg: 0.004017514413965471
