"""A 7-dof arm end to end: train -> evaluate -> monitor -> export, with 8 classes and every
per-joint shape following the robot's dof."""

import json

import pytest

from ur10fd import jobs
from ur10fd.config.compose import compose_config
from ur10fd.jobs.exporting import export

ARM = ["robot=iiwa14", "trajectory.start_deg=[0,10,0,-60,0,40,0]", "trajectory.end_deg=[30,-20,40,-90,30,60,45]"]


@pytest.fixture(scope="module")
def iiwa_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("iiwa") / "run"
    ov = ARM + ["freq=50", "fault_deg=1.0", "trainer.max_epochs=60", "trainer.progress=none", "trainer.figures=false",
                "trainer.tensorboard=false", "optim.lr=0.03", "data.batch_size=128"]
    return jobs.train(compose_config("train", ov), out, ov), out


def test_seven_dof_trains_with_eight_classes(iiwa_run):
    result, out = iiwa_run
    assert result["class_names"] == ["no_fault"] + [f"joint{j}" for j in range(1, 8)]
    assert len(result["test"]["confusion_matrix"]) == 8 and result["n_train"] + result["n_val"] + result["n_test"] == 8 * 250
    assert result["test"]["accuracy"] > 0.3  # well above chance (1/8) after 60 epochs
    assert result["config"]["robot"]["urdf"] == "iiwa14"


def test_seven_dof_evaluates_monitors_and_exports(iiwa_run, tmp_path):
    _, out = iiwa_run
    ckpt = out / "checkpoints" / "best.pt"
    ev = ["checkpoint=" + str(ckpt), "split=test", "figures=false"]
    r = jobs.evaluate(compose_config("evaluate", ev), tmp_path / "e", ev)
    assert r["scenario"]["robot"]["urdf"] == "iiwa14" and len(r["class_names"]) == 8
    mon = ARM + ["checkpoint=" + str(ckpt), "joint=7", "onset_s=1.0", "freq=50", "scopes=false"]
    s = jobs.run_monitor(compose_config("monitor", mon), tmp_path / "m")
    assert s["truth_class"] == 7 and len(s["posterior_mean"]) == 8
    with pytest.raises(ValueError, match="joint=8 is not allowed: must be a joint 1..7"):
        jobs.run_monitor(compose_config("monitor", mon + ["joint=8"]), tmp_path / "m8")
    info = export(ckpt, tmp_path / "x")
    assert len(info["class_names"]) == 8 and info["check"]["onnx_posteriors"] < 1e-5
    assert json.loads((tmp_path / "x" / "export.json").read_text())["input"]["shape"] == ["batch", 6]


def test_a_six_dof_model_refuses_the_seven_dof_arm(tiny_checkpoint, tmp_path):
    ev = ["checkpoint=" + str(tiny_checkpoint), *ARM, "figures=false"]
    with pytest.raises(ValueError, match="has 7 joints"):
        jobs.evaluate(compose_config("evaluate", ev), tmp_path / "e", ev)
