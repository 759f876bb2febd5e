# The study's features: [x, y, z] mm and ZYX [roll, pitch, yaw] deg of the end effector
# (ur10fd.learn.features.pose_rpy).
defaults:
  - pose_rpy_schema
  - _self_
