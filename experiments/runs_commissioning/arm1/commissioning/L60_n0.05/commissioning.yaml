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
    x: -0.00011985042173603206
    y: 0.00011783977414867784
    z: 0.0
    roll: 1.5705846675772237
    pitch: 0.00013046075721485592
    yaw: -1.380661097568734e-08
  forearm:
    x: -0.6121250157198596
    y: -6.173079843451468e-06
    z: -0.00011783977414867748
    roll: 0.0006837886858571001
    pitch: -0.0003577187186619608
    yaw: -0.00013436098553599188
  wrist_1:
    x: -0.5722352162078682
    y: -0.00013822281446812165
    z: 0.16378216022585132
    roll: 0.0009057624076882858
    pitch: 0.00029236716737377497
    yaw: -0.00021321119203141707
  wrist_2:
    x: -0.000832697159843765
    y: -0.11563411549212405
    z: -0.00011783977414867768
    roll: 1.5705251892993355
    pitch: -0.0002141750181083607
    yaw: -0.00011697150347864724
  wrist_3:
    x: 0.0007015361596877165
    y: 0.0922
    z: -6.588450787595785e-05
    roll: 1.5708280308210463
    pitch: 3.141592658009981
    yaw: 3.141871494383086
  hash: calib_3911664712729951308
time_offset_s: 0.05586975667432342
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [0.8289822664339446, 1.2566271032880014, 0.46762073478330857, -1.4015360296218105, 1.7092553513507112,
    -1.4225138806973117]
  matrix:
  - [-0.3392766508257833, -0.38318065993222933, 0.8591064753907642, 0.8289822664339446]
  - [-0.9144062779616084, -0.08002537167138794, -0.3968086424377032, 1.2566271032880014]
  - [0.2207997124745327, -0.9202002617597748, -0.3232320609537455, 0.46762073478330857]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [-0.06237321456553712, -0.020456568626581333, -0.00989652067427584, -0.6353135598638313, -0.10386937920985034,
    -0.19682326899731456]
  matrix:
  - [0.9761570229848829, 0.2140588474301084, -0.03600383749246962, -0.06237321456553712]
  - [-0.15052382634456618, 0.7870458831737837, 0.598248573321984, -0.020456568626581333]
  - [0.15639707215891674, -0.5785651109564873, 0.8005013230495167, -0.00989652067427584]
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
  registration: [0.0012914071765361477, 0.0017400910443913966, 0.003082274558869351, 7.06565984251483e-05,
    0.00011374309068116234, 5.3177264706111335e-05]
  marker: [0.0009241879997163067, 0.0009707121751435756, 0.001058318355196605, 0.00015498702429487637,
    0.00015074780239243295, 0.00015290611283473119]
  time_offset_ms: 0.0009939348914449996
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.00129176527596038, 0.0003676421134425862, 0.0, 6.416687587773282e-05, 0.0, 3.0844224337690024e-05]
    forearm: [0.0011625991094328947, 0.001009326917971037, 0.0003676421134425865, 0.00014376760347574374,
      0.00010234917304965374, 4.0123571098846106e-05]
    wrist_1: [0.001500860994500866, 0.0013251851799537576, 0.00036764211344258703, 0.00021550401782464426,
      0.00021671462791675788, 5.342223538356855e-05]
    wrist_2: [0.0013249971893612284, 0.0005353078091606319, 0.00036764211344258703, 0.00020841863080612615,
      5.432949858570606e-05, 9.227847397966454e-05]
    wrist_3: [0.0009981800443319181, 0.0, 0.0005353078091606317, 0.00015953210495934977, 9.181945536053477e-05,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.05015437839747811
    orientation_deg: 0.009970850831588666
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 0.9152343961195608
      orientation_deg: 0.07167571515209281
      samples: 5712
    held_out:
      position_mm: 0.8897064006549799
      orientation_deg: 0.08217885072711403
      samples: 1428
  after:
    in_sample:
      position_mm: 0.08683063455461851
      orientation_deg: 0.017262208286663198
      samples: 5712
    held_out:
      position_mm: 0.08632016232168893
      orientation_deg: 0.017353543427015183
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 21.200586527749927
  max_condition: 1000.0
  kinematic_condition_number: 11.271692626796321
  noise_amplification_index: 17.748625756905213
  singular_values: [4022.0710648965505, 3730.8515677159485, 2857.129980306218, 2452.7306126624667, 1923.1387651401617,
    1799.581985414488, 1699.4708154666664, 1537.0918516064169, 1511.3776653669026, 1443.6516289266472,
    1289.003312492065, 1117.1766385460996, 1076.3277784293048, 956.488447789591, 910.3863398415303, 829.1204380290719,
    789.6714654580334, 685.0841428950142, 632.126896376861, 618.9461855736844, 581.5089207081787, 545.3380477447372,
    481.6872522345893, 434.6056369700165, 409.90130958150024, 389.6411433137203, 349.95281900760074, 307.27422987081604,
    260.07480381905617, 234.11473252851184, 189.7150845157973]
  kinematic_singular_values: [2254.981621410729, 2100.40347944526, 1767.1365961680951, 1470.017706662396,
    1318.121357139953, 1066.3112918863565, 922.30883684863, 795.1599975513466, 744.9529107733418, 655.2716236306863,
    628.523793616196, 586.0820652661387, 532.4503406457113, 500.7178140670757, 400.85259061869715, 327.31444078940547,
    244.31899686423338, 200.0570540798758]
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
      dx: 1.0
      dy: 0.24999999999999895
      dz: 0.0
      rx: 0.9999999999999981
      ry: 0.0
      rz: 0.4530588002867461
    forearm:
      dx: 1.0
      dy: 0.7951464552945993
      dz: 0.24999999999999914
      rx: 1.0
      ry: 0.9999999999999993
      rz: 0.3411690448278062
    wrist_1:
      dx: 0.9999999999999992
      dy: 0.76766470320154
      dz: 0.25000000000000006
      rx: 0.9999999999999993
      ry: 0.9999999999999999
      rz: 0.3236179395133733
    wrist_2:
      dx: 0.9910087538639275
      dy: 0.5000000000000004
      dz: 0.25000000000000006
      rx: 0.9999999999999997
      ry: 0.32833430301200645
      rz: 0.502116215196605
    wrist_3:
      dx: 0.9957675696067918
      dy: 0.0
      dz: 0.4999999999999998
      rx: 1.0000000000000002
      ry: 0.5021162151966033
      rz: 0.0
  unidentifiable_directions: ['shoulder dx 51 %, upper_arm dz 21 %, shoulder dz 21 %', 'shoulder rz 46
      %, upper_arm ry 45 %, shoulder ry 8 %', 'shoulder dx 38 %, upper_arm dz 29 %, shoulder dz 29 %',
    'shoulder dy 88 %, shoulder dx 10 %', 'shoulder rx 68 %, shoulder ry 25 %', 'upper_arm dy 25 %, wrist_2
      dz 24 %, wrist_1 dz 24 %', 'upper_arm rz 41 %, forearm dy 15 %, wrist_2 ry 14 %', 'wrist_3 dy 86
      %, shoulder ry 8 %', 'wrist_3 dz 49 %, wrist_2 dy 49 %', 'shoulder ry 38 %, shoulder rx 18 %, wrist_3
      dy 12 %', wrist_3 rz 90 %, 'forearm rz 43 %, wrist_1 rz 22 %, wrist_1 dy 14 %', 'wrist_3 ry 45 %,
      wrist_2 rz 45 %, wrist_3 rz 7 %', 'wrist_2 ry 41 %, wrist_1 rz 40 %, upper_arm dy 5 %', 'forearm
      dz 26 %, upper_arm dy 23 %, forearm rz 17 %', 'upper_arm ry 42 %, shoulder rz 41 %, upper_arm dz
      7 %', 'wrist_1 dz 50 %, wrist_2 dz 50 %', 'shoulder dz 34 %, upper_arm dz 33 %, upper_arm dy 11
      %']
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
  seed_time_offset_s: 0.05577692661338542
  seed_position_rms_mm: 1.019365250948045
  iterations_before: 3
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.05015363660264961
    orientation_deg: 0.009971020651777955
