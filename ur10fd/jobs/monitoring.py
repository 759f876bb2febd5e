"""The monitor job: config in, stream, trace.csv / scopes.png / summary.json out."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Optional

import numpy as np
import torch
from omegaconf import OmegaConf

from ur10fd.config.build import Scenario, build_scenario
from ur10fd.io.checkpoint import RATE_TOLERANCE, load_diagnoser
from ur10fd.online.decision import (
    DECLARED,
    DIAGNOSIS_FAILED,
    DecisionLogic,
    DecisionParams,
    JointHysteresis,
    JointParams,
)
from ur10fd.online.sample import BaselineSample, SampleDiagnoser
from ur10fd.online.sources import PoseLogSource, ScenarioSource
from ur10fd.online.stream import alarm_events, held_decision, run_stream, set_detection, summarise, summarise_joints
from ur10fd.online.streaming import StreamDiagnoser
from ur10fd.online.views import LiveView, scopes_figure, write_trace_csv

log = logging.getLogger("ur10fd.monitor")

#: The decision keys of the class decision (on posteriors) and of the per-joint decisions.
CLASS_KEYS = ("smoothing", "alpha", "n", "enter", "exit")


def build_source(cfg, sc: Scenario):
    """A :class:`ScenarioSource` of the scenario, or a :class:`PoseLogSource` if ``log`` is set
    (read with the arm's limits, reach and FK: the plausibility rules of :mod:`ur10fd._checks`; a
    labelled log's ``onset_s`` checked against the log's own time span, :func:`check_log_onset`).
    With ``recording.pose_log`` (a tracker's own file) the log's joints and the tracker's poses are
    read as two streams and aligned at the tracker's samples, on the robot's clock
    (:func:`ur10fd.io.tracker.read_streams`, which ``read_log`` hands them to): the source's rate is
    the tracker's. Returns (source, onset_s, sample_hz)."""
    robot = sc.robot
    if cfg.log:
        from ur10fd.io.robot_log import read_log

        rec = read_log(cfg.log, recording_of(cfg, sc), dof=robot.dof, joint_names=robot.joint_names, robot=robot)
        truth = _joints(cfg.joint) if cfg.recording.labelled else None
        if truth is not None:
            check_log_onset(cfg.onset_s, rec, truth)
        src = PoseLogSource(rec, robot, truth, cfg.onset_s)
        hz = 1.0 / rec.period_s  # the median period: a gap does not drag the rate down
        return src, (cfg.onset_s if cfg.recording.labelled else None), hz
    return ScenarioSource(sc.plant(), sc.trajectory, sc.sample_hz, _joints(cfg.joint)), cfg.onset_s, sc.sample_hz


def recording_of(cfg, sc: Scenario):
    """How to read the log: ``cfg.recording``, with a commissioning and a tracker's file its
    registration, marker and clock offset (``recording.base_offset``, ``tcp_offset``,
    ``time_offset_s``: the commissioning's, :meth:`~ur10fd.io.commissioning.CommissioningFile.recording`)."""
    if sc.commissioning is None or cfg.recording.pose_log is None:
        return cfg.recording
    rec = OmegaConf.to_container(cfg.recording, resolve=True)
    rec.update(sc.commissioning.recording())
    return OmegaConf.create(rec)


def check_log_onset(onset_s: float, rec, truth) -> None:
    """A labelled log's fault onset (s from its first sample, as :class:`PoseLogSource` times it)
    must lie within the log's own time span, not the simulated scenario's: one line otherwise."""
    mask = truth if isinstance(truth, list) else [truth]
    if not any(j != 0 for j in mask):  # a healthy log: no onset to place
        return
    span = float(rec.t_s[-1] - rec.t_s[0])
    if not float(onset_s) <= span:
        raise ValueError(f"onset_s={onset_s:g} is not allowed with recording.labelled=true: the fault must start "
                         f"within the log {rec.path}, 0 <= onset_s <= {span:.6g} s (its time span from its first "
                         f"sample)")


def _joints(joint):
    if isinstance(joint, (list, tuple)) or hasattr(joint, "__len__") and not isinstance(joint, str):
        return [int(j) if float(j) == int(j) else j for j in joint]
    return joint


def run_monitor(cfg, out_dir: Path, overrides=None) -> dict:
    """The whole monitor job: stream, then ``trace.csv``, ``scopes.png``, ``summary.json`` in
    ``out_dir``. Returns the summary.

    A per-sample ``fault_class`` checkpoint runs through :class:`SampleDiagnoser` (the study's
    path); any other (a sequence model, another task) through :class:`StreamDiagnoser`, its
    state reset at the start of the run, with the per-joint hysteresis on ``joint_prob`` (or
    ``offset_deg``) beside the class decision, and per-joint columns, panels and summary entries.

    Samples whose posteriors are not finite are diagnosis failures
    (:data:`~ur10fd.online.decision.DIAGNOSIS_FAILED` in the trace, ``diagnosis_failures`` in the
    summary): with any, the outputs are written and then a one-line ``ValueError`` says how many
    (the entry point's exit status 2), never a "fault not detected"."""
    from ur10fd.config.monitor import validate
    from ur10fd.io.jsonio import write_json

    validate(cfg)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.set_flush_denormal(True)
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    from ur10fd.jobs.evaluation import arm_record, build_baseline, check_servable, is_baseline, override_keys, serve_arm

    sc = build_scenario(cfg, own_motion=not cfg.log)  # with a log, the onset is checked against the log's span
    robot = sc.robot
    if is_baseline(cfg.checkpoint) and cfg.log:
        raise ValueError(f"checkpoint={cfg.checkpoint} with log= is not allowed: a baseline must be told the noise and "
                         "fault size, which a recorded log does not state; run it on a scenario (no log=)")
    if is_baseline(cfg.checkpoint):  # built for this scenario: it is told its noise and fault size
        diagnoser = build_baseline(cfg.checkpoint, cfg, robot, cfg.window)
        diag = BaselineSample(diagnoser, robot)
    else:
        diagnoser = load_diagnoser(cfg.checkpoint)
        if robot.dof != diagnoser.robot_dof:
            raise ValueError(f"robot.urdf={cfg.robot.urdf!r} has {robot.dof} joints but checkpoint {cfg.checkpoint!r} was "
                             f"trained for {diagnoser.robot_dof}")
        typed = overrides is None or any(k.split(".")[0] == "features" for k in override_keys(overrides))
        check_servable(diagnoser, cfg, robot, features=typed)  # its arm (and features if given), or one line
        serve_arm(diagnoser, robot)  # a calibrated or commissioned arm: its FK is the nominal pose
        if diagnoser.returns_posteriors:  # the study's kind: a per-sample fault_class model
            diag = SampleDiagnoser(diagnoser, fast=cfg.fast, robot=robot)
        else:
            if diagnoser.sequence and not cfg.log:
                _check_rate(cfg, diagnoser, sc.sample_hz)
            diag = StreamDiagnoser(diagnoser, fast=cfg.fast, robot=robot)
    streamed = isinstance(diag, StreamDiagnoser)
    _check_decision_keys(cfg, diag, overrides)
    source, onset, hz = build_source(cfg, sc)
    notes = log_notes(cfg) if cfg.log else []
    if cfg.get("commissioning") and cfg.log and not cfg.recording.pose_log:
        notes.append(f"commissioning={cfg.commissioning} without recording.pose_log: the arm's commissioned kinematics "
                     "only; the log's own poses are not the tracker's, so its registration, marker and clock offset are "
                     "not applied")
    for note in notes:  # what this kind of log can and cannot show, said before the stream
        log.warning("%s", note)
    if cfg.log:  # the reader's own notes (a bag's skipped messages, a tracker's dropped samples), warned as it read
        notes += list(getattr(source.log, "notes", ()))
    if streamed and diagnoser.sequence and cfg.log:
        _check_rate(cfg, diagnoser, hz)
    params = DecisionParams.from_config(cfg.decision)
    change = None
    if cfg.decision.name == "cusum":
        logic, change = cusum_logic(cfg, diagnoser, diag, hz, overrides)
    else:
        logic = DecisionLogic(diag.n_classes, params) if diag.n_classes else None
    joints, score = None, None
    if streamed:
        score = joint_score(diag)
        if score is not None:
            joints = JointHysteresis.from_params(source.dof, JointParams.from_config(cfg.decision), score)
    third = "posteriors" if diag.n_classes else score or "offset_deg"
    live = LiveView((source.dof, diag.n_features, diag.n_classes if diag.n_classes else source.dof), cfg.live_every,
                    third=third) if cfg.live else None
    # warm-up outside the measured loop: first calls page in code paths and buffers
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # overflows are counted in the loop
        for k in range(min(20, source.n)):
            _, q_cmd, pose, nominal = source.step(k)
            diag(pose, nominal, q_cmd)
    if hasattr(diag, "reset"):  # a baseline's window, a sequence model's state must not hold the warm-up's samples
        diag.reset()
    trace = run_stream(source, diag, logic, realtime=cfg.realtime, on_sample=live, joints=joints)
    truth = source.truth()
    summary = summarise(trace, truth, onset if onset is not None else 0.0, hz)
    # the onset is the scenario's or a labelled log's, and only where there is a fault: never a made-up 0.0
    summary["onset_s"] = onset if truth is not None and bool(np.any(truth != 0)) else None
    summary["arm"] = arm_record(robot, sc.commissioning)
    summary.update({"checkpoint": str(cfg.checkpoint), "diagnoser": diagnoser.kind, "mode": "log" if cfg.log else "scenario",
                    "log": cfg.log, "fast_path": diag.fast, "realtime": bool(cfg.realtime),
                    "decision_params": params.__dict__, "class_names": trace.class_names,
                    "posterior_mean": _posterior_mean(trace)})
    if streamed:
        summary.update(_answers_summary(trace, diag, source, onset, hz, joints, cfg))
    if change is not None:
        summary["change"] = change_summary(change, logic, trace, truth, onset, summary["duration_s"])
    summary["finding"] = finding(trace, robot, summary["duration_s"], summary["mode"])
    if cfg.log:  # where to look in the log itself: its own time stamps
        for e in summary["finding"]["joints"]:
            e["log_time_s"] = e["from_s"] + float(source.log.t_s[0])
    summary["notes"] = notes
    if cfg.log and hasattr(source.log, "streams"):  # two streams: their files, rates, clock offset, samples dropped
        summary["streams"] = source.log.streams
    gaps = _flag_gaps(summary, source, onset) if cfg.log else []
    write_trace_csv(out_dir / "trace.csv", trace)
    if cfg.scopes:
        from ur10fd.io import plots

        what = f"log {Path(cfg.log).name}" if cfg.log else (f"joint {cfg.joint}, {cfg.fault_deg} deg, onset {cfg.onset_s} s, "
                                                           f"{cfg.freq:g} Hz")
        if streamed and not cfg.log and getattr(sc.fault, "kind", "offset") != "offset":  # its own sizes
            size = getattr(sc.fault, "size_deg", None)
            fault = f"{sc.fault.kind} fault of {list(size)} deg" if size is not None else sc.fault.describe()
            what = f"joint {cfg.joint}, {fault}, onset {cfg.onset_s} s, {cfg.freq:g} Hz"
        plots.save(scopes_figure(trace, onset, f"ur10fd.monitor: {what}", gaps), out_dir / "scopes.png")
    write_json(out_dir / "summary.json", summary)
    if live is not None:
        live.plt.ioff()
    failed = summary["diagnosis_failures"]
    if failed:
        raise ValueError(f"diagnosis failed on {failed} of {summary['n_samples']} samples (non-finite posteriors, "
                         f"the first at t = {summary['first_diagnosis_failure_t_s']:.4g} s): the model or its input "
                         f"overflows; trace.csv and summary.json are in {out_dir}")
    return summary


def cusum_logic(cfg, diagnoser, diag, hz: float, overrides):
    """``decision=cusum``: the :class:`~ur10fd.online.decision.CusumDecision` over the posteriors of
    ``diag``, its threshold ``decision.threshold`` or fitted for ``decision.false_alarms_per_hour``
    on ``decision.healthy_hours`` of healthy motion of the model's own scenario (the scenario keys
    given applied; a baseline: the monitor's scenario) at the stream's rate ``hz``
    (:func:`ur10fd.jobs.alarms.fit_threshold`). Returns (logic, the record for summary.json)."""
    from ur10fd.jobs.alarms import fit_threshold, log_prior
    from ur10fd.jobs.evaluation import is_baseline, scenario_config
    from ur10fd.online.decision import CusumDecision

    d = cfg.decision
    if not diag.n_classes:
        raise ValueError(f"decision=cusum is not allowed with checkpoint={cfg.checkpoint}: its task="
                         f"{diagnoser.task_name} model gives no class posteriors to sum (use decision=kofn)")
    if is_baseline(cfg.checkpoint) and cfg.window != 1:
        raise ValueError(f"decision=cusum with window={cfg.window} is not allowed: the CUSUM sums per-sample evidence; "
                         "a windowed baseline's posteriors already sum a window (window=1)")
    record = {"kind": "cusum", "false_alarms_per_hour": float(d.false_alarms_per_hour),
              "reset_after_alarm": bool(d.reset_after_alarm)}
    if d.threshold is not None:
        h = float(d.threshold)
        record.update({"threshold": h, "threshold_from": "decision.threshold"})
    else:
        if is_baseline(cfg.checkpoint):
            scen = cfg.copy()
        else:
            from ur10fd.jobs.evaluation import override_keys

            # the healthy motion: the model's scenario with the arm, motion and measurement keys given (not the fault's)
            fault_keys = ("fault", "fault_deg", "disturbance", "onset_s")
            healthy = [o for o, k in zip(overrides or [], override_keys(overrides or []))
                       if k.split(".")[0] not in fault_keys]
            scen = scenario_config(cfg, diagnoser, healthy)
        OmegaConf.update(scen, "freq", float(hz), merge=False)
        from ur10fd.config.build import build_scenario

        log.info("decision=cusum: fitting the threshold for %g false alarms/h on %g h of healthy motion",
                 float(d.false_alarms_per_hour), float(d.healthy_hours))
        fit, made = fit_threshold(diagnoser, build_scenario(scen, own_motion=False), hz,
                                  float(d.false_alarms_per_hour), float(d.healthy_hours), diag.n_classes)
        h = fit.h
        log.info("decision=cusum: %s", fit.describe())
        record.update({"threshold": h, "threshold_from": "fitted", **made})
    prior = log_prior(diagnoser, diag.n_classes)
    record["log_prior"] = [float(x) for x in prior]
    return CusumDecision(diag.n_classes, h, prior, bool(d.reset_after_alarm)), record


def change_summary(record: dict, logic, tr, truth, onset, duration_s: float) -> dict:
    """summary.json's ``change``: the threshold and its fit, and every alarm: its time, joint,
    estimated onset (where the statistic last left 0), statistic; the alarms per hour, and with a
    known truth those raised before the onset (false ones; a healthy run: all)."""
    from ur10fd.jobs.alarms import alarm_rate

    t = tr.t_s
    alarms = [{"t_s": float(t[a.index]), "joint": int(a.joint), "onset_t_s": float(t[min(a.onset, len(t) - 1)]),
               "delay_s": float(t[a.index] - t[min(a.onset, len(t) - 1)]), "statistic": float(a.statistic)}
              for a in logic.alarms]
    episodes = alarm_episodes(alarms)
    out = {**record, "n_alarms": len(alarms), "alarms_per_hour": alarm_rate(len(alarms), duration_s),
           "n_episodes": len(episodes), "episodes": episodes[:1000]}
    if truth is not None:
        healthy = not bool(np.any(np.asarray(truth) != 0))
        start = 0.0 if onset is None else float(onset)
        false = [a for a in alarms if healthy or a["t_s"] < start]
        out["false_alarms"] = len(false)
        out["false_episodes"] = len(alarm_episodes(false))
        if not healthy:
            after = [a for a in alarms if a["t_s"] >= start]
            out["first_alarm_after_onset"] = after[0] if after else None
            out["detection_delay_s"] = after[0]["t_s"] - start if after else None
    return out


#: Alarms on one joint at most this far apart (s) are one episode of summary.json's ``change.episodes``.
EPISODE_GAP_S = 1.0


def alarm_episodes(alarms: list) -> list:
    """The alarms grouped into episodes (renewed alarms of one fault: the same joint, each at most
    :data:`EPISODE_GAP_S` after the one before): each the first alarm's entry with ``until_t_s`` and
    ``alarms`` (its count)."""
    out: list = []
    for a in alarms:
        last = out[-1] if out else None
        if last is not None and last["joint"] == a["joint"] and a["t_s"] - last["until_t_s"] <= EPISODE_GAP_S:
            last["until_t_s"], last["alarms"] = a["t_s"], last["alarms"] + 1
        else:
            out.append({**a, "until_t_s": a["t_s"], "alarms": 1})
    return out


def joint_score(diag: StreamDiagnoser):
    """What a streamed model's per-joint decisions are on: ``joint_prob`` if it answers it, else
    ``offset_deg`` (a ``fault_size`` model), else None (a ``fault_class`` sequence model: its
    class decision)."""
    return next((a for a in ("joint_prob", "offset_deg") if a in diag.answers), None)


def _check_rate(cfg, diagnoser, hz: float) -> None:
    """A sequence model runs at the rate it was trained at: refuse another one in one line."""
    trained = diagnoser.sample_hz
    if trained and abs(hz / trained - 1.0) > RATE_TOLERANCE:
        pose_log = getattr(cfg.recording, "pose_log", None) if cfg.log else None  # two streams: the tracker's rate
        where = (f"the tracker's file {Path(pose_log).name} is sampled at {hz:.4g} Hz" if pose_log else
                 f"the log {Path(cfg.log).name} is sampled at {hz:.4g} Hz" if cfg.log
                 else f"the scenario is sampled at freq={hz:g} Hz")
        fix = (f"resample the log to {trained:g} Hz" if cfg.log else f"run it with freq={trained:g}")
        raise ValueError(f"checkpoint={cfg.checkpoint!r} is a sequence model trained at {trained:g} Hz but {where}: it "
                         f"runs at its training rate (within {100 * RATE_TOLERANCE:g} %); {fix}")


def _check_decision_keys(cfg, diag, overrides) -> None:
    """A ``decision.*`` key typed on the command line that the model's decisions do not use is
    refused in one line (it would change nothing): the class decision's keys for a model without
    posteriors, ``joint_*`` for one without joint probabilities, ``offset_*`` for one whose
    per-joint decisions are not on its offsets."""
    if overrides is None:
        return
    from ur10fd.jobs.evaluation import override_keys

    keys = [k.split(".", 1)[1] for k in override_keys(overrides) if k.startswith("decision.") and "." in k]
    from ur10fd.config.monitor import CUSUM_KEYS

    rule = cfg.decision.name
    for key in keys:
        field = key.split(".")[0]
        if rule == "cusum" and field in CLASS_KEYS or rule == "kofn" and field in CUSUM_KEYS:
            theirs = "decision=kofn's (the k-of-n rule)" if rule == "cusum" else "decision=cusum's"
            raise ValueError(f"decision.{field}={cfg.decision[field]!r} is not allowed with decision={rule}: it is "
                             f"{theirs}; give decision={'kofn' if rule == 'cusum' else 'cusum'} or drop it")
    answers = diag.answers if isinstance(diag, StreamDiagnoser) else ("posteriors",)
    score = joint_score(diag) if isinstance(diag, StreamDiagnoser) else None
    decides = []
    if "posteriors" in answers:
        decides.append("a class decision on its posteriors (decision.smoothing, alpha, n, enter, exit)")
    if score == "joint_prob":
        decides.append("per-joint decisions on its joint probabilities (decision.joint_on, joint_off, "
                       "joint_on_samples, joint_off_samples)")
    elif score == "offset_deg":
        decides.append("per-joint decisions on |offset_deg| (decision.offset_on_deg, offset_off_deg, "
                       "joint_on_samples, joint_off_samples)")
    for key in keys:
        field = key.split(".")[0]
        if field in CLASS_KEYS:
            used = "posteriors" in answers
        elif field in ("joint_on", "joint_off"):
            used = score == "joint_prob"
        elif field in ("offset_on_deg", "offset_off_deg"):
            used = score == "offset_deg"
        elif field in ("joint_on_samples", "joint_off_samples"):
            used = score is not None
        else:
            continue
        if not used:
            task = diag.task.name if isinstance(diag, StreamDiagnoser) else "fault_class"
            raise ValueError(f"decision.{field}={cfg.decision[field]!r} is not allowed with checkpoint={cfg.checkpoint}: "
                             f"its task={task} model ({', '.join(answers)}) does not use it; it makes "
                             f"{' and '.join(decides)}")


def _answers_summary(tr, diag: StreamDiagnoser, source, onset, hz: float, joints, cfg) -> dict:
    """summary.json's part of a streamed model: what it is, its per-joint detection delays and
    false alarms, its offset estimates; a model without posteriors gets the declared set's
    exact match, detection and false alarms in place of a classifier's."""
    mask = source.truth_mask() if hasattr(source, "truth_mask") else None
    on = onset if onset is not None or mask is None else 0.0  # None: an unlabelled log, no onset
    offsets = source.truth_offset_deg() if tr.offset_deg is not None and hasattr(source, "truth_offset_deg") else None
    out = {"task": diag.task.name, "sequence": diag.sequence, "answers": list(diag.answers), "stream": diag.stream,
           "model": diag.diagnoser.config.get("model", {}).get("name") if diag.diagnoser.config else None,
           "trained_hz": diag.diagnoser.sample_hz}
    if joints is not None:
        out["joint_decision_params"] = {"score": tr.joint_score, "on": joints.on, "off": joints.off,
                                        "on_samples": joints.on_samples, "off_samples": joints.off_samples}
    out.update(summarise_joints(tr, mask, on, hz, offsets))
    if not diag.n_classes and joints is not None:
        if mask is not None:
            out.update(set_detection(tr, mask, on, hz))
        out["alarms"] = out["joint_alarms"]
    if tr.joint_prob is not None:
        ok = np.isfinite(tr.joint_prob).all(1)
        out["joint_prob_mean"] = tr.joint_prob[ok].mean(0).tolist() if ok.any() else None
    return out


def _flag_gaps(summary: dict, source: PoseLogSource, onset) -> list[tuple[float, float]]:
    """Record the log's gaps in ``summary`` (times from the first sample) and mark a detection
    delay that spans one; returns the gaps as (start, end) for the scopes."""
    rec, t0 = source.log, float(source.log.t_s[0])
    gaps = [(g.t_before_s - t0, g.t_after_s - t0) for g in rec.gaps]
    summary["gaps"] = [{"index": g.index, "t_before_s": a, "t_after_s": b, "length_s": g.length_s}
                       for g, (a, b) in zip(rec.gaps, gaps)]
    dets = [summary.get(key) for key in ("detection_predicted", "detection_decision")]
    for entry in summary.get("per_joint", ()):  # a streamed model's per-joint detections
        dets += [entry.get("detection_predicted"), entry.get("detection_decision")]
    for det in dets:
        if det and det.get("detected") and onset is not None:
            g = rec.gap_spanning(onset, onset + det["delay_s"], relative=True)
            det["spans_gap"] = None if g is None else {"t_before_s": g.t_before_s - t0, "length_s": g.length_s}
    return gaps


def _posterior_mean(trace) -> list | None:
    """Mean posteriors over the samples diagnosed (None if none was)."""
    ok = trace.decision != DIAGNOSIS_FAILED
    return trace.posteriors[ok].mean(0).tolist() if np.any(ok) else None


def joint_states(tr) -> np.ndarray:
    """(N, dof) per-joint decisions of a trace (1 declared, 0 not, DIAGNOSIS_FAILED): the joint
    hysteresis' of a model that answers per joint, else the class decision's (joint j declared
    while the decision is j)."""
    if tr.joint_decision is not None:
        return tr.joint_decision
    dof = tr.q_cmd_rad.shape[1]
    d = tr.decision
    return np.stack([np.where(d == DIAGNOSIS_FAILED, DIAGNOSIS_FAILED, d == j + 1) for j in range(dof)], 1).astype(np.int8)


def finding(tr, robot, duration_s: float, mode: str) -> dict:
    """summary.json's ``finding``: what the monitor decided, from its decisions alone (no ground
    truth): the joints declared faulty at the last sample (a diagnosis failure holds the decision
    before it), each with ``from_s`` (the time its last declaration began, s from the first
    sample), ``first_declared_s`` (its first declaration in the run), and with a model that
    estimates offsets ``offset_deg`` (the mean estimate over that last declaration) and
    ``offset_final_deg`` (the last); and the alarms raised and cleared before the end."""
    states = joint_states(tr)
    t, dof = tr.t_s, states.shape[1]
    names = list(getattr(robot, "joint_names", None) or [])
    faulty, cleared = [], []
    for j in range(dof):
        held = held_decision(states[:, j])
        events = alarm_events(states[:, j])
        on_at_end = bool(held.size) and held[-1] == DECLARED
        for i in (events[:-1] if on_at_end else events):  # declarations that ended before the last sample
            cleared.append((float(t[i]), j + 1))
        if not on_at_end:
            continue
        start = int(events[-1]) if events.size else 0
        entry = {"joint": j + 1, "name": names[j] if j < len(names) else None, "from_s": float(t[start]),
                 "first_declared_s": float(t[events[0]]) if events.size else float(t[0])}
        if tr.offset_deg is not None:
            est = tr.offset_deg[start:, j]
            ok = np.isfinite(est)
            entry["offset_deg"] = float(est[ok].mean()) if ok.any() else None
            entry["offset_final_deg"] = float(est[ok][-1]) if ok.any() else None
        faulty.append(entry)
    cleared.sort()
    return {"decided": "fault" if faulty else "no_fault", "faulty_joints": [e["joint"] for e in faulty],
            "joints": faulty, "decisions_from": tr.joint_score or "posteriors", "source": mode,
            "duration_s": float(duration_s), "n_samples": int(t.shape[0]),
            "alarms_cleared": [{"t_s": a, "joint": j} for a, j in cleared[:100]], "n_alarms_cleared": len(cleared)}


def _joint_name(e: dict) -> str:
    return f"joint {e['joint']} ({e['name']})" if e.get("name") else f"joint {e['joint']}"


def finding_line(f: dict) -> str:
    """The closing line's answer: ``joint 3 (elbow_joint) faulty from 2.035 s, offset +0.51 deg``
    (several joints joined by ``and``), or ``no fault in 20.0 s of log (2500 samples)``, with the
    alarms raised and cleared before the end if there were any."""
    what = "log" if f["source"] == "log" else "the scenario"
    n = f["n_alarms_cleared"]
    cleared = ""
    if n:
        first = f["alarms_cleared"][0]
        cleared = (f"{n} {'earlier ' if f['joints'] else ''}alarm(s) raised and cleared, the first on joint "
                   f"{first['joint']} at {first['t_s']:.3f} s")
    if not f["joints"]:
        span = f"{f['duration_s']:.1f} s of {what} ({f['n_samples']} samples"
        return f"no fault at the end of {span}; {cleared})" if n else f"no fault in {span})"
    line = " and ".join(f"{_joint_name(e)} faulty from {e['from_s']:.3f} s"
                        + (f", offset {e['offset_deg']:+.2f} deg" if e.get("offset_deg") is not None else "")
                        for e in f["joints"])
    return f"{line} ({cleared})" if n else line


def log_notes(cfg) -> list[str]:
    """What a log whose pose is the controller's own can and cannot show, one line each (empty
    for an external pose: a tracker's column set, topic or own file, ``recording.pose_log``): the controller's TCP pose
    (``actual_TCP_pose``, ur_robot_driver's ``tool0_controller``) is its forward kinematics of
    ``actual_q`` (the encoders), so against the commanded ``target_q`` it shows the following error
    (servo lag) as well as faults the encoders see, against ``actual_q`` (a bag's JointState
    positions) nothing but a difference between the controller's kinematics and the robot model;
    a fault the encoders do not see (a calibration offset) needs an external pose in either case."""
    from ur10fd.io.rosbag import is_bag

    r = cfg.recording
    external = "a fault the encoders cannot see (a calibration offset) needs an external pose"
    nothing = "the log can show no joint fault, only where the controller's kinematics differ from the robot model"
    pose_log = getattr(r, "pose_log", None)
    if pose_log and not is_bag(pose_log):  # a tracker's own file: an external pose
        return []
    if is_bag(pose_log or cfg.log):
        b = r.bag
        if b.child_frame != "tool0_controller":
            return []
        return [f"the log's pose ({b.pose_topic} -> tool0_controller) is the controller's forward kinematics of its "
                f"measured joints, and the joints used ({b.joint_topic} positions) are those measured joints: {nothing}; "
                f"{external} (recording.bag.pose_topic, recording.bag.child_frame)"]
    pose, q = r.pose_columns, r.q_columns
    if pose == "target_TCP_pose":
        return [f"the log's pose (target_TCP_pose) is the controller's forward kinematics of target_q, the commanded "
                f"joints: {nothing}; {external} (recording.pose_columns)"]
    if pose != "actual_TCP_pose":
        return []
    if q == "actual_q":
        return [f"the log's pose (actual_TCP_pose) is the controller's forward kinematics of actual_q, the joints used "
                f"(recording.q_columns=actual_q): {nothing}; recording.q_columns=target_q shows what the encoders "
                f"see; {external} (recording.pose_columns)"]
    what = ("target_q (the commanded joints): it shows the following error (servo lag: actual_q behind target_q) as "
            "well as faults the encoders see, so a healthy arm moving fast can raise alarms"
            if q == "target_q" else f"{q}: it shows how actual_q differs from {q}")
    return [f"the log's pose (actual_TCP_pose) is the controller's forward kinematics of actual_q (its encoders), read "
            f"against recording.q_columns={what}; {external} (recording.pose_columns)"]


def closing_line(s: dict, out_dir: Path) -> str:
    """The monitor's one closing line: what it decided (``finding``), then accuracy, delay, false
    alarms (with a ground truth), the log's gaps and notes, latency."""
    lat = s["latency"]["end_to_end"]
    parts = [finding_line(s["finding"])] if s.get("finding") else []
    if s.get("accuracy_predicted") is not None:
        parts.append(f"accuracy predicted {100 * s['accuracy_predicted']:.2f} %, decision {100 * s['accuracy_decision']:.2f} %")
    if s.get("exact_match_decision") is not None:
        parts.append(f"exact match of the faulty joints predicted {100 * s['exact_match_predicted']:.2f} %, "
                     f"decision {100 * s['exact_match_decision']:.2f} %")
    if "per_joint" in s and s.get("truth_joints") is not None:  # a streamed model: each faulty joint's delay
        for e in s["per_joint"]:
            det = e.get("detection_decision")
            if e["faulty"] and det is not None:
                parts.append(f"joint {e['joint']} declared after {det['delay_s'] * 1e3:.1f} ms" if det["detected"]
                             else f"joint {e['joint']} not declared")
        healthy = sum(e["false_alarms"]["decision_events"] for e in s["per_joint"] if not e["faulty"])
        parts.append(f"{healthy} false declaration(s) of healthy joints")
        for e in s["per_joint"]:
            off = e.get("offset")
            if e["faulty"] and off and off.get("final_deg") is not None:
                parts.append(f"joint {e['joint']} offset {off['final_deg']:+.3f} deg"
                             + (f" (true {off['truth_final_deg']:+.3f})" if "truth_final_deg" in off else ""))
    det = s.get("detection_decision")
    if det:
        gap = det.get("spans_gap")
        parts.append((f"detection delay {det['delay_s'] * 1e3:.1f} ms"
                      + (f" (spans a {gap['length_s']:.3g} s gap in the log)" if gap else ""))
                     if det["detected"] else "fault not detected")
    if s.get("gaps"):
        parts.append(f"{len(s['gaps'])} gap(s) in the log's time stamps")
    if s.get("notes"):
        parts.append("what this kind of log can show: the warning at the start (summary.json notes)")
    fa = s.get("false_alarms")
    if fa is not None:
        parts.append(f"{fa['decision_events']} false alarm(s)")
    dia = s["latency"]["diagnosis"]
    parts.append(f"latency p50 {lat['p50_us']:.1f} us, p99 {lat['p99_us']:.1f} us, max {lat['max_us']:.1f} us "
                 f"(diagnosis alone p50 {dia['p50_us']:.1f} us, p99 {dia['p99_us']:.1f} us), "
                 f"real-time factor {s['latency']['realtime_factor']:.0f}x at {s['sample_hz']:g} Hz")
    return "; ".join(parts) + f" -> {out_dir}"
