# ur10fd training: `python -m ur10fd.train [-m] key=value ...`. Every key, its default and its type
# is in ur10fd.config.schema.TrainConfig (the scenario: ScenarioConfig); an unknown key or a wrong
# type is refused before any work. Groups: robot, trajectory, fault, measurement, features (the
# scenario), task, model, optim, scaler (minmax: the study's; zscore); experiment=NAME applies one
# named experiment.
defaults:
  - train_schema
  - scenario: default
  - task: fault_class
  - model: bpnn
  - optim: adam
  - scaler: minmax
  - hydra: default
  - _self_
  - optional experiment: null
