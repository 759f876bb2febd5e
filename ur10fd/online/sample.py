"""Per-sample stages for the online monitor: kinematics, features, normalisation, network and posteriors of one sample on NumPy buffers, each checked against the batched stages at construction."""

from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np
import torch

from ur10fd.io.checkpoint import Diagnoser
from ur10fd.learn.features import FeatureKind, get_features
from ur10fd.learn.models import ACTIVATIONS, FeedForward
from ur10fd.sim.fk import SampleKinematics  # noqa: F401 (the per-sample kinematics, re-exported)
from ur10fd.sim.kinematics import Robot


# --------------------------------------------------------------------------------------------
# Per-sample kinematics, features, normalisation, network, posteriors
# --------------------------------------------------------------------------------------------
def _numpy_activation(name: str) -> Optional[Callable[[np.ndarray], None]]:
    """In-place NumPy version of a model activation, or None if there is none here."""
    if name == "tanh":
        return lambda h: np.tanh(h, out=h)
    if name == "relu":
        return lambda h: np.maximum(h, 0, out=h)
    if name == "sigmoid":
        def sigmoid(h):
            np.negative(h, out=h)
            np.exp(h, out=h)
            h += 1
            np.reciprocal(h, out=h)
        return sigmoid
    return None


class SampleDiagnoser:
    """Pose -> features -> min-max with the training bounds -> network -> posteriors, for one
    sample. ``__call__(pose (4, 4), nominal=None)`` returns ``(posteriors (C,), features (F,),
    scaled features (F,))``, NumPy views of internal buffers (valid until the next call).

    ``fast`` (default): ``pose_rpy`` features and a :class:`FeedForward` network on NumPy buffers,
    in the network's dtype; anything else, or ``fast=False``, runs the package's batched stage
    functions on a batch of one. The fast path is checked against the batched one at construction.
    """

    def __init__(self, diagnoser: Diagnoser, fast: bool = True, check: bool = True, robot: Optional[Robot] = None):
        self.diagnoser = diagnoser
        self.robot = robot
        self.features: FeatureKind = get_features(diagnoser.feature)
        self.n_features = self.features.dim
        self.n_classes = len(diagnoser.class_names) or diagnoser.robot_dof + 1
        model = diagnoser.model
        self.dtype = next(model.parameters()).dtype
        with torch.no_grad():  # the model's own sizes, before buffers are laid out for them
            try:
                out = model(torch.zeros(1, self.n_features, dtype=self.dtype))
            except RuntimeError as exc:
                raise ValueError(f"{diagnoser.source}: the model does not take the {self.n_features} "
                                 f"{diagnoser.feature} features: {str(exc).splitlines()[0] if str(exc) else exc}") from None
        if tuple(out.shape) != (1, self.n_classes):
            raise ValueError(f"{diagnoser.source}: the model has {out.shape[-1]} outputs but {self.n_classes} classes")
        np_dtype = np.float64 if self.dtype == torch.float64 else np.float32
        self._f = np.empty(self.n_features)
        scaler = diagnoser.scaler
        self._xmin = scaler.xmin.numpy().astype(np.float64)
        self._span = torch.clamp(scaler.xmax - scaler.xmin, min=scaler.eps).numpy().astype(np.float64)
        self._clip = scaler.clip
        self._u64 = np.empty(self.n_features)
        self.fast = bool(fast) and self._fast_supported(model)
        if self.fast:
            self._np_dtype = np_dtype
            self._u = np.empty(self.n_features, dtype=np_dtype)
            self._gain = model.in_gain.detach().numpy().astype(np_dtype)
            self._bias = model.in_bias.detach().numpy().astype(np_dtype)
            self._act = _numpy_activation(model.activation)
            linears = [m for m in model.net if isinstance(m, torch.nn.Linear)]
            self._W = [lin.weight.detach().numpy().astype(np_dtype).copy() for lin in linears]
            self._b = [lin.bias.detach().numpy().astype(np_dtype).copy() for lin in linears]
            self._h = [np.empty(w.shape[0], dtype=np_dtype) for w in self._W]
            self._p = np.empty(self.n_classes, dtype=np_dtype)
        if check:
            self._self_check()

    def _fast_supported(self, model) -> bool:
        if self.features.name != "pose_rpy" or not isinstance(model, FeedForward):
            return False
        if _numpy_activation(model.activation) is None:
            return False
        kinds = [type(m) for m in model.net]
        allowed = (torch.nn.Linear, ACTIVATIONS[model.activation], torch.nn.Dropout)
        return all(k in allowed for k in kinds)

    def __call__(self, pose: np.ndarray, nominal: Optional[np.ndarray] = None):
        if not self.fast:
            return self._batched(pose, nominal)
        f = self._f
        # pose_rpy: [x, y, z] mm and ZYX [roll, pitch, yaw] deg (ur10fd.learn.features.zyx_euler_deg)
        f[0] = pose[0, 3] * 1000.0
        f[1] = pose[1, 3] * 1000.0
        f[2] = pose[2, 3] * 1000.0
        r00, r10, r20 = pose[0, 0], pose[1, 0], pose[2, 0]
        f[3] = math.degrees(math.atan2(pose[2, 1], pose[2, 2]))
        f[4] = math.degrees(math.atan2(-r20, math.sqrt(r00 * r00 + r10 * r10)))
        f[5] = math.degrees(math.atan2(r10, r00))
        u64 = self._u64
        np.subtract(f, self._xmin, out=u64)
        np.divide(u64, self._span, out=u64)
        if self._clip:
            np.clip(u64, 0.0, 1.0, out=u64)
        v = self._u  # the network's input map, in its dtype
        v[:] = u64
        v *= self._gain
        v += self._bias
        x = v
        last = len(self._W) - 1
        for i, (W, b, h) in enumerate(zip(self._W, self._b, self._h)):
            np.dot(W, x, out=h)
            h += b
            if i < last:
                self._act(h)
            x = h
        p = self._p
        np.subtract(x, x.max(), out=p)
        np.exp(p, out=p)
        p /= p.sum()
        # the scaled features are returned before the input map (u64 holds them)
        return p, f, u64

    @torch.no_grad()
    def _batched(self, pose: np.ndarray, nominal: Optional[np.ndarray]):
        P = torch.from_numpy(np.asarray(pose, dtype=np.float64))[None]
        N = None if nominal is None else torch.from_numpy(np.asarray(nominal, dtype=np.float64))[None]
        X = self.features(P, N)
        U = self.diagnoser.scaler(X)
        post = torch.softmax(self.diagnoser.model(U.to(self.dtype)), -1)[0]
        return post.numpy(), X[0].numpy(), U[0].numpy()

    def _self_check(self, n: int = 32) -> None:
        """The per-sample path equals the batched stages on random poses near the trained ones."""
        from ur10fd.learn.data import default_robot

        robot = self.robot or (default_robot() if self.diagnoser.robot_dof == 6 else None)
        if robot is None:
            return
        g = torch.Generator().manual_seed(1)
        q = (torch.rand(n, robot.dof, generator=g, dtype=torch.float64) - 0.5) * 2 * math.pi
        T = robot.fk(q)
        with torch.no_grad():
            nominal = T if self.features.needs_nominal else None
            X = self.features(T, nominal)
            ref = torch.softmax(self.diagnoser.model(self.diagnoser.scaler(X).to(self.dtype)), -1).to(torch.float64)
        tol = 1e-12 if self.dtype == torch.float64 else 1e-5
        err = 0.0
        for k in range(n):
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # an overflow: compared below
                p, f, _ = self(T[k].numpy(), None if nominal is None else nominal[k].numpy())
            r = ref[k].numpy()
            finite = np.isfinite(p)
            if (finite != np.isfinite(r)).any() or not np.isfinite(f).all():
                # one path gives NaN / inf where the other does not: the network overflows
                raise ValueError(f"{self.diagnoser.source}: the network's outputs are not finite on some poses and "
                                 "the per-sample and batched paths disagree on which (it overflows); refusing it")
            # both paths NaN at the same place agree: the loop reports those samples as failures
            if finite.any():
                err = max(err, float(np.abs(p[finite] - r[finite]).max()))
            err = max(err, float(np.abs(f - X[k].numpy()).max()) * 1e-3)
        if not err <= tol:
            raise RuntimeError(f"per-sample diagnosis differs from the batched stages by {err:.3g} (> {tol}); "
                               "run with fast=False and report it")


