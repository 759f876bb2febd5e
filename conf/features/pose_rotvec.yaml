# Position in mm and the rotation vector in deg of the measured end-effector pose (UR's pose vector;
# angle in [0, 180]) (ur10fd.learn.features.pose_rotvec).
defaults:
  - pose_rotvec_schema
  - _self_
