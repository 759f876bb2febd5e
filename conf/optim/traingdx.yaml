# MATLAB traingdx as the study trained: full batch, momentum 0.9, lr 0.01 x1.05 after an improving
# epoch, x0.7 with the step undone when the loss grows by more than 4 %. With
# trainer.max_epochs=1000 trainer.patience=50 (experiment=seed_protocol) it is the study's setting.
# Fields: ur10fd.learn.optim.traingdx.
defaults:
  - traingdx_schema
  - _self_
full_batch: true
