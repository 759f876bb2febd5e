"""Training every task through the training job: fault_multilabel and fault_heads on fault=multi
(the fixed data set: every faulty-joint subset along the motion), fault_size with the offsets as
targets (fixed and on the fly), metrics.json with the task's scores, the classifier-only figures
skipped, diagnose() under fixed names, evaluate on such checkpoints, the sweep objective."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from ur10fd import jobs
from ur10fd.config.compose import compose_config
from ur10fd.config.schema import validate
from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.jobs.entry import check_overrides
from ur10fd.jobs.training import objective
from ur10fd.learn.data import OnTheFlyBatches, fault_subsets, plant_dataset
from ur10fd.learn.normalisation import MinMaxScaler
from ur10fd.learn.tasks import get_task
from ur10fd.sim.faults import Multi, Range
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

REPO = Path(__file__).resolve().parent.parent
QUIET = ["trainer.progress=none", "trainer.tensorboard=false"]
SMALL = ["freq=20", "features=residual", "model=mlp", "model.hidden=[32]", "optim.lr=0.01", "data.batch_size=128"]
MULTI = ["fault=multi", "fault.n_faulty_probs=[0.4,0.3,0.3]", "fault.size_deg=[0.5,1.0]"]


def train(tmp_path, ov, name="run"):
    ov = QUIET + list(ov)
    return jobs.train(compose_config("train", ov), tmp_path / name, ov), tmp_path / name


@pytest.fixture(scope="module")
def multilabel_run(tmp_path_factory):
    return train(tmp_path_factory.mktemp("ml"), SMALL + MULTI + ["task=fault_multilabel", "trainer.max_epochs=30"])


@pytest.fixture(scope="module")
def size_run(tmp_path_factory):
    return train(tmp_path_factory.mktemp("sz"), SMALL + ["task=fault_size", "fault=range", "fault.size_deg=[0.2,1.0]",
                                                         "trainer.max_epochs=30", "trainer.figures=false"])


# ---- the data ------------------------------------------------------------------------------------
def test_multi_fixed_data_set_is_every_subset_along_the_motion(robot):
    fault = Multi(n_faulty_probs=[0.4, 0.3, 0.3], size_deg=[0.5, 1.0], per="motion")
    subsets = fault_subsets(fault, 6)
    assert len(subsets) == 1 + 6 + 15 and subsets[0].sum() == 0 and int(subsets.sum(1).max()) == 2
    assert len(fault_subsets(Multi(n_faulty_probs=[0.0, 0.0, 1.0]), 6)) == 15  # counts of probability 0 left out
    traj = make_trajectory("linear")
    ds = plant_dataset(Plant(robot, fault), traj, 10, "residual", seed=3)
    T = len(ds) // len(subsets)
    assert len(ds) == len(subsets) * T and torch.equal(ds.y, torch.arange(len(subsets)).repeat_interleave(T))
    assert torch.equal(ds.mask, subsets.repeat_interleave(T, 0))
    assert ds.class_names[0] == "no_fault" and ds.class_names[7] == "joint1+joint2"
    off = ds.offset_deg.reshape(len(subsets), T, 6)
    assert torch.equal(off != 0, ds.mask.reshape(len(subsets), T, 6))  # offsets exactly on the faulty joints
    assert float((off[1:7] - off[1:7, :1]).abs().max()) < 1e-9  # per: motion: one size per joint per subset's run ...
    assert len({round(float(off[k, 0].abs().sum()), 9) for k in range(1, 7)}) == 6  # ... each run its own draw


def test_on_the_fly_batches_give_the_task_targets(robot):
    traj = make_trajectory("linear")
    plant = Plant(robot, Range(size_deg=[0.2, 1.0]), pose_dtype=torch.float32)
    scaler = MinMaxScaler().fit(plant_dataset(Plant(robot, Range(size_deg=[0.2, 1.0])), traj, 10, "residual").X)
    src = OnTheFlyBatches(plant, traj, scaler, "residual", 64, 2, seed=1, task=get_task("fault_size"))
    _, Y = next(iter(src))
    assert Y.shape == (64, 6) and Y.dtype == torch.float32
    assert bool(((Y.abs() >= 0.2 - 1e-6) & (Y.abs() <= 1.0 + 1e-6) | (Y == 0)).all()) and bool((Y != 0).any())
    assert bool(((Y != 0).sum(1) <= 1).all())  # one faulty joint at most (fault=range)


# ---- end to end ----------------------------------------------------------------------------------
def test_multilabel_on_multi_faults_end_to_end(multilabel_run):
    result, out = multilabel_run
    m = json.loads((out / "metrics.json").read_text())
    assert m == json.loads(json.dumps(result))
    assert "per_class_recall" not in m and set(m["per_joint_f1"]) == {f"joint{j}" for j in range(1, 7)}
    assert m["class_names"] == [f"joint{j}" for j in range(1, 7)]
    assert m["n_train"] + m["n_val"] + m["n_test"] == 22 * 100  # 22 subsets x 100 samples (5 s at 20 Hz)
    assert set(m["test"]["exact_match_by_n_faulty"]) == {"0", "1", "2"}
    assert m["test"]["exact_match"] > 0.3 and m["test"]["macro_f1"] > 0.5  # it learns (1/22 by chance)
    assert (out / "figures" / "curves.png").is_file()
    assert not (out / "figures" / "confusion_matrix.png").exists() and not (out / "figures" / "roc.png").exists()
    assert objective(result) == m["val"]["exact_match"]


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_multilabel_cli_exits_0_and_writes_its_scalars(tmp_path):
    r = subprocess.run([sys.executable, "-m", "ur10fd.train", "task=fault_multilabel", *MULTI, "freq=10",
                        "trainer.max_epochs=2", "trainer.progress=none", "trainer.figures=false", "hydra.run.dir=run"],
                       cwd=tmp_path, capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=str(REPO)),
                       timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "ur10fd.train: test exact match" in r.stdout and "Hamming loss" in r.stdout
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (run,) = (tmp_path / "run" / "tensorboard").iterdir()
    assert run.name.startswith("train-task=fault_multilabel"), run
    ea = EventAccumulator(str(run))
    ea.Reload()
    tags = ea.Tags()["scalars"]
    assert {"loss/train", "loss/val", "exact_match/val", "hparam/test_exact_match"} <= set(tags)
    assert "accuracy/val" not in tags


def test_fault_size_learns_the_offsets(size_run):
    result, out = size_run
    t = result["test"]
    assert set(result["per_joint_mae_deg"]) == {f"joint{j}" for j in range(1, 7)} and "per_class_recall" not in result
    ds_mean_abs = 0.6 * 6 / 7 / 6  # predicting 0: the mean |offset| over (sample, joint), ~0.086 deg
    assert t["mae_deg"] < 0.8 * ds_mean_abs
    assert result["class_names"] == [f"joint{j}" for j in range(1, 7)]
    assert objective(result) == -result["val"]["mae_deg"]
    assert "offset MAE" in jobs.training.closing_line(result, out)


def test_heads_on_the_fly_with_multi_faults(tmp_path):
    result, out = train(tmp_path, SMALL + MULTI + ["task=fault_heads", "data.source=on_the_fly", "data.batches_per_epoch=2",
                                                   "trainer.max_epochs=2", "trainer.figures=false"])
    assert {"per_class_recall", "per_joint_f1", "per_joint_mae_deg"} <= set(result)
    assert {"class", "multilabel", "size", "accuracy", "exact_match", "mae_deg"} <= set(result["test"])
    d = load_diagnoser(out / "checkpoints" / "best.pt")
    assert d.answers == ("posteriors", "joint_prob", "offset_deg") and not d.sequence


def test_a_sequence_model_on_multi_faults(tmp_path):
    result, out = train(tmp_path, ["model=gru", "model.hidden_size=8", "task=fault_multilabel", *MULTI, "freq=20",
                                   "features=residual", "data.window=10", "data.n_motions=10", "trainer.max_epochs=2",
                                   "trainer.figures=false"])
    seq = result["sequence"]
    assert seq["split"] == "time_blocks" and seq["n_motions"]["test"] == 1 and seq["n_runs"]["test"] == 22  # x 22 subsets
    d = load_diagnoser(out / "checkpoints" / "best.pt")
    assert d.sequence and d.answers == ("joint_prob",)


# ---- the checkpoints -----------------------------------------------------------------------------
def test_diagnose_answers_under_fixed_names(multilabel_run, size_run, robot):
    traj = make_trajectory("linear")
    s = Plant(robot, Multi(n_faulty_probs=[0.0, 0.0, 1.0], size_deg=[0.8, 0.8])).along(
        traj, 20, torch.tensor([[True, False, False, True, False, False]]))
    ml = load_diagnoser(multilabel_run[1] / "checkpoints" / "best.pt")
    r = ml.diagnose(s.q_cmd_rad.numpy(), s.pose.numpy(), s.t_s)
    assert set(r) == {"joint_prob"} and r["joint_prob"].shape == (len(s), 6) and r["joint_prob"].dtype == torch.float64
    assert bool(((r["joint_prob"] >= 0) & (r["joint_prob"] <= 1)).all())
    sz = load_diagnoser(size_run[1] / "checkpoints" / "best.pt")
    r = sz.diagnose(s.q_cmd_rad, s.pose)
    assert set(r) == {"offset_deg"} and r["offset_deg"].shape == (len(s), 6)
    with pytest.raises(ValueError, match=r"q_cmd_rad must have shape \(N, 6\)"):
        sz.diagnose(s.q_cmd_rad[:, :5], s.pose)


def test_evaluate_multi_task_checkpoints(multilabel_run, size_run, tmp_path):
    for (result, out), key in ((multilabel_run, "exact_match"), (size_run, "mae_deg")):
        ov = [f"checkpoint={out / 'checkpoints' / 'best.pt'}", "split=test"]
        r = jobs.evaluate(compose_config("evaluate", ov), tmp_path / key, ov)
        assert r["metrics"][key] == pytest.approx(result["test"][key], abs=1e-9)  # its own test split
        assert r["metrics"]["n_samples"] == result["n_test"] and "per_class_recall" not in r
        assert not (tmp_path / key / "figures").exists()  # no confusion matrix / ROC for these tasks
    ov = [f"checkpoint={multilabel_run[1] / 'checkpoints' / 'best.pt'}", "figures=false"]
    r = jobs.evaluate(compose_config("evaluate", ov), tmp_path / "all", ov)
    assert r["task"] == "fault_multilabel" and r["metrics"]["n_samples"] == 22 * 100
    with pytest.raises(ValueError, match="window=3 is not allowed for .*: a task=fault_multilabel model"):
        jobs.evaluate(compose_config("evaluate", ov + ["window=3"]), tmp_path / "w", ov + ["window=3"])


def test_fault_class_on_multi_faults_is_refused_in_one_line():
    with pytest.raises(ValueError, match="task=fault_class is not allowed with fault=multi") as err:
        check_overrides(["fault=multi"], "train", validate)
    assert "\n" not in str(err.value)
    validate(compose_config("train", ["fault=multi", "fault.n_faulty_probs=[0.5,0.5]"]))  # one joint at most: fine
