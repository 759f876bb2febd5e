name: adam
lr: 0.01
weight_decay: 0.0
full_batch: false
