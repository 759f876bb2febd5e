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


