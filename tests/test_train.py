"""The training entry point: config, end-to-end outputs, TensorBoard, checkpoints, resume,
traingdx, sweeps."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from ur10fd import jobs
from ur10fd.config.schema import register_schema, validate
from ur10fd.io import checkpoint
from ur10fd.jobs.entry import check_overrides
from ur10fd.learn.optim import TrainGDX
from ur10fd.resources import conf_dir

REPO = Path(__file__).resolve().parent.parent
CONF = str(conf_dir())
TINY = ["freq=50", "trainer.progress=none", "data.batch_size=128"]

register_schema()


def make_cfg(overrides=()):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose("train", overrides=list(overrides))


def run(tmp_path, overrides, name="run"):
    cfg = make_cfg(overrides)
    return jobs.train(cfg, tmp_path / name, overrides), tmp_path / name


# ---- config ----------------------------------------------------------------------------------
def test_real_config_composes():
    cfg = make_cfg()
    assert cfg.freq == 200 and cfg.fault_deg == 0.5 and cfg.model.name == "bpnn"
    assert list(cfg.model.hidden) == [13, 13] and cfg.model.activation == "tanh"
    assert cfg.optim.name == "adam" and cfg.disturbance.amplitude_deg == 0.0
    validate(cfg)
    gdx = make_cfg(["experiment=seed_protocol"])
    assert gdx.optim.name == "traingdx" and gdx.optim.full_batch and gdx.trainer.max_epochs == 1000
    assert gdx.trainer.patience == 50
    assert make_cfg(["model=mlp"]).model.hidden[0] == 128


@pytest.mark.parametrize("args, message", [
    (["freq=0"], "freq=0.0 is not allowed: must be a sampling rate > 0 Hz"),
    (["-m", "freq=50,-200"], "freq=-200.0 is not allowed"),
    (["fault_deg=120"], "fault_deg=120.0 is not allowed: must be an offset in deg, |fault_deg| <= 90"),
    (["disturbance.amplitude_deg=-0.3"], "disturbance.amplitude_deg=-0.3 is not allowed"),
    (["model=resnet"], "model=resnet is not allowed: must be one of bpnn, gru, mlp, tcn, window_mlp"),
    (["model.name=resnet"], "model.name='resnet' is not allowed: must be one of bpnn, gru, mlp, tcn, window_mlp"),
    (["optim.momentum=0.5"], "unknown key 'optim.momentum'; allowed under optim:"),  # adam has no momentum
    (["optim=sgd", "optim.momentum=1.5"], "optim.momentum must be in [0, 1), got 1.5"),
    (["trajectory.duration_s=-1"], "trajectory.duration_s must be > 0, got -1.0"),
    (["robot=ur5", "robot.tip_link=nope"], "robot.urdf='ur5'"),
    (["fredq=50"], "unknown key 'fredq'"),
    (["trainer.max_epoch=5"], "unknown key 'trainer.max_epoch'; allowed under trainer:"),
    (["freq=fast"], "freq='fast' is not allowed"),
])
def test_bad_overrides_fail_with_one_line(args, message):
    with pytest.raises(ValueError) as err:
        check_overrides(args, "train", validate)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_bad_value_cli_is_one_line_no_traceback(tmp_path, monkeypatch):
    """``python -m ur10fd.train freq=-5`` run in this process (tests/test_signals.py runs the entry
    point as a subprocess): refused by its preflight, before any work."""
    from entry_points import main_in_process

    monkeypatch.chdir(tmp_path)
    code, _, err = main_in_process("ur10fd.train", ["freq=-5"])
    assert code == 2
    assert err.strip() == "ur10fd.train: error: freq=-5.0 is not allowed: must be a sampling rate > 0 Hz"
    assert not (tmp_path / "outputs").exists()  # stopped before any work


def test_validate_rejects_composed_bad_values():
    cfg = make_cfg(["data.train_fraction=0.9", "data.val_fraction=0.1"])
    with pytest.raises(ValueError, match="must leave a test split"):
        validate(cfg)
    with pytest.raises(ValueError, match="resume='/nope.pt' is not allowed"):
        validate(make_cfg(["resume=/nope.pt"]))


# ---- end to end ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("train")
    result, out = run(tmp, TINY + ["fault_deg=1.0", "trainer.max_epochs=60", "trainer.patience=60", "optim.lr=0.03"])
    return result, out


def test_outputs_written(tiny_run):
    result, out = tiny_run
    for rel in ["metrics.json", "checkpoints/best.pt", "checkpoints/last.pt", "figures/confusion_matrix.png",
                "figures/roc.png", "figures/curves.png"]:
        assert (out / rel).is_file(), rel
    runs = list((out / "tensorboard").iterdir())  # one run, named by what ran
    assert len(runs) == 1 and runs[0].name.startswith("train-"), runs
    assert list(runs[0].glob("events.out.tfevents.*"))
    assert not list((out / "checkpoints").glob(".*tmp"))  # no stray temp files


def test_metrics_json_is_sane(tiny_run):
    result, out = tiny_run
    m = json.loads((out / "metrics.json").read_text())
    assert m == json.loads(json.dumps(result))
    assert m["status"] == "completed" and m["epochs_run"] == 60
    assert m["test"]["accuracy"] > 0.6  # chance is 1/7
    for split in ("val", "test"):
        for k in ("accuracy", "precision", "recall", "auroc"):
            assert 0 <= m[split][k] <= 1
        assert len(m[split]["confusion_matrix"]) == 7
        assert sum(map(sum, m[split]["confusion_matrix"])) == m[split]["n_samples"]
    assert m["n_test"] == m["test"]["n_samples"] == 7 * 37
    assert set(m["per_class_recall"]) == {"no_fault"} | {f"joint{j}" for j in range(1, 7)}
    assert m["config"]["freq"] == 50 and m["wall_time_s"] > 0


def test_tensorboard_content(tiny_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    _, out = tiny_run
    (run,) = (out / "tensorboard").iterdir()
    ea = EventAccumulator(str(run), size_guidance={"scalars": 0, "images": 0, "tensors": 0})
    ea.Reload()
    tags = ea.Tags()
    for t in ("loss/train", "loss/val", "accuracy/val", "lr", "hparam/test_accuracy"):
        assert t in tags["scalars"], t
    assert len(ea.Scalars("loss/train")) == 60
    assert {"figures/confusion_matrix", "figures/roc", "figures/curves"} <= set(tags["images"])
    assert "_hparams_/experiment" in tags["tensors"] or "_hparams_/experiment" in ea.summary_metadata
    pr = [t for t in tags["tensors"] if t.startswith("pr/")]
    assert len(pr) == 7
    # the hparams entry is in this run's own directory, not a sub-run
    assert not [p for p in run.iterdir() if p.is_dir()]


def test_checkpoint_round_trip(tiny_run):
    result, out = tiny_run
    ckpt = torch.load(out / "checkpoints" / "best.pt", weights_only=True)
    for key in ("model", "optimizer", "epoch", "rng", "config", "scaler", "feature_names", "class_names",
                "ur10fd_version", "format_version"):
        assert key in ckpt
    d = checkpoint.load_diagnoser(out / "checkpoints" / "best.pt")
    from ur10fd.learn.data import seed_dataset

    X, y = seed_dataset(50, 1.0)
    acc = (d.logits(X).argmax(1) == y).double().mean().item()
    assert abs(acc - result["test"]["accuracy"]) < 0.05  # the test split is a sample of the same set


def test_bad_checkpoint_files(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        checkpoint.load(tmp_path / "none.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="cannot be read"):
        checkpoint.load(junk)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(2)}, other)
    with pytest.raises(ValueError, match="not a ur10fd checkpoint"):
        checkpoint.load(other)


def test_resume_equals_uninterrupted(tmp_path):
    common = TINY + ["trainer.patience=100", "trainer.figures=false", "trainer.tensorboard=false"]
    full, _ = run(tmp_path, common + ["trainer.max_epochs=16"], "full")
    half, half_dir = run(tmp_path, common + ["trainer.max_epochs=8"], "half")
    assert half["epochs_run"] == 8
    resume = [f"resume={half_dir / 'checkpoints' / 'last.pt'}", "trainer.max_epochs=16"]
    cfg = make_cfg(resume)
    resumed = jobs.train(cfg, tmp_path / "resumed", resume)
    assert resumed["epochs_run"] == 16
    for k in ("accuracy", "cross_entropy", "auroc"):
        assert resumed["test"][k] == full["test"][k]
    a = torch.load(tmp_path / "full" / "checkpoints" / "last.pt", weights_only=True)
    b = torch.load(tmp_path / "resumed" / "checkpoints" / "last.pt", weights_only=True)
    for name, w in a["model"]["state"].items():
        assert torch.equal(w, b["model"]["state"][name]), name
    with pytest.raises(ValueError, match="freq cannot be changed when resuming"):
        jobs.train(make_cfg(resume + ["freq=800"]), tmp_path / "bad", resume + ["freq=800"])


# ---- traingdx --------------------------------------------------------------------------------
def test_traingdx_adapts_and_undoes_bad_steps():
    w = torch.nn.Parameter(torch.tensor([1.0]))
    opt = TrainGDX([w], lr=0.1, momentum=0.0)

    def closure():
        opt.zero_grad()
        loss = (w ** 2).sum()
        loss.backward()
        return loss

    opt.step(closure)  # improving step: lr grows by 1.05
    assert opt.param_groups[0]["lr"] == pytest.approx(0.105)
    assert w.item() == pytest.approx(0.8)
    opt.param_groups[0]["lr"] = 5.0  # a step that overshoots: loss grows far more than 4 %
    before = w.item()
    opt.step(closure)
    assert w.item() == before  # undone
    assert opt.param_groups[0]["lr"] == pytest.approx(3.5)
    assert opt.state["gdx"]["rejected"] == 1


def test_traingdx_training_runs_full_batch(tmp_path):
    result, _ = run(tmp_path, TINY + ["experiment=seed_protocol", "trainer.max_epochs=30", "trainer.figures=false",
                                      "trainer.tensorboard=false"])
    assert result["epochs_run"] == 30 and result["config"]["optim"]["name"] == "traingdx"
    lrs = [h["lr"] for h in torch.load(Path(result["output_dir"]) / "checkpoints" / "last.pt",
                                       weights_only=True)["trainer"]["history"]]
    assert max(lrs) > 0.01  # the adaptive rate moved


# ---- sweep -----------------------------------------------------------------------------------
@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_two_job_sweep_subprocess(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-m", "ur10fd.train", "-m", "experiment=quick", "freq=50,80",
                        "hydra.sweep.dir=sweep"], cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    sweep = tmp_path / "sweep"
    jobs = sorted(p.name for p in sweep.iterdir() if p.is_dir())
    assert jobs == ["experiment=quick,freq=50", "experiment=quick,freq=80"]
    for j in jobs:
        assert (sweep / j / "metrics.json").is_file()
    md = (sweep / "summary.md").read_text()
    assert "experiment=quick freq=50" in md and "experiment=quick freq=80" in md and md.count("completed") == 2
    assert (sweep / "summary.csv").read_text().count("\n") == 3


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_sweep_lists_failed_job_and_finishes_others(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    # freq=1 passes every check on the config and fails in its job: 5 samples a class cannot be split
    r = subprocess.run([sys.executable, "-m", "ur10fd.train", "-m", "experiment=quick", "freq=50,1",
                        "hydra.sweep.dir=sweep"], cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 1  # a job failed
    md = (tmp_path / "sweep" / "summary.md").read_text()
    assert md.count("| completed |") == 1 and md.count("| failed |") == 1
    assert "split misses a class" in md


def test_resume_with_a_larger_budget_stretches_the_cosine(tmp_path):
    common = TINY + ["trainer.patience=100", "trainer.figures=false", "trainer.tensorboard=false", "optim.schedule=cosine"]
    _, d = run(tmp_path, common + ["trainer.max_epochs=4"], "a")
    resume = [f"resume={d / 'checkpoints' / 'last.pt'}", "trainer.max_epochs=12"]
    r = jobs.train(make_cfg(resume), tmp_path / "b", resume)
    lrs = [h["lr"] for h in torch.load(tmp_path / "b" / "checkpoints" / "last.pt", weights_only=True)["trainer"]["history"]]
    assert r["epochs_run"] == 12 and len(lrs) == 12
    assert all(b <= a for a, b in zip(lrs[4:], lrs[5:])), lrs  # still decaying after the old budget: no restart


def test_interrupt_inside_an_epoch_keeps_an_exact_resume_point(tmp_path, monkeypatch):
    common = TINY + ["trainer.patience=100", "trainer.figures=false", "trainer.tensorboard=false",
                     "trainer.checkpoint_every=2"]
    full, _ = run(tmp_path, common + ["trainer.max_epochs=8"], "full")
    from ur10fd.learn.data import FixedBatches

    calls = {"n": 0}
    real_iter = FixedBatches.__iter__

    def flaky(self):
        for batch in real_iter(self):
            calls["n"] += 1
            if calls["n"] == 4 * 10 + 2:  # inside epoch 5 (1225 samples at 50 Hz, batch 128: 10 batches per epoch)
                raise KeyboardInterrupt
            yield batch

    monkeypatch.setattr(FixedBatches, "__iter__", flaky)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path, common + ["trainer.max_epochs=8"], "crash")
    monkeypatch.setattr(FixedBatches, "__iter__", real_iter)
    last = torch.load(tmp_path / "crash" / "checkpoints" / "last.pt", weights_only=True)
    assert last["epoch"] == 4  # the last periodic checkpoint, not the half-done epoch 5
    resume = [f"resume={tmp_path / 'crash' / 'checkpoints' / 'last.pt'}", "trainer.max_epochs=8"]
    resumed = jobs.train(make_cfg(resume), tmp_path / "resumed", resume)
    assert resumed["test"]["cross_entropy"] == full["test"]["cross_entropy"]


def test_best_checkpoint_is_not_a_resume_point_nor_last_weights(tiny_run, tmp_path):
    _, out = tiny_run
    best = out / "checkpoints" / "best.pt"
    with pytest.raises(ValueError, match="resume from checkpoints/last.pt"):
        jobs.train(make_cfg([f"resume={best}"]), tmp_path / "r", [f"resume={best}"])
    with pytest.raises(ValueError, match="which=last needs a last.pt"):
        checkpoint.load_diagnoser(best, which="last")
    assert checkpoint.load_diagnoser(out / "checkpoints" / "last.pt", which="last").kind == "checkpoint"


def test_rate_too_low_for_a_split_is_refused(tmp_path):
    with pytest.raises(ValueError, match="freq=1.0 gives 5 samples per class: the test split misses a class"):
        run(tmp_path, ["experiment=quick", "freq=1"])


@pytest.mark.parametrize("args, message", [
    (["+fredq=1"], "+fredq is not allowed"),
    (["-m", "hydra/launcher=nope"], "hydra/launcher=nope is not allowed: must be one of basic, batched, joblib"),
])
def test_more_bad_overrides(args, message):
    with pytest.raises(ValueError, match=message.replace("+", r"\+")):
        check_overrides(args, "train", validate)



def test_select_last_keeps_the_final_weights(tmp_path):
    ov = TINY + ["fault_deg=1.0", "trainer.max_epochs=25", "trainer.figures=false", "trainer.tensorboard=false",
                 "optim.lr=0.3"]  # a large step: the validation loss does not fall every epoch
    best, out_b = run(tmp_path, ov, "best")
    last, out_l = run(tmp_path, ov + ["trainer.select=last"], "last")
    assert last["best_epoch"] == last["epochs_run"] == 25
    assert best["best_epoch"] < 25  # so the two selections differ
    b = torch.load(out_l / "checkpoints" / "best.pt", weights_only=True)["model"]["state"]
    a = torch.load(out_l / "checkpoints" / "last.pt", weights_only=True)["model"]["state"]
    assert all(torch.equal(b[k], a[k]) for k in a)  # best.pt holds the final weights
    hb = torch.load(out_b / "checkpoints" / "best.pt", weights_only=True)["model"]["state"]
    assert not all(torch.equal(hb[k], a[k]) for k in a)  # the same run kept its best-validation weights
