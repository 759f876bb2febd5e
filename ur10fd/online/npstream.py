"""NumPy forms of the models' per-sample step for the online monitor: a GRU step (the hidden state
carried), a TCN step (a ring buffer per convolution), a window-MLP step (a ring buffer of its
window) and a per-sample feed-forward network, each on preallocated buffers in the model's
dtype, with the arithmetic of the model's own streaming form (:meth:`SequenceModel.streaming`).

A PyTorch call costs microseconds of dispatch whatever its size, so a TCN step of four blocks
through ``TCNStream`` takes ~300 us; the same step here takes a few tens. :func:`numpy_step`
returns None for a model it does not know (the monitor then steps the model's torch stream), and
:class:`ur10fd.online.streaming.StreamDiagnoser` checks the result against the batched model at
construction.
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np
import torch

from ur10fd.learn.models import ACTIVATIONS, FeedForward
from ur10fd.learn.sequence import GRUModel, TCN, TCNBlock, WindowMLP, _ring_taps
from ur10fd.online.sample import _numpy_activation


def _np(t: torch.Tensor, dtype) -> np.ndarray:
    return np.ascontiguousarray(t.detach().cpu().numpy().astype(dtype))


def _aug(weight: torch.Tensor, bias: torch.Tensor, dtype) -> np.ndarray:
    """``[W | b]`` (out, in + 1): one matrix product on an input with a trailing 1 adds the bias."""
    return np.ascontiguousarray(np.hstack([_np(weight, dtype), _np(bias, dtype)[:, None]]))


def _ones_tail(n: int, dtype) -> tuple[np.ndarray, np.ndarray]:
    """A buffer of n + 1 entries whose last is 1, and the view of its first n."""
    full = np.zeros(n + 1, dtype=dtype)
    full[-1] = 1
    return full, full[:n]


def _np_dtype(model: torch.nn.Module):
    dtype = next(model.parameters()).dtype
    return {torch.float64: np.float64, torch.float32: np.float32}.get(dtype)


class _Step:
    """Base: ``reset()``, ``step(u (F,) float64 scaled features) -> (C,)`` outputs in the model's
    dtype (a view of an internal buffer, overwritten by the next step). Every matrix product
    carries its bias as a last column against a trailing 1 of its input buffer."""

    def __init__(self, model: torch.nn.Module, dtype):
        self.dtype = dtype
        self._gain = _np(model.in_gain, dtype)
        self._bias = _np(model.in_bias, dtype)
        self._v_full, self._v = _ones_tail(self._gain.shape[0], dtype)

    def _map(self, u: np.ndarray) -> None:
        v = self._v  # the model's input map v = u * gain + bias, in its dtype (as its stream)
        v[:] = u
        v *= self._gain
        v += self._bias

    def reset(self) -> None:
        pass


class _Dense:
    """A chain of Linear layers with an activation after each but the last (``acts`` per layer:
    the in-place NumPy activation or None), reading ``x_full`` (its input with a trailing 1)."""

    def __init__(self, linears: list, acts: list, dtype):
        self.W = [_aug(m.weight, m.bias, dtype) for m in linears]
        bufs = [_ones_tail(w.shape[0], dtype) for w in self.W]
        self.full = [b[0] for b in bufs]
        self.h = [b[1] for b in bufs]
        self.tmp = [np.empty(w.shape[0], dtype=dtype) for w in self.W]
        self.acts = acts

    def __call__(self, x_full: np.ndarray) -> np.ndarray:
        for W, full, h, tmp, act in zip(self.W, self.full, self.h, self.tmp, self.acts):
            np.dot(W, x_full, out=h)
            if act is not None:
                act(h, tmp)
            x_full = full
        return h


def _sequential(modules, activation: str, dtype) -> Optional[_Dense]:
    """A Sequential of Linear / the activation / Dropout (eval: identity) as a :class:`_Dense`;
    None if it holds anything else or its activations do not alternate with the layers."""
    act = _numpy_activation(activation)
    kind = ACTIVATIONS[activation]
    linears, acts = [], []
    for m in modules:
        if isinstance(m, torch.nn.Linear):
            linears.append(m)
            acts.append(None)
        elif isinstance(m, kind):
            if not acts or acts[-1] is not None:
                return None
            acts[-1] = act
        elif not isinstance(m, torch.nn.Dropout):
            return None
    if act is None or not linears:
        return None
    return _Dense(linears, acts, dtype)


class FeedForwardStep(_Step):
    """A per-sample :class:`~ur10fd.learn.models.FeedForward` network (no state): its logits."""

    def __init__(self, model: FeedForward, dtype):
        super().__init__(model, dtype)
        self.net = _sequential(list(model.net), model.activation, dtype)
        if self.net is None:
            raise ValueError("unsupported network")

    def step(self, u: np.ndarray) -> np.ndarray:
        self._map(u)
        return self.net(self._v_full)


def _sigmoid(h: np.ndarray) -> None:
    np.negative(h, out=h)
    np.exp(h, out=h)
    h += 1
    np.reciprocal(h, out=h)


class GRUStep(_Step):
    """:class:`~ur10fd.learn.sequence.GRUStream` in NumPy: per layer ``r, z = sigmoid(W_i x + b_i
    + W_h h + b_h)`` (their first two thirds), ``n = tanh(W_in x + b_in + r (W_hn h + b_hn))``,
    ``h = n + z (h - n)`` (torch's gate order r, z, n), then the linear head."""

    def __init__(self, model: GRUModel, dtype):
        super().__init__(model, dtype)
        H = self.H = model.hidden_size
        g = model.gru
        self.layers = [(_aug(getattr(g, f"weight_ih_l{k}"), getattr(g, f"bias_ih_l{k}"), dtype),
                        _aug(getattr(g, f"weight_hh_l{k}"), getattr(g, f"bias_hh_l{k}"), dtype))
                       for k in range(model.num_layers)]
        self.hs = [_ones_tail(H, dtype) for _ in self.layers]
        self._gi = np.empty(3 * H, dtype=dtype)
        self._gh = np.empty(3 * H, dtype=dtype)
        self._t = np.empty(H, dtype=dtype)
        gi, gh = self._gi, self._gh
        self._rz, self._n, self._r, self._z = gi[:2 * H], gi[2 * H:], gi[:H], gi[H:2 * H]
        self._ghrz, self._ghn = gh[:2 * H], gh[2 * H:]
        self._head = _aug(model.head.weight, model.head.bias, dtype)
        self._out = np.empty(self._head.shape[0], dtype=dtype)

    def reset(self) -> None:
        for _, h in self.hs:
            h[:] = 0

    def step(self, u: np.ndarray) -> np.ndarray:
        self._map(u)
        x_full = self._v_full
        gi, gh, t, rz, n = self._gi, self._gh, self._t, self._rz, self._n
        for (w_ih, w_hh), (h_full, h) in zip(self.layers, self.hs):
            np.dot(w_ih, x_full, out=gi)
            np.dot(w_hh, h_full, out=gh)
            rz += self._ghrz
            _sigmoid(rz)
            np.multiply(self._r, self._ghn, out=t)
            n += t
            np.tanh(n, out=n)
            np.subtract(h, n, out=t)
            t *= self._z
            np.add(n, t, out=h)
            x_full = h_full
        np.dot(self._head, x_full, out=self._out)
        return self._out


class _TCNBlockStep:
    """One :class:`~ur10fd.learn.sequence.TCNBlock` a sample at a time: a ring of each convolution's
    last ``(k - 1) d + 1`` inputs, the taps gathered (oldest first) through the slot table the
    torch stream uses, one matrix product per convolution. :meth:`bind` names its input buffer
    (with a trailing 1); its output is :attr:`h2_full` (likewise)."""

    def __init__(self, block: TCNBlock, activation: str, dtype):
        L = self.L = block.pad + 1
        self.w1 = _aug(block.conv1.weight.reshape(block.conv1.weight.shape[0], -1), block.conv1.bias, dtype)
        self.w2 = _aug(block.conv2.weight.reshape(block.conv2.weight.shape[0], -1), block.conv2.bias, dtype)
        ds = block.downsample
        self.wd = None if ds is None else _aug(ds.weight[:, :, 0], ds.bias, dtype)
        c_out, c_in, k = block.conv1.weight.shape
        self.taps = [np.ascontiguousarray(t.numpy()) for t in _ring_taps(L, k, block.dilation).unbind(0)]
        self.buf1 = np.zeros((c_in, L), dtype=dtype)
        self.buf2 = np.zeros((c_out, L), dtype=dtype)
        self.s1_full, s1 = _ones_tail(c_in * k, dtype)
        self.s2_full, s2 = _ones_tail(c_out * k, dtype)
        self.s1, self.s2 = s1.reshape(c_in, k), s2.reshape(c_out, k)
        self.h1 = np.empty(c_out, dtype=dtype)
        self.h2_full, self.h2 = _ones_tail(c_out, dtype)
        self.r = np.empty(c_out, dtype=dtype)
        self.tmp = np.empty(c_out, dtype=dtype)
        self.act: Callable = _numpy_activation(activation)
        self.ptr = 0

    def bind(self, x_full: np.ndarray) -> None:
        self.x_full, self.x = x_full, x_full[:-1]

    def reset(self) -> None:
        self.buf1[:] = 0
        self.buf2[:] = 0
        self.ptr = 0

    def __call__(self) -> None:
        p = self.ptr
        taps = self.taps[p]
        h1, h2 = self.h1, self.h2
        self.buf1[:, p] = self.x
        np.take(self.buf1, taps, axis=1, out=self.s1, mode="clip")
        np.dot(self.w1, self.s1_full, out=h1)
        self.act(h1, self.tmp)
        self.buf2[:, p] = h1
        np.take(self.buf2, taps, axis=1, out=self.s2, mode="clip")
        np.dot(self.w2, self.s2_full, out=h2)
        self.act(h2, self.tmp)
        if self.wd is not None:
            np.dot(self.wd, self.x_full, out=self.r)
            h2 += self.r
        else:
            h2 += self.x
        self.act(h2, self.tmp)
        self.ptr = (p + 1) % self.L


class TCNStep(_Step):
    """:class:`~ur10fd.learn.sequence.TCNStream` in NumPy: the blocks' ring buffers, the linear head."""

    def __init__(self, model: TCN, dtype):
        super().__init__(model, dtype)
        if _numpy_activation(model.activation) is None:
            raise ValueError("unsupported activation")
        self.blocks = [_TCNBlockStep(b, model.activation, dtype) for b in model.blocks]
        x_full = self._v_full
        for b in self.blocks:
            b.bind(x_full)
            x_full = b.h2_full
        self._last = x_full
        self._head = _aug(model.head.weight, model.head.bias, dtype)
        self._out = np.empty(self._head.shape[0], dtype=dtype)

    def reset(self) -> None:
        for b in self.blocks:
            b.reset()

    def step(self, u: np.ndarray) -> np.ndarray:
        self._map(u)
        for b in self.blocks:
            b()
        np.dot(self._head, self._last, out=self._out)
        return self._out


class WindowStep(_Step):
    """:class:`~ur10fd.learn.sequence.WindowStream` in NumPy: a ring of the last ``window`` mapped
    inputs (filled with the first one at the start with ``padding=edge``), the first layer as one
    matrix product on the window oldest first, then the rest of the MLP."""

    def __init__(self, model: WindowMLP, dtype):
        super().__init__(model, dtype)
        W = self.window = model.window
        self.edge = model.edge
        self.w = _aug(model.first.weight.reshape(model.first.weight.shape[0], -1), model.first.bias, dtype)
        self.taps = [np.ascontiguousarray(t.numpy()) for t in _ring_taps(W, W, 1).unbind(0)]
        F = model.in_features
        self.buf = np.zeros((F, W), dtype=dtype)
        self.s_full, s = _ones_tail(F * W, dtype)
        self.s = s.reshape(F, W)
        self.h0_full, self.h0 = _ones_tail(self.w.shape[0], dtype)
        self.tmp = np.empty(self.w.shape[0], dtype=dtype)
        self.act = _numpy_activation(model.activation)
        rest = list(model.rest)
        if not rest or not isinstance(rest[0], ACTIVATIONS[model.activation]):
            raise ValueError("unsupported network")
        self.rest = _sequential(rest[1:], model.activation, dtype)
        if self.rest is None or self.act is None:
            raise ValueError("unsupported network")
        self.ptr, self.started = 0, False

    def reset(self) -> None:
        self.buf[:] = 0
        self.ptr, self.started = 0, False

    def step(self, u: np.ndarray) -> np.ndarray:
        self._map(u)
        v = self._v
        p = self.ptr
        if self.edge and not self.started:
            self.buf[:] = v[:, None]
        self.started = True
        self.buf[:, p] = v
        np.take(self.buf, self.taps[p], axis=1, out=self.s, mode="clip")
        np.dot(self.w, self.s_full, out=self.h0)
        self.act(self.h0, self.tmp)
        self.ptr = (p + 1) % self.window
        return self.rest(self.h0_full)


def numpy_step(model: torch.nn.Module) -> Optional[_Step]:
    """The NumPy step of ``model`` (a :class:`GRUModel`, :class:`TCN`, :class:`WindowMLP` or
    per-sample :class:`FeedForward`) in its dtype (float32 or float64), or None for a model,
    layer or activation it does not know."""
    dtype = _np_dtype(model)
    if dtype is None:
        return None
    kinds = ((GRUModel, GRUStep), (TCN, TCNStep), (WindowMLP, WindowStep), (FeedForward, FeedForwardStep))
    for cls, step in kinds:
        if type(model) is cls:
            try:
                return step(model, dtype)
            except ValueError:  # a layer or activation the NumPy form does not have
                return None
    return None


class TorchStep:
    """The model's own per-sample form through torch: a sequence model's stream
    (:meth:`SequenceModel.streaming`, reset to batch 1), or a per-sample model called on a batch of
    one. ``step(u (F,) float64)`` -> (C,) outputs in the model's dtype (NumPy view)."""

    def __init__(self, model: torch.nn.Module, sequence: bool):
        self.dtype = next(model.parameters()).dtype
        self.model = model
        with torch.inference_mode():
            try:
                self.stream = model.streaming() if sequence else None
            except NotImplementedError:
                raise ValueError(f"the sequence model {type(model).__name__} has no streaming form (its streaming() "
                                 "is not implemented): the monitor runs a model one sample at a time; give it one "
                                 "(ur10fd.learn.sequence: reset(batch), step(x)) or score it with evaluate") from None

    def reset(self) -> None:
        if self.stream is not None:
            with torch.inference_mode():
                self.stream.reset(1)

    def step(self, u: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            x = torch.from_numpy(np.asarray(u, dtype=np.float64)).to(self.dtype)[None]
            out = self.stream.step(x) if self.stream is not None else self.model(x)
        return out[0].numpy()
