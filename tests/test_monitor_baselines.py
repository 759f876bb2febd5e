"""The baselines in the monitor (checkpoint=bayes / ls): one sample at a time with the state of
their causal window carried from sample to sample, equal to the batched baseline."""

import numpy as np
import pytest
import torch

from ur10fd.learn.baselines import make_baseline
from ur10fd.online import DecisionLogic, ScenarioSource, run_stream
from ur10fd.online.sample import BaselineSample
from ur10fd.sim.faults import Offset
from ur10fd.sim.measurement import make_measurement
from ur10fd.sim.plant import Plant
from ur10fd.sim.robot import load_robot
from ur10fd.sim.trajectory import make_trajectory


@pytest.mark.parametrize("name, window", [("bayes", 1), ("bayes", 6), ("ls", 4)])
def test_streamed_baseline_equals_the_batched_one(name, window):
    robot = load_robot()
    plant = Plant(robot, Offset(0.1, onset_s=0.5), make_measurement("noisy", position_mm=0.1, orientation_deg=0.01))
    src = ScenarioSource(plant, make_trajectory("linear", duration_s=1.5), 50.0, 5)
    b = make_baseline(name, robot, fault_deg=0.1, position_mm=0.1, orientation_deg=0.01, window=window)
    diag = BaselineSample(b, robot)
    tr = run_stream(src, diag, DecisionLogic(diag.n_classes))
    ref = b.diagnose(torch.from_numpy(src._q_cmd), torch.from_numpy(src._pose)).numpy()
    np.testing.assert_allclose(tr.posteriors, ref, rtol=0, atol=1e-9)
    assert tr.feature_names[0] == "dx_mm" and tr.class_names == b.class_names
    assert (tr.predicted[-20:] == 5).mean() > 0.5  # the fault is seen after the onset


def test_the_monitor_job_runs_a_baseline_and_refuses_a_window_for_a_model(tmp_path):
    from ur10fd.config.compose import compose_config
    from ur10fd.config.monitor import validate
    from ur10fd.jobs.monitoring import run_monitor

    cfg = compose_config("monitor", ["checkpoint=bayes", "joint=2", "fault_deg=0.5", "scopes=false", "window=3"])
    summary = run_monitor(cfg, tmp_path / "m")
    assert summary["diagnoser"] == "baseline" and summary["accuracy_predicted"] > 0.99
    with pytest.raises(ValueError, match="window=3 is not allowed: must be 1 for a trained model"):
        validate(compose_config("monitor", ["checkpoint=study", "window=3"]))


def test_the_monitor_takes_a_models_own_features_unless_told_otherwise(tmp_path):
    from ur10fd.config.compose import compose_config
    from ur10fd.jobs.monitoring import run_monitor

    ov = ["checkpoint=workspace", "trajectory=random", "joint=5", "fault_deg=0.5", "freq=125", "scopes=false"]
    summary = run_monitor(compose_config("monitor", ov), tmp_path / "a", ov)  # features not typed: the model's
    assert summary["fast_path"] is True and summary["accuracy_predicted"] > 0.95
    typed = ov + ["features=pose_rpy"]
    with pytest.raises(ValueError, match="features=pose_rpy cannot be served"):
        run_monitor(compose_config("monitor", typed), tmp_path / "b", typed)


def test_the_monitor_job_windows_a_baseline_from_the_first_sample(tmp_path):
    """The warm-up before the measured loop must not leave its samples in the window."""
    import csv

    from ur10fd.config.build import build_scenario
    from ur10fd.config.compose import compose_config
    from ur10fd.jobs.monitoring import build_source, run_monitor

    ov = ["checkpoint=bayes", "window=10", "joint=5", "fault_deg=0.1", "measurement=noisy", "scopes=false",
          "trajectory.duration_s=1"]
    cfg = compose_config("monitor", ov)
    run_monitor(cfg, tmp_path / "m", ov)
    with open(tmp_path / "m" / "trace.csv") as fh:
        rows = list(csv.DictReader(fh))
    got = np.array([[float(r[f"p_{c}"]) for c in range(7)] for r in rows])
    source, _, _ = build_source(cfg, build_scenario(cfg))
    b = make_baseline("bayes", load_robot(), fault_deg=0.1, position_mm=0.1, orientation_deg=0.01, window=10)
    ref = b.diagnose(torch.from_numpy(source._q_cmd), torch.from_numpy(source._pose)).numpy()
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6)


def test_a_baseline_on_a_log_is_refused(tmp_path):
    from ur10fd.config.compose import compose_config
    from ur10fd.jobs.monitoring import run_monitor

    log = tmp_path / "x.csv"
    log.write_text("timestamp\n0\n")
    with pytest.raises(ValueError, match="checkpoint=bayes with log= is not allowed"):
        run_monitor(compose_config("monitor", ["checkpoint=bayes", f"log={log}"]), tmp_path / "m")
