# The study's measurement: the commanded joints and the end-effector pose, exactly
# (ur10fd.sim.measurement.Exact).
defaults:
  - exact_schema
  - _self_
