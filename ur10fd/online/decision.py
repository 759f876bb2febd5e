"""Decision stage: posterior smoothing (``kofn``, ``ema`` or ``none``) with hysteresis, per sample."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

NO_FAULT = 0
#: Truth label of a sample whose fault is on several joints (no single-label class).
SEVERAL = -1
#: Decision (and predicted label) of a sample whose posteriors are not finite (NaN or inf: an
#: input or a model that overflows): no class at all, never ``NO_FAULT``.
DIAGNOSIS_FAILED = -2


# --------------------------------------------------------------------------------------------
# Decision: smoothing with hysteresis
# --------------------------------------------------------------------------------------------
SMOOTHINGS = ("ema", "kofn", "none")


@dataclass
class DecisionParams:
    """``smoothing``: ``kofn`` (default; score = fraction of the last ``n`` samples whose argmax is
    the class: with n=10, enter=0.8 an alarm needs 8 of the last 10), ``ema`` (score =
    exponential moving average of the posteriors, weight ``alpha`` on the newest) or ``none``
    (score = posterior). Hysteresis: the decision switches to a class when its score reaches
    ``enter``; a fault decision is released to no fault when its score falls below ``exit``.
    ``0 <= exit < enter`` and ``enter > 0.5`` (one class at most can reach it).

    ``kofn`` is the default because it reacts to a consistent argmax whatever its confidence: the
    study's network gives a right but unconfident joint-3 posterior of 0.70-0.8 on part of its
    path (Fig. 8), which an EMA with ``enter=0.8`` does not pass for seconds on a slow motion."""

    smoothing: str = "kofn"  # kofn | ema | none
    alpha: float = 0.2  # ema: weight of the newest posterior
    n: int = 10  # kofn: window, samples
    enter: float = 0.8  # the decision switches to a class whose score reaches this (> 0.5)
    exit: float = 0.5  # a fault decision falls back to no fault when its score drops below this

    @classmethod
    def from_config(cls, decision) -> "DecisionParams":
        """From the monitor config's ``decision`` node (typed by this class); checks every value."""
        return cls(**{f: decision[f] for f in ("smoothing", "alpha", "n", "enter", "exit")})

    def __post_init__(self):
        if self.smoothing not in SMOOTHINGS:
            raise ValueError(f"decision.smoothing={self.smoothing!r} is not allowed: must be one of {', '.join(SMOOTHINGS)}")
        if not (0 < self.alpha <= 1):
            raise ValueError(f"decision.alpha={self.alpha!r} is not allowed: must be in (0, 1]")
        if int(self.n) != self.n or self.n < 1:
            raise ValueError(f"decision.n={self.n!r} is not allowed: must be an integer >= 1")
        if not (0.5 < self.enter <= 1):
            raise ValueError(f"decision.enter={self.enter!r} is not allowed: must be in (0.5, 1]")
        if not (0 <= self.exit < self.enter):
            raise ValueError(f"decision.exit={self.exit!r} is not allowed: must be in [0, decision.enter={self.enter})")


class DecisionLogic:
    """Per-sample decision from posteriors; no allocation per sample.

    ``update(post (C,), predicted)`` -> decided class, ``predicted`` being ``post.argmax()``. The
    decision starts at no fault (0). A sample whose posteriors are not finite is a diagnosis
    failure: ``update`` returns :data:`DIAGNOSIS_FAILED` for it, counts it in ``failures`` and
    leaves the smoothing untouched (the sample neither votes nor enters the EMA); the next finite
    sample continues from the last decision made before it (``held``).
    """

    def __init__(self, n_classes: int, params: DecisionParams = DecisionParams()):
        self.params = params
        self.n_classes = n_classes
        self._score = np.zeros(n_classes)
        self._votes = np.zeros(n_classes, dtype=np.int64)
        self._ring = np.zeros(int(params.n), dtype=np.int64)
        self._tmp = np.empty(n_classes)
        self.reset()

    def reset(self) -> None:
        self.decision = NO_FAULT
        self.held = NO_FAULT  # the last decision made on finite posteriors
        self.failures = 0
        self._k = 0
        self._score[:] = 0
        self._votes[:] = 0
        self._ring[:] = 0

    @property
    def score(self) -> np.ndarray:
        """(C,) the smoothed score after the last update (a view)."""
        return self._score

    def update(self, post: np.ndarray, predicted: int) -> int:
        # NumPy's argmax of a vector holding a NaN is that NaN's index, and softmax turns any
        # non-finite logit into NaN posteriors: the argmax's value tells (without an allocation)
        if predicted == DIAGNOSIS_FAILED or not math.isfinite(post[predicted]):
            self.failures += 1
            self.decision = DIAGNOSIS_FAILED
            return DIAGNOSIS_FAILED
        p = self.params
        s = self._score
        if p.smoothing == "ema":
            if self._k == 0:
                s[:] = post
            else:
                s *= 1.0 - p.alpha
                np.multiply(post, p.alpha, out=self._tmp)
                s += self._tmp
        elif p.smoothing == "kofn":
            n = self._ring.shape[0]
            slot = self._k % n
            if self._k >= n:
                self._votes[self._ring[slot]] -= 1
            self._ring[slot] = predicted
            self._votes[predicted] += 1
            np.divide(self._votes, n, out=s)
        else:
            s[:] = post
        self._k += 1
        best = int(s.argmax())
        d = self.held
        if best != d and s[best] >= p.enter:
            d = best
        elif d != NO_FAULT and s[d] < p.exit:
            d = NO_FAULT
        self.decision = self.held = d
        return d


# --------------------------------------------------------------------------------------------
# Per-joint decisions: hysteresis on a score per joint (a joint's probability, or |offset|)
# --------------------------------------------------------------------------------------------
#: The per-joint decision of a joint declared faulty (trace.csv's ``joint_decision_<j>``); 0: healthy.
DECLARED = 1


def _probability_key(key: str, value) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not 0 < value < 1:
        raise ValueError(f"decision.{key}={value!r} is not allowed: must be in (0, 1)")
    return float(value)


#: The longest per-joint hysteresis count, samples.
MAX_COUNT = 1_000_000


def _count_key(key: str, value) -> int:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or int(value) != value or not 1 <= value <= MAX_COUNT:
        raise ValueError(f"decision.{key}={value!r} is not allowed: must be an integer in 1..{MAX_COUNT} (samples)")
    return int(value)


@dataclass
class JointParams:
    """Per-joint hysteresis of a model that answers per joint (``joint_prob``: ``fault_multilabel``,
    ``fault_heads``; or only ``offset_deg``: ``fault_size``). A joint is declared faulty once its
    score has stayed at or above the ``on`` threshold for ``joint_on_samples`` consecutive samples
    (the last of them is the first declared one), and cleared once it has stayed below the
    ``off`` threshold for ``joint_off_samples`` consecutive samples; in between it keeps its
    state. The score is the joint's probability (thresholds ``joint_on`` / ``joint_off``), or for
    a model without probabilities its offset estimate's magnitude (``offset_on_deg`` /
    ``offset_off_deg``). ``off <= on``; ``off = 0`` never clears (a latch)."""

    joint_on: float = 0.5  # a joint's probability at or above this counts toward declaring it faulty
    joint_off: float = 0.3  # below this counts toward clearing it (0 <= joint_off <= joint_on)
    joint_on_samples: int = 5  # consecutive samples at or above the on threshold that declare a joint
    joint_off_samples: int = 10  # consecutive samples below the off threshold that clear it
    offset_on_deg: float = 0.05  # fault_size models: |offset_deg| at or above this counts toward declaring
    offset_off_deg: float = 0.025  # ... below this toward clearing (0 <= offset_off_deg <= offset_on_deg)

    #: The decision keys of this class (``decision.<key>``).
    KEYS = ("joint_on", "joint_off", "joint_on_samples", "joint_off_samples", "offset_on_deg", "offset_off_deg")

    @classmethod
    def from_config(cls, decision) -> "JointParams":
        """From the monitor config's ``decision`` node; checks every value."""
        return cls(**{f: decision[f] for f in cls.KEYS})

    def __post_init__(self):
        self.joint_on = _probability_key("joint_on", self.joint_on)
        off = self.joint_off
        if isinstance(off, bool) or not isinstance(off, (int, float)) or not 0 <= off <= self.joint_on:
            raise ValueError(f"decision.joint_off={off!r} is not allowed: must be in [0, decision.joint_on={self.joint_on:g}]")
        self.joint_off = float(off)
        self.joint_on_samples = _count_key("joint_on_samples", self.joint_on_samples)
        self.joint_off_samples = _count_key("joint_off_samples", self.joint_off_samples)
        on = self.offset_on_deg
        if isinstance(on, bool) or not isinstance(on, (int, float)) or not 0 < on <= 180:
            raise ValueError(f"decision.offset_on_deg={on!r} is not allowed: must be a number of degrees in (0, 180]")
        self.offset_on_deg = float(on)
        off = self.offset_off_deg
        if isinstance(off, bool) or not isinstance(off, (int, float)) or not 0 <= off <= on:
            raise ValueError(f"decision.offset_off_deg={off!r} is not allowed: must be in [0, decision.offset_on_deg={on:g}]")
        self.offset_off_deg = float(off)

    def thresholds(self, score: str) -> tuple[float, float]:
        """(on, off) for the score ``joint_prob`` or ``offset_deg``."""
        return (self.joint_on, self.joint_off) if score == "joint_prob" else (self.offset_on_deg, self.offset_off_deg)


class JointHysteresis:
    """Per-joint decisions from a per-joint score, one sample at a time (:class:`JointParams`).

    ``update(score (dof,))`` -> the number of joints declared faulty, or :data:`DIAGNOSIS_FAILED`
    for a sample whose scores are not finite (counted in ``failures``; the counters and states
    are left as they were, the next sample continues from them). :attr:`state` (dof,) int8: 1
    (:data:`DECLARED`) or 0 per joint after the last finite sample. ``absolute``: the score is a
    signed offset whose magnitude counts."""

    def __init__(self, dof: int, on: float, off: float, on_samples: int, off_samples: int, absolute: bool = False):
        if not 0 <= off <= on:
            raise ValueError(f"off={off!r} is not allowed: must be in [0, on={on!r}]")
        self.dof, self.on, self.off = int(dof), float(on), float(off)
        self.on_samples, self.off_samples = int(on_samples), int(off_samples)
        if self.on_samples < 1 or self.off_samples < 1:
            raise ValueError(f"on_samples={on_samples!r}, off_samples={off_samples!r}: both must be integers >= 1")
        self.absolute = bool(absolute)
        self.state = np.zeros(self.dof, dtype=np.int8)
        self.reset()

    @classmethod
    def from_params(cls, dof: int, params: JointParams, score: str) -> "JointHysteresis":
        on, off = params.thresholds(score)
        return cls(dof, on, off, params.joint_on_samples, params.joint_off_samples, absolute=score == "offset_deg")

    def reset(self) -> None:
        self.failures = 0
        self._above = [0] * self.dof
        self._below = [0] * self.dof
        self._state = [0] * self.dof
        self.state[:] = 0

    def update(self, score: np.ndarray) -> int:
        vals = score.tolist()
        if not all(map(math.isfinite, vals)):
            self.failures += 1
            return DIAGNOSIS_FAILED
        on, off, n_on, n_off = self.on, self.off, self.on_samples, self.off_samples
        above, below, state = self._above, self._below, self._state
        for j, v in enumerate(vals):
            if self.absolute:
                v = abs(v)
            above[j] = above[j] + 1 if v >= on else 0
            below[j] = below[j] + 1 if v < off else 0
            if above[j] >= n_on:
                state[j] = DECLARED
            elif below[j] >= n_off:
                state[j] = 0
        self.state[:] = state
        return sum(state)


# --------------------------------------------------------------------------------------------
# decision=cusum: Page's CUSUM on the posteriors' evidence (ur10fd.online.change)
# --------------------------------------------------------------------------------------------
#: Posteriors below this are floored before their log (a float64 softmax underflows to 0 at ~1e-308).
POSTERIOR_FLOOR = 1e-300


class CusumDecision:
    """``decision=cusum``: one CUSUM statistic per joint (:class:`ur10fd.online.change.CusumStream`)
    over the per-sample log-likelihood ratios ``log p_j - log p_0 - (log prior_j - log prior_0)``
    of the posteriors (``log_prior`` (C,): the prior they carry, zeros for uniform), with the
    interface of :class:`DecisionLogic`: ``update(post (C,), predicted)`` -> decided class.

    The decision starts at no fault and is the joint of the last alarm from its sample on (an
    alarm stays until the operator resets the monitor); with ``reset_after_alarm`` the statistics
    restart from 0 after each alarm (renewal: the fitted rate's convention), else they hold.
    ``alarms``: every :class:`~ur10fd.online.change.Alarm`, sample indices since the last
    :meth:`reset`. A sample whose posteriors are not finite is a diagnosis failure: no evidence,
    the clock advances (:data:`DIAGNOSIS_FAILED`, counted in ``failures``)."""

    def __init__(self, n_classes: int, threshold, log_prior=None, reset_after_alarm: bool = False):
        from ur10fd.online.change import CusumStream

        self.n_classes = int(n_classes)
        prior = np.zeros(self.n_classes) if log_prior is None else np.asarray(log_prior, dtype=np.float64)
        if prior.shape != (self.n_classes,) or not np.isfinite(prior).all():
            raise ValueError(f"log_prior must be {self.n_classes} finite numbers, got shape {prior.shape}")
        self._offset = prior[1:] - prior[0]
        self.threshold, self.reset_after_alarm = threshold, bool(reset_after_alarm)
        self._make = lambda: CusumStream(threshold, self.n_classes - 1)
        self._lp = np.empty(self.n_classes)
        self._llr = np.empty(self.n_classes - 1)
        self.reset()

    def reset(self) -> None:
        self.stream = self._make()
        self.decision = self.held = NO_FAULT
        self.failures = 0
        self.alarms: list = []

    @property
    def statistic(self) -> np.ndarray:
        """(dof,) each joint's statistic after the last sample (a view)."""
        return self.stream.statistic

    def update(self, post: np.ndarray, predicted: int) -> int:
        if predicted == DIAGNOSIS_FAILED or not math.isfinite(post[predicted]):
            self.failures += 1
            self.stream.skip()
            self.decision = DIAGNOSIS_FAILED
            return DIAGNOSIS_FAILED
        lp = self._lp
        lp[:] = post  # float64 first: a float32 posterior would floor the floor itself to 0
        np.maximum(lp, POSTERIOR_FLOOR, out=lp)
        np.log(lp, out=lp)
        np.subtract(lp[1:], lp[0], out=self._llr)
        self._llr -= self._offset
        alarm = self.stream.step(self._llr)
        if alarm is not None:
            self.alarms.append(alarm)
            self.held = alarm.joint
            if self.reset_after_alarm:
                self.stream.reset()
        self.decision = self.held
        return self.held


def posterior_llr(post, log_prior=None):
    """(N, C) posteriors -> (N, C - 1) the log-likelihood ratios :class:`CusumDecision` sums, in
    the same float64 operations (floored at :data:`POSTERIOR_FLOOR`), batched."""
    P = np.asarray(post, dtype=np.float64)
    prior = np.zeros(P.shape[-1]) if log_prior is None else np.asarray(log_prior, dtype=np.float64)
    lp = np.log(np.maximum(P, POSTERIOR_FLOOR))
    return (lp[..., 1:] - lp[..., :1]) - (prior[1:] - prior[0])
