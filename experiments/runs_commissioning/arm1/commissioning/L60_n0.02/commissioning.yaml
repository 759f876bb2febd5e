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
    x: -0.00011594605041239441
    y: 0.00011801290985156904
    z: 0.0
    roll: 1.5705840315205664
    pitch: 0.00012996851082907807
    yaw: -1.3795850401609796e-08
  forearm:
    x: -0.6121272036151736
    y: -7.974013587880726e-06
    z: -0.00011801290985156954
    roll: 0.0006823598060526287
    pitch: -0.00035795194411443725
    yaw: -0.00013497073460349012
  wrist_1:
    x: -0.572232198009215
    y: -0.00013662749487993708
    z: 0.16378198709014843
    roll: 0.0009102857194352419
    pitch: 0.00028960151546658327
    yaw: -0.00021290871323428588
  wrist_2:
    x: -0.0008343044019715726
    y: -0.11563393159852925
    z: -0.00011801290985156949
    roll: 1.5705214376745835
    pitch: -0.00021441174320071713
    yaw: -0.00011648203494404728
  wrist_3:
    x: 0.0007013686257705992
    y: 0.0922
    z: -6.606840147074663e-05
    roll: 1.5708313287757616
    pitch: 3.141592658473653
    yaw: 3.1418717155093927
  hash: calib_9162210018487946194
time_offset_s: 0.05586991159622631
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [0.828981993396225, 1.2566275380111123, 0.4676236261231928, -1.4015380021157173, 1.7092566935708708,
    -1.4225092923917089]
  matrix:
  - [-0.3392747311051972, -0.38318280011731976, 0.859106278947923, 0.828981993396225]
  - [-0.9144073442849523, -0.08002363450906122, -0.3968065355279584, 1.2566275380111123]
  - [0.22079824625942387, -0.9201995216333305, -0.3232351695508271, 0.4676236261231928]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.06237405791719733, -0.020456662745328303, -0.009894332914522878, -0.6353130397268952, -0.103869904949545,
    -0.19682827119726923]
  matrix:
  - [0.9761560253064119, 0.21406356688345074, -0.03600282754344487, -0.06237405791719733]
  - [-0.1505282837914919, 0.7870452787389973, 0.5982482469622805, -0.020456662745328303]
  - [0.15639900906583998, -0.5785641870594727, 0.8005016123752872, -0.009894332914522878]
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
  registration: [0.0005178795723497187, 0.0006979680954161633, 0.0012348801705503406, 2.8320958048130496e-05,
    4.554832951588531e-05, 2.132062637535391e-05]
  marker: [0.0003709397469607381, 0.00038946472799690084, 0.0004244119151072847, 6.185272656929877e-05,
    6.0135301026222625e-05, 6.0994155797272347e-05]
  time_offset_ms: 0.00039830981888408886
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.0005181589145964728, 0.00014733666264276344, 0.0, 2.5737366451120138e-05, 0.0, 1.2334977324438313e-05]
    forearm: [0.00046654972877603466, 0.00040487316201854375, 0.00014733666264276355, 5.752505367933056e-05,
      4.100452489683914e-05, 1.6047005320576432e-05]
    wrist_1: [0.0006023057510499782, 0.0005311718930688436, 0.0001473366626427633, 8.605462888553425e-05,
      8.656077454548877e-05, 2.1324773428869426e-05]
    wrist_2: [0.0005316239933917322, 0.00021483341964842424, 0.0001473366626427633, 8.315127495991189e-05,
      2.1684334615960907e-05, 3.682860026008384e-05]
    wrist_3: [0.0004005390891725148, 0.0, 0.00021483341964842416, 6.36394999602253e-05, 3.664386114470246e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.020133664185377407
    orientation_deg: 0.003976325751074427
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 0.9122589620988539
      orientation_deg: 0.07000497410457097
      samples: 5712
    held_out:
      position_mm: 0.8898177504084896
      orientation_deg: 0.08044311227159955
      samples: 1428
  after:
    in_sample:
      position_mm: 0.034856754145592625
      orientation_deg: 0.00688408271743718
      samples: 5712
    held_out:
      position_mm: 0.03464580535410788
      orientation_deg: 0.007009302995630381
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 21.10324885694363
  max_condition: 1000.0
  kinematic_condition_number: 11.215998603692212
  noise_amplification_index: 44.67008349035035
  singular_values: [10020.04806096106, 9294.488707199309, 7117.58178216205, 6110.340388857188, 4792.082009926286,
    4483.465467217072, 4234.672096302146, 3829.581158778899, 3765.761834690579, 3597.060663610288, 3211.5437599189754,
    2785.397566837505, 2682.6072511140037, 2388.537499633257, 2269.857814408163, 2074.909624442584, 1974.5191716997138,
    1711.1024841284434, 1577.3093713042351, 1544.7209100413847, 1452.1033840682564, 1361.1477047159037,
    1206.658572560686, 1088.3638923879703, 1026.0114088258972, 973.6522830323233, 877.0116512890356, 769.454701495988,
    650.2665294244351, 586.0907252183579, 474.8106857330714]
  kinematic_singular_values: [5619.435067338653, 5233.119224687615, 4406.804680218879, 3662.477601049846,
    3284.158792945955, 2661.8670921279013, 2298.5116685039834, 1983.4302934114094, 1860.5576571692238,
    1638.4461810597118, 1571.540371574351, 1464.996032098362, 1331.06135387356, 1248.2526693845298, 1004.0976697401128,
    819.8804103454588, 611.6704062604182, 501.01959405458405]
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
      dx: 1.0000000000000007
      dy: 0.25000000000000033
      dz: 0.0
      rx: 1.0000000000000004
      ry: 0.0
      rz: 0.45305880028674766
    forearm:
      dx: 1.0000000000000007
      dy: 0.7951464552945997
      dz: 0.25000000000000033
      rx: 1.0
      ry: 0.9999999999999997
      rz: 0.3411690448278063
    wrist_1:
      dx: 1.0000000000000016
      dy: 0.7676647032015421
      dz: 0.2500000000000001
      rx: 0.9999999999999997
      ry: 0.9999999999999999
      rz: 0.3236179395133728
    wrist_2:
      dx: 0.991008753863927
      dy: 0.5000000000000009
      dz: 0.2500000000000001
      rx: 0.999999999999999
      ry: 0.32833430301200617
      rz: 0.5021162151966045
    wrist_3:
      dx: 0.995767569606792
      dy: 0.0
      dz: 0.5000000000000004
      rx: 1.0000000000000002
      ry: 0.5021162151966028
      rz: 0.0
  unidentifiable_directions: ['shoulder dz 41 %, upper_arm dz 40 %, shoulder dx 19 %', 'shoulder rx 58
      %, shoulder ry 17 %, shoulder rz 13 %', 'upper_arm ry 37 %, shoulder rz 37 %, shoulder rx 14 %',
    'shoulder dx 80 %, shoulder dz 11 %, upper_arm dz 8 %', 'shoulder dy 53 %, wrist_3 dy 14 %, upper_arm
      dz 5 %', 'shoulder dy 34 %, wrist_3 dy 17 %, forearm dz 10 %', 'upper_arm dy 22 %, shoulder ry 14
      %, wrist_1 dz 13 %', 'shoulder ry 48 %, shoulder rx 20 %, shoulder dy 8 %', 'wrist_3 dy 48 %, shoulder
      dz 11 %, upper_arm dz 10 %', 'upper_arm rz 19 %, upper_arm dz 11 %, wrist_1 dy 11 %', wrist_3 rz
      99 %, 'forearm rz 59 %, upper_arm rz 10 %, wrist_2 ry 9 %', 'wrist_3 dz 45 %, wrist_2 dy 45 %',
    'wrist_3 ry 47 %, wrist_2 rz 47 %', 'wrist_1 rz 31 %, wrist_2 ry 24 %, shoulder rz 17 %', 'wrist_2
      dz 50 %, wrist_1 dz 50 %', 'forearm dz 40 %, upper_arm dy 25 %, upper_arm dz 12 %', 'wrist_1 rz
      20 %, shoulder rz 18 %, upper_arm ry 17 %']
run:
  joints: joints.csv
  joint_source: actual_q
  tracker: tracker.csv
  fitted_span_s: 47.59166666666658
  joint_ranges_deg: [269.44487344448294, 209.55765186480173, 221.53469290649048, 133.26605407826023, 224.0808726312973,
    307.9639645874056]
  rotation_deg: 52.40110414456932
  samples: 7140
  fitted: 5712
  held_out: 1428
  tracker_samples: 7201
  outside_window: 61
  robot_time_s: [1000.2558700000001, 1059.7475366666665]
  held_out_from_s: 1047.8492033333332
  notes: ['7 of 7201 tracker samples of tracker.csv dropped, with no joints around them to interpolate
      from (7 after their last; recording.time_offset_s=0): the joints are never extrapolated nor interpolated
      across a gap', 61 tracker samples within commission.time_search_s of the joints' ends or gaps are
      not used (their joints could move out of reach as the clock offset is fitted)]
fit:
  seed_time_offset_s: 0.055777134676379916
  seed_position_rms_mm: 1.0158769183480483
  iterations_before: 3
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.0201329954667825
    orientation_deg: 0.003976479043353062
