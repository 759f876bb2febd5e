"""Causal sequence models: scaled features (B, T, F) -> per-time-step outputs (B, T, C).

The output at step k depends on the inputs at steps <= k only, so one model serves a whole log
in one call and a monitor sample by sample. Registered in :data:`ur10fd.learn.models.MODELS`
(``model=gru``, ``model=tcn``, ``model=window_mlp``), built like every model with the input and
output sizes from the features and the task (``in_features``, ``n_classes``: the number of
outputs, whatever the task makes of them).

- ``gru``: :class:`torch.nn.GRU` (``hidden_size``, ``num_layers``) and a linear head per step;
- ``tcn``: residual blocks of two causal dilated 1-D convolutions each (left zero padding;
  ``kernel_size``, one block per entry of ``dilations``), a linear head per step; its
  :attr:`receptive_field` is ``1 + 2 (kernel_size - 1) sum(dilations)`` samples;
- ``window_mlp``: the baseline, an MLP on the features of the last ``window`` samples
  concatenated (oldest first); before the start of a sequence the window is padded with zeros
  (``padding=zero``) or with the first sample (``padding=edge``). Its first layer is computed as
  a causal convolution of kernel ``window`` (the same arithmetic as the concatenation, without
  materialising (B, T, window * F)).

Each model's optional input map ``v = 2 u - 1`` (``input_map``, the ``mlp``'s: scaled [0, 1]
features to [-1, 1]) is applied per sample first; the padding of the TCN and the window MLP is
in the mapped units (a zero of ``v``).

**Streaming** (:meth:`SequenceModel.streaming`): a module with ``reset(batch=1)`` and
``step(x (B, F)) -> (B, C)`` (also its ``forward``) that gives, sample after sample, what the
batched model gives for the whole sequence at that step: the GRU carries its hidden state, the
TCN a ring buffer per convolution (its last ``(kernel_size - 1) dilation + 1`` inputs), the window
MLP a ring buffer of its last ``window`` inputs. The stream shares the model's parameters (it
follows later training; make it after any dtype conversion) and computes the model's eval-mode
function (no dropout). Both forms compile with :func:`torch.jit.script` (:func:`script`); the
batched form exports to ONNX (:func:`export_onnx`, dynamic batch and time).

Bad hyper-parameters are one-line ``ValueError`` s naming the field; a model over the size bounds
of :mod:`ur10fd.learn.models` (``MAX_WIDTH`` units a layer, ``MAX_LAYERS`` layers,
``MAX_PARAMETERS``) is refused before anything is allocated.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import List, Optional, Sequence

import torch
import torch.nn.functional as F
from torch import nn

from ur10fd import _checks
from ur10fd.learn.models import ACTIVATIONS, MAX_LAYERS, MAX_PARAMETERS, MAX_WIDTH, MODELS

#: The longest window / dilation a sequence model takes (samples): ``learn.windows``' bound.
MAX_SPAN = 100_000
PADDINGS = ("zero", "edge")


# --------------------------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------------------------
def _dropout(value) -> float:
    if isinstance(value, bool):
        raise ValueError(f"dropout must be a number in [0, 1), got {value!r}")
    v = _checks.finite("dropout", value)
    if not 0.0 <= v < 1.0:
        raise ValueError(f"dropout must be in [0, 1), got {value!r}")
    return v


def _act(name) -> str:
    if not isinstance(name, str) or name not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {', '.join(ACTIVATIONS)}; got {name!r}")
    return name


def _int_list(name: str, values, low: int, high: int, max_len: int) -> list[int]:
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ValueError(f"{name} must be a list of integers in [{low}, {high}], got {values!r}")
    out = []
    for i, v in enumerate(values):
        try:
            out.append(_checks.integer(name, v, low, high))
        except ValueError as exc:
            raise ValueError(f"{exc} (at [{i}])") from None
    if not 1 <= len(out) <= max_len:
        raise ValueError(f"{name} must hold 1 to {max_len} entries, got {len(out)}")
    return out


def _check_parameters(n: int, what: str) -> None:
    if n > MAX_PARAMETERS:
        raise ValueError(f"model={what}: {n} parameters, over MAX_PARAMETERS={MAX_PARAMETERS} (ur10fd.learn.models); "
                         "refusing to build it")


# --------------------------------------------------------------------------------------------
# The base
# --------------------------------------------------------------------------------------------
class SequenceModel(nn.Module):
    """Base of the causal sequence models: ``forward(x (B, T, F)) -> (B, T, C)``, output k a
    function of inputs 0..k. ``receptive_field``: how many samples an output sees (None: all of
    them, a recurrent model)."""

    kind: str = ""
    #: A causal sequence model: (B, T, F) -> (B, T, C) (the training job serves it windows).
    sequence = True

    def __init__(self, in_features: int, n_classes: int, input_map: bool):
        super().__init__()
        self.in_features = _checks.integer("in_features", in_features, 1, MAX_WIDTH)
        self.n_classes = _checks.integer("n_classes", n_classes, 1, MAX_WIDTH)
        if not isinstance(input_map, bool):
            raise ValueError(f"input_map must be true or false, got {input_map!r}")
        self.input_map = input_map
        self.register_buffer("in_gain", torch.full((in_features,), 2.0 if input_map else 1.0))
        self.register_buffer("in_bias", torch.full((in_features,), -1.0 if input_map else 0.0))
        self.receptive_field: Optional[int] = None

    def _mapped(self, x: torch.Tensor) -> torch.Tensor:
        """x (B, T, F), checked, through the input map."""
        if x.dim() != 3 or x.size(2) != self.in_features:
            raise ValueError("a sequence model takes x of shape (batch, time, " + str(self.in_features)
                             + "), got " + str(list(x.shape)))
        return x * self.in_gain + self.in_bias

    def streaming(self) -> nn.Module:
        """A fresh stream (reset to batch 1) of this model: ``reset(batch)``, ``step(x (B, F))``."""
        raise NotImplementedError


class _Stream(nn.Module):
    """Base of the streams: the step's input check."""

    def __init__(self, in_features: int, n_classes: int):
        super().__init__()
        self.in_features, self.n_classes = in_features, n_classes
        self.batch = 1

    def _check_step(self, x: torch.Tensor) -> None:
        if x.dim() != 2 or x.size(0) != self.batch or x.size(1) != self.in_features:
            raise ValueError("step takes x of shape (batch, in_features) = (" + str(self.batch) + ", "
                             + str(self.in_features) + ") (reset(batch) sets the batch), got " + str(list(x.shape)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.step(x)


def _ring_taps(length: int, kernel: int, dilation: int) -> torch.Tensor:
    """(length, kernel) int64: for a ring of ``length`` slots whose newest entry is at slot p,
    row p holds the slots of the entries ``(kernel - 1 - i) * dilation`` steps back, i = 0.. (the
    oldest first, as a convolution's weight index runs)."""
    p = torch.arange(length)[:, None]
    back = (kernel - 1 - torch.arange(kernel))[None, :] * dilation
    return (p - back) % length


# --------------------------------------------------------------------------------------------
# gru
# --------------------------------------------------------------------------------------------
@MODELS.register("gru")
class GRUModel(SequenceModel):
    """A GRU (``hidden_size`` units, ``num_layers`` layers, ``dropout`` between layers: none with
    one layer) and a linear head at every step."""

    kind = "gru"

    def __init__(self, in_features: int, n_classes: int, hidden_size: int = 64, num_layers: int = 1,
                 dropout: float = 0.0, input_map: bool = True):
        super().__init__(in_features, n_classes, input_map)
        self.hidden_size = _checks.integer("hidden_size", hidden_size, 1, MAX_WIDTH)
        self.num_layers = _checks.integer("num_layers", num_layers, 1, MAX_LAYERS)
        self.dropout = _dropout(dropout)
        H, L = self.hidden_size, self.num_layers
        n = sum(3 * ((in_features if k == 0 else H) * H + H * H + 2 * H) for k in range(L)) + (H + 1) * n_classes
        _check_parameters(n, "gru")
        self.gru = nn.GRU(in_features, H, L, batch_first=True, dropout=self.dropout if L > 1 else 0.0)
        self.head = nn.Linear(H, n_classes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y, _ = self.gru(self._mapped(x))
        return self.head(y)

    def streaming(self) -> "GRUStream":
        return GRUStream(self)


class _GRULayer(nn.Module):
    """One GRU layer's parameters (shared with the model's :class:`torch.nn.GRU`), one step."""

    def __init__(self, gru: nn.GRU, k: int):
        super().__init__()
        self.w_ih = getattr(gru, f"weight_ih_l{k}")
        self.w_hh = getattr(gru, f"weight_hh_l{k}")
        self.b_ih = getattr(gru, f"bias_ih_l{k}")
        self.b_hh = getattr(gru, f"bias_hh_l{k}")

    def forward(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        return torch.gru_cell(x, h, self.w_ih, self.w_hh, self.b_ih, self.b_hh)


class GRUStream(_Stream):
    """The GRU one sample at a time: the hidden state of every layer carried from step to step."""

    def __init__(self, model: GRUModel):
        super().__init__(model.in_features, model.n_classes)
        self.hidden_size = model.hidden_size
        self.register_buffer("in_gain", model.in_gain)  # the model's tensors (shared)
        self.register_buffer("in_bias", model.in_bias)
        self.layers = nn.ModuleList([_GRULayer(model.gru, k) for k in range(model.num_layers)])
        self.head = model.head
        self.h = [torch.zeros(1, self.hidden_size) for _ in self.layers]  # (non-empty: TorchScript infers List[Tensor])
        self.reset(1)

    @torch.jit.export
    def reset(self, batch: int = 1) -> None:
        if batch < 1:
            raise ValueError("reset takes batch >= 1, got " + str(batch))
        self.batch = batch
        w = self.head.weight
        self.h = [torch.zeros(batch, self.hidden_size, dtype=w.dtype, device=w.device) for _ in self.layers]

    @torch.jit.export
    def step(self, x: torch.Tensor) -> torch.Tensor:
        self._check_step(x)
        v = x * self.in_gain + self.in_bias
        h = self.h
        for k, layer in enumerate(self.layers):
            v = layer(v, h[k])
            h[k] = v
        return self.head(v)


# --------------------------------------------------------------------------------------------
# tcn
# --------------------------------------------------------------------------------------------
class TCNBlock(nn.Module):
    """``act(act(conv2(act(conv1(x)))) + res(x))``, both convolutions causal with dilation ``d``
    (left zero padding of ``(k - 1) d``); ``res`` a 1x1 convolution where the widths differ."""

    def __init__(self, c_in: int, c_out: int, kernel_size: int, dilation: int, activation: str, dropout: float):
        super().__init__()
        self.pad = (kernel_size - 1) * dilation
        self.kernel_size, self.dilation = kernel_size, dilation
        self.conv1 = nn.Conv1d(c_in, c_out, kernel_size, dilation=dilation)
        self.conv2 = nn.Conv1d(c_out, c_out, kernel_size, dilation=dilation)
        self.downsample = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else None
        self.act = ACTIVATIONS[activation]()
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B, C, T)
        h = self.drop(self.act(self.conv1(F.pad(x, (self.pad, 0)))))
        h = self.drop(self.act(self.conv2(F.pad(h, (self.pad, 0)))))
        res = x if self.downsample is None else self.downsample(x)
        return self.act(h + res)


@MODELS.register("tcn")
class TCN(SequenceModel):
    """A temporal convolutional network: one :class:`TCNBlock` of ``channels`` channels per entry
    of ``dilations``, ``kernel_size`` taps each, then a linear head at every step. Receptive
    field: ``1 + 2 (kernel_size - 1) sum(dilations)`` samples."""

    kind = "tcn"

    def __init__(self, in_features: int, n_classes: int, channels: int = 64, kernel_size: int = 3,
                 dilations: Sequence[int] = (1, 2, 4, 8), activation: str = "relu", dropout: float = 0.0,
                 input_map: bool = True):
        super().__init__(in_features, n_classes, input_map)
        self.channels = _checks.integer("channels", channels, 1, MAX_WIDTH)
        self.kernel_size = _checks.integer("kernel_size", kernel_size, 2, MAX_SPAN)
        self.dilations = _int_list("dilations", dilations, 1, MAX_SPAN, MAX_LAYERS)
        self.activation = _act(activation)
        self.dropout = _dropout(dropout)
        C, k = self.channels, self.kernel_size
        n, width = 0, in_features
        for _ in self.dilations:
            n += (width * k + 1) * C + (C * k + 1) * C + ((width + 1) * C if width != C else 0)
            width = C
        span = receptive_field(k, self.dilations)
        if span > MAX_SPAN:
            raise ValueError(f"kernel_size={k} and dilations={self.dilations} give a receptive field of {span} "
                             f"samples, over {MAX_SPAN}")
        _check_parameters(n + (C + 1) * n_classes, "tcn")
        self.receptive_field = span
        widths = [in_features] + [C] * len(self.dilations)
        self.blocks = nn.ModuleList([TCNBlock(widths[i], C, k, d, self.activation, self.dropout)
                                     for i, d in enumerate(self.dilations)])
        self.head = nn.Linear(C, n_classes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self._mapped(x).transpose(1, 2)
        for block in self.blocks:
            h = block(h)
        return self.head(h.transpose(1, 2))

    def streaming(self) -> "TCNStream":
        return TCNStream(self)


class _TCNBlockStep(nn.Module):
    """One :class:`TCNBlock` a sample at a time: a ring buffer of each convolution's last
    ``(k - 1) d + 1`` inputs, the taps read through a precomputed slot table (one index tensor
    per slot). ``reset`` takes views of the (shared) weights as matrices."""

    def __init__(self, block: TCNBlock):
        super().__init__()
        self.w1, self.b1 = block.conv1.weight, block.conv1.bias  # shared parameters
        self.w2, self.b2 = block.conv2.weight, block.conv2.bias
        self.has_downsample = block.downsample is not None
        ds = block.downsample
        self.wd = ds.weight if ds is not None else torch.zeros(0)
        self.bd = ds.bias if ds is not None else torch.zeros(0)
        self.act = block.act
        self.length = block.pad + 1
        self.c_in, self.c_out = self.w1.shape[1], self.w1.shape[0]
        self.taps: List[torch.Tensor] = list(_ring_taps(self.length, block.kernel_size, block.dilation).unbind(0))
        self.buf1 = torch.zeros(1, self.c_in, self.length)
        self.buf2 = torch.zeros(1, self.c_out, self.length)
        self.m1, self.m2, self.md = self._matrices()
        self.ptr = 0

    def _matrices(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The weights as matrices: views, so they follow in-place updates of the model's."""
        md = self.wd[:, :, 0] if self.has_downsample else self.wd.view(-1)
        return self.w1.reshape(self.c_out, -1), self.w2.reshape(self.c_out, -1), md

    @torch.jit.export
    def reset(self, batch: int) -> None:
        w = self.w1
        self.buf1 = torch.zeros(batch, self.c_in, self.length, dtype=w.dtype, device=w.device)
        self.buf2 = torch.zeros(batch, self.c_out, self.length, dtype=w.dtype, device=w.device)
        self.taps = [t.to(w.device) for t in self.taps]
        self.m1, self.m2, self.md = self._matrices()
        self.ptr = 0

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B, c_in) -> (B, c_out)
        p = self.ptr
        taps = self.taps[p]
        B = x.size(0)
        self.buf1[:, :, p] = x
        h = self.act(F.linear(self.buf1.index_select(2, taps).reshape(B, -1), self.m1, self.b1))
        self.buf2[:, :, p] = h
        h = self.act(F.linear(self.buf2.index_select(2, taps).reshape(B, -1), self.m2, self.b2))
        if self.has_downsample:
            res = F.linear(x, self.md, self.bd)
        else:
            res = x
        self.ptr = (p + 1) % self.length
        return self.act(h + res)


class TCNStream(_Stream):
    """The TCN one sample at a time (a ring buffer per convolution)."""

    def __init__(self, model: TCN):
        super().__init__(model.in_features, model.n_classes)
        self.register_buffer("in_gain", model.in_gain)
        self.register_buffer("in_bias", model.in_bias)
        self.blocks = nn.ModuleList([_TCNBlockStep(b) for b in model.blocks])
        self.head = model.head
        self.receptive_field = model.receptive_field
        self.reset(1)

    @torch.jit.export
    def reset(self, batch: int = 1) -> None:
        if batch < 1:
            raise ValueError("reset takes batch >= 1, got " + str(batch))
        self.batch = batch
        for block in self.blocks:
            block.reset(batch)

    @torch.jit.export
    def step(self, x: torch.Tensor) -> torch.Tensor:
        self._check_step(x)
        h = x * self.in_gain + self.in_bias
        for block in self.blocks:
            h = block(h)
        return self.head(h)


# --------------------------------------------------------------------------------------------
# window_mlp
# --------------------------------------------------------------------------------------------
@MODELS.register("window_mlp")
class WindowMLP(SequenceModel):
    """The windowed baseline: an MLP (``hidden`` widths, ``activation``) on the last ``window``
    samples' features concatenated, oldest first; before the start the window is padded with
    zeros (``padding=zero``) or the first sample (``padding=edge``)."""

    kind = "window_mlp"

    def __init__(self, in_features: int, n_classes: int, window: int = 10, hidden: Sequence[int] = (128, 128),
                 activation: str = "gelu", padding: str = "zero", dropout: float = 0.0, input_map: bool = True):
        super().__init__(in_features, n_classes, input_map)
        self.window = _checks.integer("window", window, 1, MAX_SPAN)
        self.hidden = _int_list("hidden", hidden, 1, MAX_WIDTH, MAX_LAYERS)
        self.activation = _act(activation)
        if padding not in PADDINGS:
            raise ValueError(f"padding must be one of {', '.join(PADDINGS)}; got {padding!r}")
        self.padding = padding
        self.edge = padding == "edge"
        self.dropout = _dropout(dropout)
        widths = [in_features * self.window, *self.hidden, n_classes]
        _check_parameters(sum((a + 1) * b for a, b in zip(widths[:-1], widths[1:])), "window_mlp")
        self.receptive_field = self.window
        act = ACTIVATIONS[self.activation]
        # the first layer on the window (W F inputs) as a causal convolution of kernel W
        self.first = nn.Conv1d(in_features, self.hidden[0], self.window)
        rest: list[nn.Module] = [act()]
        if self.dropout > 0:
            rest.append(nn.Dropout(self.dropout))
        for a, b in zip(self.hidden[:-1], self.hidden[1:]):
            rest += [nn.Linear(a, b), act()]
            if self.dropout > 0:
                rest.append(nn.Dropout(self.dropout))
        rest.append(nn.Linear(self.hidden[-1], n_classes))
        self.rest = nn.Sequential(*rest)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        v = self._mapped(x).transpose(1, 2)  # (B, F, T)
        if self.window > 1:
            if self.edge:
                v = torch.cat((v[:, :, :1].expand(-1, -1, self.window - 1), v), 2)
            else:
                v = F.pad(v, (self.window - 1, 0))
        return self.rest(self.first(v).transpose(1, 2))

    def streaming(self) -> "WindowStream":
        return WindowStream(self)


class WindowStream(_Stream):
    """The window MLP one sample at a time: a ring buffer of the last ``window`` (mapped) inputs."""

    def __init__(self, model: WindowMLP):
        super().__init__(model.in_features, model.n_classes)
        self.register_buffer("in_gain", model.in_gain)
        self.register_buffer("in_bias", model.in_bias)
        self.w, self.b = model.first.weight, model.first.bias  # shared parameters
        self.rest = nn.Sequential(*[m for m in model.rest if not isinstance(m, nn.Dropout)])
        self.window, self.edge = model.window, model.edge
        self.taps = _ring_taps(model.window, model.window, 1)
        self.buf = torch.zeros(1, model.in_features, model.window)
        self.ptr, self.started = 0, False
        self.receptive_field = model.receptive_field
        self.reset(1)

    @torch.jit.export
    def reset(self, batch: int = 1) -> None:
        if batch < 1:
            raise ValueError("reset takes batch >= 1, got " + str(batch))
        self.batch = batch
        w = self.w
        self.buf = torch.zeros(batch, self.in_features, self.window, dtype=w.dtype, device=w.device)
        self.taps = self.taps.to(w.device)
        self.ptr, self.started = 0, False

    @torch.jit.export
    def step(self, x: torch.Tensor) -> torch.Tensor:
        self._check_step(x)
        v = x * self.in_gain + self.in_bias
        p = self.ptr
        if self.edge and not self.started:
            self.buf = v[:, :, None].expand(-1, -1, self.window).clone()
        self.started = True
        self.buf[:, :, p] = v
        u = self.buf.index_select(2, self.taps[p]).reshape(x.size(0), -1)
        self.ptr = (p + 1) % self.window
        return self.rest(F.linear(u, self.w.reshape(self.w.size(0), -1), self.b))


# --------------------------------------------------------------------------------------------
# Export
# --------------------------------------------------------------------------------------------
SEQUENCE_MODELS = ("gru", "tcn", "window_mlp")


def script(module: nn.Module) -> torch.jit.ScriptModule:
    """``torch.jit.script`` of a sequence model or of its stream (TorchScript's deprecation warning
    silenced: it still works)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return torch.jit.script(module)


def export_onnx(model: SequenceModel, path: str | Path, opset: int = 17, example_len: int = 16) -> Path:
    """The batched form as ONNX: input ``features`` (batch, time, F), output ``outputs`` (batch,
    time, C), both axes dynamic. Needs the ``onnx`` package (one-line ``ValueError`` without)."""
    try:
        import onnx  # noqa: F401  (the exporter needs it)
    except ImportError:
        raise ValueError("ONNX export needs the onnx package (pip install onnx onnxruntime)") from None
    if not isinstance(model, SequenceModel):
        raise ValueError(f"export_onnx takes a sequence model ({', '.join(SEQUENCE_MODELS)}), "
                         f"got {type(model).__name__}")
    path = Path(path)
    dtype = next(model.parameters()).dtype
    example = torch.zeros(2, _checks.integer("example_len", example_len, 1, 4096), model.in_features, dtype=dtype)
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            torch.onnx.export(model, (example,), str(path), dynamo=False, opset_version=int(opset),
                              input_names=["features"], output_names=["outputs"],
                              dynamic_axes={"features": {0: "batch", 1: "time"}, "outputs": {0: "batch", 1: "time"}})
    finally:
        model.train(was_training)
    return path


def stream_sequence(stream: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """Run ``stream`` (reset to x's batch first) over x (B, T, F) step by step -> (B, T, C)."""
    stream.reset(x.shape[0])
    return torch.stack([stream.step(x[:, k]) for k in range(x.shape[1])], 1)


def receptive_field(kernel_size: int, dilations: Sequence[int]) -> int:
    """A :class:`TCN`'s receptive field in samples: ``1 + 2 (kernel_size - 1) sum(dilations)``."""
    return 1 + 2 * (int(kernel_size) - 1) * sum(int(d) for d in dilations)
