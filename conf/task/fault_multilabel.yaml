# Which joints are faulty, any subset at once: a sigmoid per joint (joint_prob), binary
# cross-entropy; scores: exact match (headline), Hamming loss, per-joint precision / recall / F1
# (ur10fd.learn.tasks.FaultMultilabel). Pair with fault=multi.
defaults:
  - fault_multilabel_schema
  - _self_
threshold: 0.5  # a joint is called faulty where its probability is >= threshold
