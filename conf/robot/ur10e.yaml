# A UR10e (urdf/ur10e.urdf, Universal Robots' nominal kinematics and joint limits: ur10fd.sim.calibration.UR_ARMS).
# Your arm's own factory calibration: robot.calibration=PATH (the kinematics: YAML ur_calibration extracts).
# Any serial arm: robot.urdf=PATH robot.root_link=NAME robot.tip_link=NAME (fields: ur10fd.config.components.RobotNode).
defaults:
  - robot_schema
  - _self_
urdf: ur10e
