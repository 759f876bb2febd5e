# @package _global_
# The `workspace` diagnoser (issue 10): diagnosis on any motion. Trained on the fly on a new smooth
# random motion per chunk (inside the arm's position and speed limits), faults of random size
# (|offset| log-uniform in [0.05, 2] deg, either sign), pose noise drawn per sample (domain
# randomisation, 0..0.2 mm / 0..0.02 deg), residual features against the nominal FK of the
# commanded joints in polar form (residual_polar), z-scored; a 26-128-128-128-7 GELU MLP, Adam with
# cosine decay over 1000 epochs of 100 batches of 1024 fresh samples. Validation: the configured random motion
# (trajectory.seed), never drawn for training. Shipped as `checkpoint=workspace`.
defaults:
  - override /trajectory: random
  - override /fault: range
  - override /measurement: noisy
  - override /features: residual_polar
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
  position_mm: [0.0, 0.2]
  orientation_deg: [0.0, 0.02]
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
  select: last  # the final, annealed weights: the validation motion is noisy (best-by-validation kept epoch 569 of 1000)
  log_every: 10
