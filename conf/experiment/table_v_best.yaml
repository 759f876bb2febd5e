# @package _global_
# Protocol `best`: the strongest model found on validation: a 3 x 128 GELU MLP with Adam and
# cosine decay.
defaults:
  - override /model: mlp
  - override /optim: adam
tag: best
model:
  hidden: [128, 128, 128]
  activation: gelu
optim:
  lr: 0.003
  schedule: cosine
data:
  n_batches: 4
trainer:
  max_epochs: 800
  patience: 800
  progress: none
