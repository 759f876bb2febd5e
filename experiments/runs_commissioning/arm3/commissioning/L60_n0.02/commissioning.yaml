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
    x: -0.00011952892514777035
    y: 0.0001247396901245602
    z: 0.0
    roll: 1.570740694693193
    pitch: -0.0005906164239356813
    yaw: 1.642861696389878e-08
  forearm:
    x: -0.6121930940953175
    y: 0.00021227664277203431
    z: -0.00012473969012456292
    roll: -0.0006312533004132635
    pitch: -0.00020808021559036641
    yaw: 0.0007205953914288986
  wrist_1:
    x: -0.5707505086321308
    y: 0.0003763849054839135
    z: 0.16377526030987544
    roll: 0.0005372375730407371
    pitch: 8.445573501904051e-05
    yaw: 0.0009359574464226149
  wrist_2:
    x: -0.000183539192372366
    y: -0.11579090957358383
    z: -0.0001247396901245624
    roll: 1.5659550485193627
    pitch: 0.0010003910905067718
    yaw: 0.0009547486490672631
  wrist_3:
    x: -2.2893540036137518e-06
    y: 0.0922
    z: 9.090957358383083e-05
    roll: 1.568685895925083
    pitch: 3.141593707001237
    yaw: 3.1405943636379585
  hash: calib_16008871245624059618
time_offset_s: 0.08035002269925924
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [-0.02131179372811333, -2.1390514928242816, 0.5744124799158573, -1.3114465582668844, -0.24839135160232556,
    1.1378931735632736]
  matrix:
  - [0.4787465712570377, -0.5127276641047714, -0.7126794952650838, -0.02131179372811333]
  - [0.7630770132305504, -0.15843718037903803, 0.6265868908241558, -2.1390514928242816]
  - [-0.4341833626346967, -0.8438056662142085, 0.31539943765964906, 0.5744124799158573]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [0.004292660472018964, -0.025865417054118923, 0.05648633842723214, -0.07549758223325657, -0.4633126969355474,
    0.7881320923694819]
  matrix:
  - [0.610590761212017, -0.6658570342939893, -0.42873457080546024, 0.004292660472018964]
  - [0.6984508711842198, 0.7079458932169477, -0.10478068915245159, -0.025865417054118923]
  - [0.373289837612188, -0.23547191373595083, 0.8973336475230349, 0.05648633842723214]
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
  registration: [0.0006693111466457814, 0.0011589559696871762, 0.0007990151365377057, 2.661526559368346e-05,
    2.4172577743428932e-05, 2.3926109162777695e-05]
  marker: [0.00036457911243620674, 0.0004125479984924658, 0.0004334767693752722, 6.166189814149109e-05,
    6.137406031478177e-05, 6.559210702616884e-05]
  time_offset_ms: 0.000367871226974451
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0005764679010605962, 0.00011393127358287314, 0.0, 4.613455591558811e-05, 0.0, 1.561746043936215e-05]
    forearm: [0.0005100895226967952, 0.0004888692766353032, 0.00011393127358287298, 3.8197632570084394e-05,
      5.217866354567917e-05, 1.4949733379362646e-05]
    wrist_1: [0.00039101216064794996, 0.0003710772638252224, 0.00011393127358287306, 6.687969272097225e-05,
      6.464114508711723e-05, 2.0172624435207205e-05]
    wrist_2: [0.0005395446117624703, 0.0002297321363351934, 0.00011393127358287306, 8.1179802833748e-05,
      2.0441733439948074e-05, 3.573220024099048e-05]
    wrist_3: [0.00041913987113056207, 0.0, 0.00022973213633519323, 7.051470632821812e-05, 3.6111426664587965e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.019947196943434123
    orientation_deg: 0.004029039843237154
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 1.7808545840114491
      orientation_deg: 0.37041746462332875
      samples: 5712
    held_out:
      position_mm: 1.9060490000458508
      orientation_deg: 0.32825700241684685
      samples: 1428
  after:
    in_sample:
      position_mm: 0.03453392950975986
      orientation_deg: 0.006975344902366428
      samples: 5712
    held_out:
      position_mm: 0.03459351371766313
      orientation_deg: 0.006976939051365367
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 19.20335491057872
  max_condition: 1000.0
  kinematic_condition_number: 11.166699560289914
  noise_amplification_index: 50.729584629147844
  singular_values: [10655.084654482049, 10310.657921517675, 7966.704070719446, 6787.455067727142, 6304.5618143372385,
    4641.0216476480755, 3904.4038187910724, 3831.14843027403, 3397.8851120622094, 3264.472713937404, 3098.7821854388903,
    2901.5922248692054, 2688.20843264229, 2523.076942592288, 2274.4946144210658, 2171.1106134008187, 2030.8037288328367,
    1938.5946281138708, 1753.3577021548538, 1648.8795734535195, 1531.8640142765073, 1296.3884396140859,
    1085.6777668446614, 976.5521289567632, 965.535648212368, 896.2460733458596, 883.7022976571151, 833.0354554966401,
    761.1744471424221, 603.2751128425931, 554.8553731417206]
  kinematic_singular_values: [6325.734639467096, 5789.7354527091975, 5023.127807929074, 4069.432256621284,
    2970.3867585824996, 2704.8700060166934, 2406.921805505738, 2281.126775205742, 1866.2379471275576,
    1711.6806476044333, 1626.6246527999654, 1451.519407387655, 1374.2201403425522, 1130.8616613243908,
    1002.9210733174459, 863.5706719799184, 708.4668057499935, 566.4820303719952]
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
      dx: 0.9999999999999991
      dy: 0.25000000000000006
      dz: 0.0
      rx: 0.9999999999999992
      ry: 0.0
      rz: 0.45305880028674744
    forearm:
      dx: 0.9999999999999987
      dy: 0.7951464552945992
      dz: 0.2500000000000001
      rx: 1.0000000000000002
      ry: 1.0000000000000002
      rz: 0.3411690448278065
    wrist_1:
      dx: 0.9999999999999999
      dy: 0.76766470320154
      dz: 0.25000000000000017
      rx: 0.9999999999999999
      ry: 0.9999999999999994
      rz: 0.32361793951337275
    wrist_2:
      dx: 0.9910087538639261
      dy: 0.5000000000000007
      dz: 0.25000000000000017
      rx: 1.0000000000000004
      ry: 0.32833430301200656
      rz: 0.5021162151966049
    wrist_3:
      dx: 0.9957675696067911
      dy: 0.0
      dz: 0.5000000000000004
      rx: 0.9999999999999992
      ry: 0.5021162151966041
      rz: 0.0
  unidentifiable_directions: ['shoulder dz 49 %, upper_arm dz 49 %', 'shoulder rx 57 %, shoulder rz 21
      %, upper_arm ry 20 %', 'shoulder dx 75 %, shoulder dy 24 %', 'shoulder rx 42 %, shoulder rz 29 %,
      upper_arm ry 26 %', 'upper_arm dy 24 %, wrist_1 dz 19 %, wrist_2 dz 19 %', 'shoulder dy 75 %, shoulder
      dx 25 %', 'wrist_1 dy 18 %, upper_arm rz 18 %, wrist_1 rz 17 %', 'shoulder ry 58 %, upper_arm dy
      9 %', 'forearm rz 40 %, upper_arm rz 23 %, forearm dy 8 %', 'forearm dz 16 %, upper_arm rz 10 %,
      upper_arm ry 9 %', wrist_3 rz 99 %, wrist_3 dy 97 %, 'wrist_3 ry 17 %, wrist_2 rz 17 %, forearm
      dz 13 %', 'wrist_3 ry 30 %, wrist_2 rz 30 %, wrist_2 ry 8 %', 'wrist_3 dz 26 %, wrist_2 dy 26 %,
      upper_arm ry 21 %', 'wrist_2 dz 50 %, wrist_1 dz 50 %', 'shoulder dz 24 %, upper_arm dz 24 %, forearm
      dz 19 %', 'wrist_2 ry 37 %, wrist_1 rz 32 %, shoulder dz 8 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 47.5916666666667
  joint_ranges_deg: [268.6303011771453, 190.69584303417227, 240.2240194590805, 192.0497172958764, 214.9873148542151,
    308.34780220292254]
  rotation_deg: 49.53919450036435
  samples: 7140
  fitted: 5712
  held_out: 1428
  tracker_samples: 7201
  outside_window: 61
  robot_time_s: [1000.2553499999999, 1059.7470166666667]
  held_out_from_s: 1047.8486833333334
  notes: ['10 of 7201 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (10 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.0804561318734144
  seed_position_rms_mm: 2.375158185848012
  iterations_before: 4
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.01994675200598574
    orientation_deg: 0.004029141984543733
