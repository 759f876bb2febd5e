"""K models of one architecture trained as one computation (issue 13's batched training).

:class:`BatchedFeedForward` holds K members of one :class:`~ur10fd.learn.models.FeedForward`
architecture. Every member's parameters are one row of a flat ``(K, P)`` tensor, in the order and
layout of ``FeedForward.parameters()`` (``net.0.weight`` row-major, ``net.0.bias``, ``net.2.weight``,
...): member k is ``torch.nn.utils.parameters_to_vector(member.parameters())``. Each member has its
own data batch: inputs ``(K, B, F)``, targets ``(K, B)``.

The step is written out by hand rather than through autograd (the formulations are compared by
``python -m ur10fd.bench.batched --formulations``): at these sizes a step is bound by
per-operation dispatch, and autograd's bookkeeping costs more than the arithmetic. The activations run feature-major, ``(K, features, B)``, so every product is a
``torch.bmm`` of a small ``(out, in)`` weight with a wide ``(in, B)`` block (on one thread of this
CPU 1.5x to 7x faster per product than the batch-major ``(B, in) x (in, out)`` of ``nn.Linear``).
The gradients use the primitives autograd would call (``tanh_backward``, ``sigmoid_backward``,
``threshold_backward``, the softmax cross-entropy's ``softmax - onehot``), per member: the loss is
the sum of the members' mean losses, so no gradient mixes across members. Activations without a
hand-written backward (``gelu``, ``silu``) and losses other than the softmax cross-entropy go
through autograd instead (:meth:`BatchedFeedForward.loss_and_grad`), per member as well.

Fastest: :func:`compile_adam_step` / :func:`compile_loss_and_grad`, the same step as one
``torch.compile`` graph with the backward's products as fused reductions (eager fallback if
compiling fails), and ``fast_tanh=True`` (tanh as ``2 sigmoid(2z) - 1``; torch's tanh is the
single most expensive operation of the step on this CPU).

:class:`BatchedAdam` is ``torch.optim.Adam`` per member, and :class:`BatchedTrainGDX` is
:class:`ur10fd.learn.optim.TrainGDX` per member (its own learning rate, momentum and step
rejection). Both take an ``active`` mask: a member whose entry is False does not change at all
(weights, moments, step count, learning rate), which is how an early-stopped member stops while the
others go on. Each can hand a member's state out as the state dict of the unbatched optimiser
(:meth:`member_state_dict`) and take one in (:meth:`load_member_state_dict`), for checkpoints
that look like an unbatched job's and resumes either way.
"""

from __future__ import annotations

import copy
import logging
import math
from typing import Callable, Optional, Sequence, Union

import torch
from torch import nn

from ur10fd.learn.models import ACTIVATIONS, FeedForward

#: Activations with a hand-written backward (the others use autograd).
MANUAL_ACTIVATIONS = ("tanh", "sigmoid", "relu")

PerMember = Union[float, Sequence[float], torch.Tensor]


def _per_member(name: str, value: PerMember, k: int) -> torch.Tensor:
    """A scalar or K values as a (K,) float64 tensor; one line otherwise."""
    t = torch.as_tensor(value, dtype=torch.float64).detach().clone().reshape(-1)
    if t.numel() == 1:
        t = t.expand(k).clone()
    if t.numel() != k:
        raise ValueError(f"{name} must be one number or {k} (one per member), got {t.numel()}")
    if not bool(torch.isfinite(t).all()):
        raise ValueError(f"{name} must be finite, got {t.tolist()}")
    return t


def _mask(active: Optional[torch.Tensor], k: int) -> Optional[torch.Tensor]:
    """None when every member is active, else a (K,) bool tensor."""
    if active is None:
        return None
    a = torch.as_tensor(active, dtype=torch.bool).reshape(-1)
    if a.numel() != k:
        raise ValueError(f"active must have {k} entries (one per member), got {a.numel()}")
    return None if bool(a.all()) else a


# --------------------------------------------------------------------------------------------
# The computation, as functions of tensors (the classes below hold the tensors; the compiled
# cores call these on their own arguments, so one compiled graph serves every group of a shape)
# --------------------------------------------------------------------------------------------
def _views(flat: torch.Tensor, widths: Sequence[int]) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    """The per-layer views of ``flat`` (K, P): weights (K, out, in), biases (K, out, 1)."""
    K, off = flat.shape[0], 0
    weights, biases = [], []
    for a, b in zip(widths[:-1], widths[1:]):
        weights.append(flat[:, off:off + a * b].view(K, b, a))
        off += a * b
        biases.append(flat[:, off:off + b].unsqueeze(-1))
        off += b
    return weights, biases


def _hidden(z: torch.Tensor, activation: str, fast_tanh: bool) -> torch.Tensor:
    if activation == "tanh":
        if fast_tanh:  # 2 sigmoid(2z) - 1: about 3x faster than torch.tanh here, a few ulps of 1 off
            t = torch.sigmoid(z * 2)
            return t * 2 - 1 if torch.is_grad_enabled() else t.mul_(2).sub_(1)
        return torch.tanh(z)
    if activation == "sigmoid":
        return torch.sigmoid(z)
    if activation == "relu":
        return torch.relu(z)
    return ACTIVATIONS[activation]()(z)


def _forward_fm(weights, biases, gain: torch.Tensor, bias: torch.Tensor, X: torch.Tensor, activation: str,
                fast_tanh: bool) -> list[torch.Tensor]:
    """[input-mapped (K, B, F) batch-major, hidden activations (K, width, B) ..., logits (K, C, B)].

    The input map runs batch-major (as the inputs come) and enters the first product transposed
    (``bmm`` takes a transposed operand as it is); from there on everything is feature-major."""
    acts = [X * gain.unsqueeze(1) + bias.unsqueeze(1)]
    last = len(weights) - 1
    for i, (W, b) in enumerate(zip(weights, biases)):
        z = torch.baddbmm(b, W, acts[-1].transpose(1, 2) if i == 0 else acts[-1])
        acts.append(z if i == last else _hidden(z, activation, fast_tanh))
    return acts


def _ce_loss_grad(weights, biases, gain, bias, X, y, activation: str, fast_tanh: bool, scale: float,
                  fused: bool) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-member mean softmax cross-entropy (times ``scale``) and its gradient (K, P), by hand.

    ``fused``: the backward's products as broadcast-multiply-sums, for ``torch.compile`` (inductor
    makes each one loop over the batch, never materialised; in eager they would be)."""
    K, B = X.shape[0], X.shape[1]
    acts = _forward_fm(weights, biases, gain, bias, X, activation, fast_tanh)
    lp = torch.log_softmax(acts[-1], 1)  # (K, C, B)
    idx = y.reshape(K, 1, B).to(torch.int64)
    losses = lp.gather(1, idx).mean((1, 2)).neg()
    # softmax minus the one-hot of the targets, over B: d(mean CE) / d logits
    d = lp.exp().scatter_add(1, idx, torch.full((K, 1, B), -1.0, dtype=lp.dtype)) * (scale / B)
    if scale != 1.0:
        losses = losses * scale
    grads: list[torch.Tensor] = []
    for i in range(len(weights) - 1, -1, -1):
        h = acts[i] if i > 0 else acts[0].transpose(1, 2)  # acts[0] is batch-major
        grads.append(d.sum(2))
        if fused:
            grads.append((d.unsqueeze(2) * h.unsqueeze(1)).sum(-1).reshape(K, -1))
        else:
            grads.append(torch.bmm(d, h.transpose(1, 2)).view(K, -1))
        if i > 0:
            if fused:
                dh = (weights[i].unsqueeze(-1) * d.unsqueeze(2)).sum(1)
            else:
                dh = torch.bmm(weights[i].transpose(1, 2), d)
            if activation == "tanh":
                d = torch.ops.aten.tanh_backward(dh, h)
            elif activation == "sigmoid":
                d = torch.ops.aten.sigmoid_backward(dh, h)
            else:
                d = torch.ops.aten.threshold_backward(dh, h, 0)
    return losses, torch.cat(grads[::-1], 1)


def _adam_update(flat, exp_avg, exp_avg_sq, steps, lr, weight_decay, grad, mask: Optional[torch.Tensor],
                 beta1: float, beta2: float, eps: float, decay: bool) -> None:
    """torch.optim.Adam's update of every row (member) of ``flat``, in place, as its fused CPU
    kernel computes it (step size and bias corrections in float64, then in the parameters'
    dtype); ``mask`` None (every member) or (K,) bool: the other rows stay bit for bit."""
    dt = flat.dtype
    steps += 1 if mask is None else mask.to(torch.float64)
    if decay:
        grad = grad + flat * weight_decay.to(dt)[:, None]
    bc1 = 1 - beta1 ** steps
    bc2_sqrt = (1 - beta2 ** steps).sqrt().to(dt)[:, None]
    neg_step_size = (-lr / bc1).to(dt)[:, None]
    if mask is None:
        exp_avg.lerp_(grad, 1 - beta1)
        exp_avg_sq.mul_(beta2).addcmul_(grad * (1 - beta2), grad)
        denom = (exp_avg_sq.sqrt() / bc2_sqrt).add_(eps)
        flat.addcdiv_(exp_avg * neg_step_size, denom)
        return
    # some members stopped: compute every row, keep the stopped members' old rows (their
    # coefficients may be inf / nan for a member that never stepped: discarded)
    keep = mask[:, None]
    m_new = torch.lerp(exp_avg, grad, 1 - beta1)
    v_new = (exp_avg_sq * beta2).addcmul_(grad * (1 - beta2), grad)
    denom = (v_new.sqrt() / bc2_sqrt).add_(eps)
    p_new = torch.addcdiv(flat, m_new * neg_step_size, denom)
    exp_avg.copy_(torch.where(keep, m_new, exp_avg))
    exp_avg_sq.copy_(torch.where(keep, v_new, exp_avg_sq))
    flat.copy_(torch.where(keep, p_new, flat))


class BatchedFeedForward(nn.Module):
    """K fully connected nets of one architecture (see the module docstring).

    ``flat`` (K, P) holds the parameters, ``in_gain`` / ``in_bias`` (K, F) each member's fixed
    input map. Build it with :meth:`from_members` from K independently built
    :class:`FeedForward` modules (member k is then exactly the model its own seed built) and get a
    member back as a plain :class:`FeedForward` with :meth:`member`.
    """

    def __init__(self, n_members: int = 1, in_features: int = 6, n_classes: int = 7, hidden: Sequence[int] = (13, 13),
                 activation: str = "tanh", dtype: torch.dtype = torch.float32, fast_tanh: bool = False):
        super().__init__()
        if n_members < 1:
            raise ValueError(f"n_members must be >= 1, got {n_members}")
        hidden = [int(h) for h in hidden]
        if in_features < 1 or n_classes < 2 or any(h < 1 for h in hidden):
            raise ValueError(f"need in_features >= 1, n_classes >= 2 and hidden widths >= 1, got {in_features}, "
                             f"{n_classes} and {hidden}")
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {', '.join(ACTIVATIONS)}; got {activation!r}")
        self.n_members, self.in_features, self.n_classes = int(n_members), int(in_features), int(n_classes)
        self.hidden, self.activation = hidden, activation
        self.fast_tanh = bool(fast_tanh)
        self.widths = [self.in_features, *hidden, self.n_classes]
        self.n_params = sum((a + 1) * b for a, b in zip(self.widths[:-1], self.widths[1:]))
        self.register_buffer("flat", torch.zeros(self.n_members, self.n_params, dtype=dtype))
        self.register_buffer("in_gain", torch.ones(self.n_members, self.in_features, dtype=dtype))
        self.register_buffer("in_bias", torch.zeros(self.n_members, self.in_features, dtype=dtype))
        self._refresh()

    # ----------------------------------------------------------------------------------------
    def _refresh(self) -> None:
        """The per-layer views of ``flat`` (:func:`_views`); rebuilt whenever the buffers are
        replaced (``.to``, ``.double``)."""
        self.weights, self.biases = _views(self.flat, self.widths)

    def _apply(self, fn, *args, **kwargs):
        out = super()._apply(fn, *args, **kwargs)
        self._refresh()
        return out

    @property
    def dtype(self) -> torch.dtype:
        return self.flat.dtype

    # ----------------------------------------------------------------------------------------
    @classmethod
    def from_members(cls, members: Sequence[FeedForward], fast_tanh: bool = False) -> "BatchedFeedForward":
        """Stack K :class:`FeedForward` modules of one architecture, dtype and activation (no
        dropout: its random numbers could not follow each member's own stream). ``fast_tanh``:
        tanh as ``2 sigmoid(2z) - 1`` (about 3x faster than ``torch.tanh`` on this CPU; absolute
        error up to 2e-7 in float32, 4e-16 in float64, against ``torch.tanh``'s 3e-8 and 0)."""
        members = list(members)
        if not members:
            raise ValueError("from_members needs at least one FeedForward")
        first = members[0]
        for i, m in enumerate(members):
            if not isinstance(m, FeedForward):
                raise ValueError(f"members[{i}] is a {type(m).__name__}, not a FeedForward")
            if any(isinstance(layer, nn.Dropout) for layer in m.net):
                raise ValueError(f"members[{i}] has dropout: batched training supports FeedForward without dropout")
        linears = [[layer for layer in m.net if isinstance(layer, nn.Linear)] for m in members]
        widths = [first.in_features] + [lin.out_features for lin in linears[0]]
        for i, (m, lins) in enumerate(zip(members, linears)):
            w = [m.in_features] + [lin.out_features for lin in lins]
            if w != widths or m.activation != first.activation:
                raise ValueError(f"members[{i}] is {w} {m.activation}, members[0] is {widths} {first.activation}: "
                                 "a batched group needs one architecture")
            if m.in_gain.dtype != first.in_gain.dtype or any(p.dtype != first.in_gain.dtype for p in m.parameters()):
                raise ValueError(f"members[{i}] has another dtype than members[0]: a batched group needs one dtype")
        out = cls(len(members), widths[0], widths[-1], widths[1:-1], first.activation, dtype=first.in_gain.dtype,
                  fast_tanh=fast_tanh)
        with torch.no_grad():
            for k, m in enumerate(members):
                out.flat[k].copy_(torch.cat([p.detach().reshape(-1) for p in m.parameters()]))
                out.in_gain[k].copy_(m.in_gain)
                out.in_bias[k].copy_(m.in_bias)
        return out

    def member(self, k: int) -> FeedForward:
        """Member ``k`` as a plain :class:`FeedForward` (a copy, in this model's dtype; the global
        random state is left as it was)."""
        if not 0 <= int(k) < self.n_members:
            raise ValueError(f"member index must be in [0, {self.n_members}), got {k}")
        with torch.random.fork_rng(devices=[]):
            m = FeedForward(self.in_features, self.n_classes, self.hidden, self.activation)
        m = m.to(self.dtype)
        with torch.no_grad():
            torch.nn.utils.vector_to_parameters(self.flat[k].clone(), m.parameters())
            m.in_gain.copy_(self.in_gain[k])
            m.in_bias.copy_(self.in_bias[k])
        return m

    def member_state_dict(self, k: int) -> dict:
        """Member ``k``'s ``FeedForward.state_dict()`` (copies): what an unbatched job's checkpoint holds."""
        return self.member(k).state_dict()

    @torch.no_grad()
    def load_member_state_dict(self, k: int, state: dict) -> None:
        """Set member ``k`` from a ``FeedForward.state_dict()`` of this architecture."""
        m = self.member(k)
        try:
            m.load_state_dict(state)
        except RuntimeError as exc:
            raise ValueError(f"member {k}: not a state of this {self.widths} {self.activation} architecture: "
                             f"{str(exc).splitlines()[0][:200]}") from None
        self.flat[k].copy_(torch.cat([p.detach().reshape(-1) for p in m.parameters()]))
        self.in_gain[k].copy_(m.in_gain)
        self.in_bias[k].copy_(m.in_bias)

    # ----------------------------------------------------------------------------------------
    def _check_input(self, X: torch.Tensor) -> None:
        if X.dim() != 3 or X.shape[0] != self.n_members or X.shape[2] != self.in_features:
            raise ValueError(f"inputs must be (K={self.n_members}, batch, F={self.in_features}), got {tuple(X.shape)}")

    def _forward_fm(self, X: torch.Tensor, weights, biases) -> list[torch.Tensor]:
        return _forward_fm(weights, biases, self.in_gain, self.in_bias, X, self.activation, self.fast_tanh)

    @torch.no_grad()
    def forward(self, X: torch.Tensor) -> torch.Tensor:
        """Logits (K, B, C) of inputs (K, B, F), member k on ``X[k]`` (no gradient)."""
        self._check_input(X)
        X = X.to(self.dtype)
        return self._forward_fm(X, self.weights, self.biases)[-1].transpose(1, 2)

    # ----------------------------------------------------------------------------------------
    def loss_and_grad(self, X: torch.Tensor, y: torch.Tensor, loss_scale: float = 1.0,
                      loss_fn: Optional[Callable[[torch.Tensor, torch.Tensor], torch.Tensor]] = None
                      ) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-member losses (K,) and their gradients (K, P), ``flat``'s layout.

        ``loss_fn=None`` is the softmax cross-entropy on class indices ``y`` (K, B) (the
        ``fault_class`` task's ``nn.CrossEntropyLoss``, mean over the batch); any other
        ``loss_fn(outputs (B, C), targets_k) -> scalar`` (a task's ``loss``) is applied per member
        through autograd. ``loss_scale`` multiplies every member's loss (``optim.perf=element``).
        """
        self._check_input(X)
        if len(y) != self.n_members or y.shape[1] != X.shape[1]:
            raise ValueError(f"targets must be (K={self.n_members}, batch={X.shape[1]}, ...), got {tuple(y.shape)}")
        X = X.to(self.dtype)
        if loss_fn is None and self.activation in MANUAL_ACTIVATIONS:
            with torch.no_grad():
                return self._manual(X, y, float(loss_scale))
        return self._autograd(X, y, float(loss_scale), loss_fn)

    def _manual(self, X: torch.Tensor, y: torch.Tensor, scale: float) -> tuple[torch.Tensor, torch.Tensor]:
        return _ce_loss_grad(self.weights, self.biases, self.in_gain, self.in_bias, X, y, self.activation,
                             self.fast_tanh, scale, False)

    def _autograd(self, X, y, scale, loss_fn) -> tuple[torch.Tensor, torch.Tensor]:
        K, off = self.n_members, 0
        with torch.enable_grad():
            leaf = self.flat.detach().requires_grad_(True)
            weights, biases = [], []
            for a, b in zip(self.widths[:-1], self.widths[1:]):
                weights.append(leaf[:, off:off + a * b].view(K, b, a))
                off += a * b
                biases.append(leaf[:, off:off + b].unsqueeze(-1))
                off += b
            logits = self._forward_fm(X, weights, biases)[-1].transpose(1, 2)  # (K, B, C)
            if loss_fn is None:
                losses = nn.functional.cross_entropy(logits.reshape(-1, self.n_classes), y.reshape(-1),
                                                     reduction="none").view(K, -1).mean(1)
            else:
                losses = torch.stack([loss_fn(logits[k], y[k]) for k in range(K)])
            if scale != 1.0:
                losses = losses * scale
            (grad,) = torch.autograd.grad(losses.sum(), leaf)
        return losses.detach(), grad

    def closure(self, X: torch.Tensor, y: torch.Tensor, loss_scale: float = 1.0, loss_fn=None
                ) -> Callable[[], tuple[torch.Tensor, torch.Tensor]]:
        """A closure for :class:`BatchedTrainGDX`: the losses and gradients at the current weights."""
        return lambda: self.loss_and_grad(X, y, loss_scale, loss_fn)


# --------------------------------------------------------------------------------------------
# Optimisers
# --------------------------------------------------------------------------------------------
def _split(model: BatchedFeedForward, row: torch.Tensor) -> list[torch.Tensor]:
    """A (P,) row cut into member-parameter shapes (views)."""
    out, off = [], 0
    for a, b in zip(model.widths[:-1], model.widths[1:]):
        out.append(row[off:off + a * b].view(b, a))
        off += a * b
        out.append(row[off:off + b])
        off += b
    return out


class BatchedAdam:
    """``torch.optim.Adam`` (no amsgrad, L2 ``weight_decay`` as torch's) for every member of a
    :class:`BatchedFeedForward`, with per-member learning rate, weight decay and step count.

    ``step(grad, active)``: ``grad`` (K, P) from :meth:`BatchedFeedForward.loss_and_grad`; a
    member with ``active[k] == False`` keeps its weights, moments and step count bit for bit.
    """

    def __init__(self, model: BatchedFeedForward, lr: PerMember = 1e-2, betas: tuple[float, float] = (0.9, 0.999),
                 eps: float = 1e-8, weight_decay: PerMember = 0.0):
        K = model.n_members
        self.model = model
        self.lr = _per_member("lr", lr, K)
        self.weight_decay = _per_member("weight_decay", weight_decay, K)
        if bool((self.lr <= 0).any()) or bool((self.weight_decay < 0).any()):
            raise ValueError(f"lr must be > 0 and weight_decay >= 0, got {self.lr.tolist()} and "
                             f"{self.weight_decay.tolist()}")
        self.beta1, self.beta2 = float(betas[0]), float(betas[1])
        if not (0 <= self.beta1 < 1 and 0 <= self.beta2 < 1):
            raise ValueError(f"betas must be in [0, 1), got {betas}")
        self.eps = float(eps)
        self._decay = bool((self.weight_decay != 0).any())  # a Python flag: no tensor test per step
        self.steps = torch.zeros(K, dtype=torch.float64)
        self.exp_avg = torch.zeros_like(model.flat)
        self.exp_avg_sq = torch.zeros_like(model.flat)

    @torch.no_grad()
    def step(self, grad: torch.Tensor, active: Optional[torch.Tensor] = None) -> None:
        flat = self.model.flat
        if grad.shape != flat.shape:
            raise ValueError(f"grad must be {tuple(flat.shape)}, got {tuple(grad.shape)}")
        self._update(grad, _mask(active, self.model.n_members))

    def _update(self, grad: torch.Tensor, mask: Optional[torch.Tensor]) -> None:
        _adam_update(self.model.flat, self.exp_avg, self.exp_avg_sq, self.steps, self.lr, self.weight_decay, grad,
                     mask, self.beta1, self.beta2, self.eps, self._decay)

    # ----------------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"kind": "adam", "lr": self.lr.clone(), "weight_decay": self.weight_decay.clone(),
                "betas": (self.beta1, self.beta2), "eps": self.eps, "steps": self.steps.clone(),
                "exp_avg": self.exp_avg.clone(), "exp_avg_sq": self.exp_avg_sq.clone()}

    def load_state_dict(self, state: dict) -> None:
        if state.get("kind") != "adam" or state["exp_avg"].shape != self.exp_avg.shape:
            raise ValueError("not a BatchedAdam state of this group's shape")
        self.lr, self.weight_decay = state["lr"].clone(), state["weight_decay"].clone()
        self._decay = bool((self.weight_decay != 0).any())
        self.beta1, self.beta2 = state["betas"]
        self.eps, self.steps = state["eps"], state["steps"].clone()
        self.exp_avg.copy_(state["exp_avg"])
        self.exp_avg_sq.copy_(state["exp_avg_sq"])

    def member_state_dict(self, k: int, fused: bool = True) -> dict:
        """Member k's state as ``torch.optim.Adam(member.parameters(), ...).state_dict()``
        (the project's ``adam`` is fused where torch has it): an unbatched job's checkpoint."""
        member = self.model.member(k)
        kw = dict(lr=float(self.lr[k]), betas=(self.beta1, self.beta2), eps=self.eps,
                  weight_decay=float(self.weight_decay[k]))
        try:
            opt = torch.optim.Adam(member.parameters(), **kw, fused=fused)
        except (RuntimeError, TypeError):  # a torch without fused CPU Adam (as ur10fd.learn.optim.adam)
            opt = torch.optim.Adam(member.parameters(), **kw)
        if self.steps[k] > 0:
            for p, m, v in zip(member.parameters(), _split(self.model, self.exp_avg[k]),
                               _split(self.model, self.exp_avg_sq[k])):
                opt.state[p] = {"step": torch.tensor(float(self.steps[k]), dtype=torch.float32),
                                "exp_avg": m.clone(), "exp_avg_sq": v.clone()}
        return opt.state_dict()

    @torch.no_grad()
    def load_member_state_dict(self, k: int, state: dict) -> None:
        """Member k from a ``torch.optim.Adam`` state dict of one member's parameters."""
        group = state["param_groups"][0]
        ids = group["params"]
        if len(ids) != 2 * len(self.model.weights) or len(state["param_groups"]) != 1:
            raise ValueError("not a torch.optim.Adam state of one member of this architecture")
        self.lr[k], self.weight_decay[k] = float(group["lr"]), float(group["weight_decay"])
        self._decay = bool((self.weight_decay != 0).any())
        m_row, v_row = _split(self.model, self.exp_avg[k]), _split(self.model, self.exp_avg_sq[k])
        if not state["state"]:
            self.steps[k] = 0.0
            self.exp_avg[k].zero_()
            self.exp_avg_sq[k].zero_()
            return
        steps = {float(state["state"][i]["step"]) for i in ids}
        if len(steps) != 1:
            raise ValueError(f"the member's parameters have different Adam step counts {sorted(steps)}")
        self.steps[k] = steps.pop()
        for i, m, v in zip(ids, m_row, v_row):
            m.copy_(state["state"][i]["exp_avg"])
            v.copy_(state["state"][i]["exp_avg_sq"])


class BatchedTrainGDX:
    """:class:`ur10fd.learn.optim.TrainGDX` (MATLAB ``traingdx``) for every member, one epoch per
    ``step(closure, active)``: per member its own learning rate, momentum, ``lr_inc``, ``lr_dec``,
    ``max_perf_inc``, momentum step, step rejection and learning-rate change.

    ``closure()`` returns the per-member losses (K,) and gradients (K, P) at the current weights
    (:meth:`BatchedFeedForward.closure`). ``step`` returns each member's accepted loss (K,)
    float64, what ``TrainGDX.step`` returns.
    """

    needs_closure = True

    def __init__(self, model: BatchedFeedForward, lr: PerMember = 0.01, momentum: PerMember = 0.9,
                 lr_inc: PerMember = 1.05, lr_dec: PerMember = 0.7, max_perf_inc: PerMember = 1.04):
        K = model.n_members
        self.model = model
        self.lr = _per_member("lr", lr, K)
        self.momentum = _per_member("momentum", momentum, K)
        self.lr_inc = _per_member("lr_inc", lr_inc, K)
        self.lr_dec = _per_member("lr_dec", lr_dec, K)
        self.max_perf_inc = _per_member("max_perf_inc", max_perf_inc, K)
        if bool((self.lr <= 0).any()) or bool(((self.momentum < 0) | (self.momentum >= 1)).any()):
            raise ValueError(f"lr must be > 0 and momentum in [0, 1), got {self.lr.tolist()} and "
                             f"{self.momentum.tolist()}")
        self.perf: Optional[torch.Tensor] = None  # (K,) float64 once started
        self.grad = torch.zeros_like(model.flat)
        self.dX = torch.zeros_like(model.flat)
        self.rejected = torch.zeros(K, dtype=torch.int64)
        self.accepted = torch.zeros(K, dtype=torch.int64)

    @torch.no_grad()
    def step(self, closure: Callable[[], tuple[torch.Tensor, torch.Tensor]],
             active: Optional[torch.Tensor] = None) -> torch.Tensor:
        flat, K = self.model.flat, self.model.n_members
        dt = flat.dtype
        mask = _mask(active, K)
        col = lambda t: t.to(dt)[:, None]
        if self.perf is None:  # TrainGDX's first step: the loss and gradient where it starts
            perf, g = closure()
            self.perf = perf.detach().to(torch.float64).clone()
            self.grad.copy_(g)
            self.dX.copy_(self.grad * col(-self.lr))
        perf, lr = self.perf, self.lr
        old = flat.clone()
        dX = self.dX * col(self.momentum) - self.grad * col((1 - self.momentum) * lr)
        if mask is not None:
            dX = torch.where(mask[:, None], dX, self.dX)
            flat.copy_(torch.where(mask[:, None], flat + dX, flat))
        else:
            flat.add_(dX)
        perf2, g2 = closure()
        perf2 = perf2.detach().to(torch.float64)
        reject = perf2 / perf.clamp_min(1e-300) > self.max_perf_inc
        if mask is not None:
            reject &= mask
        accept = ~reject if mask is None else (~reject & mask)
        better = accept & (perf2 < perf)
        new_lr = torch.where(reject, lr * self.lr_dec, torch.where(better, lr * self.lr_inc, lr))
        if bool(reject.any()):
            flat.copy_(torch.where(reject[:, None], old, flat))
            dX = torch.where(reject[:, None], self.grad * col(-new_lr), dX)
        self.dX.copy_(dX)
        self.grad.copy_(torch.where(accept[:, None], g2, self.grad))
        self.perf = torch.where(accept, perf2, perf)
        self.lr = new_lr
        self.rejected += reject.to(torch.int64)
        self.accepted += accept.to(torch.int64)
        return self.perf.clone()

    # ----------------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"kind": "traingdx", "lr": self.lr.clone(), "momentum": self.momentum.clone(),
                "lr_inc": self.lr_inc.clone(), "lr_dec": self.lr_dec.clone(),
                "max_perf_inc": self.max_perf_inc.clone(),
                "perf": None if self.perf is None else self.perf.clone(), "grad": self.grad.clone(),
                "dX": self.dX.clone(), "rejected": self.rejected.clone(), "accepted": self.accepted.clone()}

    def load_state_dict(self, state: dict) -> None:
        if state.get("kind") != "traingdx" or state["dX"].shape != self.dX.shape:
            raise ValueError("not a BatchedTrainGDX state of this group's shape")
        for key in ("lr", "momentum", "lr_inc", "lr_dec", "max_perf_inc", "rejected", "accepted"):
            setattr(self, key, state[key].clone())
        self.perf = None if state["perf"] is None else state["perf"].clone()
        self.grad.copy_(state["grad"])
        self.dX.copy_(state["dX"])

    def member_state_dict(self, k: int) -> dict:
        """Member k's state as ``ur10fd.learn.optim.traingdx(member.parameters(), ...).state_dict()``."""
        from ur10fd.learn.optim import TrainGDX

        member = self.model.member(k)
        opt = TrainGDX(member.parameters(), float(self.lr[k]), float(self.momentum[k]), float(self.lr_inc[k]),
                       float(self.lr_dec[k]), float(self.max_perf_inc[k]))
        if self.perf is not None:
            opt.state["gdx"] = {"perf": float(self.perf[k]), "rejected": int(self.rejected[k]),
                                "accepted": int(self.accepted[k])}
            for p, g, d in zip(member.parameters(), _split(self.model, self.grad[k]), _split(self.model, self.dX[k])):
                opt.state[p] = {"grad": g.clone(), "dX": d.clone()}
        return opt.state_dict()

    @torch.no_grad()
    def load_member_state_dict(self, k: int, state: dict) -> None:
        """Member k from a ``TrainGDX`` state dict of one member's parameters. The group must
        have started (``perf`` set) unless this member has not either."""
        group = state["param_groups"][0]
        ids = group["params"]
        if len(ids) != 2 * len(self.model.weights):
            raise ValueError("not a TrainGDX state of one member of this architecture")
        for key in ("lr", "momentum", "lr_inc", "lr_dec", "max_perf_inc"):
            getattr(self, key)[k] = float(group[key])
        gdx = state["state"]["gdx"]
        if gdx["perf"] is None:
            if self.perf is not None:
                raise ValueError("member state has not started but the group has: load every member before stepping")
            return
        if self.perf is None:
            self.perf = torch.full((self.model.n_members,), math.nan, dtype=torch.float64)
        self.perf[k] = float(gdx["perf"])
        self.rejected[k], self.accepted[k] = int(gdx["rejected"]), int(gdx["accepted"])
        for i, g, d in zip(ids, _split(self.model, self.grad[k]), _split(self.model, self.dX[k])):
            g.copy_(state["state"][i]["grad"])
            d.copy_(state["state"][i]["dX"])


def select_members(model: BatchedFeedForward, opt, rows: Sequence[int]) -> tuple[BatchedFeedForward, object]:
    """A group of the members ``rows`` of ``model`` (in that order) with their optimiser state:
    every per-member tensor of ``opt`` (a :class:`BatchedAdam`, :class:`BatchedTrainGDX` or
    ``BatchedTrainSCG``: the attributes whose first dimension is the members') keeps those rows.
    Each kept member goes on exactly as it would have in the whole group."""
    K, idx = model.n_members, torch.as_tensor(list(rows), dtype=torch.long)
    if idx.numel() < 1 or bool((idx < 0).any()) or bool((idx >= K).any()) or len(set(idx.tolist())) != idx.numel():
        raise ValueError(f"rows must be distinct member indices in [0, {K}), got {list(rows)}")
    new = BatchedFeedForward(idx.numel(), model.in_features, model.n_classes, model.hidden, model.activation,
                             dtype=model.dtype, fast_tanh=model.fast_tanh)
    with torch.no_grad():
        new.flat.copy_(model.flat[idx])
        new.in_gain.copy_(model.in_gain[idx])
        new.in_bias.copy_(model.in_bias[idx])
    out = copy.copy(opt)
    out.model = new
    for name, value in vars(opt).items():
        if isinstance(value, torch.Tensor) and value.dim() >= 1 and value.shape[0] == K:
            setattr(out, name, value[idx].clone())
    if isinstance(getattr(out, "branches", None), dict):
        out.branches = {}
    return new, out


def adam_step(model: BatchedFeedForward, opt: BatchedAdam, X: torch.Tensor, y: torch.Tensor,
              active: Optional[torch.Tensor] = None, loss_scale: float = 1.0, loss_fn=None) -> torch.Tensor:
    """One minibatch step of every active member: loss, gradient, Adam. Returns the losses (K,)
    (scaled by ``loss_scale``, as the unbatched trainer's ``loss``)."""
    losses, grad = model.loss_and_grad(X, y, loss_scale, loss_fn)
    opt.step(grad, active)
    return losses


# --------------------------------------------------------------------------------------------
# torch.compile: the fastest formulation measured (python -m ur10fd.bench.batched --formulations)
# --------------------------------------------------------------------------------------------
log = logging.getLogger("ur10fd.train")


#: How many compiled variants (shapes, masked / unmasked, configurations) the cores may hold in
#: one process; dynamo's own default (8 per code object) is too few for a sweep's groups.
RECOMPILE_LIMIT = 64

#: The compiled cores, one per static configuration: a core takes every tensor as an argument
#: (no module or optimiser object for dynamo to guard), so a later group of the same shapes in
#: the same process runs the graph the first one compiled.
_CORES: dict = {}
#: (core key, call signature) pairs that have compiled.
_SEEN: set = set()


def _core(key: tuple, make: Callable[[], Callable]) -> Callable:
    if key not in _CORES:
        _CORES[key] = torch.compile(make(), fullgraph=True, dynamic=False)
    return _CORES[key]


class _Compiled:
    """A compiled core with a way out: a call of a new signature (batch shape, dtype, masked or
    not) compiles, with :data:`RECOMPILE_LIMIT`; if that fails (no C++ compiler, an unsupported
    CPU or torch), a warning and ``eager`` from then on. A core is one graph
    (``fullgraph=True``): all or nothing, so a failed compile has changed no state."""

    def __init__(self, key: tuple, make: Callable[[], Callable], eager: Callable, what: str):
        self.key, self.fn, self.eager, self.what = key, _core(key, make), eager, what
        self.compiled: Optional[bool] = None  # None: not tried yet

    def __call__(self, signature: tuple, *args):
        if self.compiled is False:
            return self.eager(*args)
        if (self.key, signature) in _SEEN:  # compiled before (by this group or an earlier one)
            self.compiled = True
            return self.fn(*args)
        try:
            with torch._dynamo.config.patch(recompile_limit=RECOMPILE_LIMIT):
                out = self.fn(*args)
        except Exception as exc:  # compile failed: say so once and go on eagerly
            first = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else ""
            log.warning("torch.compile of %s failed (%s: %s); running it eagerly", self.what, type(exc).__name__,
                        first)
            self.compiled = False
            return self.eager(*args)
        _SEEN.add((self.key, signature))
        self.compiled = True
        return out


def _check_batch(model: BatchedFeedForward, X: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    model._check_input(X)
    if len(y) != model.n_members or y.shape[1] != X.shape[1]:
        raise ValueError(f"targets must be (K={model.n_members}, batch={X.shape[1]}), got {tuple(y.shape)}")
    return X.to(model.dtype)


def _loss_grad_core(widths: tuple, activation: str, fast_tanh: bool, scale: float, fused: bool) -> Callable:
    def run(flat, gain, bias, X, y):
        with torch.no_grad():
            weights, biases = _views(flat, widths)
            return _ce_loss_grad(weights, biases, gain, bias, X, y, activation, fast_tanh, scale, fused)
    return run


def _adam_core(widths: tuple, activation: str, fast_tanh: bool, scale: float, fused: bool, beta1: float,
               beta2: float, eps: float, decay: bool) -> Callable:
    lg = _loss_grad_core(widths, activation, fast_tanh, scale, fused)

    def run(flat, gain, bias, exp_avg, exp_avg_sq, steps, lr, weight_decay, X, y, mask):
        losses, grad = lg(flat, gain, bias, X, y)
        with torch.no_grad():
            _adam_update(flat, exp_avg, exp_avg_sq, steps, lr, weight_decay, grad, mask, beta1, beta2, eps, decay)
        return losses
    return run


def compile_adam_step(model: BatchedFeedForward, opt: BatchedAdam, loss_scale: float = 1.0
                      ) -> Callable[..., torch.Tensor]:
    """:func:`adam_step` (softmax cross-entropy) as one ``torch.compile`` graph, ``step(X, y,
    active=None) -> losses``, its backward's products as fused reductions (1.7x to 2.7x the
    eager step's throughput here at K = 32 to 1; ``python -m ur10fd.bench.batched``). Falls back to the eager step if
    compiling fails; a model without a hand-written backward gets the eager step. One compile
    (a few seconds; less with inductor's on-disk cache warm) per batch shape and per masked /
    unmasked call, shared by every group of that shape in the process."""
    scale = float(loss_scale)
    if model.activation not in MANUAL_ACTIVATIONS:
        return lambda X, y, active=None: adam_step(model, opt, X, y, active, scale)
    cfg = (tuple(model.widths), model.activation, model.fast_tanh, scale)
    adam_cfg = (opt.beta1, opt.beta2, opt.eps, opt._decay)
    compiled = _Compiled(("adam", *cfg, *adam_cfg), lambda: _adam_core(*cfg, True, *adam_cfg),
                         _adam_core(*cfg, False, *adam_cfg), "the batched Adam step")

    def step(X: torch.Tensor, y: torch.Tensor, active: Optional[torch.Tensor] = None) -> torch.Tensor:
        X = _check_batch(model, X, y)
        if opt._decay != adam_cfg[3]:
            raise ValueError("the optimiser's weight decay was switched on or off after compile_adam_step: "
                             "compile the step again")
        mask = _mask(active, model.n_members)
        return compiled((tuple(X.shape), X.dtype, mask is None), model.flat, model.in_gain, model.in_bias,
                        opt.exp_avg, opt.exp_avg_sq, opt.steps, opt.lr, opt.weight_decay, X, y, mask)

    step.compiled = compiled  # type: ignore[attr-defined]
    return step


def compile_loss_and_grad(model: BatchedFeedForward, loss_scale: float = 1.0
                          ) -> Callable[[torch.Tensor, torch.Tensor], tuple[torch.Tensor, torch.Tensor]]:
    """:meth:`BatchedFeedForward.loss_and_grad` (softmax cross-entropy) compiled as
    :func:`compile_adam_step` compiles the step; for :class:`BatchedTrainGDX`'s closure:
    ``fn = compile_loss_and_grad(model); opt.step(lambda: fn(X, y), active)``."""
    scale = float(loss_scale)
    if model.activation not in MANUAL_ACTIVATIONS:
        return lambda X, y: model.loss_and_grad(X, y, scale)
    cfg = (tuple(model.widths), model.activation, model.fast_tanh, scale)
    compiled = _Compiled(("loss_grad", *cfg), lambda: _loss_grad_core(*cfg, True), _loss_grad_core(*cfg, False),
                         "the batched loss and gradient")

    def run(X: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        X = _check_batch(model, X, y)
        return compiled((tuple(X.shape), X.dtype), model.flat, model.in_gain, model.in_bias, X, y)

    run.compiled = compiled  # type: ignore[attr-defined]
    return run
