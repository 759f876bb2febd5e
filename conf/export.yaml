# ur10fd export: `python -m ur10fd.export checkpoint=PATH`: TorchScript and ONNX of the diagnoser,
# the min-max scaler folded in (raw features in, logits and posteriors out). Keys are typed by
# ur10fd.export.ExportConfig.
defaults:
  - export_schema
  - hydra: default
  - _self_

checkpoint: null   # required: a ur10fd checkpoint (.pt) or the study's exported network (.json)
out_dir: null      # null: Hydra's run directory
opset: 17
check: true        # compare the files' outputs with the checkpoint's (onnxruntime for ONNX)
