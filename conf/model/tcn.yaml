# A causal temporal convolutional network: residual blocks of two dilated convolutions (left
# padding), one block per dilation; receptive field 1 + 2 (kernel_size - 1) sum(dilations)
# samples (61 by default). model.kernel_size=2 model.dilations=[1,2,4,8] gives 31.
# Fields and defaults: ur10fd.learn.sequence.TCN.
defaults:
  - tcn_schema
  - _self_
