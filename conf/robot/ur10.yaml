# The UR10 of the study (urdf/ur10.urdf, from its DH table, Table I).
# Your arm's own factory calibration: robot.calibration=PATH (the kinematics: YAML ur_calibration extracts).
# Any serial arm: robot.urdf=PATH robot.root_link=NAME robot.tip_link=NAME (fields: ur10fd.config.components.RobotNode).
defaults:
  - robot_schema
  - _self_
urdf: ur10
