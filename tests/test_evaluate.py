"""python -m ur10fd.evaluate: a checkpoint or the study's exported network on any scenario."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from ur10fd import jobs
from ur10fd.config.schema import register_schema
from ur10fd.learn.features import get_features
from ur10fd.resources import conf_dir

REPO = Path(__file__).resolve().parent.parent
CONF = str(conf_dir())
register_schema()


def compose_cfg(name, overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(name, overrides=list(overrides))


def run_eval(overrides, out):
    """As `python -m ur10fd.evaluate OVERRIDES`: the overrides are both composed and applied."""
    return jobs.evaluate(compose_cfg("evaluate", overrides), out, overrides)


@pytest.fixture(scope="module")
def tiny_ckpt(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ev")
    ov = ["freq=50", "fault_deg=1.0", "trainer.max_epochs=40", "trainer.progress=none", "trainer.figures=false",
          "trainer.tensorboard=false", "optim.lr=0.03", "data.batch_size=128"]
    result = jobs.train(compose_cfg("train", ov), tmp / "run", ov)
    return tmp / "run" / "checkpoints" / "best.pt", result


def test_exported_network_baseline_row(exported_path, tmp_path):
    r = run_eval([f"checkpoint={exported_path}"], tmp_path / "e")
    assert r["checkpoint_kind"] == "exported" and r["metrics"]["n_samples"] == 7000
    assert r["scenario"]["freq"] == 200 and r["scenario"]["fault_deg"] == 0.5
    assert r["metrics"]["accuracy"] >= 0.997
    assert (tmp_path / "e" / "figures" / "confusion_matrix.png").is_file()
    assert json.loads((tmp_path / "e" / "metrics.json").read_text())["metrics"]["accuracy"] == r["metrics"]["accuracy"]


def test_exported_network_degrades_with_disturbance(exported_path, tmp_path):
    r = run_eval([f"checkpoint={exported_path}", "disturbance.amplitude_deg=0.3", "disturbance.freq_hz=3",
                  "figures=false"], tmp_path / "e")
    assert r["scenario"]["amplitude_deg"] == 0.3 and 0.5 < r["metrics"]["accuracy"] < 0.95
    assert r["scenario"]["fault"]["amplitude_deg"] == 0.3 and r["scenario"]["fault"]["disturbance_hz"] == 3


def test_checkpoint_defaults_to_its_training_scenario(tiny_ckpt, tmp_path):
    ckpt, train_result = tiny_ckpt
    r = run_eval([f"checkpoint={ckpt}", "split=test", "figures=false"], tmp_path / "t")
    assert r["scenario"]["freq"] == 50 and r["scenario"]["fault_deg"] == 1.0
    # the same test split and weights as the training run's final test
    assert r["metrics"]["accuracy"] == pytest.approx(train_result["test"]["accuracy"], abs=1e-12)
    r2 = run_eval([f"checkpoint={ckpt}", "freq=200", "figures=false"], tmp_path / "a")
    assert r2["metrics"]["n_samples"] == 7000 and r2["trained_on"]["freq"] == 50
    assert r2["scenario"]["fault"]["offset_deg"] == 1.0  # the checkpoint's fault size, the rate changed
    # a knob the user sets feeds the checkpoint's fault (its config keeps the interpolation)
    r3 = run_eval([f"checkpoint={ckpt}", "fault_deg=0.25", "figures=false"], tmp_path / "b")
    assert r3["scenario"]["fault"]["offset_deg"] == 0.25 and r3["scenario"]["freq"] == 50


def test_refuses_other_features(tiny_ckpt, tmp_path):
    assert get_features("pose_quat").dim == 7
    ckpt, _ = tiny_ckpt
    with pytest.raises(ValueError, match="features=pose_quat cannot be served: .* trained on features=pose_rpy"):
        run_eval([f"checkpoint={ckpt}", "features=pose_quat"], tmp_path / "x")


def test_refuses_other_robot(tiny_ckpt, tmp_path):
    ckpt, _ = tiny_ckpt
    urdf = tmp_path / "two.urdf"
    urdf.write_text("""<robot name="two"><link name="b"/><link name="l1"/><link name="l2"/>
<joint name="j1" type="revolute"><parent link="b"/><child link="l1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>""")
    with pytest.raises(ValueError, match="has 2 joints"):
        run_eval([f"checkpoint={ckpt}", f"robot.urdf={urdf}",
                                                "trajectory.start_deg=[0,0]", "trajectory.end_deg=[10,10]"], tmp_path / "x")


def _shipped() -> str:
    from ur10fd.resources import SHIPPED_MODELS

    assert {"study", "workspace", "workspace_multi"} <= set(SHIPPED_MODELS)
    return ", ".join(sorted(SHIPPED_MODELS))


@pytest.mark.parametrize("args, msg", [
    ([], "checkpoint is required"),
    pytest.param(["checkpoint=/nope.pt"], "checkpoint='/nope.pt' is not allowed: must be a shipped model ({shipped})",
                 marks=pytest.mark.slow),
    pytest.param(["checkpoint=x.pt", "split=half"], "split='half' is not allowed: must be one of all, test",
                 marks=pytest.mark.slow)], ids=["no checkpoint", "missing file", "bad split"])
def test_cli_one_line_errors(args, msg, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    msg = msg.format(shipped=_shipped())
    r = subprocess.run([sys.executable, "-m", "ur10fd.evaluate", *args], cwd=tmp_path, capture_output=True,
                       text=True, env=env)
    assert r.returncode == 2 and msg in r.stderr and r.stderr.count("\n") == 1, r.stderr


def test_checkpoint_of_a_resumed_run_whose_origin_moved(tiny_ckpt, tmp_path):
    ckpt, _ = tiny_ckpt
    first = tmp_path / "first"
    ov = ["freq=50", "fault_deg=1.0", "trainer.max_epochs=2", "trainer.progress=none", "trainer.figures=false",
          "trainer.tensorboard=false"]
    jobs.train(compose_cfg("train", ov), first, ov)
    resume = [f"resume={first / 'checkpoints' / 'last.pt'}", "trainer.max_epochs=3"]
    jobs.train(compose_cfg("train", resume), tmp_path / "second", resume)
    (first / "checkpoints" / "last.pt").rename(tmp_path / "moved.pt")
    r = run_eval([f"checkpoint={tmp_path / 'second' / 'checkpoints' / 'best.pt'}",
                                               "figures=false"], tmp_path / "e")
    assert r["metrics"]["n_samples"] == 1750
