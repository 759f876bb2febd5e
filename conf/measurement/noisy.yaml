# A realistic measurement: Gaussian pose noise (position_mm, orientation_deg: a std, or [lo, hi]
# to draw each sample's std uniformly), encoder quantisation of the reported joints, a constant
# pose bias, and an arm unlike its nominal model (true_origin_mm: [[joint, dx, dy, dz], ...]).
# Random draws come from the scenario's seed. Fields: ur10fd.sim.measurement.Noisy.
defaults:
  - noisy_schema
  - _self_
position_mm: 0.1  # std of p += N(0, s^2 I), mm, base frame
orientation_deg: 0.01  # std of w in R <- exp([w]x) R, deg, base frame
quantisation_deg: 0.0  # encoder resolution of the reported q_cmd (0: off)
bias_mm: [0.0, 0.0, 0.0]
bias_deg: [0.0, 0.0, 0.0]  # a rotation vector: R <- exp([b]x) R, before the noise
true_origin_mm: []
true_arm_seed: null  # a simulated real arm (UR models): drawn like real factory calibrations (ur10fd.sim.calibration.draw_true_arm)
true_arm_scale: 1.0  # its deviations x this factor
true_calibration: null  # or a UR kinematics: YAML (a calibration file, a commissioning.yaml): the arm the plant moves
