# The study's network: MATLAB patternnet([13 13]), 6-13-13-7, tanh (tansig) hidden layers as in
# its code; activation=sigmoid gives the logistic sigmoid its text names.
name: bpnn
hidden: [13, 13]
activation: tanh
input_map: true
init: torch
