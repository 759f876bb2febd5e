# The study's network: MATLAB patternnet([13 13]), 6-13-13-7, tanh (tansig) hidden layers as in
# its code; activation=sigmoid gives the logistic sigmoid its text names. Input and output sizes
# follow from the features and the robot. Fields and defaults: ur10fd.learn.models.bpnn.
defaults:
  - bpnn_schema
  - _self_
