"""SIGTERM / SIGINT / SIGKILL sent to a running ``python -m ur10fd.train``: a stop at an epoch
boundary with one line, ``error.json``, exit status 128 + signal and a ``last.pt`` from which
``resume=`` ends bit-identical to an uninterrupted run; before the first epoch, a clean stop with
nothing to resume; after a kill -9, only whole files and a resumable ``last.pt``."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from ur10fd import jobs
from ur10fd.config.schema import register_schema
from ur10fd.io import checkpoint
from ur10fd.resources import conf_dir

REPO = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=str(REPO))
COMMON = ["freq=50", "trainer.patience=100000", "trainer.checkpoint_every=1", "trainer.figures=false",
          "trainer.tensorboard=false", "trainer.progress=log", "trainer.log_every=1"]
LONG = COMMON + ["trainer.max_epochs=3000"]  # minutes of work: it is always stopped long before the end

register_schema()


def make_cfg(overrides):
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return compose("train", overrides=list(overrides))


def start(run_dir: Path, args=LONG) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "ur10fd.train", *args, f"hydra.run.dir={run_dir}"],
                            cwd=run_dir.parent, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(path: Path, proc: subprocess.Popen, timeout: float = 180.0) -> None:
    t0 = time.monotonic()
    while not path.exists():
        if proc.poll() is not None:
            raise AssertionError(f"the run ended before {path} appeared: {proc.communicate()[1][-2000:]}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            raise AssertionError(f"{path} did not appear in {timeout} s")
        time.sleep(0.005)


def states_equal(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), pytest.param(signal.SIGINT, 130, marks=pytest.mark.slow)], ids=["SIGTERM", "SIGINT"])
def test_a_signal_stops_at_an_epoch_boundary_and_the_resume_is_bit_exact(tmp_path, sig, status):
    run = tmp_path / "run"
    proc = start(run)
    wait_for(run / "checkpoints" / "last.pt", proc)  # epoch 1 is done: training is under way
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err[-2000:]
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    name = sig.name
    m = re.fullmatch(rf"ur10fd\.train: interrupted by {name} at epoch (\d+); resume with resume=(\S+)", lines[0])
    assert m, lines[0]
    n, last = int(m.group(1)), Path(m.group(2))
    assert last == run / "checkpoints" / "last.pt" and 1 <= n < 3000
    record = json.loads((run / "error.json").read_text())
    assert record["status"] == "interrupted" and record["signal"] == name and record["epoch"] == n
    ck = checkpoint.load(last)
    assert ck["epoch"] == n and ck["trainer"]["epoch"] == n
    assert not (run / "metrics.json").exists() and not (run / "checkpoints" / "best.pt").exists()
    assert not list(run.rglob("*.tmp"))
    # resumed to n + 3 epochs vs one uninterrupted run of n + 3 epochs: the same numbers, bit for bit
    total = n + 3
    resume = [f"resume={last}", f"trainer.max_epochs={total}"]
    resumed = jobs.train(make_cfg(resume), tmp_path / "resumed", resume)
    whole = jobs.train(make_cfg(COMMON + [f"trainer.max_epochs={total}"]), tmp_path / "whole")
    assert resumed["epochs_run"] == whole["epochs_run"] == total
    for k in ("accuracy", "cross_entropy", "auroc"):
        assert resumed["test"][k] == whole["test"][k], k
    on_disk = json.loads((tmp_path / "resumed" / "metrics.json").read_text())
    assert on_disk["test"]["accuracy"] == whole["test"]["accuracy"]
    for which in ("last.pt", "best.pt"):
        a = torch.load(tmp_path / "resumed" / "checkpoints" / which, weights_only=True)
        b = torch.load(tmp_path / "whole" / "checkpoints" / which, weights_only=True)
        assert states_equal(a["model"]["state"], b["model"]["state"]), which
    a = torch.load(tmp_path / "resumed" / "checkpoints" / "last.pt", weights_only=True)
    b = torch.load(tmp_path / "whole" / "checkpoints" / "last.pt", weights_only=True)
    assert [h["val_loss"] for h in a["trainer"]["history"]] == [h["val_loss"] for h in b["trainer"]["history"]]


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_a_signal_before_the_first_epoch_stops_cleanly(tmp_path):
    run = tmp_path / "run"
    proc = start(run)
    wait_for(run / ".ur10fd.lock", proc)  # the job has its folder: handlers are in place, no epoch ran yet
    proc.send_signal(signal.SIGSTOP)  # hold it there, so the signal surely lands before the first epoch
    proc.send_signal(signal.SIGTERM)
    proc.send_signal(signal.SIGCONT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err[-2000:]
    assert err.strip() == "ur10fd.train: interrupted by SIGTERM before the first epoch; nothing to resume"
    record = json.loads((run / "error.json").read_text())
    assert record["status"] == "interrupted" and record["signal"] == "SIGTERM" and record["epoch"] is None
    assert "epoch 1/" not in out
    leftovers = {p.relative_to(run).parts[0] for p in run.rglob("*") if p.is_file()}
    assert leftovers <= {".hydra", ".ur10fd.lock", "train.log", "error.json"}, leftovers


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_kill_9_leaves_whole_files_and_a_last_pt_that_resumes(tmp_path):
    run = tmp_path / "run"
    proc = start(run)
    wait_for(run / "checkpoints" / "last.pt", proc)
    time.sleep(0.3)  # a few more epochs, a checkpoint write every epoch
    proc.kill()
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    # every file is whole; only an atomic write's hidden temporary file may be left over
    for p in run.rglob("*"):
        if p.is_file() and not p.name.endswith(".tmp"):
            if p.suffix in (".json", ".yaml"):
                assert p.read_text().strip(), p
            if p.suffix == ".json":
                json.loads(p.read_text())
    assert not (run / "metrics.json").exists()
    killed_at = checkpoint.load(run / "checkpoints" / "last.pt")["epoch"]  # loads, its digest checks
    assert killed_at >= 1
    # resume in the same folder: overwrite=true moves the killed run aside (its stale temporary
    # files removed), the resume reads its last.pt from there and completes the run in the folder
    r = subprocess.run([sys.executable, "-m", "ur10fd.train", f"resume={run / 'checkpoints' / 'last.pt'}",
                        f"trainer.max_epochs={killed_at + 2}", "overwrite=true", f"hydra.run.dir={run}"],
                       cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    prev = list(tmp_path.glob("run.prev-*"))
    assert len(prev) == 1
    assert checkpoint.load(prev[0] / "checkpoints" / "last.pt")["epoch"] == killed_at
    m = json.loads((run / "metrics.json").read_text())
    assert m["status"] == "completed" and m["epochs_run"] == killed_at + 2
    assert Path(m["config"]["resume"]) == prev[0] / "checkpoints" / "last.pt"
    assert not list(run.rglob("*.tmp")) and not list(prev[0].rglob("*.tmp"))
    assert checkpoint.load(run / "checkpoints" / "last.pt")["epoch"] == killed_at + 2


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143),
                                         pytest.param(signal.SIGINT, 130, marks=pytest.mark.slow)])
def test_a_signal_between_the_preflight_and_the_job_is_one_line(tmp_path, sig, status):
    """Issue 23: a signal after the preflight, while Hydra starts (before any job or launcher takes
    the signals), ends in one line and 128 + the signal, not a silent kill or a traceback. The
    process sends it to itself right after the preflight, where Hydra's start-up would be."""
    code = ("import os, signal, sys, time\n"
            "from ur10fd.config.schema import validate\n"
            "from ur10fd.jobs.entry import preflight\n"
            "preflight('ur10fd.train', ['-m', 'seed=0,1', 'freq=50'], 'train', validate)\n"
            f"os.kill(os.getpid(), {int(sig)})\n"
            "time.sleep(30)\n"
            "print('not stopped')\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=60)
    assert r.returncode == status, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert lines == [f"ur10fd.train: interrupted by {signal.Signals(sig).name} outside a running job (at start-up, "
                     "or after the last job ended): no job's files were being written"], r.stderr
    assert "not stopped" not in r.stdout and not list(tmp_path.iterdir())
