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
    x: -4.8824235136827766e-05
    y: -6.01598169351077e-05
    z: 0.0
    roll: 1.5706698452389916
    pitch: -3.0716591117466264e-05
    yaw: 1.942541121062468e-09
  forearm:
    x: -0.6122263384613049
    y: 0.0006343260019788379
    z: 6.015981693510886e-05
    roll: 0.0002642037171822142
    pitch: 4.001141797318665e-05
    yaw: 0.0004189293839098131
  wrist_1:
    x: -0.5724266560288056
    y: 0.0003534122002819247
    z: 0.1639601598169351
    roll: 0.0027628522822423143
    pitch: 0.0008044358634334113
    yaw: 0.0006222931561980824
  wrist_2:
    x: -8.111943428871188e-05
    y: -0.11569947778312838
    z: 6.0159816935108555e-05
    roll: 1.5707248190958407
    pitch: 0.0005705839663295803
    yaw: 0.0006305470037548879
  wrist_3:
    x: -5.056575640288e-05
    y: 0.0922
    z: -5.222168716157444e-07
    roll: 1.5696977970009327
    pitch: 3.141592969539861
    yaw: 3.141017430179126
  hash: calib_4137515917330563865
time_offset_s: 0.04630996422411108
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [2.089435970737028, 0.7638919756267979, 0.5034781121651951, 0.1474375639938935, -1.1710297127841518,
    -1.3643585374858371]
  matrix:
  - [-0.22290140167781464, 0.6704952683475963, -0.7076376616980972, 2.089435970737028]
  - [-0.8011185840094246, 0.28761646751472564, 0.5248673946522925, 0.7638919756267979]
  - [0.5554493491622797, 0.6838953594942985, 0.4730361062089912, 0.5034781121651951]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.003109475228919421, -0.00016423997528222753, 0.04826160392599835, 0.12123754366564364, 0.16649776726049564,
    -0.2152263744371588]
  matrix:
  - [0.9632510268720039, 0.22207565525361672, 0.15109554121054405, -0.003109475228919421]
  - [-0.20203871199911888, 0.9697144976078138, -0.1372375749675107, -0.00016423997528222753]
  - [-0.17699666122209062, 0.10166708647788948, 0.9789463649471963, 0.04826160392599835]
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
  registration: [0.0032054425502402364, 0.002759568533334942, 0.003060987654120888, 7.527549876820332e-05,
    9.011321658360754e-05, 9.327353543958994e-05]
  marker: [0.0010226946325302463, 0.000884213550700387, 0.0018712493824066532, 0.00016170150177545307,
    0.00014448214315354338, 0.0002603095065778812]
  time_offset_ms: 0.000869176065598446
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.001883400886621997, 0.0006001938070685889, 0.0, 0.00011257022799653913, 0.0, 5.939203825941395e-05]
    forearm: [0.0012251276134523938, 0.0012194988503259525, 0.00060019380706859, 0.00011478623536599047,
      0.00014393007803160967, 6.415135431003189e-05]
    wrist_1: [0.0012356897389414695, 0.0015455384949492237, 0.0006001938070685891, 0.00017964591205703803,
      0.00021689671369611705, 9.404578705525955e-05]
    wrist_2: [0.0019499669319573522, 0.0007110544038403579, 0.0006001938070685891, 0.0002691575117641074,
      9.415164622818075e-05, 9.299479865862906e-05]
    wrist_3: [0.0019601298832841226, 0.0, 0.0007110544038403578, 0.00028839900403728597, 9.37452318475667e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.04993767241410087
    orientation_deg: 0.009970875169677209
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 0.558545479859644
      orientation_deg: 0.19945726419284465
      samples: 5712
    held_out:
      position_mm: 0.9482181087367708
      orientation_deg: 0.23625903664157127
      samples: 1428
  after:
    in_sample:
      position_mm: 0.0864554585749801
      orientation_deg: 0.017262250424640156
      samples: 5712
    held_out:
      position_mm: 0.08895823053855287
      orientation_deg: 0.01740099844113041
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 32.684642371465436
  max_condition: 1000.0
  kinematic_condition_number: 15.88914208415093
  noise_amplification_index: 10.220029776515734
  singular_values: [4723.39682083801, 4666.261132044106, 2929.703477674516, 2764.3630469649493, 2568.8070661136358,
    1926.490499197938, 1647.106856643641, 1620.7916165412128, 1415.1185135880728, 1222.1147412402574,
    1189.2968819594264, 1012.0396541843418, 991.1177315140153, 915.6445307904244, 828.2237242290438, 782.9404951542742,
    740.852593652999, 690.7284164997642, 636.6681209341261, 543.0330584644574, 460.1305146058251, 410.8312336439866,
    406.0972239910832, 391.6549077569645, 379.4477905680923, 320.32469515506324, 291.750519129869, 249.588263141211,
    206.59936813903897, 166.62063145122002, 144.51425740431725]
  kinematic_singular_values: [2580.1981431840018, 2341.7524325510494, 1797.5209804436945, 1430.8942547783895,
    1004.266140604126, 861.3691939021829, 795.1967703007201, 770.3833336787068, 655.9270401247923, 598.3695242494033,
    562.6231472012279, 482.3040586859526, 393.11866339054404, 370.11005752407226, 314.83596520848636,
    288.2619442863784, 195.35214538466658, 162.38750522331176]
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
      dx: 1.0000000000000013
      dy: 0.25000000000000017
      dz: 0.0
      rx: 0.9999999999999996
      ry: 0.0
      rz: 0.45305880028674644
    forearm:
      dx: 1.0000000000000009
      dy: 0.7951464552945993
      dz: 0.2500000000000004
      rx: 0.999999999999999
      ry: 0.9999999999999996
      rz: 0.3411690448278057
    wrist_1:
      dx: 0.9999999999999999
      dy: 0.767664703201541
      dz: 0.25
      rx: 1.0000000000000002
      ry: 0.9999999999999997
      rz: 0.32361793951337303
    wrist_2:
      dx: 0.9910087538639278
      dy: 0.4999999999999996
      dz: 0.25
      rx: 0.9999999999999994
      ry: 0.32833430301200583
      rz: 0.5021162151966033
    wrist_3:
      dx: 0.9957675696067934
      dy: 0.0
      dz: 0.5
      rx: 0.9999999999999993
      ry: 0.5021162151966041
      rz: 0.0
  unidentifiable_directions: ['shoulder rz 48 %, upper_arm ry 47 %', 'shoulder ry 86 %, shoulder rx 9
      %', 'shoulder dz 46 %, upper_arm dz 45 %', 'shoulder dy 51 %, shoulder dx 41 %', 'shoulder dx 54
      %, shoulder dy 45 %', 'wrist_3 dy 34 %, shoulder dz 22 %, upper_arm dz 20 %', 'upper_arm dy 29 %,
      wrist_2 dz 21 %, wrist_1 dz 21 %', 'wrist_3 dy 57 %, upper_arm dz 20 %, shoulder dz 16 %', 'wrist_1
      dy 21 %, wrist_2 ry 18 %, upper_arm rz 17 %', 'shoulder rx 82 %, shoulder ry 10 %', 'forearm rz
      46 %, upper_arm rz 30 %, forearm dy 11 %', 'forearm dz 46 %, upper_arm dy 36 %, wrist_2 ry 7 %',
    'wrist_2 dy 20 %, wrist_3 dz 20 %, wrist_2 ry 15 %', 'wrist_3 rz 43 %, wrist_2 rz 22 %, wrist_3 ry
      22 %', 'wrist_1 rz 31 %, wrist_2 ry 22 %, wrist_2 dy 14 %', 'wrist_3 rz 57 %, wrist_2 rz 17 %, wrist_3
      ry 17 %', 'wrist_1 dz 50 %, wrist_2 dz 50 %', 'shoulder rz 45 %, upper_arm ry 45 %']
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
  seed_time_offset_s: 0.046206929743071154
  seed_position_rms_mm: 0.8536312000386861
  iterations_before: 4
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.04993642713310486
    orientation_deg: 0.009971159730588968
