# `residual` in polar form: log-magnitude and unit direction of the position residual (mm) and of
# the rotation vector (deg), then sin and cos of the commanded joints: 8 + 2 dof values, 20 on the
# UR10 (ur10fd.learn.features.residual_polar). A fault's size and its lever arm become sums.
defaults:
  - residual_polar_schema
  - _self_
