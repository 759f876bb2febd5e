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
    x: -0.00011962423480513405
    y: 0.00012514840967130114
    z: 0.0
    roll: 1.5707421265999628
    pitch: -0.0005911089058412332
    yaw: 1.6019109432247465e-08
  forearm:
    x: -0.6121935719690375
    y: 0.00021458839430178717
    z: -0.00012514840967129805
    roll: -0.0006302088179078803
    pitch: -0.0002058329396976303
    yaw: 0.00072250184824793
  wrist_1:
    x: -0.5707499371986252
    y: 0.00037770361302328997
    z: 0.1637748515903287
    roll: 0.0005435171450804153
    pitch: 8.492571648793435e-05
    yaw: 0.0009386198089191252
  wrist_2:
    x: -0.0001831748127378099
    y: -0.11579103748723427
    z: -0.00012514840967129776
    roll: 1.5659537223074271
    pitch: 0.000998318100955704
    yaw: 0.000957372815904586
  wrist_3:
    x: -3.918658094374678e-06
    y: 0.0922
    z: 9.103748723426644e-05
    roll: 1.5686873216884818
    pitch: 3.141593704254645
    yaw: 3.140596293389082
  hash: calib_9479489228506140520
time_offset_s: 0.08035014067633245
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [-0.021315112671426745, -2.1390514972733454, 0.5744116511553355, -1.3114459005716332, -0.24839054710514738,
    1.1378926319285791]
  matrix:
  - [0.47874704458498524, -0.5127282528778783, -0.7126787537186301, -0.021315112671426745]
  - [0.7630767395331071, -0.1584363858837715, 0.6265874250346962, -2.1390514972733454]
  - [-0.4341833217486185, -0.8438054576316072, 0.31540005197597665, 0.5744116511553355]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [0.004293312714323552, -0.025865397535434903, 0.05648560414267279, -0.07549918066192766, -0.4633106361479299,
    0.7881228429816687]
  matrix:
  - [0.6105979087364387, -0.6658506936258397, -0.42873423894608187, 0.004293312714323552]
  - [0.6984451203749757, 0.7079521723105884, -0.10477659827034222, -0.025865397535434903]
  - [0.37328890643986895, -0.23547096534118098, 0.8973342837595244, 0.05648560414267279]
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
  registration: [0.0016894023568939974, 0.0029239676697186273, 0.0020169375089593854, 6.711158414002106e-05,
    6.097590633811286e-05, 6.037974688033487e-05]
  marker: [0.0009210039182294751, 0.0010418288539979028, 0.0010944645286893784, 0.00015437812213044022,
    0.00015367696578168455, 0.00016423489208057103]
  time_offset_ms: 0.0009280745766868057
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0014557008647935912, 0.0002874438068078948, 0.0, 0.00011626219640375668, 0.0, 3.92986270127213e-05]
    forearm: [0.0012876514807019634, 0.0012334830642986257, 0.0002874438068078953, 9.622447915094614e-05,
      0.00013141897239081634, 3.752199266199354e-05]
    wrist_1: [0.0009870460004815684, 0.0009346113598760581, 0.00028744380680789536, 0.00016757925265955468,
      0.00016187489034843387, 5.056342966262267e-05]
    wrist_2: [0.0013623605332010128, 0.0005800589617067214, 0.00028744380680789536, 0.00020338324287409552,
      5.12216125596603e-05, 8.949086883575058e-05]
    wrist_3: [0.0010581125918142278, 0.0, 0.0005800589617067216, 0.0001765259075903023, 9.044196383474393e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.05039870487135628
    orientation_deg: 0.010081167994226488
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 1.783150276046821
      orientation_deg: 0.3709044848053006
      samples: 5712
    held_out:
      position_mm: 1.9090776131678155
      orientation_deg: 0.32893740790624576
      samples: 1428
  after:
    in_sample:
      position_mm: 0.0872536289858764
      orientation_deg: 0.01745319680088217
      samples: 5712
    held_out:
      position_mm: 0.08639781068197615
      orientation_deg: 0.01737173528911897
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 19.051179262943354
  max_condition: 1000.0
  kinematic_condition_number: 11.074832020729865
  noise_amplification_index: 20.414047243965392
  singular_values: [4217.48418234768, 4081.109244249235, 3153.210293159683, 2686.899205998455, 2495.4300276850413,
    1836.8737138025497, 1545.5235424617742, 1516.5103079479034, 1345.3472290247257, 1293.0039563905423,
    1227.512952677747, 1150.0364829511425, 1064.626913784997, 999.2656374896292, 900.6879108778065, 861.8187104285017,
    809.8660976942191, 770.8715347532965, 697.2291463047003, 654.8456057898128, 608.816961407076, 515.7110133846189,
    432.6249539359416, 387.90461147434496, 384.74649470519836, 357.37125487359, 352.1843476609172, 332.4886214878176,
    303.1336712882674, 239.80697369803667, 221.37654179503483]
  kinematic_singular_values: [2503.821768684969, 2291.528296638502, 1989.1490631096462, 1610.8386490727414,
    1175.7818777629986, 1070.7324645909916, 953.5911788354396, 903.6949244593657, 741.8831881123051, 679.3245751280617,
    649.0776252756534, 578.5858882803242, 547.0916403633056, 448.5932351445143, 399.80451839482305, 344.08878594558064,
    282.47254924977284, 226.08214409016017]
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
      dx: 0.9999999999999999
      dy: 0.24999999999999997
      dz: 0.0
      rx: 0.9999999999999999
      ry: 0.0
      rz: 0.45305880028674644
    forearm:
      dx: 0.9999999999999996
      dy: 0.7951464552945985
      dz: 0.24999999999999992
      rx: 1.0000000000000004
      ry: 1.0
      rz: 0.34116904482780575
    wrist_1:
      dx: 1.0000000000000002
      dy: 0.7676647032015405
      dz: 0.25000000000000033
      rx: 0.9999999999999988
      ry: 0.9999999999999998
      rz: 0.32361793951337336
    wrist_2:
      dx: 0.9910087538639262
      dy: 0.49999999999999956
      dz: 0.25000000000000033
      rx: 0.9999999999999994
      ry: 0.3283343030120064
      rz: 0.502116215196604
    wrist_3:
      dx: 0.9957675696067927
      dy: 0.0
      dz: 0.5
      rx: 1.0000000000000007
      ry: 0.5021162151966042
      rz: 0.0
  unidentifiable_directions: ['shoulder rz 47 %, upper_arm ry 47 %, shoulder rx 5 %', shoulder rx 95 %,
    'shoulder dy 68 %, shoulder dz 14 %, upper_arm dz 14 %', 'shoulder dx 33 %, shoulder dy 27 %, upper_arm
      dz 20 %', 'shoulder dx 63 %, upper_arm dz 17 %, shoulder dz 15 %', 'wrist_3 dy 38 %, shoulder ry
      26 %, forearm dz 20 %', 'shoulder ry 71 %, wrist_3 dy 14 %, forearm dz 6 %', 'forearm rz 60 %, wrist_1
      rz 16 %, wrist_1 dy 14 %', 'upper_arm dy 25 %, wrist_3 dy 25 %, wrist_2 dz 17 %', 'wrist_3 rz 36
      %, upper_arm dy 19 %, forearm dz 14 %', 'wrist_3 rz 63 %, wrist_3 dy 10 %, upper_arm dy 9 %', 'upper_arm
      rz 42 %, forearm dy 16 %, wrist_2 ry 11 %', 'shoulder rz 19 %, upper_arm ry 19 %, wrist_2 ry 16
      %', 'shoulder rz 16 %, upper_arm ry 16 %, wrist_2 dy 12 %', 'wrist_2 dy 17 %, wrist_3 dz 17 %, upper_arm
      dz 13 %', 'wrist_2 rz 40 %, wrist_3 ry 40 %', 'wrist_2 dz 50 %, wrist_1 dz 50 %', 'wrist_2 ry 20
      %, wrist_1 rz 14 %, upper_arm dz 13 %']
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
  seed_time_offset_s: 0.08045243623363628
  seed_position_rms_mm: 2.3749777137638217
  iterations_before: 4
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.05039796761556692
    orientation_deg: 0.010081336510738295
