# ur10fd commissioning: `python -m ur10fd.commission log=joints.csv recording.pose_log=tracker.csv robot=ur10
# [robot.calibration=FILE]`. Typed by ur10fd.config.commission.CommissionConfig (every key, its default and its
# meaning): robot (a UR arm, its nominal model or its factory calibration to start from), log (the robot's joints,
# actual_q), recording.* (the tracker's file and how to read both, as the monitor's; recording.time_offset_s: where
# the clock offset is searched from), commission.* (the fit's options). Outputs (commissioning.yaml,
# commissioning.md, commissioning.png, summary.json) go to Hydra's run directory; docs/commissioning.md.
defaults:
  - commission_schema
  - robot: ur10
  - hydra: default
  - _self_
