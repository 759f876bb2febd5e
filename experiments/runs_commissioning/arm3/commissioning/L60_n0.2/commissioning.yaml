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
    x: -0.00012424458003104367
    y: 0.00012466301102203472
    z: 0.0
    roll: 1.5707377777668683
    pitch: -0.0005891827724300374
    yaw: 1.7248039832320325e-08
  forearm:
    x: -0.6121916924759501
    y: 0.00021247701812571003
    z: -0.00012466301102203873
    roll: -0.0006315051549999335
    pitch: -0.0002106420778691196
    yaw: 0.0007192852048504136
  wrist_1:
    x: -0.5707535132721836
    y: 0.00037498228451986063
    z: 0.16377533698897795
    roll: 0.0005137993345884395
    pitch: 6.93689818049464e-05
    yaw: 0.0009338388395119007
  wrist_2:
    x: -0.00018139160083653318
    y: -0.11579032608179571
    z: -0.00012466301102203472
    roll: 1.5659409239948567
    pitch: 0.0010083918094380695
    yaw: 0.0009523599429566336
  wrist_3:
    x: -1.0418305120211511e-06
    y: 0.0922
    z: 9.032608179570799e-05
    roll: 1.5686862288688779
    pitch: 3.141593715153847
    yaw: 3.1405864788927196
  hash: calib_16811263127482719648
time_offset_s: 0.08034604197513193
registration:
  parent: base
  child: tracker
  meaning: 'T_base_tracker: the tracker''s frame in the robot''s base frame (recording.base_offset)'
  pose: [-0.02129946499124264, -2.1390491039458115, 0.5744103048895401, -1.31144547958811, -0.24839766214957404,
    1.137897847331401]
  matrix:
  - [0.478741780974886, -0.5127258244237843, -0.7126840366655793, -0.02129946499124264]
  - [0.7630810869987982, -0.15843906563688923, 0.6265814529211999, -2.1390491039458115]
  - [-0.4341814848812959, -0.8438064300827882, 0.31539997897465544, 0.5744103048895401]
  - [0.0, 0.0, 0.0, 1.0]
marker:
  parent: tool0
  child: marker
  meaning: 'T_tool0_marker: the marker on the flange (recording.tcp_offset)'
  pose: [0.004287997588062071, -0.02586738012584051, 0.05649184645404237, -0.0755122667607553, -0.46331164417362675,
    0.7881239952617953]
  matrix:
  - [0.6105967829072841, -0.6658482671090767, -0.4287396108258651, 0.004287997588062071]
  - [0.6984484012789356, 0.7079505220701697, -0.10476587732402944, -0.02586738012584051]
  - [0.3732846091846995, -0.2354827880937672, 0.8973329688902623, 0.05649184645404237]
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
  registration: [0.006734621801849397, 0.011646884845494266, 0.008040348160073763, 0.000267097414859714,
    0.00024282829730043872, 0.00024060264113901332]
  marker: [0.0036759881514412357, 0.00415606104108672, 0.004364677365163099, 0.0006078488452219494, 0.0006052051298751462,
    0.0006467495516226196]
  time_offset_ms: 0.0036964829903218077
  kinematics:
    shoulder: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    upper_arm: [0.005806596815430141, 0.0011450121323598062, 0.0, 0.0004623028417273701, 0.0, 0.00015592677444763327]
    forearm: [0.005133612260239898, 0.004914074112663337, 0.001145012132359806, 0.000382399757733577,
      0.0005221108599231564, 0.00014830034303647667]
    wrist_1: [0.003935247766700238, 0.003713557607096899, 0.0011450121323598025, 0.0006606192766389211,
      0.0006375753225687255, 0.00019943383770161966]
    wrist_2: [0.005433704989547064, 0.0023134377881459584, 0.0011450121323598025, 0.000801620797800673,
      0.00020193032426640763, 0.00035254229567912145]
    wrist_3: [0.0042189278314820515, 0.0, 0.0023134377881459584, 0.0006949488941408703, 0.000356297833109406,
      0.0]
residuals:
  meaning: 'RMS over samples of the distance (mm) and of the rotation angle (deg) between the measured
    and the predicted marker pose; before: the prior arm with its registration, marker and clock fitted;
    after: the commissioned arm; held_out: the run''s last part (robot time), not fitted'
  noise:
    position_mm: 0.2012052703286914
    orientation_deg: 0.03965657665623805
    per: axis
    estimated: true
  before:
    in_sample:
      position_mm: 1.8123474734115284
      orientation_deg: 0.3769673819916484
      samples: 5712
    held_out:
      position_mm: 1.932742510433337
      orientation_deg: 0.3349515801217693
      samples: 1428
  after:
    in_sample:
      position_mm: 0.34834010223227696
      orientation_deg: 0.06865616100348336
      samples: 5712
    held_out:
      position_mm: 0.3514222267680438
      orientation_deg: 0.06997715882947898
      samples: 1428
observability:
  meaning: 'SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): registration,
    marker, clock offset and the identifiable kinematic directions; the kinematic directions no run can
    see (a change of the registration or the marker reproduces them) are held at their prior'
  parameters: 49
  identifiable: 31
  kinematic_identifiable: 18
  unidentifiable: 18
  condition_number: 18.824382592781106
  max_condition: 1000.0
  kinematic_condition_number: 10.937412212217682
  noise_amplification_index: 5.243340882268576
  singular_values: [1056.5599810946617, 1022.3788067830545, 789.87674334597, 673.2357976396114, 625.1397703399194,
    460.12075998413457, 387.21704762887424, 379.94270048979087, 337.1940479775636, 324.27227618292864,
    307.8775647941725, 288.7079168705498, 266.94388228155856, 250.5594401483508, 225.7974196732455, 216.9245586884822,
    205.15568620006115, 194.48601925312465, 175.98075640960224, 164.82018189010444, 153.41485986755745,
    130.17463806118386, 109.51296650134286, 97.77709959632185, 97.3427911962345, 90.50252096597046, 89.12985747937185,
    84.34167052468007, 76.64751354873029, 60.46205496300644, 56.12720501653202]
  kinematic_singular_values: [627.2450657918713, 574.0097375186789, 498.6680895971012, 403.5734168796171,
    294.5746563872673, 268.27790234605766, 239.25522197538334, 226.6852267032977, 187.14069613711177,
    170.870380251212, 164.5917030247773, 146.5220044394411, 138.2205033956566, 112.74718665028674, 101.25342013986467,
    87.06754099753172, 71.54608382296314, 57.348580598544565]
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
      dx: 1.0000000000000002
      dy: 0.25000000000000056
      dz: 0.0
      rx: 1.0000000000000007
      ry: 0.0
      rz: 0.4530588002867467
    forearm:
      dx: 1.0
      dy: 0.795146455294599
      dz: 0.25000000000000067
      rx: 1.0000000000000002
      ry: 1.0
      rz: 0.3411690448278077
    wrist_1:
      dx: 0.9999999999999993
      dy: 0.7676647032015401
      dz: 0.2499999999999994
      rx: 1.0000000000000009
      ry: 0.9999999999999994
      rz: 0.32361793951337314
    wrist_2:
      dx: 0.9910087538639272
      dy: 0.5000000000000003
      dz: 0.2499999999999994
      rx: 0.9999999999999996
      ry: 0.3283343030120055
      rz: 0.5021162151966042
    wrist_3:
      dx: 0.995767569606792
      dy: 0.0
      dz: 0.5000000000000003
      rx: 0.9999999999999989
      ry: 0.5021162151966035
      rz: 0.0
  unidentifiable_directions: ['upper_arm ry 42 %, shoulder rz 41 %, shoulder rx 16 %', 'shoulder dy 67
      %, shoulder dz 17 %, upper_arm dz 16 %', 'shoulder dz 33 %, upper_arm dz 33 %, shoulder dy 31 %',
    'wrist_3 dy 48 %, shoulder rx 21 %, upper_arm dy 7 %', 'shoulder rx 32 %, shoulder ry 20 %, forearm
      dz 8 %', 'forearm dz 26 %, wrist_3 dy 19 %, wrist_1 dz 14 %', 'forearm rz 59 %, wrist_1 dy 10 %,
      wrist_3 dy 8 %', shoulder dx 97 %, 'upper_arm rz 21 %, wrist_3 dy 16 %, upper_arm dy 10 %', 'upper_arm
      rz 21 %, upper_arm dy 18 %, forearm dz 15 %', 'shoulder ry 53 %, shoulder rx 21 %, upper_arm dy
      6 %', 'wrist_1 rz 51 %, wrist_2 ry 46 %', wrist_3 rz 95 %, 'shoulder rz 38 %, upper_arm ry 36 %,
      wrist_2 dy 7 %', 'wrist_3 ry 42 %, wrist_2 rz 42 %', 'wrist_1 dz 50 %, wrist_2 dz 50 %', 'wrist_3
      dz 38 %, wrist_2 dy 38 %, upper_arm ry 7 %', 'upper_arm dz 30 %, shoulder dz 29 %, upper_arm dy
      17 %']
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
  seed_time_offset_s: 0.08046564640710153
  seed_position_rms_mm: 2.414400470925237
  iterations_before: 4
  iterations: 7
  converged: true
  time_search_s: [-0.25, 0.25]
  weights:
    position_mm: 0.2012010625758843
    orientation_deg: 0.03965753948041722
