# @package _global_
# Seed-protocol variant: traingdx with MATLAB's Nguyen-Widrow initialisation (initnw) and its
# crossentropy normalisation (mean over samples x classes, which shrinks traingdx's steps by 7).
defaults:
  - override /model: bpnn
  - override /optim: traingdx
tag: seed_traingdx_matlab
model:
  init: nguyen_widrow
optim:
  perf: element
trainer:
  max_epochs: 1000
  patience: 50
  progress: none
