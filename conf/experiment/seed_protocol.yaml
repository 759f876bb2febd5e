# @package _global_
# The study's protocol exactly: 6-13-13-7 tanh net, traingdx, 1000 epochs, 50 validation failures.
defaults:
  - override /model: bpnn
  - override /optim: traingdx
trainer:
  max_epochs: 1000
  patience: 50
