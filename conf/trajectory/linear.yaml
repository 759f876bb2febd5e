# Linear joint-space interpolation from start_deg to end_deg over duration_s; the defaults are
# the study's path (Table II). Fields and defaults: ur10fd.sim.trajectory.Linear.
defaults:
  - linear_schema
  - _self_
