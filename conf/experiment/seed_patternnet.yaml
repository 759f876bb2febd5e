# @package _global_
# Seed-protocol variant: MATLAB patternnet's defaults throughout: trainscg, Nguyen-Widrow
# initialisation (initnw), crossentropy normalised over samples x classes, max_fail = 6.
defaults:
  - override /model: bpnn
  - override /optim: trainscg
tag: seed_patternnet
model:
  init: nguyen_widrow
optim:
  perf: element
trainer:
  max_epochs: 1000
  patience: 6
  progress: none
