"""The benchmark runs and writes sane JSON (a smoke test on tiny sizes, not a measurement), and a
2-job sweep runs through the submitit launcher and the sweep summary."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from ur10fd import bench
from ur10fd.sim.kinematics import dh_fk

REPO = Path(__file__).resolve().parent.parent


def test_numpy_dh_reference_equals_closed_form():
    q = (torch.rand(50, 6, dtype=torch.float64) * 2 - 1) * math.pi
    for dt, tol in ((np.float64, 1e-12), (np.float32, 1e-5)):
        T = bench.numpy_dh_fk(q.numpy().astype(dt))
        assert T.dtype == dt and T.shape == (50, 4, 4)
        assert np.abs(T.astype(np.float64) - dh_fk(q).numpy()).max() < tol


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_bench_quick_runs_and_writes_sane_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert bench.main(["--quick", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "fk / numpy" in printed and str(out) in printed
    res = json.loads(out.read_text())
    assert res["quick"] is True and res["machine"]["torch_threads"] == 1
    assert {r["dtype"] for r in res["fk"]} == {"float32", "float64"} and {r["batch"] for r in res["fk"]} == {1, 1000}
    for r in res["fk"]:
        assert r["fk_poses_per_s"] > 0 and r["numpy_dh_poses_per_s"] > 0 and r["ratio_fk_over_numpy"] > 0
        assert r["max_abs_err_vs_closed_form"]["fk"] < (1e-12 if r["dtype"] == "float64" else 1e-5)
    assert 0 < res["generation"]["share_of_step"] < 1 and res["generation"]["samples_per_s"] > 0
    assert res["trainer"]["ratio_trainer_over_bare"] > 0
    o = res["online"]
    assert 0 < o["p50_us"] <= o["p99_us"] and 0 < o["diagnosis_p50_us"] <= o["diagnosis_p99_us"]
    assert res["memory"]["peak_rss_mb"] > 10 and res["memory"]["epochs"] == 2
    g, w = res["generation_workspace"], res["online_workspace"]
    assert 0 < g["share_of_step"] < 1 and g["features"] == "residual_polar"
    assert w["fast_path"] is True and 0 < w["p50_us"] <= w["p99_us"]
    sq = res["online_seq"]
    assert sq["model"] == "workspace_seq" and sq["fast_path"] is True and 0 < sq["p50_us"] <= sq["p99_us"]
    assert [(r["mode"], r["K"]) for r in res["batched"]] == [("eager", 1), ("eager", 8)]  # quick: no compile, no K = 32
    assert all(r["ratio_vs_plain_jobs"] > 0 for r in res["batched"])
    # quick sizes stop at batch 1000, below the FK target's batch >= 10 000, and at K = 8
    assert set(res["targets"]) == set(bench.TARGETS) - {"fk_ratio_min_batch_ge_10k", "batched_k32_over_plain_jobs",
                                                        "batched_k32_fast_tanh_over_plain_jobs"}
    sw = res["sweep"]  # the quick sweep: 2 jobs of 3 epochs by each launcher
    assert sw["basic"]["jobs"] == sw["batched"]["jobs"] == 2 and sw["batched_over_basic"] > 0
    for t in res["targets"].values():
        assert t["met"] in (True, False, None) and math.isfinite(t["value"])


def test_bench_rejects_unknown_section(tmp_path):
    with pytest.raises(SystemExit):
        bench.main(["--sections", "fk,nope", "--out", str(tmp_path / "b.json")])


@pytest.mark.slow
def test_two_job_sweep_with_submitit_local(tmp_path):
    try:  # a missing launcher fails loudly: a sweep test that silently skips proves nothing
        import hydra_plugins.hydra_submitit_launcher  # noqa: F401
    except ImportError:
        pytest.fail("hydra-submitit-launcher is not installed: pip install -e '.[cluster]'")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p))
    r = subprocess.run([sys.executable, "-m", "ur10fd.train", "-m", "hydra/launcher=submitit_local", "experiment=quick",
                        "freq=50,200", "trainer.tensorboard=false"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    summaries = list((tmp_path / "multirun" / "train").glob("*/*/summary.md"))
    assert len(summaries) == 1, r.stdout + r.stderr
    sweep = summaries[0].parent
    jobs = sorted(p.parent for p in sweep.glob("*/metrics.json"))
    assert len(jobs) == 2
    for job in jobs:
        m = json.loads((job / "metrics.json").read_text())
        assert m["status"] == "completed" and m["epochs_run"] == 5
    text = summaries[0].read_text()
    assert text.count("| completed |") == 2 and "freq=50" in text and "freq=200" in text
    assert list(sweep.glob(".submitit/*")), "submitit wrote no job folders"
