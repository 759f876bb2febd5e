"""Joints between their samples: a C1 cubic Hermite whose tangents are the parabola's through three
samples (second order on a non-uniform grid: centred inside, one-sided at a stretch's ends), never
across a gap. One home for the rule: the tracker's alignment (:func:`ur10fd.io.tracker.align`),
commissioning's clock fit (:mod:`ur10fd.learn.commissioning`, differentiable in the time) and the
``file`` trajectory's ``interp: cubic`` (:mod:`ur10fd.sim.recorded`) all interpolate with it.

Error on a smooth motion, step ``h``: at most ``h^4/384 max|q^(4)| + (8/81) h^3 max|q^(3)|`` (the
Hermite's own remainder, plus its two tangent basis functions, each at most ``4/27 h``, times the
one-sided tangent's error ``h^2/3 max|q^(3)|``); the linear rule's is ``h^2/8 max|q^(2)|``.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import torch


def three_point_tangents(t_s: np.ndarray, q: np.ndarray, gap_after: Optional[np.ndarray] = None) -> np.ndarray:
    """(M, dof) the tangents at samples ``t_s`` (M,) of ``q`` (M, dof): the parabola's through each
    sample and its neighbours within its gap-free stretch (``gap_after`` (M - 1,) bool: no step
    across those), centred where it can be, else one-sided; the chord's slope on a stretch of two
    samples, 0 on a lone sample."""
    return JointInterpolator(t_s, q, gap_after).m


class JointInterpolator:
    """The encoders' joints at robot times: a cubic Hermite between the two joint samples around
    each time, the tangents of the parabola through three samples (one-sided at a stretch's ends),
    differentiable in the time (the clock offset). ``t_s`` (M,) robot clock, ``q_rad`` (M, dof),
    ``gap_after`` (M - 1,) bool: no interpolation across those steps."""

    def __init__(self, t_s: np.ndarray, q_rad: np.ndarray, gap_after: Optional[np.ndarray] = None):
        self.t = np.asarray(t_s, dtype=np.float64)
        self.q = np.asarray(q_rad, dtype=np.float64)
        m = len(self.t)
        self.gap_after = np.zeros(m - 1, dtype=bool) if gap_after is None else np.asarray(gap_after, dtype=bool)
        h = np.diff(self.t)
        slope = np.diff(self.q, axis=0) / h[:, None]  # (M - 1, dof): step k from sample k to k + 1
        # per sample, the parabola through three samples of its stretch: centred where it can be, else one-sided
        ok = np.concatenate(([False], ~self.gap_after, [False]))  # ok[k + 1]: step k exists and is no gap
        i = np.arange(m)
        L, R = ok[i], ok[i + 1]  # the step to the left / right of sample i
        LL = L & ok[np.maximum(i - 1, 0)] & (i >= 2)
        RR = R & ok[np.minimum(i + 2, m)] & (i <= m - 3)
        hp = np.concatenate(([1.0], h, [1.0]))[:, None]  # hp[k + 1] = h[k]
        sp = np.concatenate((slope[:1], slope, slope[-1:]))  # sp[k + 1] = slope[k]
        sl, sr, hl, hr = sp[i], sp[i + 1], hp[i], hp[i + 1]  # the steps left and right of i
        sll, hll = sp[np.maximum(i - 1, 0)], hp[np.maximum(i - 1, 0)]
        srr, hrr = sp[np.minimum(i + 2, m)], hp[np.minimum(i + 2, m)]
        centred = (sl * hr + sr * hl) / (hl + hr)
        forward = sr + (sr - srr) * hr / (hr + hrr)  # at a stretch's first sample
        backward = sl + (sl - sll) * hl / (hll + hl)  # at its last
        tang = np.where((L & R)[:, None], centred,
                        np.where(RR[:, None], forward,
                                 np.where(LL[:, None], backward,
                                          np.where(R[:, None], sr, np.where(L[:, None], sl, 0.0)))))
        self.m = tang
        gaps = np.flatnonzero(self.gap_after)
        self.gap_t0, self.gap_t1 = self.t[gaps], self.t[gaps + 1]

    def valid(self, t0: np.ndarray, t1: Optional[np.ndarray] = None) -> np.ndarray:
        """(N,) bool: the robot-time spans ``[t0, t1]`` (or instants ``t0``) lie within the joint
        stream and cross no gap of it (an endpoint on a gap's edge is fine)."""
        t1 = t0 if t1 is None else t1
        ok = (t0 >= self.t[0]) & (t1 <= self.t[-1])
        if len(self.gap_t0):
            # a gap (g0, g1) overlaps (t0, t1) unless g1 <= t0 or g0 >= t1 (instants: strictly inside)
            over = (self.gap_t1[None, :] > t0[:, None]) & (self.gap_t0[None, :] < t1[:, None])
            ok &= ~over.any(1)
        return ok

    def index(self, t: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)

    def stencil(self, t: np.ndarray) -> dict:
        """What :meth:`at` needs to evaluate near robot times ``t`` (the intervals fixed)."""
        i = self.index(t)
        tt = lambda a: torch.from_numpy(np.ascontiguousarray(a))  # noqa: E731
        return {"t0": tt(self.t[i]), "h": tt(self.t[i + 1] - self.t[i]), "q0": tt(self.q[i]), "q1": tt(self.q[i + 1]),
                "m0": tt(self.m[i]), "m1": tt(self.m[i + 1])}

    @staticmethod
    def at(st: dict, t: torch.Tensor) -> torch.Tensor:
        """(N, dof) joints at robot times ``t`` (N,) (a torch tensor: differentiable) on ``st``'s intervals."""
        h = st["h"][:, None]
        s = ((t - st["t0"]) / st["h"])[:, None]
        s2, s3 = s * s, s * s * s
        return ((2 * s3 - 3 * s2 + 1) * st["q0"] + (s3 - 2 * s2 + s) * h * st["m0"]
                + (-2 * s3 + 3 * s2) * st["q1"] + (s3 - s2) * h * st["m1"])

    @staticmethod
    def rate(st: dict, t: torch.Tensor) -> torch.Tensor:
        """(N, dof) the joints' velocity (rad/s) at robot times ``t``: the Hermite's derivative."""
        h = st["h"][:, None]
        s = ((t - st["t0"]) / st["h"])[:, None]
        s2 = s * s
        return ((6 * s2 - 6 * s) * (st["q0"] - st["q1"]) / h + (3 * s2 - 4 * s + 1) * st["m0"]
                + (3 * s2 - 2 * s) * st["m1"])

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return self.at(self.stencil(t), torch.from_numpy(np.asarray(t, dtype=np.float64))).numpy()
