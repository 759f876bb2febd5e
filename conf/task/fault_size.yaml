# How far each joint is off: one output per joint, the offset in deg (true minus commanded angle,
# a lagging joint reads negative; 0 when healthy); scores: MAE / RMSE per joint and overall
# (ur10fd.learn.tasks.FaultSize). Its targets need the offsets (Task.targets_from a PlantSamples).
defaults:
  - fault_size_schema
  - _self_
loss: smooth_l1  # smooth_l1 | mse | l1, on degrees
beta_deg: 0.05  # smooth_l1: quadratic below beta_deg, linear above
