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
    x: -0.00011785909109195284
    y: 0.00012676490017846082
    z: 0.0
    roll: 1.5707405051909076
    pitch: -0.0005918902336250981
    yaw: 1.6520131599816505e-08
  forearm:
    x: -0.6121969255424631
    y: 0.0002099425855412818
    z: -0.00012676490017846367
    roll: -0.0006320360860594363
    pitch: -0.0001949285887073254
    yaw: 0.0007204366835181379
  wrist_1:
    x: -0.570749073584908
    y: 0.0003806056698951039
    z: 0.16377323509982153
    roll: 0.0005423429995725547
    pitch: 7.935555248249732e-05
    yaw: 0.0009382171887455566
  wrist_2:
    x: -0.00018449675818726376
    y: -0.11579103771514675
    z: -0.00012676490017846223
    roll: 1.5659579235091754
    pitch: 0.0009964226942028869
    yaw: 0.0009571313875772493
  wrist_3:
    x: -4.6383280701327535e-06
    y: 0.0922
    z: 9.103771514674509e-05
    roll: 1.5686858557861068
    pitch: 3.141593703057585
    yaw: 3.1405981198466564
  hash: calib_9900702256009201669
time_offset_s: 0.08034949592380765
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [-0.02130609624582029, -2.1390521139380074, 0.5744082957467005, -1.3114461354742382, -0.24839536422157762,
    1.1378936034544809]
  matrix:
  - [0.47874551471362686, -0.5127256879570483, -0.7126816267103823, -0.02130609624582029]
  - [0.7630789596075369, -0.15843694041275969, 0.6265845811356392, -2.1390521139380074]
  - [-0.4341811068504306, -0.8438069120489682, 0.31539920994276444, 0.5744082957467005]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [0.004293567686870952, -0.02586618205567601, 0.056488100864728504, -0.07550499288936145, -0.4633086871965705,
    0.7881295455906443]
  matrix:
  - [0.6105941450218981, -0.6658541597157258, -0.4287342160992535, 0.004293567686870952]
  - [0.6984509320402095, 0.7079470789867377, -0.10477227155268144, -0.02586618205567601]
  - [0.37328418878535374, -0.2354764772613404, 0.8973347998709563, 0.056488100864728504]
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
  registration: [0.0038727712286721933, 0.006232803467281903, 0.004084039686633634, 0.00013318768601983452,
    0.00010878801775060752, 0.00010763631710367689]
  marker: [0.0017150381521452702, 0.0019333831116280437, 0.002135547162259232, 0.0002624571393239078,
    0.0002732007065725204, 0.000240588774471959]
  time_offset_ms: 0.0015861057801883642
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0020596305475147547, 0.000872509800458986, 0.0, 0.0001744538370613314, 0.0, 6.866902344389262e-05]
    forearm: [0.0036628207234503667, 0.0024074692542863595, 0.0008725098004589834, 0.0002031248292547973,
      0.00038337806823358456, 6.747632411985574e-05]
    wrist_1: [0.0028207355957177295, 0.0026135061508937222, 0.0008725098004589835, 0.00038848874245166735,
      0.0004221120982121714, 7.485049539937926e-05]
    wrist_2: [0.0028901992772166806, 0.0017789802839637235, 0.0008725098004589835, 0.00041607569681640554,
      7.564348539204369e-05, 0.00017176703971550836]
    wrist_3: [0.0018586905361345314, 0.0, 0.0017789802839637211, 0.0002659357444215797, 0.00017261287327027344,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.04916814172382982
    orientation_deg: 0.010074290868107372
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 1.5623254833599496
      orientation_deg: 0.3671706099917588
      samples: 2832
    held_out:
      position_mm: 2.104004109609883
      orientation_deg: 0.4605816948967085
      samples: 708
  after:
    in_sample:
      position_mm: 0.0850840001082368
      orientation_deg: 0.01743325978207066
      samples: 2832
    held_out:
      position_mm: 0.08582549018119089
      orientation_deg: 0.01718843727638801
      samples: 708
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 34.026687774506726
  max_condition: 1000.0
  kinematic_condition_number: 18.452540304466723
  noise_amplification_index: 5.7798624109184145
  singular_values: [3359.9354943772623, 3297.2387338530293, 2385.7410911559396, 2173.1008170234304, 1921.5162066188668,
    1356.4302874342688, 1176.3221690493817, 1075.371894476989, 958.4875863446924, 887.0871372750873, 788.8531358195743,
    631.0262804574371, 618.1819519135141, 601.2920708695681, 573.8404642410763, 529.2009590326862, 483.2918435563414,
    416.0211746293417, 362.7523513179855, 331.75294627031354, 309.94130926893666, 304.5708510639231, 270.69864442518906,
    248.52064282303684, 230.71667234552922, 205.27598831558387, 174.06522291355594, 139.54622099706705,
    122.21949138319273, 106.91620021642605, 98.74412451318796]
  kinematic_singular_values: [1968.0214399510078, 1665.5861384801824, 1438.918356726656, 866.7268262857056,
    615.379240277534, 576.8441170172877, 526.721549096811, 450.7750201193397, 440.34717739908666, 381.0197840447015,
    297.0121310573338, 278.30845708759205, 263.2755338946184, 243.86148869324398, 208.91705180772814,
    132.1510449492055, 117.30181108133989, 106.65314409174425]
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
      dy: 0.2500000000000001
      dz: 0.0
      rx: 1.0000000000000016
      ry: 0.0
      rz: 0.4530588002867477
    forearm:
      dx: 0.9999999999999999
      dy: 0.795146455294599
      dz: 0.25000000000000017
      rx: 1.0000000000000016
      ry: 1.0000000000000002
      rz: 0.34116904482780613
    wrist_1:
      dx: 1.0000000000000004
      dy: 0.7676647032015405
      dz: 0.2499999999999997
      rx: 0.9999999999999996
      ry: 1.0000000000000007
      rz: 0.3236179395133726
    wrist_2:
      dx: 0.9910087538639276
      dy: 0.5000000000000006
      dz: 0.2499999999999997
      rx: 0.9999999999999997
      ry: 0.3283343030120067
      rz: 0.5021162151966052
    wrist_3:
      dx: 0.9957675696067924
      dy: 0.0
      dz: 0.4999999999999992
      rx: 0.9999999999999993
      ry: 0.502116215196603
      rz: 0.0
  unidentifiable_directions: ['shoulder dz 48 %, upper_arm dz 46 %', 'shoulder rz 46 %, upper_arm ry 46
      %, shoulder rx 6 %', 'shoulder dx 51 %, shoulder dy 44 %', shoulder rx 92 %, 'shoulder dy 50 %,
      shoulder dx 47 %', 'wrist_3 dy 49 %, upper_arm dy 20 %, forearm dz 10 %', 'shoulder ry 53 %, forearm
      dz 9 %, wrist_2 dz 9 %', 'shoulder ry 18 %, forearm dz 14 %, wrist_1 dz 13 %', 'wrist_3 dz 47 %,
      wrist_2 dy 47 %', 'forearm dz 33 %, wrist_3 dy 22 %, upper_arm dy 16 %', 'upper_arm rz 33 %, wrist_3
      dy 20 %, forearm dy 12 %', 'upper_arm dz 34 %, shoulder dz 32 %, upper_arm dy 7 %', 'wrist_3 ry
      42 %, wrist_2 rz 42 %', 'shoulder rz 29 %, upper_arm ry 27 %, wrist_3 rz 26 %', 'wrist_3 rz 63 %,
      shoulder rz 15 %, upper_arm ry 15 %', 'wrist_1 dz 50 %, wrist_2 dz 50 %', 'forearm rz 52 %, wrist_1
      rz 15 %, wrist_1 dy 11 %', 'wrist_1 rz 43 %, wrist_2 ry 43 %, wrist_3 rz 7 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 23.591666666666697
  joint_ranges_deg: [242.04992328108713, 190.6958435269047, 124.91451349225142, 178.82700115863008, 214.98731564460323,
    257.19053457067423]
  rotation_deg: 50.19224378000316
  samples: 3540
  fitted: 2832
  held_out: 708
  tracker_samples: 3601
  outside_window: 61
  robot_time_s: [1000.2553499999999, 1029.7470166666667]
  held_out_from_s: 1023.8486833333334
  notes: ['10 of 3601 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (10 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.08007193892176376
  seed_position_rms_mm: 2.395951526591946
  iterations_before: 4
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.049166877805849926
    orientation_deg: 0.010074580875362607
