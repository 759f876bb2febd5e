"""Posterior calibration: a classifier's posteriors made to mean what they say.

Not :mod:`ur10fd.sim.calibration` (the arm's kinematic calibration, ``robot.calibration=``): this
module calibrates the *posteriors* of a ``fault_class`` model, the per-sample evidence a
sequential detector (CUSUM on log-likelihood ratios, issue 22 item 2) sums.

Kinds (the training config's ``posterior_calibration=``):

- ``temperature`` (Guo et al. 2017, the default of a ``fault_class`` model): one ``T > 0``, the
  calibrated log-posteriors ``log_softmax(z / T)``. ``T`` in ``[T_MIN, T_MAX]`` minimises the
  mean negative log-likelihood (NLL) of held-out samples. The NLL is convex in ``beta = 1 / T``
  (a log-sum-exp of a linear function of it, minus a linear one), so a bounded 1-D search on
  beta finds its minimum: Newton's method on the NLL's derivative (its second derivative, the
  mean variance of the logits under the posteriors, is exact and cheap), safeguarded by a
  bracket of the derivative's sign change (bisection where a step leaves it), to a relative
  width of :data:`BETA_RTOL`; deterministic, about ten passes over the data. A positive scale
  of every logit, it never changes the argmax.
- ``vector``: per class a scale ``a_c > 0`` and a bias ``b_c`` of the *log-posteriors*,
  ``log_softmax(a * log_softmax(z) + b)`` (the diagonal case of Dirichlet calibration, Kull et al.
  2019; on log-posteriors rather than logits, so it depends on the posteriors alone, not on the
  logits' arbitrary common offset). ``temperature`` is its case ``a = 1 / T, b = 0``. The NLL
  is convex in ``(a, b)`` (the softmax's argument is linear in them); with a ridge of
  :data:`VECTOR_RIDGE` toward the temperature solution (which keeps it finite on separable data
  and fixes ``b``'s common offset) it is strictly convex, and Newton's method with its exact
  Hessian and a backtracking line search, started at the temperature solution, minimises it
  (deterministic). It can change the argmax (its biases move the decision boundaries), so its
  accuracy is reported, not assumed.
- ``none``: the posteriors as the network gives them (``T = 1``).

A fitted calibration is stored in a checkpoint as a small versioned plain entry
(:meth:`PosteriorCalibration.to_entry`, ``version`` :data:`CALIBRATION_VERSION`), read back and
checked by :meth:`PosteriorCalibration.from_entry`; a checkpoint without one is uncalibrated
(:func:`uncalibrated`, ``T = 1``) and says so in its :attr:`PosteriorCalibration.status`.

The class frequencies of the fitting set (``class_counts``) are kept with it: the training data
are balanced by class, so the posteriors carry that prior, and a likelihood ratio against "no
fault" (:meth:`PosteriorCalibration.log_likelihood_ratios`) divides it out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Optional, Sequence

import numpy as np
import torch

from ur10fd import _checks

#: The version of the checkpoint entry this ur10fd writes; it reads every version <= this one.
CALIBRATION_VERSION = 1
#: The calibration kinds (``posterior_calibration=``); ``none``: the network's own posteriors.
KINDS = ("temperature", "vector", "none")
#: The task whose outputs are calibrated (a softmax over classes); every other task: ``none``.
CALIBRATED_TASKS = ("fault_class",)
#: The bounds of the temperature search (and of a vector scaling's 1 / a_c).
T_MIN, T_MAX = 1e-2, 1e2
#: The temperature fit stops when its bracket on beta = 1 / T is this narrow, relative to beta.
BETA_RTOL = 1e-12
#: Vector scaling's ridge toward the temperature solution, per parameter (the NLL is per sample).
VECTOR_RIDGE = 1e-4


def default_kind(task_name: str) -> str:
    """The calibration of a task when ``calibration`` is not set: ``temperature`` for a classifier
    (``fault_class``), ``none`` for every other task."""
    return "temperature" if task_name in CALIBRATED_TASKS else "none"


def resolve_kind(value, task_name: str, key: str = "posterior_calibration") -> str:
    """The calibration kind a training config asks for: ``value`` (None: :func:`default_kind`)
    checked against :data:`KINDS` and the task; one-line ``ValueError`` naming ``key`` otherwise."""
    if value is None:
        return default_kind(task_name)
    if not isinstance(value, str) or value not in KINDS:
        raise ValueError(f"{key}={value!r} is not allowed: must be null (temperature for task=fault_class, none "
                         f"otherwise) or one of {', '.join(KINDS)}"[:300])
    if value != "none" and task_name not in CALIBRATED_TASKS:
        raise ValueError(f"{key}={value} is not allowed for task={task_name}: only a fault_class model's class "
                         "posteriors are calibrated (give posterior_calibration=none or leave it unset)")
    return value


def _as_logits(logits: torch.Tensor, what: str = "logits") -> torch.Tensor:
    if not isinstance(logits, torch.Tensor) or logits.ndim != 2 or logits.shape[1] < 2:
        shape = tuple(logits.shape) if isinstance(logits, torch.Tensor) else type(logits).__name__
        raise ValueError(f"{what} must be a (N, C) tensor with C >= 2, got {shape}")
    z = logits.detach().to(torch.float64)
    bad = int((~torch.isfinite(z).all(dim=1)).sum()) if z.numel() else 0
    if bad:
        raise ValueError(f"{what} are not finite on {bad} of {z.shape[0]} samples; refusing to calibrate on them")
    return z


def _as_labels(y: torch.Tensor, n: int, C: int) -> torch.Tensor:
    y = torch.as_tensor(y)
    if y.shape != (n,) or y.dtype.is_floating_point or y.dtype == torch.bool:
        raise ValueError(f"labels must be (N,) = ({n},) integer class indices, got {tuple(y.shape)} {y.dtype}")
    y = y.to(torch.int64)
    if n and (int(y.min()) < 0 or int(y.max()) >= C):
        raise ValueError(f"labels must be class indices in 0..{C - 1}, got {int(y.min())}..{int(y.max())}")
    return y


def nll(logits: torch.Tensor, y: torch.Tensor) -> float:
    """Mean negative log-likelihood (nats) of the labels ``y`` (N,) under softmax(``logits``) (N, C), float64."""
    return float(torch.nn.functional.cross_entropy(logits.to(torch.float64), y))


@dataclass(frozen=True)
class PosteriorCalibration:
    """A fitted (or absent) posterior calibration of a C-class model's outputs ``z`` (N, C).

    ``kind``: ``temperature`` (``temperature`` = T), ``vector`` (``scale`` a, ``bias`` b, C
    values each) or ``none``. ``status``: one line saying how it came about (fitted on what,
    or why there is none). ``n_samples``, ``nll_before`` / ``nll_after``: the fitting set's size
    and its mean NLL before and after; ``at_bound``: the temperature search ended at a bound
    (T_MIN / T_MAX: the held-out data ask for more than the bounds allow, e.g. a validation set
    the model gets all right with a margin); ``class_counts``: the fitting set's labels per class
    (the prior the posteriors carry; None: unknown, taken as uniform)."""

    kind: str = "none"
    temperature: float = 1.0
    scale: Optional[tuple] = None
    bias: Optional[tuple] = None
    status: str = "uncalibrated"
    n_samples: int = 0
    nll_before: float = float("nan")
    nll_after: float = float("nan")
    at_bound: bool = False
    class_counts: Optional[tuple] = None
    fitted_on: str = ""
    _tensors: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    # ---- applying it ----------------------------------------------------------------------
    @property
    def is_identity(self) -> bool:
        """No calibration: :meth:`apply` returns the outputs themselves (bit for bit)."""
        return self.kind == "none"

    @property
    def gain(self) -> float:
        """How much it can magnify a change of the outputs (max norm): ``1 / T`` (temperature),
        twice the largest scale (vector: log_softmax at most doubles a change), 1 (none). A
        float32 network's rounding reaches the posteriors magnified by it."""
        if self.kind == "temperature":
            return 1.0 / self.temperature
        if self.kind == "vector":
            return 2.0 * max(self.scale)
        return 1.0

    def _vec(self, name: str, C: int) -> torch.Tensor:
        t = self._tensors.get(name)
        if t is None:
            t = torch.tensor(getattr(self, name), dtype=torch.float64)
            self._tensors[name] = t
        if t.shape != (C,):
            raise ValueError(f"this {self.kind} calibration has {t.shape[0]} classes, the outputs {C}")
        return t

    def apply(self, logits: torch.Tensor) -> torch.Tensor:
        """Raw outputs (N, C) -> calibrated logits (N, C): ``z / T`` (temperature, float64),
        ``a * log_softmax(z) + b`` (vector, float64), ``z`` itself (none). Their softmax is the
        calibrated posteriors."""
        if self.kind == "none":
            return logits
        z = logits.to(torch.float64)
        if self.kind == "temperature":
            return z / self.temperature
        C = z.shape[-1]
        return self._vec("scale", C) * torch.log_softmax(z, dim=-1) + self._vec("bias", C)

    def posteriors(self, logits: torch.Tensor) -> torch.Tensor:
        """(N, C) calibrated posteriors (softmax of :meth:`apply`)."""
        return torch.softmax(self.apply(logits), dim=-1)

    def log_posteriors(self, logits: torch.Tensor) -> torch.Tensor:
        """(N, C) float64 calibrated log-posteriors (log_softmax of :meth:`apply`): finite wherever
        the outputs are."""
        return torch.log_softmax(self.apply(logits).to(torch.float64), dim=-1)

    def log_prior(self, C: int) -> torch.Tensor:
        """(C,) float64 log class prior the posteriors carry: the fitting set's class frequencies
        (uniform where unknown)."""
        if self.class_counts is None or len(self.class_counts) != C or min(self.class_counts) <= 0:
            return torch.full((C,), -math.log(C), dtype=torch.float64)
        n = torch.tensor(self.class_counts, dtype=torch.float64)
        return torch.log(n / n.sum())

    def log_likelihood_ratios(self, logits: torch.Tensor) -> torch.Tensor:
        """(N, C) float64 per-sample log-likelihood ratios of each class against class 0 ("no
        fault"), ``log p(x | c) - log p(x | 0) = log P(c | x) - log P(0 | x) - log(pi_c / pi_0)``
        from the calibrated posteriors and :meth:`log_prior`; column 0 is 0. What a CUSUM sums."""
        lp = self.log_posteriors(logits)
        prior = self.log_prior(lp.shape[-1])
        return (lp - lp[:, :1]) - (prior - prior[0])

    def numpy_apply(self, z: np.ndarray) -> np.ndarray:
        """One sample's (C,) outputs (NumPy) -> calibrated logits (C,) float64 (:meth:`apply`'s
        arithmetic; ``z`` itself for none): the monitor's per-sample path."""
        if self.kind == "none":
            return z
        z = np.asarray(z, dtype=np.float64)
        if self.kind == "temperature":
            return z / self.temperature
        m = z.max()
        lp = z - (m + math.log(float(np.exp(z - m).sum())))
        return self._vec("scale", z.shape[-1]).numpy() * lp + self._vec("bias", z.shape[-1]).numpy()

    def apply_floats(self, values: Sequence[float]) -> list:
        """One sample's outputs as Python floats -> calibrated logits (Python floats): the
        streamed monitor's decoder (a NumPy call per value costs more than the arithmetic)."""
        if self.kind == "none":
            return list(values)
        if self.kind == "temperature":
            t = self.temperature
            return [v / t for v in values]
        m = max(values)
        lse = m + math.log(sum(math.exp(v - m) for v in values))
        return [a * (v - lse) + b for v, a, b in zip(values, self.scale, self.bias)]

    # ---- describing and storing it --------------------------------------------------------
    def describe(self) -> str:
        """One line: the kind, its values and where it came from."""
        if self.kind == "none":
            return f"none ({self.status})"
        what = (f"T = {self.temperature:.4g}" if self.kind == "temperature" else
                f"scale {min(self.scale):.3g}..{max(self.scale):.3g}, bias {min(self.bias):.3g}..{max(self.bias):.3g}")
        nll_txt = (f", NLL {self.nll_before:.4g} -> {self.nll_after:.4g}"
                   if math.isfinite(self.nll_before) and math.isfinite(self.nll_after) else "")
        return f"{self.kind} {what} ({self.status}{nll_txt}{', at a bound' if self.at_bound else ''})"

    def summary(self) -> dict:
        """Plain values for metrics.json / summary.json."""
        out = {"kind": self.kind, "temperature": float(self.temperature), "status": self.status,
               "n_samples": int(self.n_samples), "fitted_on": self.fitted_on,
               "nll_before": _json_float(self.nll_before), "nll_after": _json_float(self.nll_after),
               "at_bound": bool(self.at_bound)}
        if self.kind == "vector":
            out |= {"scale": list(self.scale), "bias": list(self.bias)}
        if self.class_counts is not None:
            out["class_counts"] = list(self.class_counts)
        return out

    def to_entry(self) -> dict:
        """The checkpoint entry: plain Python values only (``torch.load(weights_only=True)``
        reads them; the content digest covers them)."""
        entry = {"version": CALIBRATION_VERSION, "kind": self.kind, "temperature": float(self.temperature),
                 "fitted_on": self.fitted_on, "n_samples": int(self.n_samples),
                 "nll_before": float(self.nll_before), "nll_after": float(self.nll_after),
                 "at_bound": bool(self.at_bound), "status": self.status}
        if self.kind == "vector":
            entry |= {"scale": [float(v) for v in self.scale], "bias": [float(v) for v in self.bias]}
        if self.class_counts is not None:
            entry["class_counts"] = [int(v) for v in self.class_counts]
        return entry

    @classmethod
    def from_entry(cls, entry, n_classes: int) -> "PosteriorCalibration":
        """A checkpoint entry read back and checked for a model of ``n_classes`` outputs;
        one-line ``ValueError`` (without the file's name: the caller adds it) for anything wrong:
        not a dict, a version this ur10fd does not read, an unknown kind, a temperature outside
        [T_MIN, T_MAX], scales / biases not ``n_classes`` finite values (scales in
        [1 / T_MAX, 1 / T_MIN]), class counts not ``n_classes`` integers >= 0."""
        if not isinstance(entry, dict):
            raise ValueError(f"calibration must be a dict (the posterior calibration entry), got {type(entry).__name__}")
        version = entry.get("version")
        if not isinstance(version, int) or isinstance(version, bool) or version < 1:
            raise ValueError(f"calibration.version must be an integer >= 1, got {version!r}"[:300])
        if version > CALIBRATION_VERSION:
            raise ValueError(f"calibration.version is {version}; this ur10fd reads <= {CALIBRATION_VERSION} "
                             "(upgrade ur10fd)")
        kind = entry.get("kind")
        if not isinstance(kind, str) or kind not in KINDS:
            raise ValueError(f"calibration.kind {kind!r} is not allowed: must be one of {', '.join(KINDS)}"[:300])
        T = entry.get("temperature", 1.0)
        if not _checks.is_number(T) or not T_MIN <= float(T) <= T_MAX:
            raise ValueError(f"calibration.temperature must be a finite number in [{T_MIN:g}, {T_MAX:g}], "
                             f"got {T!r}"[:300])
        if kind == "none" and float(T) != 1.0:
            raise ValueError(f"calibration.kind is none but its temperature is {T!r} (must be 1)"[:300])
        scale = bias = None
        if kind == "vector":
            scale = _floats(entry.get("scale"), n_classes, "calibration.scale", 1.0 / T_MAX, 1.0 / T_MIN)
            bias = _floats(entry.get("bias"), n_classes, "calibration.bias")
        counts = entry.get("class_counts")
        if counts is not None:
            ints = isinstance(counts, (list, tuple)) and all(isinstance(c, int) and not isinstance(c, bool) and c >= 0
                                                              for c in counts)
            if not ints or len(counts) != n_classes:
                raise ValueError(f"calibration.class_counts must be {n_classes} integers >= 0, got {counts!r}"[:300])
            counts = tuple(counts)
        n = entry.get("n_samples", 0)
        if not isinstance(n, int) or isinstance(n, bool) or n < 0:
            raise ValueError(f"calibration.n_samples must be an integer >= 0, got {n!r}"[:300])
        info = {}
        for key in ("nll_before", "nll_after"):
            v = entry.get(key, float("nan"))
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise ValueError(f"calibration.{key} must be a number, got {v!r}"[:300])
            info[key] = float(v)
        status, fitted_on = entry.get("status", ""), entry.get("fitted_on", "")
        if not isinstance(status, str) or not isinstance(fitted_on, str):
            raise ValueError("calibration.status and calibration.fitted_on must be strings")
        return cls(kind, float(T), scale, bias, status[:300] or f"stored {kind}", n, info["nll_before"],
                   info["nll_after"], bool(entry.get("at_bound", False)), counts, fitted_on[:100])


def _json_float(x: float):
    return float(x) if math.isfinite(x) else None


def _floats(x, n: int, what: str, lo: float = -math.inf, hi: float = math.inf) -> tuple:
    if not isinstance(x, (list, tuple)) or len(x) != n or not all(_checks.is_number(v) for v in x):
        raise ValueError(f"{what} must be {n} finite numbers, got {x!r}"[:300])
    if not all(lo <= float(v) <= hi for v in x):
        raise ValueError(f"{what} must be in [{lo:g}, {hi:g}], got {list(x)}"[:300])
    return tuple(float(v) for v in x)


def uncalibrated(reason: str = "uncalibrated") -> PosteriorCalibration:
    """No calibration (``T = 1``), saying why (``status``): e.g. a checkpoint written before
    calibrations were stored, the study's exported network, ``calibration=none``."""
    return PosteriorCalibration("none", 1.0, status=reason)


def _counts(y: torch.Tensor, C: int) -> tuple:
    return tuple(int(v) for v in torch.bincount(y, minlength=C).tolist())


def _newton_temperature(z: torch.Tensor, y: torch.Tensor) -> tuple[float, int]:
    """The ``beta = 1 / T`` in [1 / T_MAX, 1 / T_MIN] minimising the mean NLL of ``y`` under
    softmax(beta z), and the iterations it took. The NLL is convex in beta, with derivative
    ``mean(E_p[z] - z_y)`` and second derivative ``mean(Var_p[z]) >= 0`` (p = softmax(beta z)):
    Newton's method on that derivative, kept inside a bracket of its sign change (a step out of
    it, or a zero curvature, bisects the bracket instead), until the bracket is
    ``BETA_RTOL`` narrow or the derivative is zero to rounding."""
    zy = z.gather(1, y[:, None])[:, 0]
    scale = max(1.0, float(z.abs().mean()))

    def derivatives(beta: float) -> tuple[float, float]:
        p = torch.softmax(beta * z, dim=-1)
        ez = (p * z).sum(-1)
        return float((ez - zy).mean()), float(((p * z * z).sum(-1) - ez * ez).mean())

    lo, hi = 1.0 / T_MAX, 1.0 / T_MIN
    g, h = derivatives(1.0)
    if h <= 0.0:  # every sample's logits equal: the NLL does not depend on T
        return 1.0, 1
    if derivatives(lo)[0] >= 0:  # the NLL rises from the smallest beta on: T at its upper bound
        return lo, 2
    if derivatives(hi)[0] <= 0:  # still falling at the largest beta (e.g. every sample right with a margin)
        return hi, 3
    beta = 1.0
    for it in range(4, 204):
        if it > 4:
            g, h = derivatives(beta)
        if g > 0:
            hi = beta
        else:
            lo = beta
        if abs(g) <= 1e-13 * scale or hi - lo <= BETA_RTOL * beta:
            return beta, it
        step = beta - g / h if h > 0 else math.nan
        beta = step if lo < step < hi else 0.5 * (lo + hi)
    return beta, it


def fit_temperature(logits: torch.Tensor, y: torch.Tensor, fitted_on: str = "held-out data") -> PosteriorCalibration:
    """The temperature ``T`` in [T_MIN, T_MAX] minimising the mean NLL of ``y`` (N,) under
    ``softmax(logits / T)`` (N, C): a safeguarded Newton search on ``1 / T`` (the NLL is convex
    in it; see :func:`_newton_temperature`), deterministic, a few passes over the data."""
    z = _as_logits(logits)
    N, C = z.shape
    y = _as_labels(y, N, C)
    if N == 0:
        raise ValueError("cannot fit a calibration on 0 samples")
    beta, _ = _newton_temperature(z, y)
    T = min(max(1.0 / beta, T_MIN), T_MAX)
    at_bound = T <= T_MIN * (1 + 1e-9) or T >= T_MAX * (1 - 1e-9)
    before, after = nll(z, y), nll(z / T, y)
    return PosteriorCalibration("temperature", T, status=f"fitted on {N} samples of {fitted_on}", n_samples=N,
                                nll_before=before, nll_after=after, at_bound=at_bound, class_counts=_counts(y, C),
                                fitted_on=fitted_on)


def _vector_objective(lp: torch.Tensor, y: torch.Tensor, theta: torch.Tensor, theta0: torch.Tensor,
                      derivatives: bool = True):
    """Vector scaling's objective at ``theta = (a, b)`` (2C,): the mean NLL of ``y`` under
    softmax(a * lp + b) plus the ridge, and (``derivatives``) its gradient (2C,) and Hessian
    (2C, 2C), exact: with p the softmax and l = lp, per sample the NLL's Hessian in u = a * l + b
    is diag(p) - p p^T, and u's Jacobian in (a, b) is [diag(l), I]."""
    N, C = lp.shape
    a, b = theta[:C], theta[C:]
    u = a * lp + b
    f = torch.nn.functional.cross_entropy(u, y) + 0.5 * VECTOR_RIDGE * float(((theta - theta0) ** 2).sum())
    if not derivatives:
        return float(f)
    p = torch.softmax(u, dim=-1)
    r = p.clone()
    r[torch.arange(N), y] -= 1.0  # dNLL / du, per sample (times N)
    pl = p * lp
    grad = torch.cat(((r * lp).sum(0), r.sum(0))) / N + VECTOR_RIDGE * (theta - theta0)
    H = torch.empty(2 * C, 2 * C, dtype=torch.float64)
    H[:C, :C] = torch.diag((pl * lp).sum(0)) - pl.T @ pl
    H[:C, C:] = torch.diag(pl.sum(0)) - pl.T @ p
    H[C:, :C] = H[:C, C:].T
    H[C:, C:] = torch.diag(p.sum(0)) - p.T @ p
    H = H / N + VECTOR_RIDGE * torch.eye(2 * C, dtype=torch.float64)
    return float(f), grad, H


def fit_vector(logits: torch.Tensor, y: torch.Tensor, fitted_on: str = "held-out data") -> PosteriorCalibration:
    """Vector scaling of the log-posteriors (see the module): per class ``a_c`` and ``b_c``
    minimising the mean NLL plus the ridge :data:`VECTOR_RIDGE` toward the temperature solution
    (``a = 1 / T``, ``b = 0``), by Newton's method with the exact Hessian and a backtracking line
    search (the objective is strictly convex: the ridge), in float64, deterministic; then the
    scales are clipped to [1 / T_MAX, 1 / T_MIN] and the biases centred (their common offset
    changes nothing)."""
    temp = fit_temperature(logits, y, fitted_on)
    z = _as_logits(logits)
    N, C = z.shape
    y = _as_labels(y, N, C)
    lp = torch.log_softmax(z, dim=-1)
    theta0 = torch.cat((torch.full((C,), 1.0 / temp.temperature, dtype=torch.float64),
                        torch.zeros(C, dtype=torch.float64)))
    theta = theta0.clone()
    for _ in range(100):
        f, g, H = _vector_objective(lp, y, theta, theta0)
        step = torch.linalg.solve(H, g)
        decrement = float(g @ step)  # Newton's decrement squared: twice the predicted decrease
        if not math.isfinite(decrement):
            raise ValueError("vector scaling did not converge to finite values; use calibration=temperature")
        if decrement <= 1e-14 * (1.0 + abs(f)):
            break
        t = 1.0
        while t > 1e-12 and _vector_objective(lp, y, theta - t * step, theta0, False) > f - 0.25 * t * decrement:
            t *= 0.5
        theta = theta - t * step
    a = theta[:C].clamp(1.0 / T_MAX, 1.0 / T_MIN)
    b = theta[C:] - theta[C:].mean()
    out = PosteriorCalibration("vector", 1.0, tuple(float(v) for v in a), tuple(float(v) for v in b),
                               status=f"fitted on {N} samples of {fitted_on}", n_samples=N,
                               nll_before=temp.nll_before, class_counts=temp.class_counts, fitted_on=fitted_on)
    return replace(out, nll_after=nll(out.apply(z), y))


def fit(kind: str, logits: torch.Tensor, y: torch.Tensor, fitted_on: str = "held-out data") -> PosteriorCalibration:
    """The calibration ``kind`` (:data:`KINDS`) fitted on ``logits`` (N, C) and labels ``y`` (N,);
    ``none``: :func:`uncalibrated` (its NLL recorded)."""
    if kind == "temperature":
        return fit_temperature(logits, y, fitted_on)
    if kind == "vector":
        return fit_vector(logits, y, fitted_on)
    if kind == "none":
        z = _as_logits(logits)
        y = _as_labels(y, z.shape[0], z.shape[1])
        v = nll(z, y) if z.shape[0] else float("nan")
        return replace(uncalibrated("posterior_calibration=none at training"), n_samples=int(z.shape[0]), nll_before=v,
                       nll_after=v, class_counts=_counts(y, z.shape[1]), fitted_on=fitted_on)
    raise ValueError(f"posterior_calibration={kind!r} is not allowed: must be one of {', '.join(KINDS)}")
