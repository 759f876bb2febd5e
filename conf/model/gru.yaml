# A causal GRU over time: inputs (batch, time, features) -> outputs at every time step (the output
# at k sees samples <= k); streams sample by sample (the hidden state carried) for a monitor.
# model.hidden_size=64 model.num_layers=1. Fields and defaults: ur10fd.learn.sequence.GRUModel.
defaults:
  - gru_schema
  - _self_
