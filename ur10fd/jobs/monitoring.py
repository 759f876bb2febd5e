"""The monitor job: config in, stream, trace.csv / scopes.png / summary.json out."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ur10fd.config.build import Scenario, build_scenario
from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.online.decision import DIAGNOSIS_FAILED, DecisionLogic, DecisionParams
from ur10fd.online.sample import BaselineSample, SampleDiagnoser
from ur10fd.online.sources import PoseLogSource, ScenarioSource
from ur10fd.online.stream import run_stream, summarise
from ur10fd.online.views import LiveView, scopes_figure, write_trace_csv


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
        if not diagnoser.returns_posteriors:
            kind = "a sequence model" if diagnoser.sequence else f"a task={diagnoser.task_name} model"
            raise ValueError(f"checkpoint={cfg.checkpoint!r} is {kind}: the monitor runs per-sample fault_class models "
                             "(use diagnose() or python -m ur10fd.evaluate for it)")
        if robot.dof != diagnoser.robot_dof:
            raise ValueError(f"robot.urdf={cfg.robot.urdf!r} has {robot.dof} joints but checkpoint {cfg.checkpoint!r} was "
                             f"trained for {diagnoser.robot_dof}")
        typed = overrides is None or any(k.split(".")[0] == "features" for k in override_keys(overrides))
        check_servable(diagnoser, cfg, robot, features=typed)  # its arm (and features if given), or one line
        diag = SampleDiagnoser(diagnoser, fast=cfg.fast, robot=robot)
    source, onset, hz = build_source(cfg, sc)
    params = DecisionParams.from_config(cfg.decision)
    logic = DecisionLogic(diag.n_classes, params)
    live = LiveView((source.dof, diag.n_features, diag.n_classes), cfg.live_every) if cfg.live else None
    # warm-up outside the measured loop: first calls page in code paths and buffers
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # overflows are counted in the loop
        for k in range(min(20, source.n)):
            _, q_cmd, pose, nominal = source.step(k)
            diag(pose, nominal, q_cmd)
    if hasattr(diag, "reset"):  # a baseline's window must not hold the warm-up's samples
        diag.reset()
    trace = run_stream(source, diag, logic, realtime=cfg.realtime, on_sample=live)
    truth = source.truth()
    summary = summarise(trace, truth, onset if onset is not None else 0.0, hz)
    summary.update({"checkpoint": str(cfg.checkpoint), "diagnoser": diagnoser.kind, "mode": "log" if cfg.log else "scenario",
                    "log": cfg.log, "fast_path": diag.fast, "realtime": bool(cfg.realtime),
                    "decision_params": params.__dict__, "class_names": trace.class_names,
                    "posterior_mean": _posterior_mean(trace)})
    gaps = _flag_gaps(summary, source, onset) if cfg.log else []
    write_trace_csv(out_dir / "trace.csv", trace)
    if cfg.scopes:
        from ur10fd.io import plots

        what = f"log {Path(cfg.log).name}" if cfg.log else (f"joint {cfg.joint}, {cfg.fault_deg} deg, onset {cfg.onset_s} s, "
                                                           f"{cfg.freq:g} Hz")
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


def _flag_gaps(summary: dict, source: PoseLogSource, onset) -> list[tuple[float, float]]:
    """Record the log's gaps in ``summary`` (times from the first sample) and mark a detection
    delay that spans one; returns the gaps as (start, end) for the scopes."""
    rec, t0 = source.log, float(source.log.t_s[0])
    gaps = [(g.t_before_s - t0, g.t_after_s - t0) for g in rec.gaps]
    summary["gaps"] = [{"index": g.index, "t_before_s": a, "t_after_s": b, "length_s": g.length_s}
                       for g, (a, b) in zip(rec.gaps, gaps)]
    for key in ("detection_predicted", "detection_decision"):
        det = summary.get(key)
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
