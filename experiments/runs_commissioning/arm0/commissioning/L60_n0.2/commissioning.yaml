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
    x: 0.00012785310613665948
    y: -0.00014871778182867602
    z: 0.0
    roll: 1.56868811226258
    pitch: -0.0001849035158245159
    yaw: 1.9490821231440724e-07
  forearm:
    x: -0.6118762449403471
    y: -0.00010302189050583365
    z: 0.00014871778182867765
    roll: -0.0011842801362647224
    pitch: -0.0002541656493510341
    yaw: 0.00012200482634853015
  wrist_1:
    x: -0.57340071165423
    y: -0.0005519988980233456
    z: 0.16404871778182867
    roll: 0.0004697552193791551
    pitch: 0.0001929841090790739
    yaw: -0.0001940093162665863
  wrist_2:
    x: -1.765017753277231e-05
    y: -0.11565242075312011
    z: 0.00014871778182867543
    roll: 1.5671039807586138
    pitch: -0.005017143120265385
    yaw: -0.00018274997418271782
  wrist_3:
    x: -0.00019061806937437783
    y: 0.0922
    z: -4.7579246879889144e-05
    roll: 1.5775101217706566
    pitch: 3.141609435404185
    yaw: 3.1465918281150063
  hash: calib_17435466416285251202
time_offset_s: 0.038123340504195365
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [-1.4624927809492079, -0.34872829211397943, 0.6831240510522444, -0.4698756155858661, 2.2503537596700722,
    1.9161384197349836]
  matrix:
  - [-0.9399123121061862, -0.3297680254971308, -0.08841886060636638, -1.4624927809492079]
  - [-0.13985475600688002, 0.13563032333565514, 0.9808389585523823, -0.34872829211397943]
  - [-0.3114570480394694, 0.9342684115133024, -0.17360023754289713, 0.6831240510522444]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.029176892614546757, 0.026298156807072256, -0.02377606812332268, 0.05111194816595518, -0.19440015915959538,
    -0.050261154414282125]
  matrix:
  - [0.9799132122943599, 0.04495196917790165, -0.19429209154769458, -0.029176892614546757]
  - [-0.05485264418299674, 0.9974398711178037, -0.04587909034225486, 0.026298156807072256]
  - [0.19173232329756573, 0.05561496175965798, 0.97987024254816, -0.02377606812332268]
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
  registration: [0.0053696896722588705, 0.005413743321485101, 0.008386616223611814, 0.00020108216010680758,
    0.00035008939531284636, 0.00022559581339295153]
  marker: [0.003394788504926648, 0.0032370840198651897, 0.003942226297264581, 0.0005707296165940992, 0.000590523662945079,
    0.0006617368515446765]
  time_offset_ms: 0.0037141011243999795
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.004382261540543236, 0.0017895087191893005, 0.0, 0.0002597694803823609, 0.0, 0.00012923203565398588]
    forearm: [0.005228929527147742, 0.0044976350900348344, 0.0017895087191892966, 0.0005128408751576848,
      0.0005651209171661538, 0.00017745262928274343]
    wrist_1: [0.006243189709588219, 0.0053895843456327934, 0.0017895087191892973, 0.0007896949236146344,
      0.000850185655938005, 0.000218780277826245]
    wrist_2: [0.004555069717169172, 0.0020415783528074122, 0.0017895087191892973, 0.0007668839703811664,
      0.00022190386784113703, 0.0003308121475518589]
    wrist_3: [0.003869365547589604, 0.0, 0.002041578352807419, 0.0006643220005662692, 0.00032903504142777737,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.20091610722884157
    orientation_deg: 0.04031570708615667
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 1.5183390978929194
      orientation_deg: 0.6863020301839776
      samples: 5712
    held_out:
      position_mm: 1.6134210871872314
      orientation_deg: 0.6578695002563116
      samples: 1428
  after:
    in_sample:
      position_mm: 0.3478394836172728
      orientation_deg: 0.06979729358231782
      samples: 5712
    held_out:
      position_mm: 0.3500471371346436
      orientation_deg: 0.07016653486703513
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 18.489125317016274
  max_condition: 1000.0
  kinematic_condition_number: 11.479264029196472
  noise_amplification_index: 4.496147573897924
  singular_values: [948.0590198302573, 928.1218091565979, 660.0094463159124, 645.2388056299062, 552.6271178706548,
    466.59088544209663, 442.1967691241588, 355.56654257207055, 344.9464184812922, 333.57059043376927,
    302.55707404935544, 282.599545458651, 263.6835801564477, 260.7648405717993, 245.11670447378893, 210.4937641850305,
    193.80168973975177, 174.53173636295148, 170.5500168479541, 155.93492746777497, 147.2132836579047,
    137.20225639516158, 125.20622573670626, 112.91211472213142, 102.26082412794867, 95.52168566855467,
    93.91186079594803, 78.26494013574826, 73.6860153213344, 63.51069875867164, 51.27657493660455]
  kinematic_singular_values: [592.4731142528397, 532.8393557221715, 464.9931681758733, 398.30255718772395,
    365.25088528977017, 250.92852823700858, 241.33447176405153, 199.48384355706375, 182.7394285791585,
    159.37577418336423, 157.62835019864926, 139.88689134555995, 134.48715475146025, 128.7707074084811,
    117.901459986465, 75.41184656846501, 64.34712208415444, 51.612465115005435]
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
      rx: 0.9999999999999992
      ry: 0.0
      rz: 0.45305880028674705
    forearm:
      dx: 1.0000000000000004
      dy: 0.7951464552946004
      dz: 0.25000000000000006
      rx: 1.000000000000001
      ry: 1.0000000000000004
      rz: 0.341169044827806
    wrist_1:
      dx: 1.0000000000000002
      dy: 0.7676647032015411
      dz: 0.24999999999999978
      rx: 0.9999999999999997
      ry: 0.9999999999999999
      rz: 0.32361793951337264
    wrist_2:
      dx: 0.9910087538639281
      dy: 0.4999999999999979
      dz: 0.24999999999999978
      rx: 0.9999999999999997
      ry: 0.32833430301200583
      rz: 0.5021162151966041
    wrist_3:
      dx: 0.995767569606792
      dy: 0.0
      dz: 0.5000000000000016
      rx: 1.0000000000000002
      ry: 0.502116215196604
      rz: 0.0
  unidentifiable_directions: ['shoulder rz 47 %, upper_arm ry 46 %', shoulder dx 89 %, shoulder ry 95
      %, 'shoulder dz 40 %, upper_arm dz 40 %, shoulder dx 11 %', 'shoulder dy 79 %, shoulder dz 5 %',
    'wrist_2 dy 46 %, wrist_3 dz 46 %, shoulder dy 7 %', 'shoulder rx 40 %, upper_arm dz 13 %, shoulder
      dz 9 %', 'shoulder rx 39 %, wrist_3 dy 28 %, shoulder dz 8 %', 'wrist_3 dy 64 %, shoulder dz 10
      %, upper_arm dz 8 %', 'upper_arm dy 36 %, wrist_2 dz 14 %, wrist_1 dz 14 %', 'forearm rz 19 %, wrist_1
      dy 15 %, wrist_2 ry 14 %', 'wrist_3 rz 61 %, forearm dz 15 %', 'upper_arm rz 29 %, forearm rz 26
      %, forearm dy 11 %', 'forearm dz 38 %, wrist_3 rz 22 %, upper_arm dy 9 %', 'wrist_1 rz 28 %, wrist_2
      ry 24 %, wrist_2 rz 15 %', 'wrist_2 rz 30 %, wrist_3 ry 30 %, wrist_1 rz 17 %', 'wrist_2 dz 50 %,
      wrist_1 dz 50 %', 'upper_arm ry 36 %, shoulder rz 33 %, upper_arm dz 7 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 47.59166666666658
  joint_ranges_deg: [311.7882702732691, 202.944841691044, 158.44529173884925, 215.75361207529838, 214.63472577560444,
    288.50269589910033]
  rotation_deg: 53.716497767076184
  samples: 7140
  fitted: 5712
  held_out: 1428
  tracker_samples: 7201
  outside_window: 61
  robot_time_s: [1000.2547866666667, 1059.7464533333332]
  held_out_from_s: 1047.8481199999999
  notes: ['5 of 7201 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (5 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.03757166372252512
  seed_position_rms_mm: 2.642040371831256
  iterations_before: 3
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.20091223339973557
    orientation_deg: 0.04031659266113725
