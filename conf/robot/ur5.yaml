# A UR5 (urdf/ur5.urdf, from its published DH table).
# Your arm's own factory calibration: robot.calibration=PATH (the kinematics: YAML ur_calibration extracts).
# Any serial arm: robot.urdf=PATH robot.root_link=NAME robot.tip_link=NAME (fields: ur10fd.config.components.RobotNode).
defaults:
  - robot_schema
  - _self_
urdf: ur5
