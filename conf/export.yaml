# ur10fd export: `python -m ur10fd.export checkpoint=NAME|PATH`: TorchScript and ONNX of the
# diagnoser, the min-max scaler folded in (raw features in, logits and posteriors out). Typed by
# ur10fd.config.schema.ExportConfig.
defaults:
  - export_schema
  - hydra: default
  - _self_
