# Which joint is faulty: 1 + dof classes (0 = no fault), softmax posteriors, cross-entropy
# (ur10fd.learn.tasks.FaultClass).
defaults:
  - fault_class_schema
  - _self_
