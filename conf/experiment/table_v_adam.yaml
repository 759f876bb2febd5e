# @package _global_
# Protocol `adam`: the study's 6-13-13-7 tanh net trained with Adam long enough to converge:
# 20 mini-batches per epoch at every rate, cosine learning-rate decay from 0.02, and
# 1500 * sqrt(50 / freq) epochs (1500 / 750 / 375 at 50 / 200 / 800 Hz: an 800 Hz epoch holds
# 16 times the samples of a 50 Hz one); the best validation weights are kept.
defaults:
  - override /model: bpnn
  - override /optim: adam
tag: adam
optim:
  lr: 0.02
  schedule: cosine
data:
  n_batches: 20
trainer:
  max_epochs: ${ur10fd_epochs_for_rate:1500,50,${freq}}
  patience: 100000
  progress: none
