"""Optimisers by name. ``adam`` is torch's; ``traingdx`` emulates MATLAB's ``traingdx`` (full-batch
gradient descent with momentum and an adaptive learning rate with step rejection).

An optimiser whose ``needs_closure`` is true is stepped once per batch with a closure that
re-evaluates the loss and its gradient (``step(closure)``, as ``torch.optim.LBFGS``).
"""

from __future__ import annotations

from typing import Callable, Iterable

import torch

from .registry import Registry

OPTIMIZERS: Registry = Registry("optimizer")


@OPTIMIZERS.register("adam")
def adam(params: Iterable, lr: float = 1e-2, weight_decay: float = 0.0, **_) -> torch.optim.Optimizer:
    return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay)


@OPTIMIZERS.register("sgd")
def sgd(params: Iterable, lr: float = 1e-2, momentum: float = 0.9, weight_decay: float = 0.0, **_) -> torch.optim.Optimizer:
    return torch.optim.SGD(params, lr=lr, momentum=momentum, weight_decay=weight_decay)


class TrainGDX(torch.optim.Optimizer):
    """MATLAB ``traingdx``, one epoch per ``step``::

        dX = mc * dX + (1 - mc) * lr * (-g)       # momentum step
        if perf(X + dX) / perf(X) > max_perf_inc:  # loss grew too much: undo, slow down
            lr *= lr_dec; dX = lr * (-g)
        else:
            if perf(X + dX) < perf(X): lr *= lr_inc
            X += dX

    The learning rate lives in ``param_groups[0]['lr']`` so it is logged like any other.
    """

    needs_closure = True

    def __init__(self, params, lr: float = 0.01, momentum: float = 0.9, lr_inc: float = 1.05, lr_dec: float = 0.7,
                 max_perf_inc: float = 1.04):
        super().__init__(params, dict(lr=lr, momentum=momentum, lr_inc=lr_inc, lr_dec=lr_dec, max_perf_inc=max_perf_inc))
        self.state["gdx"] = {"perf": None, "rejected": 0, "accepted": 0}

    def _params(self):
        return [p for group in self.param_groups for p in group["params"]]

    @torch.no_grad()
    def step(self, closure: Callable[[], torch.Tensor]) -> torch.Tensor:  # type: ignore[override]
        group = self.param_groups[0]
        lr, mc = group["lr"], group["momentum"]
        st = self.state["gdx"]
        params = self._params()
        if st["perf"] is None or any("grad" not in self.state[p] for p in params):
            with torch.enable_grad():
                st["perf"] = float(closure().detach())
            for p in params:
                self.state[p]["grad"] = p.grad.detach().clone()
                self.state[p]["dX"] = -lr * p.grad.detach().clone()
        perf = st["perf"]
        old = [p.detach().clone() for p in params]
        for p in params:
            s = self.state[p]
            s["dX"] = mc * s["dX"] - (1 - mc) * lr * s["grad"]
            p.add_(s["dX"])
        with torch.enable_grad():
            perf2 = float(closure().detach())
        if perf2 / max(perf, 1e-300) > group["max_perf_inc"]:
            lr = lr * group["lr_dec"]
            for p, p_old in zip(params, old):
                p.copy_(p_old)
                self.state[p]["dX"] = -lr * self.state[p]["grad"]
            st["rejected"] += 1
        else:
            if perf2 < perf:
                lr = lr * group["lr_inc"]
            for p in params:
                self.state[p]["grad"] = p.grad.detach().clone()
            st["perf"] = perf2
            st["accepted"] += 1
        group["lr"] = lr
        return torch.tensor(st["perf"])


@OPTIMIZERS.register("traingdx")
def traingdx(params: Iterable, lr: float = 0.01, momentum: float = 0.9, lr_inc: float = 1.05, lr_dec: float = 0.7,
             max_perf_inc: float = 1.04, **_) -> TrainGDX:
    return TrainGDX(params, lr, momentum, lr_inc, lr_dec, max_perf_inc)


def build_optimizer(name: str, params: Iterable, **kwargs) -> torch.optim.Optimizer:
    return OPTIMIZERS.get(name)(params, **kwargs)
