# SGD with momentum (ur10fd.learn.optim.sgd).
defaults:
  - sgd_schema
  - _self_
