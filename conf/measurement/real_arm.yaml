# A real arm seen by a tracker: the plant moves a simulated real UR arm (joint-origin deviations
# of the sizes real factory calibrations show: ur10fd.sim.calibration.draw_true_arm of the
# robot's model and true_arm_seed), the pose measured with a tracker's noise (0.05 mm, 0.01 deg);
# the diagnoser knows the arm it is given (the nominal model, robot.calibration=, commissioning=).
# measurement=real_arm measurement.true_arm_seed=3: another arm. Fields: ur10fd.sim.measurement.RealArm.
defaults:
  - real_arm_schema
  - _self_
position_mm: 0.05
orientation_deg: 0.01
quantisation_deg: 0.0
bias_mm: [0.0, 0.0, 0.0]
bias_deg: [0.0, 0.0, 0.0]
true_origin_mm: []
true_arm_seed: 0
true_arm_scale: 1.0
true_calibration: null
