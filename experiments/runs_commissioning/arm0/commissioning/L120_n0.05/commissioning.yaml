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
    x: 0.00012927175648281736
    y: -0.0001465385819049406
    z: 0.0
    roll: 1.5686784560536828
    pitch: -0.00018166138581733618
    yaw: 1.9236773934795298e-07
  forearm:
    x: -0.6118708291725383
    y: -0.00010532849216627545
    z: 0.000146538581904938
    roll: -0.0012017160183417713
    pitch: -0.00024796728086623617
    yaw: 0.00011734954582749501
  wrist_1:
    x: -0.5734076085849936
    y: -0.0005562165552849504
    z: 0.16404653858190493
    roll: 0.0004651956096014123
    pitch: 0.00018372467442907104
    yaw: -0.00020107944713853855
  wrist_2:
    x: -1.3771452809961656e-05
    y: -0.115650148765925
    z: 0.00014653858190493823
    roll: 1.5671245428747809
    pitch: -0.005011667736352009
    yaw: -0.00019032791392233777
  wrist_3:
    x: -0.00019223956135226255
    y: 0.0922
    z: -4.985123407500259e-05
    roll: 1.5774827334709913
    pitch: 3.141609348100022
    yaw: 3.146586191718632
  hash: calib_1020841137059375565
time_offset_s: 0.038119060250296065
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [-1.4624876697811187, -0.3487255588737198, 0.6831331844815757, -0.46986135307739907, 2.2503542070081455,
    1.9161412736490782]
  matrix:
  - [-0.9399152750637315, -0.3297611470145961, -0.08841301726266021, -1.4624876697811187]
  - [-0.1398474940932162, 0.13563083214490665, 0.9808399236203266, -0.3487255588737198]
  - [-0.31145136714697136, 0.9342707655124919, -0.17359776096189877, 0.6831331844815757]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.029178235806809127, 0.026292924775324963, -0.023783229514979402, 0.05110618543757248, -0.19438118353171605,
    -0.05022545154356195]
  matrix:
  - [0.9799186558749158, 0.04491765403895171, -0.1942725719805423, -0.029178235806809127]
  - [-0.054816256000829525, 0.9974419495504437, -0.04587739481554943, 0.026292924775324963]
  - [0.19171490799191768, 0.05560541010232062, 0.979874192139482, -0.023783229514979402]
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
  registration: [0.0008241535591006766, 0.0008728919990535862, 0.0012152867663840022, 3.504487731625396e-05,
    4.755672470229585e-05, 3.782795143941715e-05]
  marker: [0.0005611801286829043, 0.0005348462129422363, 0.0005561143690394217, 0.00010234457404534757,
    0.0001017838721885534, 0.00010772691321323399]
  time_offset_ms: 0.00068910809394897
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0005974393827519226, 0.00018325641505643223, 0.0, 4.6734133811206314e-05, 0.0, 2.1020214962455102e-05]
    forearm: [0.0006843629534459484, 0.0005828811916543595, 0.00018325641505643217, 7.033844798903021e-05,
      6.097227843210613e-05, 2.565624841898042e-05]
    wrist_1: [0.0006904660678375558, 0.0006809649270503506, 0.00018325641505643225, 0.00012133236266293526,
      0.00012200571777858492, 3.475300506968125e-05]
    wrist_2: [0.0007287167242447119, 0.00033117263272990083, 0.00018325641505643225, 0.00012802270718942298,
      3.53587896442206e-05, 5.933132909728043e-05]
    wrist_3: [0.0006209862203460598, 0.0, 0.0003311726327299007, 0.00011196192772012554, 5.916492815995296e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.05018780041917239
    orientation_deg: 0.01003657364186139
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 1.671200272777751
      orientation_deg: 0.6502753131706905
      samples: 11472
    held_out:
      position_mm: 1.769395165293521
      orientation_deg: 0.7983398958496369
      samples: 2868
  after:
    in_sample:
      position_mm: 0.08690824311698317
      orientation_deg: 0.017379940890552344
      samples: 11472
    held_out:
      position_mm: 0.0859348254174202
      orientation_deg: 0.017309348776329815
      samples: 2868
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 14.168813605335858
  max_condition: 1000.0
  kinematic_condition_number: 9.75796940202527
  noise_amplification_index: 35.72785017237518
  singular_values: [4852.176829457425, 4633.733609310303, 3864.1010460466864, 3416.961032602947, 3352.0722004505183,
    2637.716658883252, 2486.927763220689, 2163.500593691583, 2036.7081010290312, 1906.5695786244464, 1704.7148609645808,
    1682.804430478348, 1614.1892454916933, 1553.461403145789, 1483.3134891495297, 1335.6151330173916,
    1164.485534951735, 1159.9512398496306, 1099.980943839974, 1023.1026709869554, 958.5732266081819, 916.9738882599645,
    808.7793367065921, 771.1584582727645, 662.3322988759248, 582.6622650981957, 543.4999302813588, 501.0524236192593,
    490.00192082637824, 426.2230979882234, 342.45470119178754]
  kinematic_singular_values: [3401.933253365762, 3248.132996905095, 2855.7263658273855, 2392.572517585201,
    2276.051325536006, 1667.8409895311527, 1494.0769174601846, 1348.7936416565901, 1183.24222773915, 1094.707267469063,
    1019.744464620959, 955.0314459860479, 932.2592350826435, 793.9104317749998, 750.8781981081188, 500.43291467592405,
    431.680274179601, 348.6312687821802]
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
      dx: 0.9999999999999998
      dy: 0.2500000000000004
      dz: 0.0
      rx: 0.9999999999999998
      ry: 0.0
      rz: 0.4530588002867471
    forearm:
      dx: 1.0
      dy: 0.7951464552946002
      dz: 0.2500000000000002
      rx: 1.0000000000000004
      ry: 0.9999999999999994
      rz: 0.3411690448278065
    wrist_1:
      dx: 0.9999999999999983
      dy: 0.7676647032015418
      dz: 0.2500000000000002
      rx: 0.9999999999999993
      ry: 0.9999999999999997
      rz: 0.3236179395133727
    wrist_2:
      dx: 0.9910087538639274
      dy: 0.5000000000000008
      dz: 0.2500000000000002
      rx: 0.9999999999999991
      ry: 0.32833430301200606
      rz: 0.5021162151966039
    wrist_3:
      dx: 0.995767569606792
      dy: 0.0
      dz: 0.5000000000000002
      rx: 0.9999999999999998
      ry: 0.5021162151966049
      rz: 0.0
  unidentifiable_directions: [shoulder dy 92 %, 'upper_arm ry 47 %, shoulder rz 46 %, shoulder rx 6 %',
    'shoulder dz 47 %, upper_arm dz 44 %, shoulder dy 7 %', shoulder ry 95 %, shoulder dx 96 %, 'upper_arm
      dy 22 %, upper_arm rz 14 %, wrist_3 dz 12 %', wrist_3 dy 96 %, 'forearm rz 24 %, upper_arm dy 22
      %, upper_arm rz 18 %', 'wrist_3 dz 15 %, wrist_2 dy 15 %, upper_arm dy 12 %', 'forearm dz 35 %,
      wrist_3 dz 13 %, wrist_2 dy 13 %', 'wrist_2 ry 33 %, shoulder rx 12 %, forearm dz 12 %', 'shoulder
      rx 43 %, wrist_2 ry 12 %, forearm rz 10 %', 'wrist_1 rz 26 %, upper_arm ry 22 %, shoulder rz 14
      %', wrist_3 rz 87 %, 'upper_arm dz 35 %, shoulder dz 34 %, wrist_3 rz 10 %', 'shoulder rz 25 %,
      wrist_1 rz 24 %, upper_arm ry 22 %', 'wrist_1 dz 50 %, wrist_2 dz 50 %', 'wrist_2 rz 37 %, wrist_3
      ry 37 %, upper_arm dz 7 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 95.59166666666658
  joint_ranges_deg: [329.43728315217953, 240.66667187299714, 245.28721268148368, 215.7536126635711, 214.6408657683881,
    333.4032138426285]
  rotation_deg: 55.535837508923386
  samples: 14340
  fitted: 11472
  held_out: 2868
  tracker_samples: 14401
  outside_window: 61
  robot_time_s: [1000.2547866666667, 1119.7464533333332]
  held_out_from_s: 1095.8481199999999
  notes: ['5 of 14401 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (5 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.03758765796037275
  seed_position_rms_mm: 2.0909815005903285
  iterations_before: 3
  iterations: 6
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.05018705497373326
    orientation_deg: 0.010036744030646815
