# @package _global_
# Protocol `best`: the strongest model found on validation at 0.1 deg: a 6-64-64-7 tanh MLP,
# Adam with cosine decay from 0.01, 20 mini-batches per epoch, 1500 * sqrt(50 / freq) epochs.
defaults:
  - override /model: mlp
  - override /optim: adam
tag: best
model:
  hidden: [64, 64]
  activation: tanh
optim:
  lr: 0.01
  schedule: cosine
data:
  n_batches: 20
trainer:
  max_epochs: ${ur10fd_epochs_for_rate:1500,50,${freq}}
  patience: 100000
  progress: none
