"""The online loop (one sample at a time, per-sample latency, optional pacing) and its summary: accuracy, detection delay, false alarms, latency."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np
import torch

from ur10fd.online.decision import DECLARED, DIAGNOSIS_FAILED, NO_FAULT, SEVERAL, DecisionLogic, JointHysteresis
from ur10fd.online.sample import SampleDiagnoser
from ur10fd.online.streaming import StreamDiagnoser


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
    # a StreamDiagnoser's answers beyond the posteriors (None for a per-sample fault_class model):
    answers: tuple = ()  # the model's answers (posteriors, joint_prob, offset_deg), in that order
    joint_prob: Optional[np.ndarray] = None  # (N, dof) each joint's probability of being faulty
    offset_deg: Optional[np.ndarray] = None  # (N, dof) each joint's offset estimate, deg
    joint_score: Optional[str] = None  # what the per-joint decisions are on: joint_prob | offset_deg
    joint_predicted: Optional[np.ndarray] = None  # (N, dof) int8: the score past its threshold (no hysteresis)
    joint_decision: Optional[np.ndarray] = None  # (N, dof) int8: 1 declared, 0 not, DIAGNOSIS_FAILED


def run_stream(source, diag: SampleDiagnoser, decision: Optional[DecisionLogic], realtime: bool = False,
               on_sample: Optional[Callable[[int, Trace], None]] = None,
               joints: Optional[JointHysteresis] = None) -> Trace:
    """Run ``source`` through ``diag`` and ``decision``, one sample at a time.

    ``realtime``: each sample is processed no earlier than its time stamp on the wall clock (the
    loop sleeps until then). ``on_sample(k, trace)`` (e.g. a live view) is called after sample k,
    outside the timed section. A sample whose posteriors are not finite is recorded as
    :data:`~ur10fd.online.decision.DIAGNOSIS_FAILED` in ``predicted`` and ``decision`` (never as
    a class) and the loop goes on; :func:`summarise` counts them (``diagnosis_failures``).

    A :class:`~ur10fd.online.streaming.StreamDiagnoser` (a sequence model, another task) runs
    through :func:`run_answers` (reset first: its state starts from zero); ``joints``: its
    per-joint hysteresis (a model that answers per joint), ``decision`` None for a model without
    posteriors.
    """
    if isinstance(diag, StreamDiagnoser):
        return run_answers(source, diag, decision, joints, realtime, on_sample)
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


def _pace(start_ns: int, t_s: float) -> None:
    """Sleep until sample time ``t_s`` of a paced run that started at ``start_ns``. (A paced loop
    runs each sample on caches that other processes used while it slept: expect 3-5x the
    per-sample time of the free-running loop.)"""
    wait = start_ns + int(t_s * 1e9) - time.perf_counter_ns()
    if wait > 0:
        time.sleep(wait / 1e9)


def _loop(source, diag, decision, tr: Trace, realtime: bool, on_sample, start: int) -> None:
    clock = time.perf_counter_ns
    t_stamps, n, late = tr.t_s, tr.t_s.shape[0], 0
    with_q = diag.features.needs_q_cmd or diag.features.needs_nominal  # residual kinds: the commanded joints too
    for k in range(n):
        if realtime:
            _pace(start, t_stamps[k])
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


def joint_code(states: np.ndarray) -> np.ndarray:
    """(N, dof) per-joint states (1 declared / 0 / DIAGNOSIS_FAILED) -> (N,) one label per sample:
    0 no joint, j the one joint j, SEVERAL (-1) several, DIAGNOSIS_FAILED where the sample failed."""
    on = states == DECLARED
    count = on.sum(1)
    code = np.where(count == 0, NO_FAULT, np.where(count == 1, on.argmax(1) + 1, SEVERAL)).astype(np.int64)
    code[(states == DIAGNOSIS_FAILED).any(1)] = DIAGNOSIS_FAILED
    return code


def run_answers(source, diag: StreamDiagnoser, decision: Optional[DecisionLogic], joints: Optional[JointHysteresis],
                realtime: bool = False, on_sample: Optional[Callable[[int, Trace], None]] = None) -> Trace:
    """:func:`run_stream` for a :class:`StreamDiagnoser`: its state reset (and again at the first
    sample after each gap of a recorded log: a sequence model's window or memory never spans a
    gap), then per sample the
    features, the model's step, the answers, the class decision (``decision``, on the posteriors)
    and the per-joint decisions (``joints``, on ``joint_prob`` or, without it, on ``offset_deg``).
    A model without posteriors gets ``predicted`` / ``decision`` from its joints
    (:func:`joint_code`); ``joint_predicted`` is the score past the on threshold, sample by sample."""
    n, dof, F, C = source.n, source.dof, diag.n_features, diag.n_classes
    source.needs_nominal = diag.features.needs_nominal and not diag.computes_nominal
    if C and decision is None:
        raise ValueError("a model that answers posteriors needs a DecisionLogic")
    names = diag.answers
    score = "joint_prob" if "joint_prob" in names else ("offset_deg" if "offset_deg" in names else None)
    tr = Trace(np.asarray(source.t_s[:n], dtype=np.float64), np.empty((n, dof)), np.empty((n, F)), np.empty((n, F)),
               np.empty((n, C)), np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64),
               np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64),
               feature_names=tuple(diag.features.feature_names(dof)),
               class_names=list(diag.diagnoser.class_names[:C]) if C else [], answers=names,
               joint_prob=np.empty((n, dof)) if "joint_prob" in names else None,
               offset_deg=np.empty((n, dof)) if "offset_deg" in names else None,
               joint_score=score if joints is not None else None,
               joint_decision=np.empty((n, dof), dtype=np.int8) if joints is not None else None)
    diag.reset()
    if decision is not None:
        decision.reset()
    if joints is not None:
        joints.reset()
    clock = time.perf_counter_ns
    start = clock()
    with torch.inference_mode(), np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        _loop_answers(source, diag, decision, joints, tr, realtime, on_sample, start)
    tr.wall_s = (clock() - start) / 1e9
    tr.compute_s = float(tr.latency_ns.sum()) / 1e9
    with np.errstate(invalid="ignore"):
        if joints is not None:
            s = getattr(tr, score)
            s = np.abs(s) if joints.absolute else s
            thr = getattr(diag.task, "threshold", joints.on) if score == "joint_prob" else joints.on
            jp = (s >= thr).astype(np.int8)
            jp[~np.isfinite(s).all(1)] = DIAGNOSIS_FAILED
            tr.joint_predicted = jp
            if not C:
                tr.predicted = joint_code(jp)
                tr.decision = joint_code(tr.joint_decision)
        elif not C:  # no posteriors, no joint decisions: nothing is decided
            bad = ~np.isfinite(tr.offset_deg).all(1) if tr.offset_deg is not None else np.zeros(n, bool)
            tr.predicted[:] = np.where(bad, DIAGNOSIS_FAILED, NO_FAULT)
            tr.decision[:] = tr.predicted
    return tr


def _loop_answers(source, diag, decision, joints, tr: Trace, realtime: bool, on_sample, start: int) -> None:
    clock = time.perf_counter_ns
    t_stamps, n, late = tr.t_s, tr.t_s.shape[0], 0
    out = diag.decoder.out  # the answers' buffers, refilled by every call
    P, JP, OFF = out.get("posteriors"), out.get("joint_prob"), out.get("offset_deg")
    S = JP if JP is not None else OFF  # the per-joint decisions' score
    joint_rows = tr.joint_decision
    pred = d = NO_FAULT
    log = getattr(source, "log", None)  # a recorded log: a sequence model starts afresh after each gap
    restarts = {g.index for g in getattr(log, "gaps", ())} if diag.sequence else set()
    for k in range(n):
        if realtime:
            _pace(start, t_stamps[k])
        a = clock()
        t, q_cmd, pose, nominal = source.step(k)
        b = clock()
        if k in restarts:
            diag.reset()
        _, f, u = diag(pose, nominal, q_cmd)
        if P is not None:
            pred = int(P.argmax())
            d = decision.update(P, pred)
            if d == DIAGNOSIS_FAILED:
                pred = DIAGNOSIS_FAILED
        if joints is not None:
            nj = joints.update(S)
        e = clock()
        tr.q_cmd_rad[k] = q_cmd
        tr.features[k] = f
        tr.scaled[k] = u
        if P is not None:
            tr.posteriors[k] = P
            tr.predicted[k] = pred
            tr.decision[k] = d
        if JP is not None:
            tr.joint_prob[k] = JP
        if OFF is not None:
            tr.offset_deg[k] = OFF
        if joints is not None:
            joint_rows[k] = joints.state if nj != DIAGNOSIS_FAILED else DIAGNOSIS_FAILED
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


def _rate(events: int, window_s: float) -> Optional[float]:
    return events / window_s * 60 if window_s > 0 else None


def _joint_entry(t: np.ndarray, states: np.ndarray, predicted: np.ndarray, j: int, faulty: Optional[bool],
                 onset_s: float, duration: float, sample_hz: float) -> dict:
    """One joint's detection delay (a truly faulty joint) and false alarms (a faulty joint's
    before the onset; a healthy joint's over the whole run), from its decision column."""
    held = held_decision(states)
    events = alarm_events(states)
    entry: dict = {"joint": j + 1, "faulty": faulty, "alarm_events": int(events.size),
                   "declared_fraction": float((held == DECLARED).mean()) if held.size else None,
                   "declared_last": bool(held[-1] == DECLARED) if held.size else False}
    if faulty is None:
        return entry
    if faulty:
        before = t < onset_s
        window = float(before.sum()) / sample_hz
        fa = int((t[events] < onset_s).sum()) if events.size else 0
        entry["detection_decision"] = detection(t, states, onset_s, DECLARED)
        entry["detection_predicted"] = detection(t, predicted, onset_s, DECLARED)
        frac = float((held[before] == DECLARED).mean()) if before.any() else None
    else:
        window, fa = duration, int(events.size)
        entry["detection_decision"] = entry["detection_predicted"] = None
        frac = float((held == DECLARED).mean()) if held.size else None
    entry["false_alarms"] = {"window_s": window, "decision_events": fa, "decision_events_per_min": _rate(fa, window),
                             "decision_sample_fraction": frac}
    return entry


def _offset_entry(est: np.ndarray, truth: Optional[np.ndarray], after: Optional[np.ndarray]) -> dict:
    """One joint's offset estimate: the last finite one, the mean after the onset (``after`` None:
    no onset is known, an unlabelled log: the mean over the run, ``mean_deg``), and (with the
    true offsets) the errors."""
    ok = np.isfinite(est)
    out: dict = {"final_deg": float(est[ok][-1]) if ok.any() else None}
    if after is None:
        out["mean_deg"] = float(est[ok].mean()) if ok.any() else None
        after = np.ones_like(ok)
    else:
        out["mean_after_onset_deg"] = float(est[ok & after].mean()) if (ok & after).any() else None
    if truth is not None:
        err = np.abs(est - truth)
        out.update({"truth_final_deg": float(truth[-1]),
                    "error_final_deg": float(err[ok][-1]) if ok.any() else None,
                    "mae_deg": float(err[ok].mean()) if ok.any() else None,
                    "mae_after_onset_deg": float(err[ok & after].mean()) if (ok & after).any() else None})
    return out


def summarise_joints(tr: Trace, truth_mask: Optional[np.ndarray], onset_s: Optional[float], sample_hz: float,
                     truth_offset_deg: Optional[np.ndarray] = None) -> dict:
    """``summary.json``'s per-joint part for a :class:`StreamDiagnoser`'s trace: ``per_joint`` (one
    entry a joint: whether it is faulty, its detection delay after the onset (``delay_s`` of its
    first declared sample, ``settled_delay_s`` from which it stays declared), its false alarms
    (declarations of a healthy joint over the run, of a faulty joint before the onset), its offset
    estimate), the per-joint ``alarms``, and for a model without posteriors the exact match of the
    declared set (``exact_match_*``) and the set's ``detection_*`` / ``false_alarms`` in place of
    the classifier's. The per-joint decisions are the joint hysteresis' or, for a ``fault_class``
    sequence model, its class decision (joint j declared while the decision is j). ``onset_s``
    None: no onset is known (an unlabelled log; ``truth_mask`` is None then)."""
    t = tr.t_s
    n = t.shape[0]
    dof = tr.q_cmd_rad.shape[1]
    duration = float(t[-1] - t[0]) + (1.0 / sample_hz if sample_hz else 0.0)
    if tr.joint_decision is not None:
        states, predicted, source = tr.joint_decision, tr.joint_predicted, tr.joint_score
    else:  # the class decision as per-joint states
        states = np.stack([np.where(tr.decision == DIAGNOSIS_FAILED, DIAGNOSIS_FAILED, tr.decision == j + 1)
                           for j in range(dof)], 1).astype(np.int8)
        predicted = np.stack([np.where(tr.predicted == DIAGNOSIS_FAILED, DIAGNOSIS_FAILED, tr.predicted == j + 1)
                              for j in range(dof)], 1).astype(np.int8)
        source = "posteriors"
    faulty = truth_mask.any(0) if truth_mask is not None else None
    if onset_s is None and truth_mask is not None:
        raise ValueError("summarise_joints: a ground truth (truth_mask) needs its onset_s")
    after = t >= onset_s if onset_s is not None else None
    out: dict = {"joint_decisions_from": source, "per_joint": []}
    for j in range(dof):
        e = _joint_entry(t, states[:, j], predicted[:, j], j, None if faulty is None else bool(faulty[j]),
                         onset_s, duration, sample_hz)
        if tr.offset_deg is not None:
            e["offset"] = _offset_entry(tr.offset_deg[:, j], None if truth_offset_deg is None else truth_offset_deg[:n, j],
                                        after)
        out["per_joint"].append(e)
    alarms = []
    for j in range(dof):
        for i in alarm_events(states[:, j]):
            alarms.append((float(t[i]), j + 1))
    out["joint_alarms"] = [{"t_s": a, "joint": j} for a, j in sorted(alarms)[:100]]
    if truth_mask is not None:
        ok_d = (states == truth_mask).all(1)
        ok_p = (predicted == truth_mask).all(1)
        out["exact_match_decision"] = float(ok_d.mean())
        out["exact_match_predicted"] = float(ok_p.mean())
        out["truth_joints"] = [j + 1 for j in range(dof) if faulty[j]]
    return out


def set_detection(tr: Trace, truth_mask: np.ndarray, onset_s: float, sample_hz: float) -> dict:
    """A joint model's top-level detection and false alarms (in place of a classifier's): the
    declared set equal to the true set after the onset (``detection_decision`` / ``_predicted``),
    joint declarations before the onset (every one if no joint is faulty)."""
    t = tr.t_s
    faulty = truth_mask.any(0)
    match_d = (tr.joint_decision == truth_mask).all(1).astype(np.int64)
    match_p = (tr.joint_predicted == truth_mask).all(1).astype(np.int64)
    events = np.sort(np.concatenate([alarm_events(tr.joint_decision[:, j]) for j in range(truth_mask.shape[1])]))
    before = t < onset_s
    pre_s = float(before.sum()) / sample_hz
    if faulty.any():
        fa = int((t[events] < onset_s).sum()) if events.size else 0
    else:
        fa = int(events.size)
    held = np.stack([held_decision(tr.joint_decision[:, j]) for j in range(truth_mask.shape[1])], 1)
    return {
        "accuracy_predicted": None, "accuracy_decision": None,
        "detection_predicted": detection(t, match_p, onset_s, 1) if faulty.any() else None,
        "detection_decision": detection(t, match_d, onset_s, 1) if faulty.any() else None,
        "false_alarms": {
            "pre_onset_s": pre_s,
            "decision_events": fa,
            "decision_events_per_min": _rate(fa, pre_s),
            "decision_sample_fraction": float((held[before] == DECLARED).any(1).mean()) if before.any() else None,
            "predicted_sample_fraction": float((tr.joint_predicted[before] == DECLARED).any(1).mean()) if before.any() else None,
        },
    }
