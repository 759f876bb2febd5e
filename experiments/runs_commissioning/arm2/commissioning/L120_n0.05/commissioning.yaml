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
    x: -4.9109191298123704e-05
    y: -5.968035189205576e-05
    z: 0.0
    roll: 1.5706677542395124
    pitch: -3.1642557686223915e-05
    yaw: 2.034182253276308e-09
  forearm:
    x: -0.6122263102295569
    y: 0.000633480959670797
    z: 5.968035189205546e-05
    roll: 0.0002620179689072077
    pitch: 4.1203296410856084e-05
    yaw: 0.0004193382969955854
  wrist_1:
    x: -0.57242475258708
    y: 0.00035359894623372603
    z: 0.16395968035189204
    roll: 0.0027682714822622363
    pitch: 0.0008102464245779789
    yaw: 0.0006228190538564064
  wrist_2:
    x: -8.041922508033277e-05
    y: -0.11569912888237516
    z: 5.968035189205546e-05
    roll: 1.5707232926118497
    pitch: 0.0005691323032085246
    yaw: 0.0006309812824157048
  wrist_3:
    x: -4.723343502848684e-05
    y: 0.0922
    z: -8.711176248400544e-07
    roll: 1.56969405769931
    pitch: 3.1415929696456613
    yaw: 3.141019189580018
  hash: calib_6278155241513129349
time_offset_s: 0.04631075541504835
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [2.0894348511183107, 0.7638965775614361, 0.5034779250798942, 0.14743959965211645, -1.1710272712197372,
    -1.3643576041084922]
  matrix:
  - [-0.22289910217070277, 0.6704951930294855, -0.7076384573889747, 2.0894348511183107]
  - [-0.8011201281903217, 0.2876167221019328, 0.5248648982125421, 0.7638965775614361]
  - [0.5554480447889051, 0.6838953262683494, 0.4730376858649741, 0.5034779250798942]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.003110100791919593, -0.0001642569655305265, 0.04826426383054418, 0.12123942387643837, 0.16650156404546973,
    -0.21522811608927706]
  matrix:
  - [0.9632500348580562, 0.22207766521293304, 0.15109891117915739, -0.003110100791919593]
  - [-0.202039958420293, 0.9697139054905873, -0.13723992385497466, -0.0001642569655305265]
  - [-0.17700063713862954, 0.101668343705233, 0.9789455155118465, 0.04826426383054418]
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
  registration: [0.0016823093450695486, 0.0010012765338542748, 0.0017797106651567388, 4.1014409373489376e-05,
    4.52981575419018e-05, 3.8197399901735465e-05]
  marker: [0.0005206652522119047, 0.0005413417417327972, 0.0005726678129171193, 9.970963837155834e-05,
    9.901009868122601e-05, 0.00010492094702814471]
  time_offset_ms: 0.0006593863542848422
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0006550599609351514, 0.00019555486663309893, 0.0, 4.278456410740157e-05, 0.0, 2.1931865489665942e-05]
    forearm: [0.000754811921053973, 0.0006236503335393296, 0.00019555486663309893, 6.88890825484418e-05,
      7.3029794531266e-05, 2.3650050504329948e-05]
    wrist_1: [0.0006499026785711838, 0.0006343693406361955, 0.00019555486663309904, 0.0001051560964998257,
      0.00010997501738744598, 3.40030105915768e-05]
    wrist_2: [0.0007163990584975413, 0.0003263822527977261, 0.00019555486663309904, 0.00011845648689902318,
      3.456898069300981e-05, 5.756270794062474e-05]
    wrist_3: [0.0006208277586642758, 0.0, 0.00032638225279772596, 0.00010883919430470131, 5.8088399738742084e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.049983899486099825
    orientation_deg: 0.010019982309722604
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 0.6585627385539208
      orientation_deg: 0.21402129424064148
      samples: 11472
    held_out:
      position_mm: 0.7183375789547973
      orientation_deg: 0.21681289416398597
      samples: 2868
  after:
    in_sample:
      position_mm: 0.08655515587834657
      orientation_deg: 0.017351210321564812
      samples: 11472
    held_out:
      position_mm: 0.08731975897511483
      orientation_deg: 0.017266416577114658
      samples: 2868
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 16.94120807547868
  max_condition: 1000.0
  kinematic_condition_number: 9.001678081641705
  noise_amplification_index: 46.17853977040655
  singular_values: [6250.873987764243, 6135.902692474373, 4069.169584268851, 3672.0483038167586, 3429.1306109185734,
    2673.419137667394, 2353.8394908188866, 2256.1160432245347, 2143.1189034088766, 2028.488933229013,
    1940.7560572565324, 1663.9859282363952, 1507.6867185012318, 1471.0192316613643, 1445.1967335037423,
    1265.4427768822925, 1221.1929511128046, 1200.3689899013884, 1076.1344154322612, 1060.9248113437695,
    998.0156082327877, 803.7537707320204, 693.5578097982841, 676.9283601197316, 632.9741227692615, 575.6413795967736,
    543.3972763237854, 491.3267772011923, 481.0775857570011, 412.8182747375364, 368.9745123201683]
  kinematic_singular_values: [3741.8566959166897, 3620.9942442837623, 3067.963963908321, 2385.516396950126,
    1926.860736991497, 1557.3326501091924, 1489.4791865488705, 1316.2547675408023, 1271.4087385233347,
    1180.7081235744472, 1052.0421142840592, 992.5138570279723, 942.749110608407, 682.8986274500985, 618.7186622738831,
    525.7727266324325, 475.0807085529432, 415.6843492934884]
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
      dx: 1.0000000000000016
      dy: 0.2499999999999993
      dz: 0.0
      rx: 1.0000000000000009
      ry: 0.0
      rz: 0.453058800286747
    forearm:
      dx: 1.0000000000000004
      dy: 0.7951464552945999
      dz: 0.24999999999999936
      rx: 1.0000000000000009
      ry: 1.0000000000000013
      rz: 0.341169044827807
    wrist_1:
      dx: 1.000000000000001
      dy: 0.7676647032015413
      dz: 0.2500000000000001
      rx: 0.9999999999999998
      ry: 0.9999999999999998
      rz: 0.32361793951337287
    wrist_2:
      dx: 0.9910087538639271
      dy: 0.5000000000000006
      dz: 0.2500000000000001
      rx: 0.9999999999999997
      ry: 0.3283343030120073
      rz: 0.5021162151966045
    wrist_3:
      dx: 0.9957675696067922
      dy: 0.0
      dz: 0.5000000000000002
      rx: 0.9999999999999999
      ry: 0.5021162151966039
      rz: 0.0
  unidentifiable_directions: ['upper_arm ry 48 %, shoulder rz 47 %', 'shoulder dx 66 %, shoulder dz 15
      %, upper_arm dz 15 %', 'shoulder dz 35 %, upper_arm dz 34 %, shoulder dx 31 %', 'shoulder ry 80
      %, shoulder rx 18 %', shoulder dy 92 %, 'forearm dz 32 %, wrist_3 dy 29 %, shoulder dz 6 %', 'upper_arm
      dy 34 %, wrist_1 dz 18 %, wrist_2 dz 18 %', 'shoulder rx 60 %, shoulder ry 15 %, wrist_3 dy 8 %',
    'wrist_3 dy 56 %, upper_arm dy 10 %, forearm dz 9 %', 'forearm rz 48 %, wrist_2 ry 18 %, wrist_1 dy
      18 %', 'upper_arm rz 46 %, forearm dy 17 %, forearm rz 14 %', 'wrist_3 rz 75 %, wrist_1 rz 13 %,
      wrist_2 ry 9 %', 'wrist_3 dz 47 %, wrist_2 dy 47 %', 'shoulder rz 37 %, upper_arm ry 32 %, wrist_2
      ry 9 %', 'wrist_1 rz 34 %, wrist_3 rz 19 %, wrist_2 ry 18 %', 'wrist_2 dz 50 %, wrist_1 dz 50 %',
    'wrist_3 ry 41 %, wrist_2 rz 41 %', 'upper_arm dz 26 %, shoulder dz 24 %, upper_arm dy 21 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 95.59166666666658
  joint_ranges_deg: [317.96884491293093, 234.22054617691512, 241.27463824406496, 254.37421198674173, 250.00825608959184,
    285.6787051694465]
  rotation_deg: 55.992448016757116
  samples: 14340
  fitted: 11472
  held_out: 2868
  tracker_samples: 14401
  outside_window: 61
  robot_time_s: [1000.2546433333333, 1119.74631]
  held_out_from_s: 1095.8479766666667
  notes: ['6 of 14401 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (6 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.046219194150175454
  seed_position_rms_mm: 0.8601446484629726
  iterations_before: 3
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.04998318518996938
    orientation_deg: 0.010020146016099659
