# A 7-dof KUKA LBR iiwa 14 R820 (urdf/iiwa14.urdf, from its published DH table): 8 classes; give
# trajectory.start_deg and trajectory.end_deg 7 values each.
# Any serial arm: robot.urdf=PATH robot.root_link=NAME robot.tip_link=NAME (fields: ur10fd.config.components.RobotNode).
defaults:
  - robot_schema
  - _self_
urdf: iiwa14
