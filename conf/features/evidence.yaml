# Model-based evidence for a sequence model: residual's 6 values, then per joint the matched-filter
# statistics of a fault on that joint alone, s_j = J_j^T W r and n_j = J_j^T W J_j (J the pose
# Jacobian of the commanded joints, W a 1 mm / 0.1 deg noise), then sin and cos of the commanded
# joints: 6 + 4 dof values, 30 on the UR10. Summed over a window they are the sufficient statistics
# of the single-fault question (ur10fd.learn.features.evidence).
defaults:
  - evidence_schema
  - _self_
