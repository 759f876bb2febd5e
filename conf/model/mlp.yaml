# A wider MLP (widths configurable: model.hidden=[256,256]). Fields and defaults:
# ur10fd.learn.models.mlp.
defaults:
  - mlp_schema
  - _self_
