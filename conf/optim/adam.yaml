# torch's Adam (fused). Fields: ur10fd.learn.optim.adam, plus the protocol fields of every
# optimiser (full_batch, schedule, min_lr_ratio, perf: ur10fd.config.components.OptimProtocol).
defaults:
  - adam_schema
  - _self_
