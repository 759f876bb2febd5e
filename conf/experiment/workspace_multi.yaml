# @package _global_
# The `workspace_multi` diagnoser (issue 11): several faulty joints at once and their offsets, from
# one pose, on any motion. Trained on the fly on a new smooth random motion per chunk (inside the
# arm's position and speed limits); 0, 1, 2 or 3 faulty joints (equally likely), each its own offset
# (|offset| log-uniform in [0.05, 2] deg, either sign, drawn per sample); noise-free poses; the
# model-based `joint_ls` features (every joint's offset fitted together from the pose by least
# squares and Gauss-Newton), z-scored; a 24-128-128-128-19 GELU MLP with the three heads of
# task=fault_heads (class, per-joint faulty, per-joint offset in deg), Adam with cosine decay over
# 1000 epochs of 100 batches of 1024 fresh samples, the final weights kept.
# Validation: the configured random motion (trajectory.seed), never drawn for training.
# Shipped as `checkpoint=workspace_multi`.
defaults:
  - override /trajectory: random
  - override /fault: multi
  - override /measurement: exact
  - override /features: joint_ls
  - override /scaler: zscore
  - override /model: mlp
  - override /optim: adam
  - override /task: fault_heads
tag: workspace_multi
freq: 125
trajectory:
  seed: 0
fault:
  n_faulty_probs: [0.25, 0.25, 0.25, 0.25]
  size_deg: [0.05, 2.0]
  distribution: log_uniform
  sign: both
  per: sample
model:
  hidden: [128, 128, 128]
  activation: gelu
optim:
  lr: 0.003
  schedule: cosine
data:
  source: on_the_fly
  batch_size: 1024
  batches_per_epoch: 100
  fresh_motions: true
trainer:
  max_epochs: 1000
  patience: 100000
  select: last
  log_every: 10
