"""Model stage: scaled features (B, F) in [0, 1] -> class logits (B, C).

Models are registered by name and built with their input and output sizes from the chosen
features and task (:func:`build_model`). ``bpnn`` is the study's MATLAB ``patternnet([13 13])``:
the internal [0, 1] -> [-1, 1] input mapping, tanh (tansig) hidden layers (``sigmoid`` as the
text names it, selectable), a softmax output (applied by the loss / posterior stage, not here).
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Optional, Sequence

import torch
from torch import nn

from ur10fd import _checks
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
# Size bounds of a model read from a file (checked before anything of a declared size is built)
# --------------------------------------------------------------------------------------------
#: At most this many parameters (weights and biases) in a model loaded from a file.
MAX_PARAMETERS = 10_000_000
#: At most this many units in one layer of a model loaded from a file (a batch of N samples holds
#: N x width activations per layer: 7000 samples x 4096 units x 8 bytes = 229 MB).
MAX_WIDTH = 4096
#: At most this many hidden layers in a model loaded from a file.
MAX_LAYERS = 64
#: The exported-network JSON format this ur10fd reads (a file without ``format_version`` is 1).
EXPORTED_FORMAT_VERSION = 1


def check_widths(widths: Sequence[int], what: str) -> int:
    """Refuse a fully connected architecture ``widths`` = [in, hidden..., out] over the bounds
    (:data:`MAX_LAYERS`, :data:`MAX_WIDTH`, :data:`MAX_PARAMETERS`) with a one-line ``ValueError``
    starting with ``what``; returns its parameter count. Pure arithmetic: nothing is allocated."""
    widths = list(widths)
    if len(widths) - 2 > MAX_LAYERS:
        raise ValueError(f"{what}: {len(widths) - 2} hidden layers, over MAX_LAYERS={MAX_LAYERS} "
                         "(ur10fd.learn.models); refusing to build it")
    for w in widths:
        if w > MAX_WIDTH:
            raise ValueError(f"{what}: a layer of {w} units, over MAX_WIDTH={MAX_WIDTH} (ur10fd.learn.models); "
                             "refusing to build it")
    params = sum((a + 1) * b for a, b in zip(widths[:-1], widths[1:]))
    if params > MAX_PARAMETERS:
        raise ValueError(f"{what}: {params} parameters, over MAX_PARAMETERS={MAX_PARAMETERS} (ur10fd.learn.models); "
                         "refusing to build it")
    return params


def nonfinite(t: torch.Tensor) -> int:
    """How many values of ``t`` are NaN or infinite (0 for a non-floating tensor)."""
    if not (t.is_floating_point() or t.is_complex()):
        return 0
    return int((~torch.isfinite(t)).sum())


# --------------------------------------------------------------------------------------------
# The study's exported network
# --------------------------------------------------------------------------------------------
def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _list(x, what: str, where: str) -> list:
    if not isinstance(x, list):
        raise ValueError(f"{where}: {what} must be a list, got {type(x).__name__}")
    return x


def _tensor(x, shape: tuple, what: str, where: str) -> torch.Tensor:
    """A list (of lists) of finite numbers of exactly ``shape`` as a float64 tensor; one line otherwise.
    ``shape`` was checked against the size bounds before this is called."""
    rows = _list(x, what, where)
    if len(rows) != shape[0]:
        raise ValueError(f"{where}: {what} has {len(rows)} entries, expected {shape[0]}")
    if len(shape) == 2:
        for r in rows:
            if not isinstance(r, list) or len(r) != shape[1]:
                got = f"a row of {len(r)}" if isinstance(r, list) else f"a {type(r).__name__} row"
                raise ValueError(f"{where}: {what} has {got}, expected rows of {shape[1]} numbers")
        ok = all(_is_number(v) for r in rows for v in r)
    else:
        ok = all(_is_number(v) for v in rows)
    if not ok:
        raise ValueError(f"{where}: {what} must hold numbers only")
    try:
        t = torch.tensor(rows, dtype=torch.float64).reshape(shape)
    except (RuntimeError, OverflowError, TypeError, ValueError):  # e.g. an integer of 400 digits
        raise ValueError(f"{where}: {what} holds a number beyond float64's range; refusing a broken model") from None
    bad = nonfinite(t)
    if bad:
        raise ValueError(f"{where}: {what} has {bad} non-finite values; refusing a broken model")
    return t


def _number(x, what: str, where: str) -> float:
    if not _is_number(x):
        raise ValueError(f"{where}: {what} must be a number, got {type(x).__name__}")
    if not math.isfinite(x):
        raise ValueError(f"{where}: {what} is {x}; refusing a broken model")
    return float(x)


def load_exported_bpnn(path: str | Path, sha256: Optional[str] = None) -> tuple[FeedForward, MinMaxScaler, dict]:
    """Load the seed study's exported ``patternnet`` JSON as a ur10fd model.

    Returns (model, scaler, meta): the model maps scaled features to logits exactly as the MATLAB
    net (its softmax is the posterior stage); the scaler carries its min-max bounds; meta holds
    ``feature_order`` and ``class_order``.

    Everything is checked before a model is built: the value types, the layer shapes (they chain,
    match ``feature_order`` / ``class_order`` and stay within :func:`check_widths`' bounds), every
    number finite, ``xmax >= xmin``. ``sha256``: the file's expected SHA-256 (a shipped model's).
    Anything wrong is a one-line ``ValueError`` naming the file.
    """
    path = Path(path)
    where = f"exported network {str(path)!r}"
    try:
        return _load_exported(path, sha256, where)
    except Exception as exc:
        if type(exc) is ValueError:
            raise
        # a value of a type no check expected: still one line
        text = str(exc).splitlines()[0][:200] if str(exc).strip() else ""
        raise ValueError(f"{where} is not a well-formed exported network: {type(exc).__name__}: {text}") from None


def _load_exported(path: Path, sha256: Optional[str], where: str) -> tuple[FeedForward, MinMaxScaler, dict]:
    if not path.is_file():
        raise ValueError(f"{where} does not exist")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{where} cannot be read: {type(exc).__name__}") from None
    if sha256 is not None:
        got = hashlib.sha256(data).hexdigest()
        if got != sha256:
            raise ValueError(f"{where}: its sha256 {got} differs from the {sha256} recorded for this shipped model "
                             "(the package's file is damaged or was changed: reinstall ur10fd)")
    try:
        spec = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(f"{where} is not an exported network JSON: {first}") from None
    if not isinstance(spec, dict):
        raise ValueError(f"{where} is not an exported network JSON: its top level is a {type(spec).__name__}")
    version = spec.get("format_version", 1)
    if not isinstance(version, int) or isinstance(version, bool):
        raise ValueError(f"{where}: format_version must be an integer, got {repr(version)[:60]}")
    if not 1 <= version <= EXPORTED_FORMAT_VERSION:
        raise ValueError(f"{where} has format_version {version}; this ur10fd reads 1 to {EXPORTED_FORMAT_VERSION}")
    def node(parent: dict, key: str, what: str):
        if key not in parent:
            raise ValueError(f"{where} is not an exported network JSON (network.layers, network.input_mapminmax, "
                             f"normalisation): it has no {what}")
        return parent[key]

    net, norm = node(spec, "network", "network"), node(spec, "normalisation", "normalisation")
    for what, obj in (("network", net), ("normalisation", norm)):
        if not isinstance(obj, dict):
            raise ValueError(f"{where}: {what} must be an object, got {type(obj).__name__}")
    layers, mm = node(net, "layers", "network.layers"), node(net, "input_mapminmax", "network.input_mapminmax")
    if not isinstance(mm, dict):
        raise ValueError(f"{where}: network.input_mapminmax must be an object, got {type(mm).__name__}")
    layers = _list(layers, "network.layers", where)
    if not layers or len(layers) > MAX_LAYERS + 1:
        raise ValueError(f"{where}: network.layers has {len(layers)} layers; expected 1 to {MAX_LAYERS + 1}")
    shapes, acts = [], []
    for i, layer in enumerate(layers):
        if not isinstance(layer, dict) or not {"weight", "bias", "activation"} <= set(layer):
            raise ValueError(f"{where}: network.layers[{i}] must be an object with weight, bias, activation")
        w = _list(layer["weight"], f"network.layers[{i}].weight", where)
        if not w or not isinstance(w[0], list) or not w[0]:
            raise ValueError(f"{where}: network.layers[{i}].weight must be a non-empty list of rows")
        shapes.append((len(w), len(w[0])))
        acts.append(layer["activation"])
    if not all(isinstance(a, str) for a in acts) or acts[-1] != "softmax" or len(set(acts[:-1])) > 1:
        raise ValueError(f"{where}: expected hidden layers with one activation and a softmax output, "
                         f"got {repr(acts)[:200]}")
    activation = acts[0] if len(acts) > 1 else "tanh"
    if activation not in ACTIVATIONS:
        raise ValueError(f"{where}: activation must be one of {', '.join(ACTIVATIONS)}; got {repr(activation)[:60]}")
    for i in range(1, len(shapes)):
        if shapes[i][1] != shapes[i - 1][0]:
            raise ValueError(f"{where}: network.layers[{i}].weight is {shapes[i]} but the layer before has "
                             f"{shapes[i - 1][0]} outputs: the layers do not chain")
    in_features, n_classes = shapes[0][1], shapes[-1][0]
    check_widths([in_features, *[s[0] for s in shapes]], where)  # before any tensor of those sizes
    if n_classes < 2:
        raise ValueError(f"{where}: the network has {n_classes} output(s); expected at least 2 classes")
    feature_order = spec.get("feature_order")
    class_order = spec.get("class_order")
    if feature_order is not None:
        feature_order = _checks.names(_list(feature_order, "feature_order", where), in_features, "feature_order", where)
    if class_order is not None:
        class_order = _checks.names(_list(class_order, "class_order", where), n_classes, "class_order", where)
    weights = [_tensor(layer["weight"], s, f"network.layers[{i}].weight", where)
               for i, (layer, s) in enumerate(zip(layers, shapes))]
    biases = [_tensor(layer["bias"], (s[0],), f"network.layers[{i}].bias", where)
              for i, (layer, s) in enumerate(zip(layers, shapes))]
    gain = _tensor(mm.get("gain"), (in_features,), "network.input_mapminmax.gain", where)
    xoffset = _tensor(mm.get("xoffset"), (in_features,), "network.input_mapminmax.xoffset", where)
    ymin = _number(mm.get("ymin"), "network.input_mapminmax.ymin", where)
    xmin = _tensor(norm.get("xmin"), (in_features,), "normalisation.xmin", where)
    xmax = _tensor(norm.get("xmax"), (in_features,), "normalisation.xmax", where)
    eps = _number(norm.get("eps", 1e-9), "normalisation.eps", where)
    if eps <= 0:
        raise ValueError(f"{where}: normalisation.eps must be > 0, got {eps}")
    below = torch.nonzero(xmax < xmin).flatten().tolist()
    if below:
        raise ValueError(f"{where}: normalisation.xmax < xmin for feature(s) {below}; refusing a broken model")
    in_bias = ymin - xoffset * gain  # v = (u - xoffset) * gain + ymin
    if nonfinite(in_bias):
        raise ValueError(f"{where}: the input map's bias ymin - xoffset * gain overflows; refusing a broken model")
    # built (and filled) in torch's default dtype, then float64: the numbers the golden checks were made with
    model = FeedForward(in_features, n_classes, [s[0] for s in shapes[:-1]], activation, input_map=True)
    linears = [m for m in model.net if isinstance(m, nn.Linear)]
    with torch.no_grad():
        model.in_gain.copy_(gain)
        model.in_bias.copy_(in_bias)
        for lin, w, b in zip(linears, weights, biases):
            lin.weight.copy_(w)
            lin.bias.copy_(b)
    model = model.double()
    bad = {k: nonfinite(v) for k, v in model.state_dict().items() if nonfinite(v)}
    if bad:  # a finite float64 number beyond float32's range
        k = next(iter(bad))
        raise ValueError(f"{where}: {k} has {bad[k]} values beyond float32's range; refusing a broken model")
    scaler = MinMaxScaler(xmin, xmax, eps, True, feature_order or ())
    meta = {"feature_order": feature_order, "class_order": class_order, "source": str(path)}
    return model, scaler, meta


# The causal sequence models (gru, tcn, window_mlp) register themselves in MODELS (an import for
# its effect, after every name above exists: ur10fd.learn.sequence imports them).
import ur10fd.learn.sequence  # noqa: E402,F401
