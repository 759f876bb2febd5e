# `residual` in polar form: log-magnitude and unit direction of the position residual (mm) and of
# the rotation vector (deg), both directions also in the nominal tool frame, then sin and cos of
# the commanded joints: 14 + 2 dof values, 26 on the UR10 (ur10fd.learn.features.residual_polar).
defaults:
  - residual_polar_schema
  - _self_
