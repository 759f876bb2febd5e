"""experiments/temporal.md and multifault.md generated from saved evaluation runs (as
experiments/temporal.sh and multifault.sh make them, on a small scale): every number in the tables
comes from a metrics.json, and `python -m ur10fd.report --only temporal|multifault` writes them."""

import json

import pytest

from ur10fd import jobs
from ur10fd.config.compose import compose_config
from ur10fd.jobs.report import load_runs, main as report_main
from ur10fd.jobs.temporal_report import label, multifault_md, temporal_md

#: make test-all (CI): the fixture trains two models and runs 12 evaluations (about 10 s)
pytestmark = pytest.mark.slow

QUIET = ["trainer.progress=none", "trainer.figures=false", "trainer.tensorboard=false"]
NOISY = ["measurement=noisy", "measurement.position_mm=0.5", "measurement.orientation_deg=0.05"]
SET = ["test_set=heldout_random", "test_motions=1", "freq=20", "figures=false"]
FIXED = ["fault=range", "fault.size_deg=[0.1,0.1]", "fault.per=motion"]


def run_eval(overrides, out):
    return jobs.evaluate(compose_config("evaluate", overrides), out, overrides)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("temporal")
    seq = QUIET + ["tag=workspace_seq", "trajectory=random", "trajectory.n_waypoints=3", "freq=20", "data.n_motions=6",
                   "data.window=16", "features=evidence", "scaler=zscore", "model=gru", "model.hidden_size=8",
                   "trainer.max_epochs=2", *FIXED, *NOISY]
    multi = QUIET + ["tag=workspace_multi", "features=joint_ls", "scaler=zscore", "model=mlp", "model.hidden=[16]",
                     "task=fault_heads", "fault=multi", "fault.size_deg=[0.5,1.0]", "freq=20", "trainer.max_epochs=3"]
    jobs.train(compose_config("train", seq), root / "train" / "seq", seq)
    jobs.train(compose_config("train", multi), root / "train" / "multi", multi)
    seq_ckpt = str(root / "train" / "seq" / "checkpoints" / "best.pt")
    multi_ckpt = str(root / "train" / "multi" / "checkpoints" / "best.pt")
    grid = {"seq": [f"checkpoint={seq_ckpt}", *SET, *FIXED, *NOISY],
            "seq_onset": [f"checkpoint={seq_ckpt}", *SET, *FIXED, *NOISY, "onset_s=3"],
            "bayes_onset": ["checkpoint=bayes", *SET, *FIXED, *NOISY, "onset_s=3", "window=10"]}
    for w in (1, 2, 5, 10):
        grid[f"bayes_w{w}"] = ["checkpoint=bayes", *SET, *FIXED, *NOISY, f"window={w}"]
    every = ["fault=multi", "fault.per=motion", "fault.n_faulty_probs=[0.25,0.25,0.25,0.25]", "fault.size_deg=[0.5,0.5]"]
    one = ["fault=multi", "fault.per=motion", "fault.n_faulty_probs=[0,1]"]
    grid |= {"multi_exact": [f"checkpoint={multi_ckpt}", *SET, *every],
             "ls_exact": ["checkpoint=ls", *SET, *every, "baseline.joints=all", "baseline.gauss_newton_iters=2",
                          "baseline.task=fault_heads"],
             "multi_off01": [f"checkpoint={multi_ckpt}", *SET, *one, "fault.size_deg=[0.1,0.1]"],
             "multi_off1": [f"checkpoint={multi_ckpt}", *SET, *one, "fault.size_deg=[1.0,1.0]"],
             "ls_off1": ["checkpoint=ls", *SET, *one, "fault.size_deg=[1.0,1.0]", "baseline.joints=all",
                         "baseline.task=fault_size"]}
    out = {k: run_eval(ov, root / "eval" / k) for k, ov in grid.items()}
    return root, out


def test_temporal_md_quotes_the_runs(runs):
    root, r = runs
    train, evals = load_runs(root)
    md = temporal_md([e for e in evals if e.get("test_set")], train)
    assert label(r["seq"]) == "workspace_seq" and label(r["bayes_w5"]) == "bayes"
    seq = r["seq"]["by_time"]
    # the k >= 10 row: the model's accuracy from the 10th sample on, beside bayes of the last 10 samples
    goal = next(line for line in md.splitlines() if line.startswith("| 0.1 | 0.5 mm / 0.05 deg | 1 |"))
    cells = [c.strip() for c in goal.strip("|").split("|")]
    assert cells[3] == f"{100 * seq['accuracy_from_k']:.2f}" and cells[4] == f"{100 * r['bayes_w10']['metrics']['accuracy']:.2f}"
    # by k: the model at its k-th sample beside bayes with a window of k, on the same rows
    for k in (1, 2, 5, 10):
        row = next(line for line in md.splitlines() if line.startswith(f"| {k} | {1000 * k / 20:.0f} |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[2] == f"{100 * seq['accuracy_at'][str(k)]:.2f}"
        assert cells[3] == f"{100 * r[f'bayes_w{k}']['by_time']['accuracy_at'][str(k)]:.2f}"
    det = r["seq_onset"]["by_time"]["detection"]
    onset_row = next(line for line in md.splitlines() if line.startswith("| workspace_seq | 1 | 0.1 |"))
    assert f"| {det['n_faulty_runs']} |" in onset_row and "| bayes | 10 |" in md
    assert "## Training run" in md and "experiment=workspace_seq" in md


def test_multifault_md_quotes_the_runs(runs):
    root, r = runs
    train, evals = load_runs(root)
    md = multifault_md([e for e in evals if e.get("test_set")], train)
    by = r["multi_exact"]["metrics"]["multilabel"]["exact_match_by_n_faulty"]
    row = next(line for line in md.splitlines() if line.startswith("| workspace_multi | "))
    assert row.split("|")[2].strip() == "1" and row.split("|")[3].strip() == f"{100 * by['0']:.2f}"
    assert label(r["ls_exact"]) == "ls (all joints, GN 2)" and "| ls (all joints, GN 2) |" in md
    off = next(line for line in md.splitlines() if line.startswith("| workspace_multi |") and "(" in line)
    assert f"{r['multi_off1']['metrics']['size']['mae_faulty_deg']:.4g}" in off
    assert f"{r['ls_off1']['metrics']['mae_faulty_deg']:.4g}" in md and "| ls (all joints, linear) |" in md


def test_the_report_command_writes_each_table(runs, tmp_path):
    root, _ = runs
    for only in ("temporal", "multifault"):
        assert report_main([str(root), "--out", str(tmp_path), "--only", only]) == 0
        assert (tmp_path / f"{only}.md").read_text().startswith("# ")
    empty = tmp_path / "empty"
    (empty / "x").mkdir(parents=True)
    (empty / "x" / "metrics.json").write_text(json.dumps({"status": "completed", "config": {"tag": "t", "seed": 0}}))
    assert report_main([str(empty), "--out", str(tmp_path / "o"), "--only", "temporal"]) == 2
