# ur10fd evaluation: `python -m ur10fd.evaluate checkpoint=NAME|PATH [-m] key=value ...`.
# The scenario keys you set are applied to the checkpoint's own training scenario; the rest stay
# the checkpoint's. Typed by ur10fd.config.schema.EvalConfig.
defaults:
  - eval_schema
  - scenario: default
  - decision: kofn
  - hydra: default
  - _self_
