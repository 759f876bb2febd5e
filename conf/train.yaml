# ur10fd training: `python -m ur10fd.train [-m] key=value ...`. Keys are typed by
# ur10fd.config.schema.TrainConfig: an unknown key or a wrong type is refused before any work.
defaults:
  - train_schema
  - model: bpnn
  - optim: adam
  - hydra: default
  - _self_
  - optional experiment: null

freq: 200            # sampling rate, Hz (the study: 50, 200, 800)
fault_deg: 0.5       # constant offset on the faulty joint, deg (the study: 0.1, 0.5, 1)
disturbance:
  amplitude_deg: 0.0 # A of A sin(2 pi f t) added to the faulty joint, deg
  freq_hz: 1.0       # f, Hz
seed: 0
features: pose_rpy
urdf: null           # null: urdf/ur10.urdf
trajectory:
  kind: linear
  duration_s: 5.0
data:
  source: fixed      # fixed: the study's data set (70/15/15 split); on_the_fly: fresh samples each batch
  batch_size: 256
trainer:
  max_epochs: 2000
  patience: 200
resume: null
