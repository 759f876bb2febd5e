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
    x: -0.00011450260965588594
    y: 0.00011789305421186146
    z: 0.0
    roll: 1.570584756439577
    pitch: 0.00012975891629317003
    yaw: -1.3726570083481178e-08
  forearm:
    x: -0.6121279792147254
    y: -8.300870603512002e-06
    z: -0.00011789305421186218
    roll: 0.0006818906074336803
    pitch: -0.00035788870604246885
    yaw: -0.00013496107101196327
  wrist_1:
    x: -0.5722325262288251
    y: -0.00013853984381144522
    z: 0.16378210694578813
    roll: 0.0009129566756362036
    pitch: 0.0002910012779536224
    yaw: -0.00021399256674198462
  wrist_2:
    x: -0.0008358360343839918
    y: -0.11563376862222623
    z: -0.0001178930542118626
    roll: 1.5705266297486669
    pitch: -0.0002146128155266024
    yaw: -0.00011739023381530635
  wrist_3:
    x: 0.0007010509296834308
    y: 0.0922
    z: -6.623137777377659e-05
    roll: 1.5708285497888526
    pitch: 3.141592658088669
    yaw: 3.1418718874700735
  hash: calib_10257625771938365681
time_offset_s: 0.055870175876095704
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [0.8289809925227166, 1.2566279933128874, 0.46762373633349724, -1.401537653454917, 1.7092564443191511,
    -1.4225087915541443]
  matrix:
  - [-0.339274527780945, -0.3831824834400049, 0.8591065004897632, 0.8289809925227166]
  - [-0.9144075494182966, -0.08002331724952225, -0.39680612679645855, 1.2566279933128874]
  - [0.22079770914989566, -0.920199681091627, -0.3232350824910951, 0.46762373633349724]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.062374254502636214, -0.020457078936773898, -0.00989515687840712, -0.6353133384360282, -0.10386865545775495,
    -0.1968238110580023]
  matrix:
  - [0.9761569922051516, 0.21405912446905395, -0.03600302488033391, -0.062374254502636214]
  - [-0.15052456706874187, 0.7870459119914122, 0.5982483490377333, -0.020457078936773898]
  - [0.1563965513614659, -0.5785649692550942, 0.8005015272147157, -0.00989515687840712]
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
  registration: [0.0007402692339651628, 0.0009759180175202818, 0.001166975940949301, 3.261405235517479e-05,
    4.5976394649332245e-05, 3.405683578239063e-05]
  marker: [0.0005517180168820357, 0.00054128869179518, 0.0006365734751852145, 9.887594151286494e-05, 0.00010032693684533883,
    0.00010967543752319917]
  time_offset_ms: 0.0005994192229827138
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0005963456315615545, 0.0001778314959914513, 0.0, 3.8233506829317696e-05, 0.0, 2.0353423270175318e-05]
    forearm: [0.000687423703701814, 0.0006247305390326003, 0.00017783149599145105, 7.737292005851472e-05,
      5.9522914285902125e-05, 2.5246326622117e-05]
    wrist_1: [0.0007670014692176118, 0.0007191055058518468, 0.00017783149599145083, 0.00011860937123261042,
      0.00011719983303780875, 3.5908689361567635e-05]
    wrist_2: [0.0007158202292562486, 0.00030206289451605365, 0.00017783149599145083, 0.00012611906429297226,
      3.653831747031424e-05, 5.5659853574890006e-05]
    wrist_3: [0.000583168992374685, 0.0, 0.00030206289451605424, 0.0001089294784859424, 5.580904969678147e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.05004655998097272
    orientation_deg: 0.01003705700505548
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 1.0468372701139688
      orientation_deg: 0.07096525756448756
      samples: 11472
    held_out:
      position_mm: 0.9170532948551674
      orientation_deg: 0.07842262713571732
      samples: 2868
  after:
    in_sample:
      position_mm: 0.08666366259664786
      orientation_deg: 0.017380777904094515
      samples: 11472
    held_out:
      position_mm: 0.08534885200958568
      orientation_deg: 0.01734672568664657
      samples: 2868
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 13.920968383482062
  max_condition: 1000.0
  kinematic_condition_number: 10.47283581708338
  noise_amplification_index: 34.69561099465518
  singular_values: [4949.91061358448, 4861.488398382292, 3967.504524604302, 3590.0625590453674, 3063.3332769468884,
    2705.164555897791, 2429.8702236935706, 2296.6436736326064, 2270.125430091005, 1981.2788258840137,
    1865.1827100674611, 1740.5008735110753, 1735.5474178518386, 1642.5908447214142, 1473.9022769212095,
    1355.601769580268, 1218.1016215769503, 1105.09443768922, 1076.5019667516015, 1055.519499118958, 969.6634263599096,
    863.4590984352469, 843.1077384780505, 782.6073310266927, 665.894315590015, 601.3649319942003, 576.2683886119205,
    498.77606610423993, 469.01260305511954, 437.49624778895543, 355.5722904634854]
  kinematic_singular_values: [3805.4246774107255, 3653.932726049933, 2986.9370591718557, 2437.7383845726536,
    1977.3141531371152, 1731.5153351238207, 1679.1738671571181, 1501.0747155123636, 1236.1985779518557,
    1083.5061715402405, 1040.1090324716927, 969.1184388540696, 926.3031433843101, 798.0471371984049, 664.8202706577335,
    497.1300384628613, 454.1075534058235, 363.36143752041676]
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
      dy: 0.25000000000000056
      dz: 0.0
      rx: 1.0000000000000016
      ry: 0.0
      rz: 0.4530588002867472
    forearm:
      dx: 1.0000000000000004
      dy: 0.7951464552945999
      dz: 0.25000000000000044
      rx: 1.0000000000000007
      ry: 1.0000000000000007
      rz: 0.3411690448278068
    wrist_1:
      dx: 1.0000000000000009
      dy: 0.7676647032015409
      dz: 0.24999999999999992
      rx: 0.9999999999999999
      ry: 0.9999999999999998
      rz: 0.3236179395133733
    wrist_2:
      dx: 0.9910087538639274
      dy: 0.4999999999999999
      dz: 0.24999999999999992
      rx: 0.9999999999999998
      ry: 0.3283343030120061
      rz: 0.5021162151966039
    wrist_3:
      dx: 0.9957675696067919
      dy: 0.0
      dz: 0.5000000000000013
      rx: 0.9999999999999997
      ry: 0.502116215196604
      rz: 0.0
  unidentifiable_directions: ['shoulder rx 63 %, shoulder ry 15 %, shoulder rz 11 %', 'shoulder dx 74
      %, shoulder dy 25 %', 'shoulder dy 56 %, shoulder dx 22 %, shoulder dz 12 %', 'shoulder dz 40 %,
      upper_arm dz 35 %, shoulder dy 19 %', 'shoulder rz 39 %, upper_arm ry 33 %, shoulder rx 12 %', 'upper_arm
      dy 28 %, wrist_1 dz 23 %, wrist_2 dz 23 %', 'wrist_3 dy 51 %, shoulder ry 33 %, shoulder rx 6 %',
    'shoulder ry 41 %, wrist_3 dy 38 %, shoulder rx 16 %', 'upper_arm dz 40 %, shoulder dz 30 %, wrist_3
      dy 6 %', 'wrist_2 dy 35 %, wrist_3 dz 35 %, forearm rz 17 %', 'forearm rz 44 %, wrist_2 dy 14 %,
      wrist_3 dz 14 %', 'wrist_3 rz 79 %, wrist_2 ry 10 %, wrist_1 rz 8 %', 'wrist_2 ry 33 %, wrist_1
      rz 28 %, wrist_3 rz 20 %', 'upper_arm rz 45 %, wrist_1 rz 19 %, forearm dy 17 %', 'wrist_2 dz 50
      %, wrist_1 dz 50 %', 'upper_arm ry 36 %, shoulder rz 34 %, wrist_2 rz 11 %', 'wrist_2 rz 34 %, wrist_3
      ry 34 %, upper_arm ry 13 %', 'forearm dz 41 %, upper_arm dy 32 %, shoulder dz 7 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 95.59166666666658
  joint_ranges_deg: [269.44487406511877, 252.63888875768572, 237.69726608729982, 228.7070214424217, 224.75367036150962,
    328.28926244591236]
  rotation_deg: 55.17454306887095
  samples: 14340
  fitted: 11472
  held_out: 2868
  tracker_samples: 14401
  outside_window: 61
  robot_time_s: [1000.2558700000001, 1119.7475366666665]
  held_out_from_s: 1095.8492033333332
  notes: ['7 of 14401 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (7 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.05571737768931067
  seed_position_rms_mm: 1.075593254358073
  iterations_before: 3
  iterations: 6
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.05004623777724452
    orientation_deg: 0.01003713083519046
