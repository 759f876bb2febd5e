# @package _global_
# The `workspace` diagnoser (issue 10): diagnosis on any motion. Trained on the fly on a new smooth
# random motion per chunk (inside the arm's position and speed limits), faults of random size
# (|offset| log-uniform in [0.05, 2] deg, either sign), pose noise drawn per sample (domain
# randomisation), residual features against the nominal FK of the commanded joints, z-scored;
# a 18-128-128-128-7 GELU MLP, Adam with cosine decay. Validation: the configured random motion
# (trajectory.seed), never drawn for training. Shipped as `checkpoint=workspace`.
defaults:
  - override /trajectory: random
  - override /fault: range
  - override /measurement: noisy
  - override /features: residual
  - override /scaler: zscore
  - override /model: mlp
  - override /optim: adam
tag: workspace
freq: 125
trajectory:
  seed: 0
fault:
  size_deg: [0.05, 2.0]
  distribution: log_uniform
  sign: both
  per: sample
measurement:
  position_mm: [0.0, 0.5]
  orientation_deg: [0.0, 0.05]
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
  max_epochs: 200
  patience: 100000
  log_every: 10
