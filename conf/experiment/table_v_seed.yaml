# @package _global_
# Protocol `seed`: the study's own setting exactly (PROTOCOL.md): 6-13-13-7 tanh net, MATLAB
# traingdx emulation, full batch, at most 1000 epochs, 50 validation failures.
defaults:
  - override /model: bpnn
  - override /optim: traingdx
tag: seed
trainer:
  max_epochs: 1000
  patience: 50
  progress: none
