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
    x: -0.00010857896521549373
    y: 0.00011793584242770447
    z: 0.0
    roll: 1.570582243543751
    pitch: 0.0001286234908617206
    yaw: -1.3768067620254675e-08
  forearm:
    x: -0.6121302300387065
    y: -1.610434190153786e-05
    z: -0.00011793584242770434
    roll: 0.0006779619951134161
    pitch: -0.00036124913283742786
    yaw: -0.00013860180613268802
  wrist_1:
    x: -0.5722297208460085
    y: -0.00013226819982341484
    z: 0.1637820641575723
    roll: 0.0009190112848788883
    pitch: 0.00028733436297369487
    yaw: -0.00021404440792551554
  wrist_2:
    x: -0.0008286213348679456
    y: -0.11563473199678252
    z: -0.00011793584242770422
    roll: 1.570519236575167
    pitch: -0.00021159356318550061
    yaw: -0.00011827563667952674
  wrist_3:
    x: 0.0006990812814062566
    y: 0.0922
    z: -6.526800321748159e-05
    roll: 1.5708355074168099
    pitch: 3.141592658997355
    yaw: 3.141868686059544
  hash: calib_2521529451530385538
time_offset_s: 0.055868448969752925
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [0.8289837240799309, 1.2566298901394028, 0.4676183793615136, -1.4015458253194053, 1.7092555525117867,
    -1.4225057547654176]
  matrix:
  - [-0.3392699373717942, -0.3831870263402463, 0.8591062870450075, 0.8289837240799309]
  - [-0.9144085147560005, -0.08002603204376578, -0.3968033547452144, 1.2566298901394028]
  - [0.22080076480271693, -0.9201975532676934, -0.3232390527499514, 0.4676183793615136]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.062371875904457016, -0.02045788830940713, -0.009892480624276714, -0.6353259641910224, -0.10387136253451769,
    -0.19682658149475152]
  matrix:
  - [0.9761562319011247, 0.21406254780888706, -0.03600328521350412, -0.062371875904457016]
  - [-0.15052516627722734, 0.787037980403767, 0.5982586327995375, -0.02045788830940713]
  - [0.15640072006806754, -0.5785744922026261, 0.8004938299166726, -0.009892480624276714]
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
  registration: [0.002285407972687579, 0.003905360983043688, 0.005188435654712109, 0.0001149691447160487,
    0.0002288809856570076, 0.00011220292863719228]
  marker: [0.001668212200868256, 0.0018400843713056753, 0.0028150079247194477, 0.00026403622920741275,
    0.00027415220207008327, 0.0002676534351768974]
  time_offset_ms: 0.001594308476013313
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0023623211827684945, 0.0009895846547304343, 0.0, 0.00012378678015199823, 0.0, 8.364994344546297e-05]
    forearm: [0.003986381200470514, 0.003243821848670488, 0.0009895846547304343, 0.0004903858540914034,
      0.0002939412674064383, 7.82499428551773e-05]
    wrist_1: [0.002463970439940502, 0.0023475901080651776, 0.0009895846547304343, 0.0003428943249606916,
      0.0003971263190029273, 9.038304939249313e-05]
    wrist_2: [0.0032216740013942357, 0.001067004384894522, 0.0009895846547304343, 0.00032541885683744025,
      9.896543367044543e-05, 0.00014502953282892047]
    wrist_3: [0.0020647495520799562, 0.0, 0.0010670043848945224, 0.00027109197207907435, 0.0001453990189761321,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.04951993569682545
    orientation_deg: 0.010015103246338876
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 0.8519055274086603
      orientation_deg: 0.07224522246065052
      samples: 2832
    held_out:
      position_mm: 1.7347234727465568
      orientation_deg: 0.07892157750367847
      samples: 708
  after:
    in_sample:
      position_mm: 0.08569276906689628
      orientation_deg: 0.01733083735654824
      samples: 2832
    held_out:
      position_mm: 0.08711036571515618
      orientation_deg: 0.016876066301546172
      samples: 708
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 34.878200923487036
  max_condition: 1000.0
  kinematic_condition_number: 18.107552207494372
  noise_amplification_index: 4.885594819111956
  singular_values: [2858.262126703354, 2730.4393142845142, 2081.4950655058146, 1706.3645298884805, 1494.427059840071,
    1344.538841153214, 1228.4122634889754, 1008.6104822381445, 964.584584913451, 823.5614440852487, 768.8267940907381,
    725.8069631739235, 692.3190573177307, 633.2610375396413, 583.2002502139366, 542.2106536261673, 493.5028664436603,
    444.89477247074876, 375.92406835133585, 341.8035721846258, 304.4439102852002, 288.9525967432025, 262.94317683302353,
    244.0366151589582, 214.97540166859923, 201.75874823904664, 183.36100694590309, 154.35502077747884,
    142.80522346351268, 121.21216440249839, 81.9498153867964]
  kinematic_singular_values: [1601.9056696774894, 1364.8993290693763, 1166.153408954528, 835.5346229911827,
    773.982582903658, 668.6320780891313, 550.6245144644969, 423.1112810314838, 409.15290967599293, 373.587884364943,
    347.41658260459195, 274.7380942679266, 239.64185830041694, 202.53067203944914, 195.10459352080835,
    170.81187929081668, 143.14443570152736, 88.46616325173378]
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
      dx: 0.9999999999999993
      dy: 0.2500000000000006
      dz: 0.0
      rx: 1.0000000000000009
      ry: 0.0
      rz: 0.45305880028674705
    forearm:
      dx: 1.0
      dy: 0.7951464552945987
      dz: 0.2500000000000006
      rx: 1.0000000000000009
      ry: 1.0000000000000007
      rz: 0.34116904482780563
    wrist_1:
      dx: 0.9999999999999991
      dy: 0.7676647032015407
      dz: 0.2500000000000003
      rx: 0.9999999999999987
      ry: 0.9999999999999997
      rz: 0.32361793951337275
    wrist_2:
      dx: 0.9910087538639268
      dy: 0.5000000000000013
      dz: 0.2500000000000003
      rx: 0.9999999999999994
      ry: 0.3283343030120061
      rz: 0.5021162151966035
    wrist_3:
      dx: 0.9957675696067914
      dy: 0.0
      dz: 0.5000000000000006
      rx: 1.0000000000000004
      ry: 0.5021162151966043
      rz: 0.0
  unidentifiable_directions: ['shoulder dz 42 %, upper_arm dz 41 %, shoulder dx 9 %', 'shoulder rx 54
      %, shoulder rz 17 %, upper_arm ry 16 %', 'shoulder rz 33 %, upper_arm ry 32 %, shoulder rx 18 %',
    'shoulder dx 85 %, shoulder dz 6 %, upper_arm dz 6 %', 'forearm dz 27 %, wrist_2 dz 25 %, wrist_1
      dz 25 %', 'shoulder dy 90 %, shoulder dx 5 %', 'shoulder ry 64 %, shoulder rx 25 %, upper_arm ry
      7 %', 'wrist_3 dy 79 %, forearm rz 6 %', 'forearm rz 36 %, upper_arm rz 33 %, wrist_3 dy 14 %',
    'upper_arm dz 22 %, wrist_3 dz 21 %, wrist_2 dy 21 %', 'wrist_3 dz 27 %, wrist_2 dy 27 %, upper_arm
      dz 19 %', wrist_3 rz 95 %, 'wrist_2 ry 23 %, forearm rz 17 %, wrist_1 dy 16 %', 'wrist_2 rz 28 %,
      wrist_3 ry 28 %, upper_arm dy 14 %', 'shoulder rz 22 %, upper_arm ry 20 %, upper_arm dy 16 %', 'wrist_1
      dz 50 %, wrist_2 dz 50 %', 'wrist_1 rz 55 %, wrist_2 ry 32 %', 'shoulder rz 20 %, upper_arm ry 18
      %, upper_arm dy 14 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 23.591666666666583
  joint_ranges_deg: [237.7128687032875, 169.59994842229636, 129.587451533766, 129.62774211853298, 185.40939783829484,
    272.6781068112112]
  rotation_deg: 52.34454034253187
  samples: 3540
  fitted: 2832
  held_out: 708
  tracker_samples: 3601
  outside_window: 61
  robot_time_s: [1000.2558700000001, 1029.7475366666665]
  held_out_from_s: 1023.8492033333332
  notes: ['7 of 3601 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (7 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.055900210395588824
  seed_position_rms_mm: 0.9437025655830559
  iterations_before: 3
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.04951874401919229
    orientation_deg: 0.010015375528171002
