# MATLAB trainscg (scaled conjugate gradient), patternnet's default trainer: full batch
# (ur10fd.learn.optim.trainscg).
defaults:
  - trainscg_schema
  - _self_
full_batch: true
