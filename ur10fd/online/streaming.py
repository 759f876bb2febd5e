"""The monitor's diagnoser for every model that is not a per-sample ``fault_class`` one: a causal
sequence model (``gru``, ``tcn``, ``window_mlp``) stepped one sample at a time with its state
carried, and any task (``fault_class``, ``fault_multilabel``, ``fault_size``, ``fault_heads``),
its outputs decoded under the fixed names ``posteriors``, ``joint_prob``, ``offset_deg``.

Per sample: the features as the model was trained (the feature kind and the training scaler, on
NumPy buffers as :class:`~ur10fd.online.sample.SampleDiagnoser` computes them), the model's step
(:mod:`ur10fd.online.npstream`: a GRU step, a TCN or window ring buffer, in NumPy; or the model's
torch stream), then the task's decoding. At construction it runs itself over a random motion and
checks every answer against the batched model (``Diagnoser.logits`` over the whole sequence,
decoded by the task), and refuses to run if they disagree.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np
import torch

from ur10fd.io.checkpoint import Diagnoser
from ur10fd.learn.tasks import FaultClass, FaultHeads, FaultMultilabel, FaultSize
from ur10fd.online.npstream import TorchStep, numpy_step
from ur10fd.online.sample import FAST_FEATURES, SampleDiagnoser, _affine_scaler, check_motion
from ur10fd.sim.fk import compile_chain
from ur10fd.sim.kinematics import Robot

#: The answers in the order trace.csv and the scopes show them.
ANSWERS = ("posteriors", "joint_prob", "offset_deg")


# --------------------------------------------------------------------------------------------
# Decoding: model outputs -> named answers
# --------------------------------------------------------------------------------------------
_exp = math.exp


def _softmax(x: list, out: np.ndarray) -> None:
    """softmax of a few float64 values (Python floats: a NumPy call per stage costs more than the
    arithmetic); a NaN or an infinite logit gives NaN everywhere, as torch's softmax."""
    m = max(x)
    e = [_exp(v - m) for v in x]
    s = sum(e)
    out[:] = [v / s for v in e]


def _sigmoid(x: list, out: np.ndarray) -> None:
    """1 / (1 + exp(-x)) per value (0 where exp(-x) overflows, as torch's sigmoid)."""
    out[:] = [1.0 / (1.0 + _exp(-v)) if v > -700.0 else 1.0 / (1.0 + math.inf) for v in x]


class Decoder:
    """A task's :meth:`~ur10fd.learn.tasks.Task.decode` for one sample, into float64 buffers
    (:attr:`out`: name -> (n,) array, the same arrays every call). The study's tasks are decoded
    in NumPy (softmax, sigmoid, the offsets as they are); another task kind through its own
    ``decode`` on a batch of one."""

    def __init__(self, task, dof: int, n_outputs: int, names: tuple, calibration=None):
        self.task, self.dof = task, dof
        # a classifier's posterior calibration (Diagnoser.calibration), applied before the softmax
        self._cal = None if calibration is None or calibration.is_identity else calibration
        self._o = np.empty(n_outputs)
        sizes = {"posteriors": dof + 1, "joint_prob": dof, "offset_deg": dof}
        self.out = {n: np.empty(sizes[n]) for n in ANSWERS if n in names}
        d = dof
        kind = type(task)
        if kind is FaultClass:
            self._parts = (("posteriors", slice(0, d + 1), _softmax),)
        elif kind is FaultMultilabel:
            self._parts = (("joint_prob", slice(0, d), _sigmoid),)
        elif kind is FaultSize:
            self._parts = (("offset_deg", slice(0, d), None),)
        elif kind is FaultHeads:
            self._parts = (("posteriors", slice(0, d + 1), _softmax), ("joint_prob", slice(d + 1, 2 * d + 1), _sigmoid),
                           ("offset_deg", slice(2 * d + 1, 3 * d + 1), None))
        else:
            self._parts = None
        if self._parts is not None and {p[0] for p in self._parts} != set(self.out):
            self._parts = None  # a task that answers otherwise than its kind's decode: through it

    def __call__(self, o: np.ndarray) -> dict:
        if self._parts is None:
            o64 = self._o
            o64[:] = o
            o1 = torch.from_numpy(o64)[None]
            res = self.task.decode(o1 if self._cal is None else self._cal.apply(o1))
            for n, buf in self.out.items():
                buf[:] = res[n][0].to(torch.float64).numpy()
            return self.out
        values = o.tolist()  # float64 Python floats, as decode's float64 outputs
        for name, sl, fn in self._parts:
            if fn is None:
                self.out[name][:] = values[sl]
            elif fn is _softmax and self._cal is not None:
                fn(self._cal.apply_floats(values[sl]), self.out[name])
            else:
                fn(values[sl], self.out[name])
        return self.out


# --------------------------------------------------------------------------------------------
# The diagnoser
# --------------------------------------------------------------------------------------------
class StreamDiagnoser(SampleDiagnoser):
    """Pose -> features -> the training scaler -> the model's step (its state carried) -> the
    task's answers, for one sample. ``__call__(pose, nominal, q_cmd)`` -> ``(answers, features,
    scaled)``: ``answers`` a dict of float64 arrays under :attr:`answers`' names (the same buffers
    every call), like :class:`SampleDiagnoser`'s ``(posteriors, features, scaled)``.

    ``reset()`` forgets the state (the monitor calls it before every run). ``fast``: the features
    on NumPy buffers (the kinds of :data:`FAST_FEATURES` with an affine scaler) and the NumPy step
    (:func:`ur10fd.online.npstream.numpy_step`); each part falls back to the batched feature
    stages on a batch of one / the model's torch stream where it has no NumPy form, and
    ``fast=False`` uses those throughout. :attr:`stream` says which step runs (``numpy`` or
    ``torch``). ``check``: the construction-time check against the batched model.
    """

    def __init__(self, diagnoser: Diagnoser, fast: bool = True, check: bool = True, robot: Optional[Robot] = None):
        self._bind(diagnoser, robot)
        self.sequence = bool(diagnoser.sequence)
        self.task = diagnoser.task_kind
        self.answers = tuple(n for n in ANSWERS if n in diagnoser.answers)
        self.n_outputs = len(diagnoser.class_names)
        self.n_classes = self.dof + 1 if "posteriors" in self.answers else 0
        model = diagnoser.model
        self.dtype = next(model.parameters()).dtype
        with torch.no_grad():  # the model's own sizes
            shape = (1, 2, self.n_features) if self.sequence else (1, self.n_features)
            try:
                out = model(torch.zeros(shape, dtype=self.dtype))
            except (RuntimeError, ValueError) as exc:
                raise ValueError(f"{diagnoser.source}: the model does not take the {self.n_features} "
                                 f"{diagnoser.feature} features: {str(exc).splitlines()[0] if str(exc) else exc}") from None
        if out.shape[-1] != self.n_outputs:
            raise ValueError(f"{diagnoser.source}: the model has {out.shape[-1]} outputs but its task "
                             f"{self.task.name} {self.n_outputs}")
        self._f = np.empty(self.n_features)
        self._u64 = np.empty(self.n_features)
        affine = _affine_scaler(diagnoser.scaler)
        self.fast_features = bool(fast) and affine is not None and self.features.name in FAST_FEATURES
        if self.fast_features:
            self._offset, self._scale, self._clip = affine
            if self.features.needs_nominal:
                self._fk = compile_chain(self.robot.folded_transforms, axes=self.features.name == "evidence")
        step = numpy_step(model) if fast else None
        self._step = step if step is not None else TorchStep(model, self.sequence)
        self.stream = "torch" if isinstance(self._step, TorchStep) else "numpy"
        self.fast = self.fast_features and self.stream == "numpy"
        self.decoder = Decoder(self.task, self.dof, self.n_outputs, self.answers, getattr(diagnoser, "calibration", None))
        if check:
            self._self_check()
        self.reset()

    @property
    def computes_nominal(self) -> bool:
        return self.fast_features and self.features.needs_nominal

    def reset(self) -> None:
        """Forget the model's state (a new run starts from zero state, as the batched model)."""
        self._step.reset()

    def __call__(self, pose: np.ndarray, nominal: Optional[np.ndarray] = None, q_cmd: Optional[np.ndarray] = None):
        if self.features.needs_q_cmd and q_cmd is None:
            raise ValueError(f"feature kind {self.features.name!r} needs the commanded joints q_cmd")
        if self.fast_features:
            f = self._f
            name = self.features.name
            if name == "pose_rpy":
                f[0] = pose[0, 3] * 1000.0
                f[1] = pose[1, 3] * 1000.0
                f[2] = pose[2, 3] * 1000.0
                r00, r10, r20 = pose[0, 0], pose[1, 0], pose[2, 0]
                f[3] = math.degrees(math.atan2(pose[2, 1], pose[2, 2]))
                f[4] = math.degrees(math.atan2(-r20, math.sqrt(r00 * r00 + r10 * r10)))
                f[5] = math.degrees(math.atan2(r10, r00))
            elif name == "residual":
                f[:] = self._residual(pose, nominal, q_cmd)
            elif name == "evidence":
                self._evidence(pose, nominal, q_cmd)
            else:
                self._residual_polar(pose, nominal, q_cmd)
            u = self._u64
            np.subtract(f, self._offset, out=u)
            np.divide(u, self._scale, out=u)
            if self._clip is not None:  # np.clip's arithmetic, in two cheaper calls
                np.maximum(u, self._clip[0], out=u)
                np.minimum(u, self._clip[1], out=u)
        else:
            if self.features.needs_nominal and nominal is None:
                nominal = self.nominal(q_cmd)
            f, u = self._batched_features(pose, nominal, q_cmd)
        return self.decoder(self._step.step(u)), f, u

    @torch.no_grad()
    def _batched_features(self, pose, nominal, q_cmd):
        P = torch.from_numpy(np.asarray(pose, dtype=np.float64))[None]
        N = None if nominal is None else torch.from_numpy(np.asarray(nominal, dtype=np.float64))[None]
        Q = None if q_cmd is None else torch.from_numpy(np.asarray(q_cmd, dtype=np.float64))[None]
        X = self.features(P, N, Q, self.robot)
        U = self.diagnoser.scaler(X)
        return X[0].numpy(), U[0].numpy()

    def batched(self, X: torch.Tensor) -> dict:
        """The batched reference: raw features (N, F) of one motion -> the task's answers (N, .)
        float64 (``Diagnoser.logits`` over the whole motion, decoded as ``Diagnoser.diagnose``)."""
        with torch.no_grad():
            out = self.task.decode(self.diagnoser.calibrated(self.diagnoser.logits(X).to(torch.float64)))
        return {n: out[n].to(torch.float64).numpy() for n in self.answers}

    def _self_check(self, n: int = 80) -> None:
        """Stream a random motion (random commanded joints, measured poses off their nominal
        ones) sample by sample from a reset state and compare every answer with the batched model
        over the whole sequence (1e-9 in float64, 1e-5 relative for a float32 model, times the
        largest scaled feature of the check where that exceeds 1)."""
        robot = self._check_robot()
        if robot is None:
            return
        q, nominal, T = check_motion(robot, n)
        with torch.no_grad():
            X = self.features(T, nominal, q, robot)
        ref = self.batched(X)
        # float32 rounding grows with the inputs: relative to the largest scaled feature of the check
        # (joint_ls on the check's arbitrary pose errors reaches tens of standard deviations), and
        # with the posterior calibration's gain (a temperature T < 1 sharpens: 1 / T)
        scale = max(1.0, float(self.diagnoser.scaler(X).abs().max()))
        tol = (1e-9 if self.dtype == torch.float64 else 1e-5 * scale) * max(1.0, getattr(self.decoder._cal, "gain", 1.0))
        err = 0.0
        self.reset()
        for k in range(n):
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                ans, f, _ = self(T[k].numpy(), None if k % 2 else nominal[k].numpy(), q[k].numpy())
            if not np.isfinite(f).all():
                raise ValueError(f"{self.diagnoser.source}: the features are not finite on some poses; refusing it")
            err = max(err, float(np.abs(f - X[k].numpy()).max()) * 1e-3)
            for name in self.answers:
                a, r = ans[name], ref[name][k]
                finite = np.isfinite(r)
                if (np.isfinite(a) != finite).any():
                    raise ValueError(f"{self.diagnoser.source}: the model's outputs are not finite on some poses and "
                                     "the streamed and batched runs disagree on which (it overflows); refusing it")
                if finite.any():
                    err = max(err, float((np.abs(a[finite] - r[finite]) / (1.0 + np.abs(r[finite]))).max()))
        self.reset()
        if not err <= tol:
            raise RuntimeError(f"{self.diagnoser.source}: the streamed diagnosis differs from the batched model by "
                               f"{err:.3g} (> {tol}); run with fast=false and report it")
