# @package _global_
# Protocol `adam`: the study's 6-13-13-7 tanh net trained with Adam long enough to converge:
# 4 mini-batches per epoch at every rate (so every rate gets the same number of steps), cosine
# learning-rate decay from 0.02 over 2000 epochs, best validation weights kept.
defaults:
  - override /model: bpnn
  - override /optim: adam
tag: adam
optim:
  lr: 0.02
  schedule: cosine
data:
  n_batches: 4
trainer:
  max_epochs: 2000
  patience: 2000
  progress: none
