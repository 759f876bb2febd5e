# @package _global_
# Seed-protocol variant: MATLAB patternnet's default trainer, trainscg, otherwise the study's setting.
defaults:
  - override /model: bpnn
  - override /optim: trainscg
tag: seed_trainscg
trainer:
  max_epochs: 1000
  patience: 50
  progress: none
