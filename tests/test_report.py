"""The report command on a tiny synthetic sweep directory."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ur10fd.jobs.report import main, write_report
from ur10fd.resources import paper_tables

PAPER = paper_tables()


def scores(acc, ce=0.7):
    return {"accuracy": acc, "precision": acc, "recall": acc, "auroc": 0.99, "cross_entropy": ce,
            "cross_entropy_per_element": ce / 7, "n_samples": 100}


def train_run(root, tag, fault, freq, seed, acc, wall=3.0):
    d = root / "table_v" / tag / f"fault_deg={fault},freq={freq},seed={seed}"
    d.mkdir(parents=True)
    (d / "metrics.json").write_text(json.dumps({
        "status": "completed", "test": scores(acc), "val": scores(acc), "epochs_run": 10, "wall_time_s": wall,
        "n_train": 700, "n_val": 150, "n_test": 150,
        "config": {"tag": tag, "freq": freq, "fault_deg": fault, "seed": seed,
                   "disturbance": {"amplitude_deg": 0.0, "freq_hz": 1.0}}}))
    return d


def eval_run(root, name, ckpt, kind, A, f, acc, trained_on):
    d = root / "table_vi" / name
    d.mkdir(parents=True)
    (d / "metrics.json").write_text(json.dumps({
        "status": "completed", "checkpoint": str(ckpt), "checkpoint_kind": kind, "split": "all",
        "scenario": {"freq": 200, "fault_deg": 0.5, "amplitude_deg": A, "disturbance_hz": f},
        "metrics": scores(acc), "trained_on": trained_on}))


@pytest.fixture
def sweep(tmp_path):
    root = tmp_path / "runs"
    train_run(root, "seed", 0.5, 200, 0, 0.89)
    train_run(root, "seed", 0.5, 200, 1, 0.91)
    train_run(root, "adam", 0.5, 200, 0, 0.995)
    train_run(root, "adam", 0.1, 50, 0, 0.97, wall=5.0)
    train_run(root, "seed_trainscg", 0.1, 50, 0, 0.85)
    failed = root / "table_v" / "seed" / "broken"
    failed.mkdir(parents=True)
    (failed / "error.json").write_text(json.dumps({"status": "failed", "error": "boom"}))
    on = {"freq": 200, "fault_deg": 0.5, "disturbance": {"amplitude_deg": 0.0}, "seed": 0, "tag": "seed"}
    ck = root / "table_v" / "seed" / "fault_deg=0.5,freq=200,seed=0" / "checkpoints" / "best.pt"
    for f in (1, 3, 10):  # a baseline evaluated at several f is one scenario
        eval_run(root, f"base{f}", ck, "checkpoint", 0.0, f, 0.90, on)
    eval_run(root, "a03", ck, "checkpoint", 0.3, 3, 0.70, on)
    eval_run(root, "x03", "exported.json", "exported", 0.3, 3, 0.7721, None)
    return root


def test_report_tables(sweep, tmp_path):
    out = tmp_path / "exp"
    written = write_report(sweep, out, PAPER)
    assert {p.name for p in written} >= {"table_v.md", "table_vi.md", "tradeoff.md", "variants.md"}
    v = (out / "table_v.md").read_text()
    assert "| fault (deg) | rate (Hz) | paper | seed (n) | adam (n) |" in v
    assert "| 0.5 | 200 | 97.48 | 90.00 ± 1.41 (2) | 99.50 (1) |" in v  # paper, mean ± sd over seeds
    assert "| 0.1 | 50 | 58.02 | – | 97.00 (1) |" in v
    assert "seed_trainscg" not in v
    assert "| 0.1 | 50 | 58.02 | 85.00 (1) |" in (out / "variants.md").read_text()
    vi = (out / "table_vi.md").read_text()
    assert "| f (Hz) | A (deg) | paper | seed (n) | exported (n) |" in vi
    assert "| – | 0 | 97.96 | 90.00 (1) | – |" in vi  # baseline counted once per checkpoint
    assert "| 3 | 0.3 | 71.81 | 70.00 (1) | 77.21 (1) |" in vi
    c = (out / "closeness.md").read_text()
    assert "| paper | 58.02 |" in c
    # per fault size: seed at 0.5 deg / 200 Hz is 90.00 against 97.48 -> 7.48; adam 99.50 -> 2.02 and 38.98
    assert "| seed | – | 7.48 | – | 7.48 | 1 |" in c
    assert "| adam | – | 2.02 | 38.98 | 20.50 | 2 |" in c
    # one run: its median and interval are its value; neither holds the paper's, so ranked by gap
    assert c.index("| seed_trainscg | 85.00 [85.00, 85.00] | 0 of 1 | 26.98 | 1 |") < c.index(
        "| adam | 97.00 [97.00, 97.00] | 0 of 1 | 38.98 | 1 |")
    t = (out / "tradeoff.md").read_text()
    assert "| adam | 50 | 1000 | 0.1 | 5.0 | 97.00 | 10 |" in t


def test_report_copies_the_figures_from_any_working_directory(sweep, tmp_path, monkeypatch):
    run_dir = sweep / "table_v" / "seed" / "fault_deg=0.5,freq=200,seed=0"
    for d in (run_dir, sweep / "table_vi" / "a03"):
        (d / "figures").mkdir(parents=True)
        for name in ("confusion_matrix", "roc"):
            (d / "figures" / f"{name}.png").write_bytes(f"{d.name} {name}".encode())
    # the evaluation recorded its checkpoint relative to the repository, as reproduce.sh does
    m = json.loads((sweep / "table_vi" / "a03" / "metrics.json").read_text())
    m["checkpoint"] = "experiments/runs/table_v/seed/fault_deg=0.5,freq=200,seed=0/checkpoints/best.pt"
    (sweep / "table_vi" / "a03" / "metrics.json").write_text(json.dumps(m))
    monkeypatch.chdir(tmp_path)
    write_report(sweep, tmp_path / "exp", PAPER)
    figs = tmp_path / "exp" / "figures"
    assert (figs / "fig4_200hz_0p5deg_roc.png").read_bytes() == b"fault_deg=0.5,freq=200,seed=0 roc"
    assert (figs / "fig6_f3hz_a0p3_confusion_matrix.png").read_bytes() == b"a03 confusion_matrix"
    assert not (figs / "fig5_f3hz_a0p1_roc.png").exists()  # no A = 0.1 evaluation in this sweep


def test_report_cli_errors(tmp_path):
    assert main([str(tmp_path / "none")]) == 2
    (tmp_path / "empty").mkdir()
    r = subprocess.run([sys.executable, "-m", "ur10fd.report", str(tmp_path / "empty")], capture_output=True, text=True,
                       cwd=Path(__file__).resolve().parent.parent)
    assert r.returncode == 2 and r.stderr.startswith("ur10fd.report: error: no completed metrics.json")


def test_quantiles_and_interval():
    from ur10fd.jobs.report import interval, quantile

    v = [float(x) for x in range(21)]  # 0..20: type-7 quantiles are exact multiples
    assert quantile(v, 0.5) == 10 and quantile(v, 0.025) == 0.5 and quantile(v, 0.975) == 19.5
    assert interval([3.0, 1.0, 2.0]) == (2.0, 1.05, 2.95)
    assert quantile([], 0.5) != quantile([], 0.5)  # nan


def test_closeness_ranks_by_whether_the_paper_is_inside_the_interval(tmp_path):
    """21 seeds of a wide protocol holding the paper's 0.1 deg / 200 Hz value (67.33) rank above a
    tight protocol whose median is nearer but whose interval misses it; the cells show the median
    and the 95 % interval from 10 seeds on."""
    for seed in range(21):
        train_run(tmp_path, "wide", 0.1, 200, seed, 0.40 + 0.03 * seed)  # 40 % .. 100 % by 3: median 70
        train_run(tmp_path, "tight", 0.1, 200, seed, 0.675 + 0.0001 * seed)  # 67.50 .. 67.70
    write_report(tmp_path, tmp_path / "out", PAPER)
    c = (tmp_path / "out" / "closeness.md").read_text()
    wide = next(line for line in c.splitlines() if line.startswith("| wide |"))
    tight = next(line for line in c.splitlines() if line.startswith("| tight |"))
    assert "| 1 of 1 |" in wide and "| 0 of 1 |" in tight
    assert c.index("| wide |") < c.index("| tight |")
    assert "70.00 [41.50, 98.50]" in wide  # 2.5 %: halfway from 40 to 43; 97.5 %: from 97 to 100
    t5 = (tmp_path / "out" / "table_v.md").read_text()
    assert "70.00 [41.50, 98.50] (21)" in t5
