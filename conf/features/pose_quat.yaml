# Position in mm and the unit quaternion (w first, w >= 0): no Euler singularity
# (ur10fd.learn.features.pose_quat).
defaults:
  - pose_quat_schema
  - _self_
