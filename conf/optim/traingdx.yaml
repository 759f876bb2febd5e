# MATLAB traingdx as the study trained: full batch, momentum 0.9, lr 0.01 x1.05 after an improving
# epoch, x0.7 with the step undone when the loss grows by more than 4 %. With
# trainer.max_epochs=1000 trainer.patience=50 (experiment=seed_protocol) it is the study's setting.
name: traingdx
lr: 0.01
momentum: 0.9
lr_inc: 1.05
lr_dec: 0.7
max_perf_inc: 1.04
full_batch: true
