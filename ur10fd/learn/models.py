"""Model stage: scaled features (B, F) in [0, 1] -> class logits (B, C).

Models are registered by name and built with their input and output sizes from the chosen
features and task (:func:`build_model`). ``bpnn`` is the study's MATLAB ``patternnet([13 13])``:
the internal [0, 1] -> [-1, 1] input mapping, tanh (tansig) hidden layers (``sigmoid`` as the
text names it, selectable), a softmax output (applied by the loss / posterior stage, not here).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import torch
from torch import nn

from ur10fd.learn.normalisation import MinMaxScaler
from ur10fd.registry import Registry

MODELS: Registry = Registry("model")

ACTIVATIONS = {"tanh": nn.Tanh, "sigmoid": nn.Sigmoid, "relu": nn.ReLU, "gelu": nn.GELU, "silu": nn.SiLU}


def _activation(name: str) -> type[nn.Module]:
    if name not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {', '.join(ACTIVATIONS)}; got {name!r}")
    return ACTIVATIONS[name]


class FeedForward(nn.Module):
    """Fully connected net: optional affine input map ``v = gain * u + bias``, hidden layers with
    one activation, a linear output of logits."""

    def __init__(self, in_features: int, n_classes: int, hidden: Sequence[int], activation: str = "tanh",
                 input_map: bool = False, dropout: float = 0.0, init: str = "torch"):
        super().__init__()
        if in_features < 1 or n_classes < 2:
            raise ValueError(f"need in_features >= 1 and n_classes >= 2, got {in_features} and {n_classes}")
        hidden = [int(h) for h in hidden]
        if any(h < 1 for h in hidden):
            raise ValueError(f"hidden widths must be >= 1, got {hidden}")
        act = _activation(activation)
        self.in_features, self.n_classes = in_features, n_classes
        self.activation = activation
        # MATLAB's mapminmax to [-1, 1]: a fixed affine map (a buffer, not trained).
        self.register_buffer("in_gain", torch.full((in_features,), 2.0 if input_map else 1.0))
        self.register_buffer("in_bias", torch.full((in_features,), -1.0 if input_map else 0.0))
        layers: list[nn.Module] = []
        width = in_features
        for h in hidden:
            layers += [nn.Linear(width, h), act()]
            if dropout > 0:
                layers.append(nn.Dropout(dropout))
            width = h
        layers.append(nn.Linear(width, n_classes))
        self.net = nn.Sequential(*layers)
        if init == "nguyen_widrow":
            nguyen_widrow_(self)
        elif init != "torch":
            raise ValueError(f"init must be one of torch, nguyen_widrow; got {init!r}")

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        return self.net(u * self.in_gain + self.in_bias)


@torch.no_grad()
def nguyen_widrow_(model: "FeedForward") -> None:
    """MATLAB's ``initnw`` for the hidden layers (inputs in [-1, 1], tansig active region
    [-2, 2]): weight rows of norm 0.7 S^(1/R) in random directions, biases evenly spaced; the
    output layer as ``rands`` (uniform in [-1, 1]), as patternnet's softmax layer gets."""
    linears = [m for m in model.net if isinstance(m, nn.Linear)]
    for lin in linears[:-1]:
        S, R = lin.weight.shape
        magw = 0.7 * S ** (1.0 / R)
        w = torch.rand(S, R) * 2 - 1
        w = magw * w / w.norm(dim=1, keepdim=True).clamp_min(1e-12)
        b = magw * torch.linspace(-1, 1, S) * torch.sign(w[:, 0]) if S > 1 else torch.zeros(1)
        lin.weight.copy_(2.0 * w)  # scale [-1, 1] to tansig's active range [-2, 2]
        lin.bias.copy_(2.0 * b)
    out = linears[-1]
    out.weight.uniform_(-1, 1)
    out.bias.uniform_(-1, 1)


@MODELS.register("bpnn")
def bpnn(in_features: int, n_classes: int, hidden: Sequence[int] = (13, 13), activation: str = "tanh",
         input_map: bool = True, init: str = "torch") -> FeedForward:
    """The study's back-propagation network, 6-13-13-7 by default (``init="nguyen_widrow"``: MATLAB's)."""
    return FeedForward(in_features, n_classes, hidden, activation, input_map, init=init)


@MODELS.register("mlp")
def mlp(in_features: int, n_classes: int, hidden: Sequence[int] = (128, 128, 128), activation: str = "gelu",
        input_map: bool = True, dropout: float = 0.0, init: str = "torch") -> FeedForward:
    """A wider multilayer perceptron."""
    return FeedForward(in_features, n_classes, hidden, activation, input_map, dropout, init)


def build_model(name: str, in_features: int, n_classes: int, **kwargs) -> nn.Module:
    factory = MODELS.get(name)
    try:
        return factory(in_features, n_classes, **kwargs)
    except TypeError as exc:
        raise ValueError(f"model {name!r}: {exc}") from None


# --------------------------------------------------------------------------------------------
# The study's exported network
# --------------------------------------------------------------------------------------------
def load_exported_bpnn(path: str | Path) -> tuple[FeedForward, MinMaxScaler, dict]:
    """Load the seed study's exported ``patternnet`` JSON as a ur10fd model.

    Returns (model, scaler, meta): the model maps scaled features to logits exactly as the MATLAB
    net (its softmax is the posterior stage); the scaler carries its min-max bounds; meta holds
    ``feature_order`` and ``class_order``.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"exported network {str(path)!r} does not exist")
    try:
        spec = json.loads(path.read_text())
        layers = spec["network"]["layers"]
        mm = spec["network"]["input_mapminmax"]
        norm = spec["normalisation"]
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ValueError(f"{str(path)!r} is not an exported network JSON (network.layers, normalisation): {exc}") from None
    acts = [layer["activation"] for layer in layers]
    if acts[-1] != "softmax" or len(set(acts[:-1])) > 1:
        raise ValueError(f"{str(path)!r}: expected hidden layers with one activation and a softmax output, got {acts}")
    weights = [torch.tensor(layer["weight"], dtype=torch.float64) for layer in layers]
    biases = [torch.tensor(layer["bias"], dtype=torch.float64) for layer in layers]
    in_features, n_classes = weights[0].shape[1], weights[-1].shape[0]
    model = FeedForward(in_features, n_classes, [w.shape[0] for w in weights[:-1]], acts[0], input_map=True)
    gain = torch.as_tensor(mm["gain"], dtype=torch.float64)
    xoffset = torch.as_tensor(mm["xoffset"], dtype=torch.float64)
    linears = [m for m in model.net if isinstance(m, nn.Linear)]
    with torch.no_grad():
        # v = (u - xoffset) * gain + ymin
        model.in_gain.copy_(gain)
        model.in_bias.copy_(float(mm["ymin"]) - xoffset * gain)
        for lin, w, b in zip(linears, weights, biases):
            if lin.weight.shape != w.shape:
                raise ValueError(f"{str(path)!r}: layer weight shape {tuple(w.shape)} does not chain")
            lin.weight.copy_(w)
            lin.bias.copy_(b)
    scaler = MinMaxScaler(norm["xmin"], norm["xmax"], norm.get("eps", 1e-9), True, spec.get("feature_order", ()))
    meta = {"feature_order": spec.get("feature_order"), "class_order": spec.get("class_order"), "source": str(path)}
    return model.double(), scaler, meta
