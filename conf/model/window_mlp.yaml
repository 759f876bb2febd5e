# The windowed baseline for the sequence models: an MLP on the last model.window samples'
# features concatenated (model.padding=zero or edge before the start of a sequence), at every
# time step. Fields and defaults: ur10fd.learn.sequence.WindowMLP.
defaults:
  - window_mlp_schema
  - _self_
