"""Optimisers by name. ``adam`` is torch's; ``traingdx`` emulates MATLAB's ``traingdx`` (full-batch
gradient descent with momentum and an adaptive learning rate with step rejection).

An optimiser whose ``needs_closure`` is true is stepped once per batch with a closure that
re-evaluates the loss and its gradient (``step(closure)``, as ``torch.optim.LBFGS``).
"""

from __future__ import annotations

from typing import Callable, Iterable

import torch

from ur10fd import _checks
from ur10fd.registry import Registry

OPTIMIZERS: Registry = Registry("optimizer")


def _check_rates(lr: float, weight_decay: float = 0.0, momentum: float = 0.0) -> None:
    if not 0 < _checks.positive("lr", lr) <= 100:
        raise ValueError(f"lr must be in (0, 100], got {lr!r}")
    _checks.non_negative("weight_decay", weight_decay)
    if not 0 <= _checks.finite("momentum", momentum) < 1:
        raise ValueError(f"momentum must be in [0, 1), got {momentum!r}")


@OPTIMIZERS.register("adam")
def adam(params: Iterable, lr: float = 1e-2, weight_decay: float = 0.0) -> torch.optim.Optimizer:
    _check_rates(lr=lr, weight_decay=weight_decay)
    # fused: one kernel for all parameters; on the small nets here it takes a third off a step
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)
    except (RuntimeError, TypeError):  # a torch without fused CPU Adam
        return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay)


@OPTIMIZERS.register("sgd")
def sgd(params: Iterable, lr: float = 1e-2, momentum: float = 0.9, weight_decay: float = 0.0) -> torch.optim.Optimizer:
    _check_rates(lr=lr, weight_decay=weight_decay, momentum=momentum)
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
        return torch.tensor(st["perf"], dtype=torch.float64)  # the loss as computed (float64), not rounded to float32


@OPTIMIZERS.register("traingdx")
def traingdx(params: Iterable, lr: float = 0.01, momentum: float = 0.9, lr_inc: float = 1.05, lr_dec: float = 0.7,
             max_perf_inc: float = 1.04) -> TrainGDX:
    _check_rates(lr=lr, momentum=momentum)
    for name, v in (("lr_inc", lr_inc), ("max_perf_inc", max_perf_inc)):
        if not _checks.finite(name, v) >= 1:
            raise ValueError(f"{name} must be >= 1, got {v!r}")
    if not 0 < _checks.finite("lr_dec", lr_dec) < 1:
        raise ValueError(f"lr_dec must be in (0, 1), got {lr_dec!r}")
    return TrainGDX(params, lr, momentum, lr_inc, lr_dec, max_perf_inc)


class TrainSCG(torch.optim.Optimizer):
    """MATLAB ``trainscg`` (Moller's scaled conjugate gradient, patternnet's default trainer), one
    iteration per ``step``, following trainscg.m: sigma = 5e-5, lambda = 5e-7, a restart to the
    steepest descent every ``n_weights`` iterations. Works on the flattened parameter vector."""

    needs_closure = True

    def __init__(self, params, sigma: float = 5e-5, lambda_: float = 5e-7):
        super().__init__(params, dict(lr=0.0, sigma=sigma, lambda_=lambda_))
        self.state["scg"] = {"init": False}

    def _params(self):
        return [p for group in self.param_groups for p in group["params"]]

    def _get(self) -> torch.Tensor:
        return torch.cat([p.detach().reshape(-1) for p in self._params()])

    def _set(self, x: torch.Tensor) -> None:
        i = 0
        for p in self._params():
            n = p.numel()
            p.copy_(x[i:i + n].view_as(p))
            i += n

    def _eval(self, closure, x: torch.Tensor) -> tuple[float, torch.Tensor]:
        """perf and NEGATIVE gradient at x (MATLAB's gX)."""
        self._set(x)
        with torch.enable_grad():
            perf = float(closure().detach())
        g = torch.cat([(p.grad if p.grad is not None else torch.zeros_like(p)).detach().reshape(-1).to(torch.float64)
                       for p in self._params()])
        return perf, -g

    @torch.no_grad()
    def step(self, closure: Callable[[], torch.Tensor]) -> torch.Tensor:  # type: ignore[override]
        st = self.state["scg"]
        group = self.param_groups[0]
        sigma = group["sigma"]
        if not st["init"]:
            X = self._get().to(torch.float64)
            perf, gX = self._eval(closure, X)
            st.update(init=True, X=X, perf=perf, gX=gX, dX=gX.clone(), success=True, lambdak=group["lambda_"],
                      lambdab=0.0, deltak=0.0, epoch=0)
        X, perf, gX, dX = st["X"], st["perf"], st["gX"], st["dX"]
        lambdak, lambdab, deltak = st["lambdak"], st["lambdab"], st["deltak"]
        st["epoch"] += 1
        normdX = float(dX.norm())
        if normdX == 0.0:  # at a stationary point: nothing to do
            self._set(X)
            return torch.tensor(perf, dtype=torch.float64)
        if st["success"]:
            sigmak = sigma / normdX
            _, gX_temp = self._eval(closure, X + sigmak * dX)
            sk = (gX - gX_temp) / sigmak
            deltak = float(dX @ sk)
        deltak = deltak + (lambdak - lambdab) * normdX ** 2
        if deltak <= 0:
            lambdab = 2 * (lambdak - deltak / normdX ** 2)
            deltak = -deltak + lambdak * normdX ** 2
            lambdak = lambdab
        muk = float(dX @ gX)
        alphak = muk / deltak
        X_temp = X + alphak * dX
        perf_temp, gX_temp = self._eval(closure, X_temp)
        difk = 2 * deltak * (perf - perf_temp) / (muk ** 2) if muk != 0 else -1.0
        if difk >= 0:
            gX_old = gX
            X, perf, gX = X_temp, perf_temp, gX_temp
            lambdab = 0.0
            st["success"] = True
            if st["epoch"] % X.numel() == 0:
                dX = gX.clone()
            else:
                betak = float(gX @ gX - gX @ gX_old) / muk
                dX = gX + betak * dX
            normdX = float(dX.norm())
            if difk >= 0.75:
                lambdak = 0.25 * lambdak
        else:
            lambdab = lambdak
            st["success"] = False
        if difk < 0.25 and normdX > 0:
            lambdak = lambdak + deltak * (1 - difk) / normdX ** 2
        self._set(X)
        st.update(X=X, perf=perf, gX=gX, dX=dX, lambdak=lambdak, lambdab=lambdab, deltak=deltak)
        return torch.tensor(perf, dtype=torch.float64)


@OPTIMIZERS.register("trainscg")
def trainscg(params: Iterable, sigma: float = 5e-5, lambda_: float = 5e-7) -> TrainSCG:
    return TrainSCG(params, sigma, lambda_)


def build_optimizer(name: str, params: Iterable, **kwargs) -> torch.optim.Optimizer:
    return OPTIMIZERS.get(name)(params, **kwargs)


def build_scheduler(name: str, optimizer: torch.optim.Optimizer, max_epochs: int, min_lr_ratio: float = 0.01):
    """A per-epoch learning-rate schedule, or None. ``cosine``: from lr to lr * min_lr_ratio."""
    if name == "none":
        return None
    if name == "cosine":
        if getattr(optimizer, "needs_closure", False):
            raise ValueError("optim.schedule=cosine is not allowed with a MATLAB trainer (traingdx, trainscg adapt their own step)")
        base = optimizer.param_groups[0]["lr"]
        return torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=max_epochs, eta_min=base * min_lr_ratio)
    raise ValueError(f"optim.schedule must be one of none, cosine; got {name!r}")
