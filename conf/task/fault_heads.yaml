# All three questions from one model: class logits (dof + 1) | joint logits (dof) | offsets in deg
# (dof); loss: the weighted sum of cross-entropy (samples with at most one faulty joint), binary
# cross-entropy and the size loss (ur10fd.learn.tasks.FaultHeads). Its targets need the offsets.
defaults:
  - fault_heads_schema
  - _self_
threshold: 0.5
loss: smooth_l1  # smooth_l1 | mse | l1, on degrees
beta_deg: 0.05
class_weight: 1.0
multilabel_weight: 1.0
size_weight: 1.0
