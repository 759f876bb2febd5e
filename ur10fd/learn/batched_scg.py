"""MATLAB ``trainscg`` (Moller's scaled conjugate gradient) for K members trained as one computation.

:class:`BatchedTrainSCG` is :class:`ur10fd.learn.optim.TrainSCG` for every member of a
:class:`~ur10fd.learn.batched.BatchedFeedForward`, one full-batch iteration per ``step(closure,
active)``. Every scalar of TrainSCG (``perf``, ``lambdak``, ``lambdab``, ``deltak``, ``success``,
``epoch``) is a (K,) tensor, every vector (``X``, ``gX``, ``dX``, float64 as TrainSCG keeps them) a
(K, P) tensor; each of TrainSCG's branches (the curvature probe after a success, the
non-positive-curvature fix, success or failure of the comparison parameter, lambda lowered or
raised, the restart to steepest descent every P iterations, a member at a stationary point) is a
mask, and ``torch.where`` takes each member's branch.

The closure is evaluated by all members together (at most three times a step: the first step's
start, the curvature probe, the trial point); a member that does not need an evaluation keeps its
weights for it and its result is discarded, and a member with ``active[k] == False`` does not
change at all (weights, state, epoch count) bit for bit. :meth:`BatchedTrainSCG.member_state_dict`
is exactly ``TrainSCG.state_dict()`` of that member alone, so an unbatched job can continue it, and
:meth:`BatchedTrainSCG.load_member_state_dict` takes one back.
"""

from __future__ import annotations

import math
from typing import Callable, Optional

import torch

from ur10fd.learn.batched import BatchedFeedForward, PerMember, _mask, _per_member

F64 = torch.float64

#: The per-member (K,) state of TrainSCG's ``state["scg"]`` and its dtype in the batched form.
_SCALARS = {"perf": F64, "success": torch.bool, "lambdak": F64, "lambdab": F64, "deltak": F64,
            "epoch": torch.int64, "started": torch.bool}
#: The per-member vectors (K, P), float64 as TrainSCG keeps them.
_VECTORS = ("X", "gX", "dX")


def _rowdot(a: torch.Tensor, b: torch.Tensor, exact: bool) -> torch.Tensor:
    """The K row dot products of a, b (K, P). ``exact``: each one as TrainSCG computes it, a
    ``torch.dot`` of two freshly allocated vectors (MKL's ddot sums in an order that depends on the
    operands' alignment, so the rows are first copied to 64-byte aligned rows); else one (K, P)
    reduction (faster, a few ulps off)."""
    if not exact:
        return (a * b).sum(1)
    K, P = a.shape
    padded = -(-P // 8) * 8  # 8 float64 = 64 bytes: every row starts aligned as a fresh tensor does
    buf = a.new_empty(2, K, padded)
    buf[0, :, :P] = a
    buf[1, :, :P] = b
    A, B = buf[0, :, :P], buf[1, :, :P]
    return torch.stack([torch.dot(A[k], B[k]) for k in range(K)])


class BatchedTrainSCG:
    """:class:`ur10fd.learn.optim.TrainSCG` (MATLAB ``trainscg``) per member: its own ``sigma``
    and ``lambda_`` (one number or K), its own state.

    ``closure()`` returns the per-member losses (K,) and gradients (K, P) at the model's current
    weights (:meth:`BatchedFeedForward.closure`, or a compiled one); ``step`` returns each
    member's loss at its weights after the step (K,) float64, what ``TrainSCG.step`` returns.

    ``exact_dots``: the dot products bit for bit as TrainSCG's (K small ``torch.dot`` calls each,
    some 0.1 ms a step at K = 32); with a closure that computes each member as its unbatched job
    does, a member then follows TrainSCG exactly. False: one (K, P) reduction each.

    ``branches`` holds the last step's branch masks (K,) bool (diagnostics, not state): ``probe``
    (curvature probed), ``nonpositive`` (curvature fixed up), ``success``, ``failure``,
    ``restart``, ``lowered`` (lambda / 4), ``raised`` (lambda raised), ``stationary``.
    """

    needs_closure = True

    def __init__(self, model: BatchedFeedForward, sigma: PerMember = 5e-5, lambda_: PerMember = 5e-7,
                 exact_dots: bool = True):
        K = model.n_members
        self.model = model
        self.exact_dots = bool(exact_dots)
        self.sigma = _per_member("sigma", sigma, K)
        self.lambda_ = _per_member("lambda_", lambda_, K)
        if bool((self.sigma <= 0).any()) or bool((self.lambda_ < 0).any()):
            raise ValueError(f"sigma must be > 0 and lambda_ >= 0, got {self.sigma.tolist()} and "
                             f"{self.lambda_.tolist()}")
        P = model.n_params
        for name in _VECTORS:
            setattr(self, name, torch.zeros(K, P, dtype=F64))
        for name, dt in _SCALARS.items():
            setattr(self, name, torch.zeros(K, dtype=dt))
        self.branches: dict[str, torch.Tensor] = {}

    # ----------------------------------------------------------------------------------------
    def _eval(self, closure, X: torch.Tensor, rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """perf (K,) and NEGATIVE gradient (K, P) float64 with the ``rows`` members at X (the
        others keep the weights they have; their results are not used)."""
        flat = self.model.flat
        flat.copy_(torch.where(rows[:, None], X.to(flat.dtype), flat))
        perf, g = closure()
        if tuple(perf.shape) != (flat.shape[0],) or g.shape != flat.shape:
            raise ValueError(f"the closure must return losses ({flat.shape[0]},) and gradients {tuple(flat.shape)}, "
                             f"got {tuple(perf.shape)} and {tuple(g.shape)}")
        return perf.detach().to(F64), g.detach().to(F64).neg()

    @torch.no_grad()
    def step(self, closure: Callable[[], tuple[torch.Tensor, torch.Tensor]],
             active: Optional[torch.Tensor] = None) -> torch.Tensor:
        flat, K = self.model.flat, self.model.n_members
        mask = _mask(active, K)
        act = torch.ones(K, dtype=torch.bool) if mask is None else mask
        where = torch.where
        new = act & ~self.started
        if bool(new.any()):  # TrainSCG's first step: the loss and gradient where it starts
            X0 = flat.to(F64)
            perf0, g0 = self._eval(closure, X0, new)
            r = new[:, None]
            self.X, self.gX, self.dX = where(r, X0, self.X), where(r, g0, self.gX), where(r, g0, self.dX)
            self.perf = where(new, perf0, self.perf)
            self.success = self.success | new
            self.lambdak = where(new, self.lambda_, self.lambdak)
            self.lambdab = where(new, 0.0, self.lambdab)
            self.deltak = where(new, 0.0, self.deltak)
            self.epoch = where(new, 0, self.epoch)
            self.started = self.started | new
        X, perf, gX, dX = self.X, self.perf, self.gX, self.dX
        lambdak, lambdab, deltak = self.lambdak, self.lambdab, self.deltak
        self.epoch = self.epoch + act.to(torch.int64)
        normdX = torch.linalg.vector_norm(dX, dim=1)
        go = act & (normdX != 0)  # a member at a stationary point only counts the epoch
        none = torch.zeros(K, dtype=torch.bool)
        self.branches = dict(probe=none, nonpositive=none, success=none, failure=none, restart=none, lowered=none,
                             raised=none, stationary=act & ~go)
        if not bool(go.any()):
            flat.copy_(where(act[:, None], X.to(flat.dtype), flat))
            return self.perf.clone()
        col = lambda t: t[:, None]
        exact = self.exact_dots
        # the second-order information along dX, after a success (else the last deltak is reused)
        probe = go & self.success
        if bool(probe.any()):
            sigmak = self.sigma / normdX
            _, gX_temp = self._eval(closure, X + col(sigmak) * dX, probe)
            sk = (gX - gX_temp) / col(sigmak)
            deltak = where(probe, _rowdot(dX, sk, exact), deltak)
        n2 = normdX ** 2
        deltak = deltak + (lambdak - lambdab) * n2
        nonpos = go & (deltak <= 0)  # make the Hessian approximation positive definite
        lambdab = where(nonpos, 2 * (lambdak - deltak / n2), lambdab)
        deltak = where(nonpos, -deltak + lambdak * n2, deltak)
        lambdak = where(nonpos, lambdab, lambdak)
        # the step size and the comparison parameter
        muk = _rowdot(dX, gX, exact)
        alphak = muk / deltak
        X_temp = X + col(alphak) * dX
        perf_temp, gX_temp = self._eval(closure, X_temp, go)
        difk = where(muk != 0, 2 * deltak * (perf - perf_temp) / (muk ** 2), -1.0)
        ok = go & (difk >= 0)
        fail = go & ~ok
        # a success: take the step, a new conjugate direction (or restart), maybe a smaller lambda
        restart = ok & (self.epoch % self.model.n_params == 0)
        betak = (_rowdot(gX_temp, gX_temp, exact) - _rowdot(gX_temp, gX, exact)) / muk
        dX_new = where(col(restart), gX_temp, gX_temp + col(betak) * dX)
        r = col(ok)
        X, gX, dX = where(r, X_temp, X), where(r, gX_temp, gX), where(r, dX_new, dX)
        perf = where(ok, perf_temp, perf)
        normdX = where(ok, torch.linalg.vector_norm(dX, dim=1), normdX)
        lowered = ok & (difk >= 0.75)
        lambdak = where(lowered, 0.25 * lambdak, lambdak)
        lambdab = where(ok, 0.0, where(fail, lambdak, lambdab))
        # a poor (or failed) step: a larger lambda
        raised = go & (difk < 0.25) & (normdX > 0)
        lambdak = where(raised, lambdak + deltak * (1 - difk) / normdX ** 2, lambdak)
        self.X, self.gX, self.dX, self.perf = X, gX, dX, perf
        self.lambdak = where(go, lambdak, self.lambdak)
        self.lambdab = where(go, lambdab, self.lambdab)
        self.deltak = where(go, deltak, self.deltak)
        self.success = where(go, ok, self.success)
        self.branches.update(probe=probe, nonpositive=nonpos, success=ok, failure=fail, restart=restart,
                             lowered=lowered, raised=raised)
        flat.copy_(where(act[:, None], X.to(flat.dtype), flat))
        return self.perf.clone()

    # ----------------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        out = {"kind": "trainscg", "sigma": self.sigma.clone(), "lambda_": self.lambda_.clone()}
        for name in (*_VECTORS, *_SCALARS):
            out[name] = getattr(self, name).clone()
        return out

    def load_state_dict(self, state: dict) -> None:
        K, P = self.model.n_members, self.model.n_params
        if not isinstance(state, dict) or state.get("kind") != "trainscg":
            raise ValueError("not a BatchedTrainSCG state (kind must be 'trainscg')")
        shapes = {"sigma": (K,), "lambda_": (K,), **{n: (K, P) for n in _VECTORS}, **{n: (K,) for n in _SCALARS}}
        for name, shape in shapes.items():
            t = state.get(name)
            if not isinstance(t, torch.Tensor) or tuple(t.shape) != shape:
                raise ValueError(f"BatchedTrainSCG state: {name} must be a tensor of shape {shape} (K={K}, P={P}), "
                                 f"got {getattr(t, 'shape', type(t).__name__)}")
        sigma, lambda_ = _per_member("sigma", state["sigma"], K), _per_member("lambda_", state["lambda_"], K)
        self.sigma, self.lambda_ = sigma, lambda_
        for name in _VECTORS:
            setattr(self, name, state[name].to(F64).clone())
        for name, dt in _SCALARS.items():
            setattr(self, name, state[name].to(dt).clone())

    # ----------------------------------------------------------------------------------------
    def member_state_dict(self, k: int) -> dict:
        """Member k's state as ``ur10fd.learn.optim.trainscg(member.parameters(), sigma,
        lambda_).state_dict()``: what an unbatched job's checkpoint holds."""
        from ur10fd.learn.optim import TrainSCG

        member = self.model.member(k)  # checks k
        opt = TrainSCG(member.parameters(), float(self.sigma[k]), float(self.lambda_[k]))
        if bool(self.started[k]):
            opt.state["scg"] = {"init": True, "X": self.X[k].clone(), "perf": float(self.perf[k]),
                                "gX": self.gX[k].clone(), "dX": self.dX[k].clone(),
                                "success": bool(self.success[k]), "lambdak": float(self.lambdak[k]),
                                "lambdab": float(self.lambdab[k]), "deltak": float(self.deltak[k]),
                                "epoch": int(self.epoch[k])}
        return opt.state_dict()

    @torch.no_grad()
    def load_member_state_dict(self, k: int, state: dict) -> None:
        """Member k from a ``TrainSCG`` state dict of one member's parameters (the member's
        weights are the model's: load them with :meth:`BatchedFeedForward.load_member_state_dict`)."""
        K, P = self.model.n_members, self.model.n_params
        if not 0 <= int(k) < K:
            raise ValueError(f"member index must be in [0, {K}), got {k}")
        try:
            groups, scg = state["param_groups"], state["state"]["scg"]
            group = groups[0]
            sigma, lambda_ = group["sigma"], group["lambda_"]
            ids = group["params"]
        except (KeyError, IndexError, TypeError):
            raise ValueError("not a TrainSCG state dict (needs param_groups[0] with sigma, lambda_ and state['scg'])"
                             ) from None
        if len(groups) != 1 or len(ids) != 2 * len(self.model.weights):
            raise ValueError(f"not a TrainSCG state of one member of this architecture ({len(groups)} parameter "
                             f"groups of {len(ids)} tensors; need 1 of {2 * len(self.model.weights)})")
        sigma, lambda_ = float(_per_member("sigma", sigma, 1)), float(_per_member("lambda_", lambda_, 1))
        if sigma <= 0 or lambda_ < 0:
            raise ValueError(f"TrainSCG state: sigma must be > 0 and lambda_ >= 0, got {sigma!r} and {lambda_!r}")
        if not scg.get("init", False):
            values = dict(X=0.0, gX=0.0, dX=0.0, perf=0.0, success=False, lambdak=0.0, lambdab=0.0, deltak=0.0,
                          epoch=0, started=False)
        else:
            values = {}
            for name in _VECTORS:
                v = scg.get(name)
                if not isinstance(v, torch.Tensor) or tuple(v.shape) != (P,):
                    raise ValueError(f"TrainSCG state: {name} must be a tensor of {P} numbers, got "
                                     f"{getattr(v, 'shape', type(v).__name__)}")
                values[name] = v.to(F64)
            for name in ("perf", "lambdak", "lambdab", "deltak"):
                v = float(scg[name])
                if math.isnan(v):
                    raise ValueError(f"TrainSCG state: {name} must be a number, got {scg[name]!r}")
                values[name] = v
            values.update(success=bool(scg["success"]), epoch=int(scg["epoch"]), started=True)
        self.sigma[k], self.lambda_[k] = sigma, lambda_
        for name, v in values.items():
            getattr(self, name)[k] = v
