# The measured pose against the nominal pose of the commanded joints (FK of q_cmd), in the base
# frame: [dx, dy, dz] mm, the rotation vector of R_meas R_nom^T in deg, then sin(q_cmd) and
# cos(q_cmd) per joint: 6 + 2 dof values, 18 on the UR10 (ur10fd.learn.features.residual).
defaults:
  - residual_schema
  - _self_
