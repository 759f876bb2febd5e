# Every joint's offset fitted together from each pose: residual's 6 values, then the all-joint
# weighted least-squares offsets in deg (linear, then 2 Gauss-Newton steps with the true kinematics,
# a 100 deg prior for singular poses), then sin and cos of the commanded joints: 6 + 3 dof values,
# 24 on the UR10 (ur10fd.learn.features.joint_ls).
defaults:
  - joint_ls_schema
  - _self_
