# @package _global_
# Seed-protocol variant: patternnet's defaults throughout: trainscg and max_fail = 6.
defaults:
  - override /model: bpnn
  - override /optim: trainscg
tag: seed_trainscg_fail6
trainer:
  max_epochs: 1000
  patience: 6
  progress: none
