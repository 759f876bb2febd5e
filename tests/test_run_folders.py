"""Run folders never collide and are never reused silently: unique default folders, a rerun into a
folder with an earlier run refused in one line (or, with overwrite=true, the earlier run moved
aside whole), evaluate never writing into a training run's folder, stale temporary files removed,
the same rules for a sweep's folder. The real entry points: in subprocesses where processes
matter (two jobs at once), else in this process
(:func:`entry_points.main_in_process`: the same ``main``, its imports paid once)."""

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from entry_points import main_in_process

REPO = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=str(REPO))
TINY = ["freq=50", "trainer.max_epochs=3", "trainer.figures=false", "trainer.tensorboard=false",
        "trainer.progress=log", "trainer.log_every=1"]
LOCKS = (".ur10fd.lock", ".ur10fd-sweep.lock")  # held by a running job; they stay in the folder


def cli(entry, args, cwd, timeout=240):
    return subprocess.run([sys.executable, "-m", f"ur10fd.{entry}", *args], cwd=cwd, env=ENV, capture_output=True,
                          text=True, timeout=timeout)


def snapshot(folder: Path) -> dict:
    """Every file below ``folder`` (the lock files aside) -> its SHA-256."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name not in LOCKS}


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    return lines[0]


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    """A complete tiny training run in a folder of its own (copied by each test)."""
    base = tmp_path_factory.mktemp("first")
    code, _, err = main_in_process("ur10fd.train", TINY + [f"hydra.run.dir={base / 'run'}"])
    assert code == 0, err[-2000:]
    return base / "run"


@pytest.fixture
def run_copy(first_run, tmp_path):
    dst = tmp_path / "run"
    shutil.copytree(first_run, dst)
    return dst


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_two_jobs_started_together_land_in_two_folders(tmp_path):
    args = [sys.executable, "-m", "ur10fd.train", *TINY]
    procs = [subprocess.Popen(args, cwd=tmp_path, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=240) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-1000:] for o in outs]
    folders = sorted(p.parent for p in (tmp_path / "outputs" / "train").glob("*/*/metrics.json"))
    assert len(folders) == 2 and folders[0] != folders[1]
    for f in folders:
        m = json.loads((f / "metrics.json").read_text())
        assert m["status"] == "completed" and m["epochs_run"] == 3 and Path(m["output_dir"]) == f
        assert {"best.pt", "last.pt"} <= {p.name for p in (f / "checkpoints").iterdir()}
        assert (f / ".hydra" / "config.yaml").is_file()
    assert {o[0].strip().splitlines()[-1].rsplit("-> ", 1)[1] for o in outs} == {str(f) for f in folders}
    # sub-second time and a random suffix: outputs/train/<date>/<HH-MM-SS-micro>-<6 hex>
    for f in folders:
        hh, mm, ss, micro, uid = f.name.split("-")
        assert len(micro) == 6 and len(uid) == 6 and int(uid, 16) >= 0


def test_rerun_is_refused_in_one_line_and_leaves_the_run_intact(run_copy, tmp_path):
    stale = [run_copy / "checkpoints" / ".last.pt.xyz.tmp", run_copy / ".metrics.json.tmp"]
    for p in stale:  # what a kill in the middle of an atomic write leaves
        p.write_bytes(b"")
    before = {k: v for k, v in snapshot(run_copy).items() if not k.endswith(".tmp")}
    code, _, err = main_in_process("ur10fd.train", TINY + [f"hydra.run.dir={run_copy}"])
    assert code == 2
    line = one_line(err)
    assert line.startswith("ur10fd.train: error: ") and str(run_copy) in line and "overwrite=true" in line
    assert snapshot(run_copy) == before  # .hydra and the log too: refused before Hydra wrote anything
    assert not any(p.exists() for p in stale)  # stale temporary files are removed on the next start
    assert not list(tmp_path.glob("run.prev-*"))


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_overwrite_moves_the_earlier_run_aside_whole(run_copy, tmp_path):
    (run_copy / "checkpoints" / ".best.pt.abc123.tmp").write_bytes(b"\0" * 10)
    before = {k: v for k, v in snapshot(run_copy).items() if not k.endswith(".tmp")}
    old_log = (run_copy / "train.log").read_text()
    assert "epoch 3/3" in old_log
    r = cli("train", TINY + ["trainer.max_epochs=4", "overwrite=true", f"hydra.run.dir={run_copy}"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    prev = list(tmp_path.glob("run.prev-*"))
    assert len(prev) == 1
    assert snapshot(prev[0]) == before  # the earlier run whole, its .hydra and log included, nothing else
    # the folder holds the new run only, complete: both checkpoints and the metrics are its own
    m = json.loads((run_copy / "metrics.json").read_text())
    assert m["epochs_run"] == 4 and m["config"]["overwrite"] is True
    import torch

    for name in ("best.pt", "last.pt"):
        ck = torch.load(run_copy / "checkpoints" / name, weights_only=True)
        assert ck["config"]["trainer"]["max_epochs"] == 4
    assert "trainer.max_epochs=4" in (run_copy / ".hydra" / "overrides.yaml").read_text()
    new_log = (run_copy / "train.log").read_text()
    assert "epoch 4/4" in new_log and "epoch 3/3" not in new_log
    assert not list(run_copy.rglob("*.tmp")) and not list(prev[0].rglob("*.tmp"))


def test_evaluate_never_writes_into_a_training_run(run_copy, tmp_path):
    before = snapshot(run_copy)
    ckpt = run_copy / "checkpoints" / "best.pt"
    # refused even with overwrite=true: an evaluation neither writes into nor moves a training run
    code, _, err = main_in_process("ur10fd.evaluate", [f"checkpoint={ckpt}", f"hydra.run.dir={run_copy}",
                                                       "overwrite=true"])
    assert code == 2
    line = one_line(err)
    assert line.startswith("ur10fd.evaluate: error: ") and str(run_copy) in line and "training run" in line
    assert snapshot(run_copy) == before  # metrics.json, .hydra, the log: untouched
    assert not list(tmp_path.glob("run.prev-*"))


def test_a_folder_held_by_a_running_job_is_refused(tmp_path):
    import fcntl

    run = tmp_path / "run"
    run.mkdir()
    with open(run / ".ur10fd.lock", "w") as held:  # what a running job holds for its whole run
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        # flock locks belong to open files: this process's own second open is refused as another's would be
        code, _, err = main_in_process("ur10fd.train", TINY + ["overwrite=true", f"hydra.run.dir={run}"])
    assert code == 2
    assert one_line(err) == f"ur10fd.train: error: {run} is in use by another running job: give this one " \
                            "another hydra.run.dir (or leave it unset)"
    assert [p.name for p in run.iterdir()] == [".ur10fd.lock"] and not list(tmp_path.glob("run.prev-*"))


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_a_rerun_sweep_is_refused_or_moved_aside_whole(tmp_path):
    base = ["-m", "experiment=quick", "freq=50", "hydra.sweep.dir=sweep"]
    r = cli("train", base, tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    sweep = tmp_path / "sweep"
    before = snapshot(sweep)
    assert "summary.md" in before and "experiment=quick,freq=50/metrics.json" in before
    junk = tmp_path / "junk.pt"
    junk.write_text("not a checkpoint")  # resume= is left out of the job's folder name: the same folders
    r = cli("train", base + [f"resume={junk}"], tmp_path)
    assert r.returncode == 2
    line = one_line(r.stderr)
    assert str(sweep) in line and "overwrite=true" in line
    assert snapshot(sweep) == before
    r = cli("train", base + [f"resume={junk}", "overwrite=true"], tmp_path)
    assert r.returncode == 1  # the one job failed (not a checkpoint), the summary lists it
    prev = list(tmp_path.glob("sweep.prev-*"))
    assert len(prev) == 1 and snapshot(prev[0]) == before
    md = (sweep / "summary.md").read_text()
    assert md.count("| failed |") == 1 and "completed" not in md  # no stale result reported
    job = sweep / "experiment=quick,freq=50"
    assert json.loads((job / "error.json").read_text())["status"] == "failed"
    assert not (job / "metrics.json").exists()


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_a_sweep_job_whose_folder_name_would_be_too_long_gets_a_short_one(tmp_path):
    from ur10fd.jobs.entry import NAME_MAX, sweep_subdir

    short = "freq=50,seed=1"
    assert sweep_subdir(short, 3) == short and sweep_subdir("", 0) == "" and sweep_subdir(None, 0) == ""
    long = ",".join(f"measurement.bias_mm=[{i}.0,0.0,0.0]" for i in range(12))
    assert len(long) > NAME_MAX
    name = sweep_subdir(long, 7)
    assert name.startswith("job7-") and len(name) == len("job7-") + 10 and name == sweep_subdir(long, 7)
    assert sweep_subdir(long + "x", 7) != name
    # a real sweep with many overrides: Hydra's key=value,... name would exceed a file name
    ov = ["figures=false", "measurement=noisy", "measurement.position_mm=0.0", "measurement.orientation_deg=0.0",
          "measurement.quantisation_deg=0.0", "measurement.bias_mm=[0.0,0.0,0.0]", "measurement.bias_deg=[0.0,0.0,0.0]",
          "disturbance.amplitude_deg=0.0", "disturbance.freq_hz=1.0", "onset_s=0.0", "fault_deg=0.5", "seed=0",
          "which=best", "split=all", "window=1", "freq=50,200"]
    r = cli("evaluate", ["-m", "checkpoint=study", *ov, f"hydra.sweep.dir={tmp_path / 'sw'}"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    jobs = sorted(p for p in (tmp_path / "sw").iterdir() if p.is_dir())
    assert [p.name[:5] for p in jobs] == ["job0-", "job1-"]
    freqs = sorted(json.loads((p / "metrics.json").read_text())["scenario"]["freq"] for p in jobs)
    assert freqs == [50.0, 200.0] and all((p / ".hydra" / "overrides.yaml").is_file() for p in jobs)
