"""Online diagnosis: the study's Simulink model as a stream, one sample at a time.

The stages are the package's own (trajectory -> fault injection -> kinematics -> features ->
normalisation -> model -> posteriors -> decision); this module runs them per sample, with no
look-ahead, and adds the decision logic an operator can trust:

- :class:`SampleKinematics`, :class:`SampleDiagnoser`: the kinematics, feature, normalisation,
  model and posterior stages for one sample. A PyTorch call costs a few microseconds of dispatch
  whatever the size of its tensor, so the batched stages take ~300 us per sample; these classes
  take the stages' own constants (the robot's folded float64 transforms, the scaler's bounds, the
  network's weights) and evaluate them on preallocated NumPy buffers. At construction each checks
  itself against the batched stage functions (``robot.fk``, the feature kind, ``scaler``,
  ``model``) on random inputs and refuses to run if they disagree; a feature kind or model they do
  not know runs through the batched stage functions on a batch of one (slow but exact).
- :class:`DecisionLogic`: posterior smoothing (``kofn``, ``ema`` or ``none``) with hysteresis.
- :class:`ScenarioSource`, :class:`PoseLogSource`: where samples come from (a simulated
  scenario, or a recorded log read by :mod:`ur10fd.rtde_log`).
- :func:`run_stream`: the loop, with per-sample latency, optional wall-clock pacing and an
  optional live view; :func:`summarise`: accuracy, detection delay, false alarms, latency.
- :func:`run_monitor`: what ``python -m ur10fd.monitor`` runs, config in, files out.
"""

from __future__ import annotations

import csv
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import torch

from .checkpoint import Diagnoser, load_diagnoser
from .faults import FaultSpec, inject, joint_mask
from .features import FeatureKind, get_features
from .kinematics import Robot
from .models import ACTIVATIONS, FeedForward
from .trajectory import Trajectory, sample_times

log = logging.getLogger("ur10fd.monitor")

#: A sample whose decision has not been made (no class reached ``enter`` yet).
NO_FAULT = 0
#: Truth label of a sample whose fault is on several joints (no single-label class).
SEVERAL = -1


# --------------------------------------------------------------------------------------------
# Per-sample kinematics, features, normalisation, network, posteriors
# --------------------------------------------------------------------------------------------
class SampleKinematics:
    """``robot.fk`` for one configuration: q (dof,) rad -> (4, 4) metres, float64.

    The same product as :meth:`Robot.fk` (``C_0 Rz(q_1) C_1 ... Rz(q_n) C_n`` with the robot's
    folded float64 constants) on preallocated 4x4 buffers. Checked against ``robot.fk`` at
    construction (1e-12 m and 1e-12 on rotation entries).
    """

    def __init__(self, robot: Robot, check: bool = True):
        self.robot = robot
        self.dof = robot.dof
        C = robot.folded_transforms.numpy()  # (dof + 1, 4, 4)
        self._C = [np.ascontiguousarray(C[i]) for i in range(C.shape[0])]
        self._Z = np.eye(4)
        self._T = np.empty((4, 4))
        self._tmp = np.empty((4, 4))
        if check:
            self._self_check()

    def __call__(self, q_rad: np.ndarray) -> np.ndarray:
        """q_rad (dof,) float64 -> (4, 4) base-to-tip pose (a view of an internal buffer, valid
        until the next call)."""
        T, tmp, Z, C = self._T, self._tmp, self._Z, self._C
        np.copyto(T, C[0])
        for i in range(self.dof):
            c, s = math.cos(q_rad[i]), math.sin(q_rad[i])
            Z[0, 0] = c
            Z[0, 1] = -s
            Z[1, 0] = s
            Z[1, 1] = c
            np.matmul(T, Z, out=tmp)
            np.matmul(tmp, C[i + 1], out=T)
        return T

    def _self_check(self, n: int = 32) -> None:
        g = torch.Generator().manual_seed(0)
        q = (torch.rand(n, self.dof, generator=g, dtype=torch.float64) - 0.5) * 4 * math.pi
        ref = self.robot.fk(q).numpy()
        err = max(float(np.abs(self(q[k].numpy()) - ref[k]).max()) for k in range(n))
        if err > 1e-12:
            raise RuntimeError(f"per-sample kinematics differs from robot.fk by {err:.3g}; fix SampleKinematics")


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

    def __init__(self, diagnoser: Diagnoser, fast: bool = True, check: bool = True):
        self.diagnoser = diagnoser
        self.features: FeatureKind = get_features(diagnoser.feature)
        self.n_features = self.features.dim
        self.n_classes = len(diagnoser.class_names) or diagnoser.robot_dof + 1
        model = diagnoser.model
        self.dtype = next(model.parameters()).dtype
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
        # pose_rpy: [x, y, z] mm and ZYX [roll, pitch, yaw] deg (ur10fd.features.zyx_euler_deg)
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
        from .data import default_robot

        robot = default_robot() if self.diagnoser.robot_dof == 6 else None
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
            p, f, _ = self(T[k].numpy(), None if nominal is None else nominal[k].numpy())
            err = max(err, float(np.abs(p - ref[k].numpy()).max()), float(np.abs(f - X[k].numpy()).max()) * 1e-3)
        if err > tol:
            raise RuntimeError(f"per-sample diagnosis differs from the batched stages by {err:.3g} (> {tol}); "
                               "run with fast=False and report it")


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

    ``update(post (C,), predicted)`` -> decided class. The decision starts at no fault (0).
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
        self._k = 0
        self._score[:] = 0
        self._votes[:] = 0
        self._ring[:] = 0

    @property
    def score(self) -> np.ndarray:
        """(C,) the smoothed score after the last update (a view)."""
        return self._score

    def update(self, post: np.ndarray, predicted: int) -> int:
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
        d = self.decision
        if best != d and s[best] >= p.enter:
            d = best
        elif d != NO_FAULT and s[d] < p.exit:
            d = NO_FAULT
        self.decision = d
        return d


# --------------------------------------------------------------------------------------------
# Sources: one sample at a time
# --------------------------------------------------------------------------------------------
def truth_labels(mask: torch.Tensor, t_s: np.ndarray, onset_s: float) -> np.ndarray:
    """(N,) ground truth per sample of a fault on the ``mask`` joints from ``onset_s``: 0 before,
    the faulty joint after, ``SEVERAL`` (-1) when several joints are faulty."""
    faulty = mask.nonzero().flatten().tolist()
    label = 0 if not faulty else (faulty[0] + 1 if len(faulty) == 1 else SEVERAL)
    return np.where(t_s >= onset_s, label, 0).astype(np.int64)


class ScenarioSource:
    """The study's simulated arm: at sample k, the commanded joints of the trajectory at t_k, the
    fault injected (``ur10fd.faults.inject``) and the measured pose by forward kinematics of the
    faulted joints. ``t_s`` is the study's clock (``sample_times``).

    The joint signals are the plant's input, independent of the diagnosis, so they are generated
    once by the batched trajectory and fault stages (as Simulink's source blocks generate theirs);
    the kinematics runs per sample inside the loop, and the diagnosis at sample k sees nothing
    after k."""

    def __init__(self, trajectory: Trajectory, sample_hz: float, joints, spec: FaultSpec, robot: Robot,
                 kinematics: Optional[SampleKinematics] = None):
        if trajectory.dof != robot.dof:
            raise ValueError(f"trajectory has {trajectory.dof} joints but robot {robot.name!r} has {robot.dof}")
        self.trajectory, self.spec, self.robot = trajectory, spec, robot
        self.mask = joint_mask(joints, robot.dof)
        t = sample_times(trajectory.duration_s, sample_hz)
        self.t_s = t.numpy()
        self.n = self.t_s.shape[0]
        self.dof = robot.dof
        self.kin = kinematics or SampleKinematics(robot)
        q_cmd = trajectory.q_rad(t)
        self._q_cmd = np.ascontiguousarray(q_cmd.numpy())
        self._q_act = np.ascontiguousarray(inject(q_cmd, t, self.mask[None], spec).numpy())
        self.needs_nominal = False

    def truth(self) -> np.ndarray:
        """(N,) label per sample: 0 before the onset, the faulty joint after (-1 if several)."""
        return truth_labels(self.mask, self.t_s, self.spec.onset_s)

    def step(self, k: int):
        """Sample k: (t_s, commanded joints (dof,) rad, measured pose (4, 4), nominal pose or None)."""
        q_cmd = self._q_cmd[k]
        nominal = self.kin(q_cmd).copy() if self.needs_nominal else None
        return self.t_s[k], q_cmd, self.kin(self._q_act[k]), nominal


class PoseLogSource:
    """A recorded log (:class:`ur10fd.rtde_log.RobotLog`): sample k is row k, time relative to the
    first row. Commanded joints from the log; the measured pose as recorded (already in the
    robot's base / tool0 frame)."""

    def __init__(self, robot_log, robot: Optional[Robot] = None, truth_joints=None, onset_s: float = 0.0):
        self.log = robot_log
        self.t_s = (robot_log.t_s - robot_log.t_s[0]).numpy()
        self.n = self.t_s.shape[0]
        self.dof = robot_log.q_cmd_rad.shape[1]
        self._q = robot_log.q_cmd_rad.numpy()
        self._pose = robot_log.pose.numpy()
        self._truth_joints, self._onset = truth_joints, float(onset_s)
        self.needs_nominal = False
        self.kin = SampleKinematics(robot) if robot is not None else None

    def truth(self) -> Optional[np.ndarray]:
        if self._truth_joints is None:
            return None
        return truth_labels(joint_mask(self._truth_joints, self.dof), self.t_s, self._onset)

    def step(self, k: int):
        q = self._q[k]
        nominal = self.kin(q).copy() if self.needs_nominal else None
        return self.t_s[k], q, self._pose[k], nominal


# --------------------------------------------------------------------------------------------
# The loop
# --------------------------------------------------------------------------------------------
@dataclass
class Trace:
    """What the stream produced, one row per sample (NumPy arrays)."""

    t_s: np.ndarray  # (N,) seconds from the start
    q_cmd_rad: np.ndarray  # (N, dof)
    features: np.ndarray  # (N, F) raw, feature units
    scaled: np.ndarray  # (N, F) in [0, 1]
    posteriors: np.ndarray  # (N, C)
    predicted: np.ndarray  # (N,) argmax
    decision: np.ndarray  # (N,) smoothed decision
    latency_ns: np.ndarray  # (N,) end-to-end per sample (source + diagnosis + decision)
    diagnosis_ns: np.ndarray  # (N,) pose in -> decision out
    wall_s: float = 0.0  # wall time of the whole loop (pacing included)
    compute_s: float = 0.0  # sum of the per-sample times
    late_samples: int = 0  # realtime only: samples finished after the next one was due
    feature_names: tuple = ()
    class_names: list = field(default_factory=list)


def run_stream(source, diag: SampleDiagnoser, decision: DecisionLogic, realtime: bool = False,
               on_sample: Optional[Callable[[int, Trace], None]] = None) -> Trace:
    """Run ``source`` through ``diag`` and ``decision``, one sample at a time.

    ``realtime``: each sample is processed no earlier than its time stamp on the wall clock (the
    loop sleeps until then). ``on_sample(k, trace)`` (e.g. a live view) is called after sample k,
    outside the timed section.
    """
    n, dof, F, C = source.n, source.dof, diag.n_features, diag.n_classes
    source.needs_nominal = diag.features.needs_nominal
    tr = Trace(np.asarray(source.t_s[:n], dtype=np.float64), np.empty((n, dof)), np.empty((n, F)), np.empty((n, F)),
               np.empty((n, C)), np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64),
               np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64),
               feature_names=tuple(diag.features.names), class_names=list(diag.diagnoser.class_names))
    decision.reset()
    clock = time.perf_counter_ns
    start = clock()
    with torch.inference_mode():
        _loop(source, diag, decision, tr, realtime, on_sample, start)
    tr.wall_s = (clock() - start) / 1e9
    tr.compute_s = float(tr.latency_ns.sum()) / 1e9
    return tr


def _loop(source, diag, decision, tr: Trace, realtime: bool, on_sample, start: int) -> None:
    clock = time.perf_counter_ns
    t_stamps, n, late = tr.t_s, tr.t_s.shape[0], 0
    for k in range(n):
        if realtime:
            # a paced loop runs each sample on caches that other processes used while it slept:
            # expect 3-5x the per-sample time of the free-running loop
            due = start + int(t_stamps[k] * 1e9)
            wait = due - clock()
            if wait > 0:
                time.sleep(wait / 1e9)
        a = clock()
        t, q_cmd, pose, nominal = source.step(k)
        b = clock()
        post, f, u = diag(pose, nominal)
        pred = int(post.argmax())
        d = decision.update(post, pred)
        e = clock()
        tr.q_cmd_rad[k] = q_cmd
        tr.features[k] = f
        tr.scaled[k] = u
        tr.posteriors[k] = post
        tr.predicted[k] = pred
        tr.decision[k] = d
        tr.latency_ns[k] = e - a
        tr.diagnosis_ns[k] = e - b
        if realtime and k + 1 < n and e > start + int(t_stamps[k + 1] * 1e9):
            late += 1
        if on_sample is not None:
            on_sample(k, tr)
    tr.late_samples = late


# --------------------------------------------------------------------------------------------
# Summary
# --------------------------------------------------------------------------------------------
def latency_stats(ns: np.ndarray) -> dict:
    """p50 / p99 / max / mean of per-sample times, microseconds."""
    us = ns.astype(np.float64) / 1e3
    return {"p50_us": float(np.percentile(us, 50)), "p99_us": float(np.percentile(us, 99)),
            "max_us": float(us.max()), "mean_us": float(us.mean())}


def alarm_events(decision: np.ndarray) -> np.ndarray:
    """Indices where the decision becomes a fault class it was not the sample before (an alarm
    raised or switched to another joint)."""
    prev = np.concatenate(([NO_FAULT], decision[:-1]))
    return np.nonzero((decision != NO_FAULT) & (decision != prev))[0]


def detection(t_s: np.ndarray, labels: np.ndarray, onset_s: float, target: int) -> dict:
    """Detection of ``target`` in ``labels`` (predicted or decided) after ``onset_s``: the delay
    of the first sample equal to it and of the sample from which it stays (``settled``)."""
    after = t_s >= onset_s
    if not after.any():
        return {"detected": False, "delay_s": None, "settled_delay_s": None}
    idx = np.nonzero(after)[0]
    hit = labels[idx] == target if target != SEVERAL else labels[idx] != NO_FAULT
    if not hit.any():
        return {"detected": False, "delay_s": None, "settled_delay_s": None}
    first = idx[np.argmax(hit)]
    miss = np.nonzero(~hit)[0]
    settled = None
    if miss.size == 0:
        settled = idx[0]
    elif miss[-1] + 1 < idx.size:
        settled = idx[miss[-1] + 1]
    return {"detected": True, "delay_s": float(t_s[first] - onset_s),
            "settled_delay_s": None if settled is None else float(t_s[settled] - onset_s)}


def summarise(tr: Trace, truth: Optional[np.ndarray], onset_s: float, sample_hz: float) -> dict:
    """``summary.json``: accuracy of ``predicted`` and ``decision``, detection delay after the
    onset, false alarms before it, latency and real-time factor."""
    n = tr.t_s.shape[0]
    duration = float(tr.t_s[-1] - tr.t_s[0]) + (1.0 / sample_hz if sample_hz else 0.0)
    out: dict = {"n_samples": int(n), "duration_s": duration, "sample_hz": sample_hz, "onset_s": onset_s}
    if truth is not None:
        single = truth != SEVERAL
        acc = lambda lab: float((lab[single] == truth[single]).mean()) if single.any() else None  # noqa: E731
        target = int(truth[-1])
        before = tr.t_s < onset_s
        pre_s = float(before.sum()) / sample_hz
        events = alarm_events(tr.decision)
        pre_events = int((tr.t_s[events] < onset_s).sum()) if events.size else 0
        out.update({
            "truth_class": target,
            "accuracy_predicted": acc(tr.predicted),
            "accuracy_decision": acc(tr.decision),
            "detection_predicted": detection(tr.t_s, tr.predicted, onset_s, target) if target != 0 else None,
            "detection_decision": detection(tr.t_s, tr.decision, onset_s, target) if target != 0 else None,
            "false_alarms": {
                "pre_onset_s": pre_s,
                "decision_events": pre_events,
                "decision_events_per_min": pre_events / pre_s * 60 if pre_s > 0 else None,
                "decision_sample_fraction": float((tr.decision[before] != NO_FAULT).mean()) if before.any() else None,
                "predicted_sample_fraction": float((tr.predicted[before] != NO_FAULT).mean()) if before.any() else None,
            },
        })
        if target == 0:  # no fault at all: every alarm is a false one
            out["false_alarms"]["decision_events"] = int(events.size)
    else:
        out["truth_class"] = None
    out["alarms"] = [{"t_s": float(tr.t_s[i]), "class": int(tr.decision[i])} for i in alarm_events(tr.decision)[:100]]
    out["latency"] = {
        "end_to_end": latency_stats(tr.latency_ns),
        "diagnosis": latency_stats(tr.diagnosis_ns),
        "compute_s": tr.compute_s,
        "wall_s": tr.wall_s,
        # > 1: the loop keeps up with the configured rate that many times over
        "realtime_factor": duration / tr.compute_s if tr.compute_s > 0 else None,
        "late_samples": tr.late_samples,
    }
    return out


# --------------------------------------------------------------------------------------------
# Outputs: trace.csv, scopes.png, live view
# --------------------------------------------------------------------------------------------
def write_trace_csv(path: Path, tr: Trace) -> None:
    """``t_s, p_0, ..., p_{C-1}, predicted, decision``, one row per sample."""
    C = tr.posteriors.shape[1]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", *[f"p_{c}" for c in range(C)], "predicted", "decision"])
        for k in range(tr.t_s.shape[0]):
            w.writerow([repr(float(tr.t_s[k])), *[repr(float(v)) for v in tr.posteriors[k]],
                        int(tr.predicted[k]), int(tr.decision[k])])


def read_trace_csv(path: Path) -> dict:
    """``trace.csv`` back as arrays: t_s (N,), posteriors (N, C), predicted (N,), decision (N,)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], np.array(rows[1:], dtype=np.float64)
    C = sum(1 for h in head if h.startswith("p_"))
    return {"header": head, "t_s": body[:, 0], "posteriors": body[:, 1:1 + C],
            "predicted": body[:, 1 + C].astype(np.int64), "decision": body[:, 2 + C].astype(np.int64)}


def scopes_figure(tr: Trace, onset_s: Optional[float], title: str = ""):
    """The study's three scopes (Figs. 8-10): joint angles, normalised features, posteriors, over
    time, with the onset marked and the decision drawn under the posteriors."""
    from . import plots  # Agg backend

    plt = plots.plt
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    t = tr.t_s
    a0, a1, a2 = axes
    for j in range(tr.q_cmd_rad.shape[1]):
        a0.plot(t, np.degrees(tr.q_cmd_rad[:, j]), lw=1.2, label=f"q{j + 1}")
    a0.set_ylabel("commanded joint angle (deg)")
    a0.legend(fontsize=7, ncol=6, loc="upper center", bbox_to_anchor=(0.5, 1.18), frameon=False)
    for i, name in enumerate(tr.feature_names):
        a1.plot(t, tr.scaled[:, i], lw=1.2, label=name)
    a1.set_ylabel("normalised feature")
    a1.set_ylim(-0.05, 1.05)
    a1.legend(fontsize=7, ncol=6, loc="upper center", bbox_to_anchor=(0.5, 1.18), frameon=False)
    names = tr.class_names or [str(c) for c in range(tr.posteriors.shape[1])]
    for c in range(tr.posteriors.shape[1]):
        a2.plot(t, tr.posteriors[:, c], lw=1.2, label=names[c])
    a2.set_ylabel("posterior")
    a2.set_ylim(-0.05, 1.05)
    a2.set_xlabel("time (s)")
    a2.legend(fontsize=7, ncol=7, loc="upper center", bbox_to_anchor=(0.5, -0.25))
    ad = a2.twinx()
    ad.step(t, tr.decision, where="post", color="k", lw=0.8, ls="--", label="decision")
    ad.set_ylabel("decision (- -)")
    ad.set_ylim(-0.5, tr.posteriors.shape[1] - 0.5)
    if onset_s is not None and t[0] <= onset_s <= t[-1]:
        for ax in axes:
            ax.axvline(onset_s, color="r", lw=1.0, ls=":")
        a2.annotate(f" onset {onset_s:g} s", (onset_s, 0.7), xycoords=("data", "axes fraction"), color="r",
                    fontsize=8, ha="left", va="center")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


class LiveView:
    """A matplotlib window redrawn every ``every`` samples with the three scopes so far."""

    def __init__(self, tr_shape: tuple[int, int, int], every: int = 20):
        import matplotlib
        import matplotlib.pyplot as plt

        if matplotlib.get_backend().lower() in ("agg", "pdf", "svg", "ps", "cairo", "template"):
            raise ValueError(f"live=true needs an interactive matplotlib backend, got {matplotlib.get_backend()!r} "
                             "(no display?); run with live=false (the default) or set MPLBACKEND")
        self.plt, self.every = plt, int(every)
        plt.ion()
        self.fig, self.axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        dof, F, C = tr_shape
        self.lines = [[ax.plot([], [], lw=1)[0] for _ in range(m)] for ax, m in zip(self.axes, (dof, F, C))]
        self.title = self.fig.suptitle("")

    def __call__(self, k: int, tr: Trace) -> None:
        if k % self.every and k + 1 != tr.t_s.shape[0]:
            return
        t = tr.t_s[:k + 1]
        for lines, data in zip(self.lines, (np.degrees(tr.q_cmd_rad), tr.scaled, tr.posteriors)):
            for i, ln in enumerate(lines):
                ln.set_data(t, data[:k + 1, i])
        for ax in self.axes:
            ax.relim()
            ax.autoscale_view()
        self.title.set_text(f"t = {t[-1]:.2f} s   predicted {tr.predicted[k]}   decision {tr.decision[k]}")
        self.fig.canvas.draw_idle()
        self.plt.pause(0.001)


# --------------------------------------------------------------------------------------------
# The monitor job
# --------------------------------------------------------------------------------------------
def build_source(cfg, diagnoser: Diagnoser, robot: Robot):
    """A :class:`ScenarioSource` from the scenario keys, or a :class:`PoseLogSource` if ``log`` is
    set. Returns (source, onset_s, sample_hz)."""
    if cfg.log:
        from .rtde_log import read_log

        rec = read_log(cfg.log, cfg.recording, dof=robot.dof)
        truth = _joints(cfg.joint) if cfg.recording.labelled else None
        src = PoseLogSource(rec, robot, truth, cfg.onset_s)
        hz = rec.sample_hz
        return src, (cfg.onset_s if cfg.recording.labelled else None), hz
    from .jobs import scenario_motion_and_fault

    traj, spec = scenario_motion_and_fault(cfg, cfg.onset_s)
    return ScenarioSource(traj, cfg.freq, _joints(cfg.joint), spec, robot), cfg.onset_s, float(cfg.freq)


def _joints(joint):
    if isinstance(joint, (list, tuple)) or hasattr(joint, "__len__") and not isinstance(joint, str):
        return [int(j) if float(j) == int(j) else j for j in joint]
    return joint


def run_monitor(cfg, out_dir: Path) -> dict:
    """The whole monitor job: stream, then ``trace.csv``, ``scopes.png``, ``summary.json`` in
    ``out_dir``. Returns the summary."""
    from .kinematics import load_robot
    from .monitor_config import validate
    from .jobs import write_json

    validate(cfg)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.set_flush_denormal(True)
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    diagnoser = load_diagnoser(cfg.checkpoint)
    robot = load_robot(cfg.urdf)
    if robot.dof != diagnoser.robot_dof:
        raise ValueError(f"urdf={cfg.urdf!r} has {robot.dof} joints but checkpoint {cfg.checkpoint!r} was trained "
                         f"for {diagnoser.robot_dof}")
    diag = SampleDiagnoser(diagnoser, fast=cfg.fast)
    source, onset, hz = build_source(cfg, diagnoser, robot)
    params = DecisionParams.from_config(cfg.decision)
    logic = DecisionLogic(diag.n_classes, params)
    live = LiveView((source.dof, diag.n_features, diag.n_classes), cfg.live_every) if cfg.live else None
    # warm-up outside the measured loop: first calls page in code paths and buffers
    for k in range(min(20, source.n)):
        diag(source.step(k)[2], None)
    trace = run_stream(source, diag, logic, realtime=cfg.realtime, on_sample=live)
    truth = source.truth()
    summary = summarise(trace, truth, onset if onset is not None else 0.0, hz)
    summary.update({"checkpoint": str(cfg.checkpoint), "diagnoser": diagnoser.kind, "mode": "log" if cfg.log else "scenario",
                    "log": cfg.log, "fast_path": diag.fast, "realtime": bool(cfg.realtime),
                    "decision_params": params.__dict__, "class_names": trace.class_names,
                    "posterior_mean": trace.posteriors.mean(0).tolist()})
    write_trace_csv(out_dir / "trace.csv", trace)
    if cfg.scopes:
        from . import plots

        what = f"log {Path(cfg.log).name}" if cfg.log else (f"joint {cfg.joint}, {cfg.fault_deg} deg, onset {cfg.onset_s} s, "
                                                           f"{cfg.freq:g} Hz")
        plots.save(scopes_figure(trace, onset, f"ur10fd.monitor: {what}"), out_dir / "scopes.png")
    write_json(out_dir / "summary.json", summary)
    if live is not None:
        live.plt.ioff()
    return summary


def closing_line(s: dict, out_dir: Path) -> str:
    """The monitor's one closing line: accuracy, delay, false alarms, latency."""
    lat = s["latency"]["end_to_end"]
    parts = []
    if s.get("accuracy_predicted") is not None:
        parts.append(f"accuracy predicted {100 * s['accuracy_predicted']:.2f} %, decision {100 * s['accuracy_decision']:.2f} %")
    det = s.get("detection_decision")
    if det:
        parts.append(f"detection delay {det['delay_s'] * 1e3:.1f} ms" if det["detected"] else "fault not detected")
    fa = s.get("false_alarms")
    if fa is not None:
        parts.append(f"{fa['decision_events']} false alarm(s)")
    dia = s["latency"]["diagnosis"]
    parts.append(f"latency p50 {lat['p50_us']:.1f} us, p99 {lat['p99_us']:.1f} us, max {lat['max_us']:.1f} us "
                 f"(diagnosis alone p50 {dia['p50_us']:.1f} us, p99 {dia['p99_us']:.1f} us), "
                 f"real-time factor {s['latency']['realtime_factor']:.0f}x at {s['sample_hz']:g} Hz")
    return "; ".join(parts) + f" -> {out_dir}"
