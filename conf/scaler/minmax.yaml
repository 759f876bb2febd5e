# The study's normalisation: (f - min) / max(max - min, eps) with the train split's bounds, clipped
# to [0, 1] (ur10fd.learn.normalisation.MinMaxScaler).
defaults:
  - minmax_schema
  - _self_
