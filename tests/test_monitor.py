"""Online diagnosis (ur10fd.online, ur10fd.monitor) and robot logs (ur10fd.io.robot_log)."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.io.robot_log import (
    matrix_to_rotvec,
    read_log,
    rotvec_to_matrix,
    simulate_log,
)
from ur10fd.jobs.monitoring import run_monitor
from ur10fd.learn.features import get_features
from ur10fd.online import (
    DecisionLogic,
    DecisionParams,
    PoseLogSource,
    SampleDiagnoser,
    SampleKinematics,
    ScenarioSource,
    alarm_events,
    read_trace_csv,
    run_stream,
    summarise,
)
from ur10fd.resources import conf_dir
from ur10fd.sim.faults import FaultSpec, inject, joint_mask
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

REPO = Path(__file__).resolve().parent.parent
CONF = conf_dir()


# ---- fixtures ----------------------------------------------------------------------------------
def compose(config_name: str, overrides: list):
    from hydra import compose as hcompose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return hcompose(config_name=config_name, overrides=overrides)


@pytest.fixture(scope="session")
def exported(exported_path):
    return load_diagnoser(exported_path)


@pytest.fixture(scope="session")
def exported_stream(exported):
    return SampleDiagnoser(exported)


def monitor_cfg(overrides: list):
    from ur10fd.config.schema import register_schema

    register_schema()
    return compose("monitor", overrides)


def batched_posteriors(diagnoser, robot, joints, spec: FaultSpec, hz: float, traj=None) -> np.ndarray:
    """The same scenario evaluated batched, with the package's stages (the diagnoser's posterior
    calibration included: a trained checkpoint's temperature; the study's network has none)."""
    traj = traj or make_trajectory("linear")
    t, q = traj.sample(hz)
    mask = joint_mask(joints, robot.dof).expand(t.shape[0], robot.dof)
    X = get_features(diagnoser.feature)(robot.fk(inject(q, t, mask, spec)))  # the stages by hand, not the plant
    return torch.softmax(diagnoser.calibrated(diagnoser.logits(X)), -1).to(torch.float64).numpy()


def stream(diag, robot, joints, spec, hz=200.0, params=DecisionParams(), traj=None):
    src = ScenarioSource(Plant(robot, spec), traj or make_trajectory("linear"), hz, joints)
    return src, run_stream(src, diag, DecisionLogic(diag.n_classes, params))


# ---- the study's Fig. 8 ------------------------------------------------------------------------
def test_fig8_joint3_posterior(exported_stream, robot):
    _, tr = stream(exported_stream, robot, 3, FaultSpec(offset_deg=0.5), 200)
    p3 = tr.posteriors[:, 3]
    assert abs(p3.mean() - 0.89) <= 0.01
    assert abs(p3.min() - 0.70) <= 0.02
    assert 0.28 <= tr.t_s[p3.argmin()] <= 0.38
    assert (tr.predicted == 3).all()


# ---- streaming equals batched ------------------------------------------------------------------
@pytest.mark.parametrize("joints, spec, hz", [
    (3, FaultSpec(offset_deg=0.5), 200),
    (1, FaultSpec(offset_deg=0.5, onset_s=2.0), 200),
    ([2, 5], FaultSpec(offset_deg=1.0, amplitude_deg=0.3, disturbance_hz=3.0, onset_s=1.0), 50),
    (0, FaultSpec(offset_deg=0.5), 50),
])
def test_stream_equals_batched_exported(exported, exported_stream, robot, joints, spec, hz):
    _, tr = stream(exported_stream, robot, joints, spec, hz)
    ref = batched_posteriors(exported, robot, joints, spec, hz)
    assert tr.posteriors.shape == ref.shape
    np.testing.assert_allclose(tr.posteriors, ref, rtol=0, atol=1e-12)
    assert (tr.predicted == ref.argmax(1)).all()


def test_stream_equals_batched_checkpoint_both_paths(tiny_checkpoint, robot):
    d = load_diagnoser(tiny_checkpoint)
    spec = FaultSpec(offset_deg=0.5, onset_s=1.5)
    ref = batched_posteriors(d, robot, 4, spec, 50)
    fast = SampleDiagnoser(d)
    assert fast.fast and fast.dtype == torch.float32
    _, tr = stream(fast, robot, 4, spec, 50)
    np.testing.assert_allclose(tr.posteriors, ref, rtol=0, atol=1e-5)
    slow = SampleDiagnoser(d, fast=False)
    _, tr2 = stream(slow, robot, 4, spec, 50)
    np.testing.assert_allclose(tr2.posteriors, ref, rtol=0, atol=1e-7)


def test_sample_kinematics_equals_robot_fk(robot):
    kin = SampleKinematics(robot)
    q = (torch.rand(200, 6, dtype=torch.float64, generator=torch.Generator().manual_seed(3)) - 0.5) * 12
    ref = robot.fk(q).numpy()
    for k in range(200):
        np.testing.assert_allclose(kin(q[k].numpy()), ref[k], rtol=0, atol=1e-13)


def test_no_look_ahead(exported_stream, robot):
    """Sample k's posterior and decision depend on nothing after k: replacing every measured pose
    after sample 59 by another scenario's leaves samples 0..59 unchanged (and changes the rest)."""
    from types import SimpleNamespace

    def log_of(joint):
        src = ScenarioSource(Plant(robot, FaultSpec(offset_deg=0.5, onset_s=1.0)), make_trajectory("linear"), 50, joint)
        poses = torch.from_numpy(np.stack([src.step(k)[2].copy() for k in range(src.n)]))
        return SimpleNamespace(t_s=torch.from_numpy(src.t_s), q_cmd_rad=torch.from_numpy(src._q_cmd), pose=poses)

    a, b = log_of(2), log_of(5)
    mixed = SimpleNamespace(t_s=a.t_s, q_cmd_rad=a.q_cmd_rad, pose=torch.cat([a.pose[:60], b.pose[60:]]))
    full = run_stream(PoseLogSource(a), exported_stream, DecisionLogic(7))
    cut = run_stream(PoseLogSource(mixed), exported_stream, DecisionLogic(7))
    np.testing.assert_array_equal(cut.posteriors[:60], full.posteriors[:60])
    np.testing.assert_array_equal(cut.decision[:60], full.decision[:60])
    assert not np.array_equal(cut.posteriors[60:], full.posteriors[60:])


# ---- decision logic ----------------------------------------------------------------------------
@pytest.mark.parametrize("smoothing", ["ema", "kofn"])
def test_onset_at_2s_decision(exported_stream, robot, smoothing):
    spec = FaultSpec(offset_deg=0.5, onset_s=2.0)
    src, tr = stream(exported_stream, robot, 3, spec, 200, DecisionParams(smoothing=smoothing))
    before, after = tr.t_s < 2.0, tr.t_s >= 2.0
    assert (tr.decision[before] == 0).all()
    s = summarise(tr, src.truth(), 2.0, 200.0)
    det = s["detection_decision"]
    assert det["detected"] and 0 < det["delay_s"] < 0.1
    first = np.nonzero(after & (tr.decision == 3))[0][0]
    assert math.isclose(det["delay_s"], tr.t_s[first] - 2.0)
    assert (tr.decision[first:] == 3).all()
    assert det["settled_delay_s"] == det["delay_s"]
    assert s["false_alarms"]["decision_events"] == 0 and s["false_alarms"]["decision_sample_fraction"] == 0
    assert s["accuracy_decision"] == pytest.approx(1 - first_miss_count(tr, 2.0, 3) / tr.t_s.shape[0])
    for key in ("p50_us", "p99_us", "max_us"):
        assert s["latency"]["end_to_end"][key] > 0
    assert s["latency"]["realtime_factor"] > 1


def first_miss_count(tr, onset, joint):
    return int(((tr.t_s >= onset) & (tr.decision != joint)).sum())


def test_hysteresis_and_release():
    logic = DecisionLogic(3, DecisionParams(smoothing="none", enter=0.8, exit=0.5))
    seq = [[0.9, 0.1, 0], [0.3, 0.7, 0], [0.1, 0.85, 0.05], [0.4, 0.6, 0], [0.2, 0.55, 0.25], [0.55, 0.45, 0],
           [0.1, 0.1, 0.8]]
    got = [logic.update(np.array(p), int(np.argmax(p))) for p in seq]
    # 0.7 is not enough to switch; 0.85 is; 0.6 and 0.55 keep the alarm; 0.45 releases it
    assert got == [0, 0, 1, 1, 1, 0, 2]


def test_ema_smooths_a_single_glitch():
    logic = DecisionLogic(3, DecisionParams(smoothing="ema", alpha=0.2, enter=0.8, exit=0.5))
    calm, glitch = np.array([0.98, 0.01, 0.01]), np.array([0.0, 1.0, 0.0])
    out = [logic.update(p, int(p.argmax())) for p in [calm] * 5 + [glitch] + [calm] * 5]
    assert out == [0] * 11
    out = [logic.update(glitch, 1) for _ in range(20)]
    # class 1's EMA starts at 0.075 (the glitch's trace): 1 - 0.925 * 0.8^k >= 0.8 -> k = 7 samples
    assert out.index(1) == 6 and out[-1] == 1


def test_k_of_n_votes():
    logic = DecisionLogic(3, DecisionParams(smoothing="kofn", n=5, enter=0.8, exit=0.5))
    preds = [0, 1, 1, 1, 0, 1, 1, 0, 0, 0, 0]
    out = [logic.update(np.eye(3)[p], p) for p in preds]
    # 4 of the last 5 say 1 at the 6th sample; 3 of 5 (0.6 >= exit) keep it; 2 of 5 release it
    assert out == [0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0]
    assert alarm_events(np.array(out)).tolist() == [5]


@pytest.mark.parametrize("kw, match", [
    ({"smoothing": "median"}, "decision.smoothing='median' is not allowed: must be one of ema, kofn, none"),
    ({"enter": 0.4}, r"decision.enter=0.4 is not allowed: must be in \(0.5, 1\]"),
    ({"exit": 0.9}, r"decision.exit=0.9 is not allowed: must be in \[0, decision.enter=0.8\)"),
    ({"alpha": 0}, r"decision.alpha=0 is not allowed"),
    ({"n": 0}, "decision.n=0 is not allowed"),
])
def test_decision_params_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        DecisionParams(**kw)


# ---- robot logs --------------------------------------------------------------------------------
def test_rotvec_roundtrip():
    g = torch.Generator().manual_seed(0)
    axis = torch.nn.functional.normalize(torch.randn(500, 3, generator=g, dtype=torch.float64), dim=-1)
    ang = torch.rand(500, 1, generator=g, dtype=torch.float64) * (math.pi - 1e-3)
    r = torch.cat((axis * ang, torch.zeros(1, 3, dtype=torch.float64), torch.full((1, 3), 1e-10, dtype=torch.float64)))
    R = rotvec_to_matrix(r)
    assert torch.allclose(R @ R.transpose(-1, -2), torch.eye(3, dtype=torch.float64).expand_as(R), atol=1e-14)
    assert torch.allclose(matrix_to_rotvec(R), r, atol=1e-9)


@pytest.mark.parametrize("delimiter", ["comma", "space"])
def test_simulated_log_roundtrip_same_diagnosis(tmp_path, robot, exported_stream, delimiter):
    spec = FaultSpec(offset_deg=0.5, onset_s=2.0)
    path = simulate_log(tmp_path / "run.csv", Plant(robot, spec), make_trajectory("linear"), 200, 3, delimiter=delimiter,
                        t0_s=1234.5)
    head = path.read_text().splitlines()[0]
    assert head.startswith("timestamp,target_q_0," if delimiter == "comma" else "timestamp target_q_0 ")
    rec = read_log(path)
    assert rec.delimiter == delimiter and len(rec) == 1000 and rec.sample_hz == pytest.approx(999 / 5)
    src, tr = stream(exported_stream, robot, 3, spec, 200)
    lsrc = PoseLogSource(rec, robot, truth_joints=3, onset_s=2.0)
    ltr = run_stream(lsrc, exported_stream, DecisionLogic(7))
    np.testing.assert_allclose(ltr.t_s, tr.t_s, atol=1e-9)
    np.testing.assert_allclose(ltr.posteriors, tr.posteriors, rtol=0, atol=1e-9)
    assert (ltr.predicted == tr.predicted).all() and (ltr.decision == tr.decision).all()
    np.testing.assert_allclose(ltr.q_cmd_rad, tr.q_cmd_rad, atol=1e-15)


def test_log_offsets_and_tracker_columns(tmp_path, robot):
    """A TCP offset and a base offset written by the simulator are undone by the reader; a
    tracker's quaternion column set reads to the same pose."""
    from pytorch_kinematics.transforms import matrix_to_quaternion

    tcp, base = [0.0, 0.01, 0.15, 0.0, 0.0, 0.3], [0.2, -0.1, 0.05, 0.0, 0.0, math.pi / 2]
    spec = FaultSpec(offset_deg=1.0)
    traj = make_trajectory("linear", duration_s=0.5)
    path = simulate_log(tmp_path / "off.csv", Plant(robot, spec), traj, 50, 5, tcp_offset=tcp, base_offset=base)
    ref = read_log(tmp_path / "off.csv", {"tcp_offset": tcp, "base_offset": base}).pose
    t, q = traj.sample(50)
    from ur10fd.sim.faults import inject

    T = robot.fk(inject(q, t, joint_mask(5, 6).expand_as(q), spec))
    assert torch.allclose(ref, T, atol=1e-12)
    raw = read_log(path).pose  # without the offsets: a different frame
    assert not torch.allclose(raw, T, atol=1e-3)
    # a tracker: x y z in mm and a w-first quaternion, space-separated
    quat = matrix_to_quaternion(T[:, :3, :3])
    lines = ["timestamp " + " ".join(f"target_q_{j}" for j in range(6)) + " " +
             " ".join(f"tracker_{j}" for j in range(7))]
    for k in range(len(t)):
        vals = [float(t[k])] + q[k].tolist() + (T[k, :3, 3] * 1000).tolist() + quat[k].tolist()
        lines.append(" ".join(format(v, ".17g") for v in vals))
    (tmp_path / "tracker.txt").write_text("\n".join(lines) + "\n")
    trk = read_log(tmp_path / "tracker.txt", {"pose_columns": "tracker", "pose_format": "quat_wxyz",
                                             "position_unit": "mm"})
    assert trk.delimiter == "space" and torch.allclose(trk.pose, T, atol=1e-12)


@pytest.fixture
def good_log(tmp_path, robot):
    return simulate_log(tmp_path / "good.csv", Plant(robot, FaultSpec(offset_deg=0.5)), make_trajectory("linear", duration_s=0.2), 50, 3, extra_columns=False)


def _rewrite(path: Path, line_no: int, column: str, value: str) -> Path:
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    cells = lines[line_no - 1].split(",")
    cells[head.index(column)] = value
    lines[line_no - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    return path


def test_bad_log_missing_column(good_log):
    lines = good_log.read_text().splitlines()
    lines[0] = lines[0].replace("actual_TCP_pose_4", "actual_TCP_pose_x")
    good_log.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"good.csv: line 1 \(header, comma-separated\): missing column\(s\) "
                                         r"actual_TCP_pose_4; found 19 column\(s\)"):
        read_log(good_log)


@pytest.mark.parametrize("line_no, column, value, message", [
    (4, "actual_TCP_pose_2", "nan", r"good.csv: line 4, column 'actual_TCP_pose_2': 'nan' is not finite"),
    (3, "target_q_5", "0.1.2", r"line 3, column 'target_q_5': '0.1.2' is not a number"),
    (6, "timestamp", "0.01", r"good.csv: line 6, column 'timestamp': time 0.01 s does not increase"),
])
def test_bad_log_cell(good_log, line_no, column, value, message):
    _rewrite(good_log, line_no, column, value)
    with pytest.raises(ValueError, match=message):
        read_log(good_log)


def test_bad_log_short_line(good_log):
    lines = good_log.read_text().splitlines()
    lines[4] = ",".join(lines[4].split(",")[:-2])
    good_log.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"line 5: 17 value\(s\) but the header has 19 columns"):
        read_log(good_log)


def test_bad_log_error_is_one_line(good_log):
    _rewrite(good_log, 4, "actual_TCP_pose_2", "nan")
    with pytest.raises(ValueError) as exc:
        read_log(good_log)
    assert "\n" not in str(exc.value)


# ---- the monitor job ---------------------------------------------------------------------------
def test_run_monitor_scenario_outputs(tmp_path, exported_path):
    cfg = monitor_cfg([f"checkpoint={exported_path}", "onset_s=2.0", "freq=100"])
    s = run_monitor(cfg, tmp_path)
    tr = read_trace_csv(tmp_path / "trace.csv")
    assert tr["header"] == ["t_s"] + [f"p_{c}" for c in range(7)] + ["predicted", "decision"]
    assert tr["posteriors"].shape == (500, 7)
    assert (tr["decision"][tr["t_s"] < 2.0] == 0).all() and tr["decision"][-1] == 3
    assert (tmp_path / "scopes.png").stat().st_size > 10_000
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["accuracy_predicted"] == s["accuracy_predicted"] >= 0.99
    assert on_disk["detection_decision"]["detected"]
    assert set(on_disk["latency"]["end_to_end"]) == {"p50_us", "p99_us", "max_us", "mean_us"}
    assert on_disk["latency"]["realtime_factor"] > 1


def test_run_monitor_log_matches_scenario(tmp_path, exported_path, robot):
    spec = FaultSpec(offset_deg=0.5, onset_s=1.0)
    log = simulate_log(tmp_path / "rec.txt", Plant(robot, spec), make_trajectory("linear", duration_s=2.0), 100, 2,
                       delimiter="space")
    common = [f"checkpoint={exported_path}", "joint=2", "onset_s=1.0", "freq=100", "trajectory.duration_s=2.0",
              "scopes=false"]
    s_scn = run_monitor(monitor_cfg(common), tmp_path / "scn")
    s_log = run_monitor(monitor_cfg(common + [f"log={log}", "recording.labelled=true"]), tmp_path / "log")
    a, b = read_trace_csv(tmp_path / "scn" / "trace.csv"), read_trace_csv(tmp_path / "log" / "trace.csv")
    np.testing.assert_allclose(a["posteriors"], b["posteriors"], atol=1e-9)
    assert (a["decision"] == b["decision"]).all()
    assert s_log["mode"] == "log" and s_log["accuracy_decision"] == s_scn["accuracy_decision"]
    assert s_log["detection_decision"]["delay_s"] == pytest.approx(s_scn["detection_decision"]["delay_s"], abs=1e-9)


def test_run_monitor_checkpoint_and_realtime(tmp_path, tiny_checkpoint):
    cfg = monitor_cfg([f"checkpoint={tiny_checkpoint}", "freq=50", "trajectory.duration_s=0.5", "realtime=true",
                       "decision.smoothing=kofn", "scopes=false"])
    s = run_monitor(cfg, tmp_path)
    assert s["diagnoser"] == "checkpoint" and s["n_samples"] == 25
    assert s["latency"]["wall_s"] >= 0.48 - 1e-3  # paced: the last sample is due at 0.48 s


@pytest.mark.parametrize("override, match", [
    ("joint=7", r"joint=7 is not allowed: must be a joint 1..6, 0 for no fault, or a list"),
    ("joint=[0,2]", r"joint=\[0, 2\] is not allowed"),
    ("onset_s=-1", r"onset_s=-1.0 is not allowed: must be a time >= 0 s"),
    ("recording.pose_format=euler", "recording.pose_format='euler' is not allowed: must be one of rotvec"),
    ("log=/nonexistent.csv", "log='/nonexistent.csv' is not allowed: must be an existing log file"),
    ("freq=0", "freq=0.0 is not allowed: must be a sampling rate > 0 Hz"),
])
def test_monitor_config_errors(exported_path, override, match):
    from ur10fd.config.monitor import validate

    with pytest.raises(ValueError, match=match):
        validate(monitor_cfg([f"checkpoint={exported_path}", override]))


def test_monitor_cli_end_to_end(tmp_path, exported_path):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    run = subprocess.run([sys.executable, "-m", "ur10fd.monitor", f"checkpoint={exported_path}", "freq=50",
                          "onset_s=2", f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "latency p50" in run.stdout and "real-time factor" in run.stdout
    assert {"trace.csv", "scopes.png", "summary.json"} <= {p.name for p in (tmp_path / "run").iterdir()}
    bad = subprocess.run([sys.executable, "-m", "ur10fd.monitor", f"checkpoint={exported_path}", "decison.n=3"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [bad.stderr.strip()]
    assert "unknown key 'decison.n'" in bad.stderr


def test_live_view_needs_a_display(tmp_path, exported_path):
    import matplotlib

    matplotlib.use("Agg")
    cfg = monitor_cfg([f"checkpoint={exported_path}", "live=true", "freq=50", "scopes=false"])
    with pytest.raises(ValueError, match="(?i)live=true needs an interactive matplotlib backend, got 'agg'"):
        run_monitor(cfg, tmp_path)


def test_log_with_a_byte_order_mark(tmp_path, robot):
    path = simulate_log(tmp_path / "bom.csv", Plant(robot, FaultSpec(offset_deg=0.5)), make_trajectory("linear"), 50, 2)
    plain = read_log(path)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert torch.equal(read_log(path).pose, plain.pose)
