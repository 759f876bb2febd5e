"""The monitor job: config in, stream, trace.csv / scopes.png / summary.json out."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ur10fd.config.build import Scenario, build_scenario
from ur10fd.io.checkpoint import RATE_TOLERANCE, load_diagnoser
from ur10fd.online.decision import DIAGNOSIS_FAILED, DecisionLogic, DecisionParams, JointHysteresis, JointParams
from ur10fd.online.sample import BaselineSample, SampleDiagnoser
from ur10fd.online.sources import PoseLogSource, ScenarioSource
from ur10fd.online.stream import run_stream, set_detection, summarise, summarise_joints
from ur10fd.online.streaming import StreamDiagnoser
from ur10fd.online.views import LiveView, scopes_figure, write_trace_csv

#: The decision keys of the class decision (on posteriors) and of the per-joint decisions.
CLASS_KEYS = ("smoothing", "alpha", "n", "enter", "exit")


def build_source(cfg, sc: Scenario):
    """A :class:`ScenarioSource` of the scenario, or a :class:`PoseLogSource` if ``log`` is set.
    Returns (source, onset_s, sample_hz)."""
    robot = sc.robot
    if cfg.log:
        from ur10fd.io.robot_log import read_log

        rec = read_log(cfg.log, cfg.recording, dof=robot.dof, joint_names=robot.joint_names)
        truth = _joints(cfg.joint) if cfg.recording.labelled else None
        src = PoseLogSource(rec, robot, truth, cfg.onset_s)
        hz = 1.0 / rec.period_s  # the median period: a gap does not drag the rate down
        return src, (cfg.onset_s if cfg.recording.labelled else None), hz
    return ScenarioSource(sc.plant(), sc.trajectory, sc.sample_hz, _joints(cfg.joint)), cfg.onset_s, sc.sample_hz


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
    from ur10fd.jobs.evaluation import build_baseline, check_servable, is_baseline, override_keys

    sc = build_scenario(cfg)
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
        if diagnoser.returns_posteriors:  # the study's kind: a per-sample fault_class model
            diag = SampleDiagnoser(diagnoser, fast=cfg.fast, robot=robot)
        else:
            if diagnoser.sequence and not cfg.log:
                _check_rate(cfg, diagnoser, sc.sample_hz)
            diag = StreamDiagnoser(diagnoser, fast=cfg.fast, robot=robot)
    streamed = isinstance(diag, StreamDiagnoser)
    _check_decision_keys(cfg, diag, overrides)
    source, onset, hz = build_source(cfg, sc)
    if streamed and diagnoser.sequence and cfg.log:
        _check_rate(cfg, diagnoser, hz)
    params = DecisionParams.from_config(cfg.decision)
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
    summary.update({"checkpoint": str(cfg.checkpoint), "diagnoser": diagnoser.kind, "mode": "log" if cfg.log else "scenario",
                    "log": cfg.log, "fast_path": diag.fast, "realtime": bool(cfg.realtime),
                    "decision_params": params.__dict__, "class_names": trace.class_names,
                    "posterior_mean": _posterior_mean(trace)})
    if streamed:
        summary.update(_answers_summary(trace, diag, source, onset, hz, joints, cfg))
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


def joint_score(diag: StreamDiagnoser):
    """What a streamed model's per-joint decisions are on: ``joint_prob`` if it answers it, else
    ``offset_deg`` (a ``fault_size`` model), else None (a ``fault_class`` sequence model: its
    class decision)."""
    return next((a for a in ("joint_prob", "offset_deg") if a in diag.answers), None)


def _check_rate(cfg, diagnoser, hz: float) -> None:
    """A sequence model runs at the rate it was trained at: refuse another one in one line."""
    trained = diagnoser.sample_hz
    if trained and abs(hz / trained - 1.0) > RATE_TOLERANCE:
        where = (f"the log {Path(cfg.log).name} is sampled at {hz:.4g} Hz" if cfg.log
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
    on = onset if onset is not None else 0.0
    mask = source.truth_mask() if hasattr(source, "truth_mask") else None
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


def closing_line(s: dict, out_dir: Path) -> str:
    """The monitor's one closing line: accuracy, delay, false alarms, latency."""
    lat = s["latency"]["end_to_end"]
    parts = []
    if s.get("accuracy_predicted") is not None:
        parts.append(f"accuracy predicted {100 * s['accuracy_predicted']:.2f} %, decision {100 * s['accuracy_decision']:.2f} %")
    if s.get("exact_match_decision") is not None:
        parts.append(f"exact match of the faulty joints predicted {100 * s['exact_match_predicted']:.2f} %, "
                     f"decision {100 * s['exact_match_decision']:.2f} %")
    if "per_joint" in s and s.get("truth_joints") is None:  # a streamed model on an unlabelled log: what it says
        last = [e["joint"] for e in s["per_joint"] if e.get("declared_last")]
        parts.append(f"joints declared faulty at the end: {', '.join(map(str, last))}" if last
                     else "no joint declared faulty at the end")
        for e in s["per_joint"]:
            off = e.get("offset")
            if e["joint"] in last and off and off.get("final_deg") is not None:
                parts.append(f"joint {e['joint']} offset {off['final_deg']:+.3f} deg")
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
    fa = s.get("false_alarms")
    if fa is not None:
        parts.append(f"{fa['decision_events']} false alarm(s)")
    dia = s["latency"]["diagnosis"]
    parts.append(f"latency p50 {lat['p50_us']:.1f} us, p99 {lat['p99_us']:.1f} us, max {lat['max_us']:.1f} us "
                 f"(diagnosis alone p50 {dia['p50_us']:.1f} us, p99 {dia['p99_us']:.1f} us), "
                 f"real-time factor {s['latency']['realtime_factor']:.0f}x at {s['sample_hz']:g} Hz")
    return "; ".join(parts) + f" -> {out_dir}"
