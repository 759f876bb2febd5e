# ur10fd evaluation: `python -m ur10fd.evaluate checkpoint=PATH [-m] key=value ...`.
# Scenario keys left null take the checkpoint's own training values. Typed by
# ur10fd.config.schema.EvalConfig.
defaults:
  - eval_schema
  - hydra: default
  - _self_

checkpoint: ???
split: all           # all: the whole scenario data set (Table VI); test: the training run's test split
