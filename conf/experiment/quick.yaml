# @package _global_
# A smoke run: a few epochs, no figures (for trying the pipeline end to end).
trainer:
  max_epochs: 5
  patience: 5
  figures: false
