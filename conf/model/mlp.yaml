# A wider MLP (widths configurable: model.hidden=[256,256]).
name: mlp
hidden: [128, 128, 128]
activation: gelu
input_map: true
dropout: 0.0
init: torch
