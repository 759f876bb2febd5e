"""The online loop (one sample at a time, per-sample latency, optional pacing) and its summary: accuracy, detection delay, false alarms, latency."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np
import torch

from ur10fd.online.decision import DIAGNOSIS_FAILED, NO_FAULT, SEVERAL, DecisionLogic
from ur10fd.online.sample import SampleDiagnoser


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
    predicted: np.ndarray  # (N,) argmax (DIAGNOSIS_FAILED where the posteriors are not finite)
    decision: np.ndarray  # (N,) smoothed decision (DIAGNOSIS_FAILED where the posteriors are not finite)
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
    outside the timed section. A sample whose posteriors are not finite is recorded as
    :data:`~ur10fd.online.decision.DIAGNOSIS_FAILED` in ``predicted`` and ``decision`` (never as
    a class) and the loop goes on; :func:`summarise` counts them (``diagnosis_failures``).
    """
    n, dof, F, C = source.n, source.dof, diag.n_features, diag.n_classes
    # the source hands over the nominal pose unless the diagnoser computes it (its fast residual path)
    source.needs_nominal = diag.features.needs_nominal and not getattr(diag, "computes_nominal", False)
    tr = Trace(np.asarray(source.t_s[:n], dtype=np.float64), np.empty((n, dof)), np.empty((n, F)), np.empty((n, F)),
               np.empty((n, C)), np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64),
               np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64),
               feature_names=tuple(diag.features.feature_names(dof)), class_names=list(diag.diagnoser.class_names))
    decision.reset()
    clock = time.perf_counter_ns
    start = clock()
    # a model or input that overflows gives NaN posteriors: counted as diagnosis failures, not warned about
    with torch.inference_mode(), np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        _loop(source, diag, decision, tr, realtime, on_sample, start)
    tr.wall_s = (clock() - start) / 1e9
    tr.compute_s = float(tr.latency_ns.sum()) / 1e9
    return tr


def _loop(source, diag, decision, tr: Trace, realtime: bool, on_sample, start: int) -> None:
    clock = time.perf_counter_ns
    t_stamps, n, late = tr.t_s, tr.t_s.shape[0], 0
    with_q = diag.features.needs_q_cmd or diag.features.needs_nominal  # residual kinds: the commanded joints too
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
        post, f, u = diag(pose, nominal, q_cmd) if with_q else diag(pose, nominal)
        pred = int(post.argmax())
        d = decision.update(post, pred)
        if d == DIAGNOSIS_FAILED:
            pred = DIAGNOSIS_FAILED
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


def held_decision(decision: np.ndarray) -> np.ndarray:
    """``decision`` with each diagnosis failure replaced by the last decision before it (no fault
    before the first one): what :class:`DecisionLogic` continues from."""
    decision = np.asarray(decision)
    failed = decision == DIAGNOSIS_FAILED
    if not failed.any():
        return decision
    idx = np.where(failed, 0, np.arange(decision.shape[0]))
    np.maximum.accumulate(idx, out=idx)
    held = decision[idx]
    held[held == DIAGNOSIS_FAILED] = NO_FAULT  # failures before any decision
    return held


def alarm_events(decision: np.ndarray) -> np.ndarray:
    """Indices where the decision becomes a fault class it was not the sample before (an alarm
    raised or switched to another joint); a diagnosis failure is no alarm, and the decision after
    it is compared with the one before it."""
    decision = held_decision(decision)
    prev = np.concatenate(([NO_FAULT], decision[:-1]))
    return np.nonzero((decision > NO_FAULT) & (decision != prev))[0]


def detection(t_s: np.ndarray, labels: np.ndarray, onset_s: float, target: int) -> dict:
    """Detection of ``target`` in ``labels`` (predicted or decided) after ``onset_s``: the delay
    of the first sample equal to it and of the sample from which it stays (``settled``)."""
    after = t_s >= onset_s
    if not after.any():
        return {"detected": False, "delay_s": None, "settled_delay_s": None}
    idx = np.nonzero(after)[0]
    hit = labels[idx] == target if target != SEVERAL else labels[idx] > NO_FAULT  # a failure is no detection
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
    onset, false alarms before it, latency and real-time factor, and ``diagnosis_failures`` (the
    samples whose posteriors were not finite: wrong in every accuracy, never an alarm)."""
    n = tr.t_s.shape[0]
    duration = float(tr.t_s[-1] - tr.t_s[0]) + (1.0 / sample_hz if sample_hz else 0.0)
    failed = np.nonzero(tr.decision == DIAGNOSIS_FAILED)[0]
    out: dict = {"n_samples": int(n), "duration_s": duration, "sample_hz": sample_hz, "onset_s": onset_s,
                 "diagnosis_failures": int(failed.size),
                 "first_diagnosis_failure_t_s": float(tr.t_s[failed[0]]) if failed.size else None}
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
                "decision_sample_fraction": float((tr.decision[before] > NO_FAULT).mean()) if before.any() else None,
                "predicted_sample_fraction": float((tr.predicted[before] > NO_FAULT).mean()) if before.any() else None,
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


