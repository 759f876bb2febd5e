# As residual, with R_meas R_nom^T in the 6D representation: its first two columns minus the
# identity's, x 180/pi (degree-comparable for small rotations, continuous everywhere): 9 + 2 dof
# values, 21 on the UR10 (ur10fd.learn.features.residual_6d).
defaults:
  - residual_6d_schema
  - _self_
