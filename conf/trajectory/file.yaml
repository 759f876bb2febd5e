# A recorded joint trajectory, trajectory.path=FILE: CSV (t_s,<joint names or q_0..q_n>, in unit) or NPZ (t_s, q_rad),
# interpolated between its samples. Fields and defaults: ur10fd.sim.motions.File.
defaults:
  - file_schema
  - _self_
