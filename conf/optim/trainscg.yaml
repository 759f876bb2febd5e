# MATLAB trainscg (scaled conjugate gradient), patternnet's default trainer: full batch.
name: trainscg
full_batch: true
