"""Training the causal sequence models (gru, tcn, window_mlp) through the training job: fixed windows
of motions split by motion (random motions) or by time block (one motion), fresh windows on the
fly, exact resume, the checkpoint's diagnose() over a whole log at its rate, evaluate on it, and
the one-line refusals of a model / data mismatch."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from ur10fd import jobs
from ur10fd.config.build import build_scenario, data_plan
from ur10fd.config.compose import compose_config
from ur10fd.config.schema import validate
from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.jobs.entry import check_overrides
from ur10fd.jobs.training import sequence_motions
from ur10fd.learn.sequences import FixedWindows
from ur10fd.learn.tasks import get_task
from ur10fd.learn.trainer import Trainer, flatten_time

REPO = Path(__file__).resolve().parent.parent
QUIET = ["trainer.progress=none", "trainer.figures=false", "trainer.tensorboard=false"]
#: 6 random motions (residual features) at 20 Hz, each run once per class: 42 runs, 4 / 1 / 1 motions train / val / test
RANDOM = ["trajectory=random", "trajectory.n_waypoints=3", "features=residual", "freq=20", "data.n_motions=6",
          "data.window=16"]
GRU = ["model=gru", "model.hidden_size=12"]
TCN = ["model=tcn", "model.channels=8", "model.kernel_size=2", "model.dilations=[1,2]"]
WMLP = ["model=window_mlp", "model.window=4", "model.hidden=[12]"]


def train(tmp_path, ov, name="run"):
    ov = QUIET + list(ov)
    return jobs.train(compose_config("train", ov), tmp_path / name, ov), tmp_path / name


@pytest.fixture(scope="module")
def gru_run(tmp_path_factory):
    """A GRU on fixed windows of 6 random motions, 15 epochs (shared by the diagnose / evaluate tests)."""
    tmp = tmp_path_factory.mktemp("seq")
    return train(tmp, GRU + RANDOM + ["trainer.max_epochs=15", "optim.lr=0.01", "fault_deg=1.0"])


# ---- the data: split by motion ------------------------------------------------------------------
def test_random_motions_run_in_every_class_and_are_split_by_motion():
    cfg = compose_config("train", GRU + RANDOM)
    sc = build_scenario(cfg)
    plan = data_plan(cfg, sc)
    assert plan.sequence and plan.split == "motions" and plan.n_motions == 6 and plan.stride == 8
    ms, (tr, va, te) = sequence_motions(cfg, sc, plan)
    assert len(ms) == 42 and torch.equal(ms.group, torch.arange(6).repeat_interleave(7))
    assert torch.equal(ms.label, torch.arange(7).repeat(6))  # every motion once per class
    for m in range(6):  # the runs of a motion share its commanded joints: no class is told by the motion
        assert all(torch.equal(ms.q_cmd_rad[7 * m], ms.q_cmd_rad[7 * m + c]) for c in range(7))
    groups = [set(ms.group[p].tolist()) for p in (tr, va, te)]
    assert [len(g) for g in groups] == [4, 1, 1] and not (groups[0] & groups[1] | groups[0] & groups[2] | groups[1] & groups[2])
    for p in (tr, va, te):
        assert sorted(ms.label[p].tolist()) == sorted(list(range(7)) * len(set(ms.group[p].tolist())))
    assert len({len(x) for x in ms.X}) > 1  # motions of their own lengths
    again, _ = sequence_motions(cfg, sc, plan)
    assert all(torch.equal(a, b) for a, b in zip(ms.X, again.X))  # deterministic from the config
    src = FixedWindows([x.float() for x in ms.X], ms.targets(), 7, 16, 8, batch_size=32, motions=tr)
    assert set(ms.group[src.motion].tolist()) == groups[0]  # no window of a held-out motion is served


def test_one_motion_is_cut_into_time_blocks_split_by_block():
    cfg = compose_config("train", GRU + ["freq=50", "data.window=10", "data.n_motions=10"])
    sc = build_scenario(cfg)
    plan = data_plan(cfg, sc)
    assert plan.split == "time_blocks" and plan.n_runs == 7 and plan.n_motions == 10
    ms, (tr, va, te) = sequence_motions(cfg, sc, plan)
    assert len(ms) == 70 and set(ms.lengths) == {25}  # 250 samples a class, 10 blocks of 25
    assert torch.equal(ms.group, torch.arange(10).repeat(7)) and torch.equal(ms.label, torch.arange(7).repeat_interleave(10))
    blocks = [set(ms.group[p].tolist()) for p in (tr, va, te)]
    assert [len(b) for b in blocks] == [7, 2, 1] and len(blocks[0] | blocks[1] | blocks[2]) == 10
    for p, b in zip((tr, va, te), blocks):
        assert len(p) == 7 * len(b)  # every class's copy of the block
    t_train = {float(ms.t_s[m][0]) for m in tr.tolist()}
    assert not {float(ms.t_s[m][0]) for m in te.tolist()} & t_train  # held-out stretches of time


# ---- end to end --------------------------------------------------------------------------------
@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_gru_trains_through_the_cli_and_exits_0(tmp_path):
    r = subprocess.run([sys.executable, "-m", "ur10fd.train", *GRU, "freq=50", "data.window=10", "data.n_motions=10",
                        "trainer.max_epochs=3", "trainer.progress=none", "hydra.run.dir=run"],
                       cwd=tmp_path, capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=str(REPO)),
                       timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "ur10fd.train: test accuracy" in r.stdout and "(3 epochs" in r.stdout
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["sequence"]["split"] == "time_blocks" and m["sequence"]["window"] == 10
    assert m["n_test"] == m["test"]["n_samples"] == 7 * 25  # every sample of the held-out block, each class
    for rel in ("checkpoints/best.pt", "checkpoints/last.pt", "figures/confusion_matrix.png", "figures/curves.png"):
        assert (tmp_path / "run" / rel).is_file(), rel


@pytest.mark.parametrize("model, source", [(TCN, "fixed"), (WMLP, "fixed"), (TCN, "on_the_fly"),
                                           (WMLP, "on_the_fly"), (GRU, "on_the_fly")])
def test_each_model_trains_on_fixed_and_fresh_windows(tmp_path, model, source):
    extra = ["data.source=on_the_fly", "data.batch_size=16", "data.batches_per_epoch=2", "data.windows_per_call=4",
             "data.onset_prob=0.5"] if source == "on_the_fly" else ["data.batch_size=64"]
    result, out = train(tmp_path, model + RANDOM + extra + ["trainer.max_epochs=2"])
    assert result["epochs_run"] == 2 and result["config"]["model"]["name"] == model[0].split("=")[1]
    seq = result["sequence"]
    assert seq["n_motions"] == {"train": 4, "val": 1, "test": 1} and seq["n_runs"] == {"train": 28, "val": 7, "test": 7}
    assert result["n_val"] == result["val"]["n_samples"] and result["n_test"] == result["test"]["n_samples"]
    assert ("n_windows_train" in seq) == (source == "fixed") and ("windows_per_call" in seq) == (source != "fixed")
    d = load_diagnoser(out / "checkpoints" / "best.pt")
    assert d.sequence and d.sample_hz == 20.0


def test_a_gru_learns_from_windows(gru_run):
    result, _ = gru_run
    hist = [h["val_loss"] for h in torch.load(Path(result["output_dir"]) / "checkpoints" / "last.pt",
                                              weights_only=True)["trainer"]["history"]]
    assert min(hist[1:]) < hist[0]  # it learns (the validation loss falls)
    assert result["test"]["accuracy"] > 0.2  # chance is 1/7


def test_sequence_resume_equals_uninterrupted(tmp_path):
    for source in (["data.batch_size=64"], ["data.source=on_the_fly", "data.batch_size=16", "data.batches_per_epoch=2"]):
        ov = GRU + RANDOM + source + ["trainer.patience=100"]
        full, _ = train(tmp_path, ov + ["trainer.max_epochs=4"], "full")
        _, half = train(tmp_path, ov + ["trainer.max_epochs=2"], "half")
        resume = [f"resume={half / 'checkpoints' / 'last.pt'}", "trainer.max_epochs=4"]
        resumed = jobs.train(compose_config("train", resume), tmp_path / "resumed", resume)
        assert resumed["epochs_run"] == 4 and resumed["test"]["cross_entropy"] == full["test"]["cross_entropy"]
        a = torch.load(tmp_path / "full" / "checkpoints" / "last.pt", weights_only=True)["model"]["state"]
        b = torch.load(tmp_path / "resumed" / "checkpoints" / "last.pt", weights_only=True)["model"]["state"]
        assert all(torch.equal(a[k], b[k]) for k in a)
        for d in ("full", "half", "resumed"):
            import shutil

            shutil.rmtree(tmp_path / d)


def test_warmup_leaves_the_first_samples_of_each_window_out_of_the_loss():
    task = get_task("fault_class")
    out = torch.randn(3, 5, 7)
    y = torch.randint(0, 7, (3, 5))
    o, t = flatten_time(out, y, 2)
    assert o.shape == (9, 7) and torch.equal(t, y[:, 2:].reshape(-1))
    model = torch.nn.Linear(4, 7)
    X = torch.randn(2, 6, 4)
    tr = Trainer(model, torch.optim.SGD(model.parameters(), lr=0.0), [(torch.randn(3, 5, 4), y)], X,
                 torch.randint(0, 7, (2, 6)), 1, 1, task=task, sequence=True, warmup=2,
                 val_mask=torch.ones(2, 6, dtype=torch.bool))
    Xb = torch.randn(3, 5, 4)
    expect = task.loss(model(Xb)[:, 2:].reshape(-1, 7), y[:, 2:].reshape(-1))
    assert torch.allclose(tr.loss_fn(model(Xb), y), expect)


# ---- the checkpoint: diagnose, evaluate -----------------------------------------------------------
def _log(d, trajectory_seed=7, hz=20.0):
    cfg = compose_config("train", ["trajectory=random", f"trajectory.seed={trajectory_seed}", f"freq={hz}"])
    sc = build_scenario(cfg)
    return sc.plant().along(sc.trajectory, hz, torch.tensor([[False, False, True, False, False, False]]))


def test_diagnose_runs_causally_over_the_whole_log_at_its_rate(gru_run):
    _, out = gru_run
    d = load_diagnoser(out / "checkpoints" / "best.pt")
    assert d.sequence and d.task_name == "fault_class" and d.answers == ("posteriors",) and not d.returns_posteriors
    s = _log(d)
    r = d.diagnose(s.q_cmd_rad, s.pose, s.t_s)
    assert set(r) == {"posteriors"} and r["posteriors"].shape == (len(s), 7) and r["posteriors"].dtype == torch.float64
    assert torch.allclose(r["posteriors"].sum(1), torch.ones(len(s), dtype=torch.float64))
    k = 40
    head = d.diagnose(s.q_cmd_rad[:k], s.pose[:k], s.t_s[:k])["posteriors"]
    assert torch.allclose(head, r["posteriors"][:k], atol=1e-6)  # causal: sample k sees nothing after k
    assert torch.allclose(d.diagnose(s.q_cmd_rad, s.pose)["posteriors"], r["posteriors"])  # no t_s: the trained rate
    with pytest.raises(ValueError, match=r"^t_s is sampled at 9.9\d+ Hz but .* trained at 20 Hz") as err:
        d.diagnose(s.q_cmd_rad, s.pose, s.t_s * 2)
    assert "\n" not in str(err.value)
    backwards = s.t_s.clone()
    backwards[5] = backwards[3]
    with pytest.raises(ValueError, match=r"t_s\[5\] .* does not come after"):
        d.diagnose(s.q_cmd_rad, s.pose, backwards)


@pytest.mark.parametrize("hz", [125, 500])
def test_sequence_models_train_and_diagnose_at_125_and_500_hz(tmp_path, hz):
    _, out = train(tmp_path, TCN + [f"freq={hz}", "data.window=10", "data.n_motions=10", "trainer.max_epochs=1",
                                    "trajectory.duration_s=2.0", "data.batch_size=256"])
    d = load_diagnoser(out / "checkpoints" / "best.pt")
    assert d.sample_hz == hz
    s = _log(d, hz=float(hz))
    assert d.diagnose(s.q_cmd_rad, s.pose, s.t_s)["posteriors"].shape == (len(s), 7)
    other = 500.0 if hz == 125 else 125.0
    with pytest.raises(ValueError, match=f"trained at {hz} Hz"):
        d.diagnose(s.q_cmd_rad, s.pose, s.t_s * hz / other)


def test_evaluate_a_sequence_checkpoint(gru_run, tmp_path):
    result, out = gru_run
    ckpt = out / "checkpoints" / "best.pt"
    ov = [f"checkpoint={ckpt}", "split=test", "figures=false"]
    r = jobs.evaluate(compose_config("evaluate", ov), tmp_path / "t", ov)
    assert r["sequence"] and r["task"] == "fault_class" and r["n_motions"] == 1
    assert r["metrics"]["n_samples"] == result["n_test"]  # every sample of its own test motions, run whole
    assert r["metrics"]["accuracy"] == pytest.approx(result["test"]["accuracy"], abs=1e-9)
    ov = [f"checkpoint={ckpt}", "test_set=heldout_random", "test_motions=2"]
    r = jobs.evaluate(compose_config("evaluate", ov), tmp_path / "h", ov)
    assert r["n_motions"] == 2 and set(r["per_class_recall"]) == set(result["class_names"])
    assert (tmp_path / "h" / "figures" / "confusion_matrix.png").is_file()
    for bad, message in ((["window=5"], "window=5 is not allowed for .*: a sequence model \\(gru\\)"),
                         (["freq=40"], "t_s is sampled at 40 Hz but .* trained at 20 Hz")):
        ov = [f"checkpoint={ckpt}"] + bad
        with pytest.raises(ValueError, match=message) as err:
            jobs.evaluate(compose_config("evaluate", ov), tmp_path / "x", ov)
        assert "\n" not in str(err.value)


# ---- refusals ---------------------------------------------------------------------------------
@pytest.mark.parametrize("args, message", [
    (["data.window=20"], "data.window=20 is not allowed with model=bpnn: a per-sample model takes no windows"),
    (["model=mlp", "data.onset_prob=0.5"], "data.onset_prob=0.5 is not allowed with model=mlp"),
    (["model=gru"], "model=gru is a sequence model: it trains on causal windows .* give data.window=T"),
    (["model=tcn", "data.window=10", "data.warmup=10"], "data.warmup=10 is not allowed: must be < data.window=10"),
    (["model=gru", "data.window=60"], "data.window=60 is not allowed with data.n_motions=20 time blocks"),
    (["model=gru", "data.window=10", "data.n_motions=2"], "data.n_motions=2 time blocks leave the validation split"),
    (["model=gru", "data.window=10", "trajectory=random", "data.n_motions=4"],
     "data.n_motions=4 random motions leave the test split none"),
    (["model=gru", "data.window=10", "data.source=on_the_fly", "data.windows_per_call=3"],
     "data.windows_per_call=3 is not allowed: must divide data.batch_size=256"),
    (["model=gru", "data.window=10", "data.source=on_the_fly", "data.batch_size=null"],
     "data.batch_size=null is not allowed with data.source=on_the_fly for model=gru"),
    (["model=gru", "data.window=0"], "data.window=0 is not allowed: must be null"),
    (["model=gru", "data.window=10", "data.onset_prob=1.5"], "data.onset_prob=1.5 is not allowed"),
])
def test_model_data_mismatch_is_one_line_before_any_work(args, message):
    with pytest.raises(ValueError, match=message) as err:
        check_overrides(args, "train", validate)
    assert "\n" not in str(err.value)


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_cli_refusal_exits_2_before_any_work(tmp_path):
    r = subprocess.run([sys.executable, "-m", "ur10fd.train", "model=gru"], cwd=tmp_path, capture_output=True,
                       text=True, env=dict(os.environ, PYTHONPATH=str(REPO)), timeout=120)
    assert r.returncode == 2 and r.stderr.strip().startswith("ur10fd.train: error: model=gru is a sequence model")
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "outputs").exists()


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_export_writes_a_sequence_checkpoint_and_the_monitor_refuses_one_off_its_rate(gru_run, tmp_path):
    """export writes a GRU (its files over (batch, time, F), checked against the checkpoint on
    windows of another length than the traced example's); the monitor runs a sequence model at
    its training rate (20 Hz here) and refuses the default 200 Hz scenario in one line."""
    ckpt = gru_run[1] / "checkpoints" / "best.pt"
    r = subprocess.run([sys.executable, "-m", "ur10fd.export", f"checkpoint='{ckpt}'",
                        f"hydra.run.dir={tmp_path / 'export'}"], cwd=tmp_path, capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(REPO)), timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    info = json.loads((tmp_path / "export" / "export.json").read_text())
    assert info["sequence"] and set(info["sha256"]) == {"torchscript", "onnx"}
    assert max(v for k, v in info["check"].items() if k.endswith("_logits")) <= info["check"]["tolerance"]
    for entry, extra, words in (("monitor", ["onset_s=1.0"], "20"),):
        r = subprocess.run([sys.executable, "-m", f"ur10fd.{entry}", f"checkpoint='{ckpt}'", *extra,
                            f"hydra.run.dir={tmp_path / entry}"], cwd=tmp_path, capture_output=True, text=True,
                           env=dict(os.environ, PYTHONPATH=str(REPO)), timeout=120)
        assert r.returncode == 2, r.stderr[-2000:]
        last = r.stderr.strip().splitlines()[-1]
        assert last.startswith(f"ur10fd.{entry}: error: ") and words in last, last
