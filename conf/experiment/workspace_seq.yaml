# @package _global_
# The `workspace_seq` diagnoser (issue 11): a causal sequence model over noisy pose measurements on
# any motion. A window MLP on the last 32 samples (0.26 s at 125 Hz; finite memory, so a monitor can
# run it for hours and it forgets a healthy past when a fault starts) of the model-based `evidence`
# features (the residual projected on each joint's Jacobian column: what a window adds up),
# z-scored. Trained on the fly on windows of 64 samples, each cut from a new smooth random motion
# inside the arm's position and speed limits; faults of random size (|offset| log-uniform in
# [0.05, 2] deg, either sign, one draw per plant call), in half the windows from a random sample on
# (mid-window onsets: the samples before are labelled no fault); pose noise drawn per sample,
# 0.1..0.6 mm / 0.01..0.06 deg; Adam with cosine decay, the final weights kept. Validation and test:
# whole held-out random motions. Shipped as `checkpoint=workspace_seq`.
defaults:
  - override /trajectory: random
  - override /fault: range
  - override /measurement: noisy
  - override /features: evidence
  - override /scaler: zscore
  - override /model: window_mlp
  - override /optim: adam
tag: workspace_seq
freq: 125
trajectory:
  seed: 0
fault:
  size_deg: [0.05, 2.0]
  distribution: log_uniform
  sign: both
  per: motion
measurement:
  position_mm: [0.1, 0.6]
  orientation_deg: [0.01, 0.06]
model:
  window: 32
  hidden: [256, 128]
optim:
  lr: 0.003
  schedule: cosine
data:
  source: on_the_fly
  window: 64
  batch_size: 64
  batches_per_epoch: 50
  windows_per_call: 8
  onset_prob: 0.5
  n_motions: 40
  fresh_motions: true
trainer:
  max_epochs: 300
  patience: 100000
  select: last
  log_every: 10
