"""A parallel sweep (``hydra/launcher=batched hydra.launcher.n_jobs=2``) stops as one unit of work
(issue 23 D3, D4, D5). ``kill -9`` of the sweep ends its worker processes too (the parent-death
signal, and the watchdog on the parent's pid where there is none) and none writes after it; the
sweep folder is held while any process of the sweep lives (a rerun is refused in one line naming
the holders' pids), and a rerun with ``overwrite=true`` never mixes with a killed sweep; SIGTERM /
SIGINT reach every worker: each running job stops at an epoch boundary with ``last.pt``,
``error.json`` and its one-line resume hint as a job alone does, the queued job never starts, the
sweep exits 143 / 130 and its folder keeps no lock. Processes of the sweep alive 30 s later: 0.

The sweeps are ``seed=0,1,2 freq=50 hydra.launcher.max_group=1`` on 2 workers: three tasks of one
job each, seeds 0 and 1 running, seed 2 queued (the issue's ``seed=0,1 freq=50,200`` plans the
same shape, two running tasks and a queued one, with more data to generate)."""

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ur10fd.io import checkpoint
from ur10fd.jobs import entry

REPO = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=str(REPO))
SWEEP = ["-m", "seed=0,1,2", "freq=50", "hydra/launcher=batched", "hydra.launcher.n_jobs=2",
         "hydra.launcher.max_group=1", "trainer.threads=1", "trainer.patience=100000", "trainer.checkpoint_every=1",
         "trainer.figures=false", "trainer.tensorboard=false", "trainer.progress=none"]
LONG = SWEEP + ["trainer.max_epochs=3000"]  # minutes of work: always stopped long before the end
RUNNING, QUEUED = ("seed=0", "seed=1"), "seed=2"


# ---- processes, from /proc (no psutil) ------------------------------------------------------------
def _stat(pid: int):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return fields[0], int(fields[1])  # state, parent pid


def alive(pid: int) -> bool:
    """Running: any of its threads (a zombie, dead but not yet reaped, is not; its main thread can
    be a zombie while another thread still exits, its files and locks still open)."""
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return False
    for t in tasks:
        try:
            with open(f"/proc/{pid}/task/{t}/stat") as fh:
                if fh.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X"):
                    return True
        except OSError:
            pass
    return False


def descendants(root: int) -> set:
    parents = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            st = _stat(int(d))
            if st is not None:
                parents[int(d)] = st[1]
    found, front = set(), {root}
    while front:
        front = {p for p, q in parents.items() if q in front} - found
        found |= front
    return found


def wait_until(what, timeout: float, proc=None, every: float = 0.02):
    t0 = time.monotonic()
    while True:
        got = what()
        if got:
            return got
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the sweep ended (status {proc.returncode}) before the condition held: "
                                 f"{Path(proc.err_path).read_text()[-2000:]}")
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"not within {timeout} s")
        time.sleep(every)


def all_dead(pids, timeout: float = 30.0) -> None:
    """Every one of ``pids`` ends within ``timeout`` (the issue's goal: 0 alive 30 s later)."""
    try:
        wait_until(lambda: not [p for p in pids if alive(p)], timeout)
    except AssertionError:
        left = [p for p in pids if alive(p)]
        for p in left:  # (ours: do not leave them to the next test)
            os.kill(p, signal.SIGKILL)
        raise AssertionError(f"processes of the sweep alive {timeout} s later: {left}") from None


# ---- the sweep ------------------------------------------------------------------------------------
@pytest.fixture
def start():
    """Start a sweep, its output in files (a worker outliving the sweep must not hold the test's
    pipes); whatever of it is still running when the test ends (a failed test) is killed."""
    started = []

    def run(sweep: Path, args=LONG) -> subprocess.Popen:
        out, err = sweep.parent / f"{sweep.name}.out", sweep.parent / f"{sweep.name}.err"
        with open(out, "w") as o, open(err, "w") as e:
            proc = subprocess.Popen([sys.executable, "-m", "ur10fd.train", *args, f"hydra.sweep.dir={sweep}"],
                                    cwd=sweep.parent, env=ENV, stdout=o, stderr=e, text=True)
        proc.err_path, proc.tree = err, set()
        started.append(proc)
        return proc

    yield run
    for proc in started:
        tree = proc.tree | (descendants(proc.pid) if proc.poll() is None else set())
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=60)
        for pid in tree:
            if alive(pid):
                os.kill(pid, signal.SIGKILL)


def job(sweep: Path, seed: str):
    return next((p for p in sweep.iterdir() if p.is_dir() and seed + "," in p.name + ","), None) \
        if sweep.is_dir() else None


def training(sweep: Path, proc) -> set:
    """Wait until both running jobs wrote a last.pt (they train); the processes of the sweep then."""
    wait_until(lambda: all(job(sweep, s) and (job(sweep, s) / "checkpoints" / "last.pt").is_file() for s in RUNNING),
               240, proc)
    workers = proc.tree = descendants(proc.pid)
    assert len([p for p in workers if "popen_loky_posix" in Path(f"/proc/{p}/cmdline").read_text()]) == 2, workers
    return workers


def files(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}


def cli(args, cwd, timeout=240):
    return subprocess.run([sys.executable, "-m", "ur10fd.train", *args], cwd=cwd, env=ENV, capture_output=True,
                          text=True, timeout=timeout)


# ---- D3: kill -9 --------------------------------------------------------------------------------
@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_kill_9_of_the_sweep_ends_its_workers_and_none_writes_after_it(tmp_path, start):
    sweep = tmp_path / "s"
    proc = start(sweep)
    procs = training(sweep, proc)
    proc.kill()
    proc.wait(timeout=60)
    t_kill, at_kill = time.monotonic(), files(sweep)
    all_dead(procs)
    print(f"workers dead {time.monotonic() - t_kill:.2f} s after the kill -9")
    # a worker that outlived the sweep would write on (the issue: epoch 700 of 300, error.json)
    assert files(sweep) == at_kill
    assert job(sweep, QUEUED) is None  # the queued job never ran
    for s in RUNNING:  # each left a last.pt that loads (as a job alone killed -9), and nothing more
        assert checkpoint.load(job(sweep, s) / "checkpoints" / "last.pt")["epoch"] >= 1
        assert not (job(sweep, s) / "metrics.json").exists() and not (job(sweep, s) / "error.json").exists()


def test_the_watchdog_ends_a_worker_where_there_is_no_parent_death_signal(tmp_path):
    """The portable fallback alone (the parent-death signal switched off): the worker polls its
    parent's pid and ends itself once it is reparented."""
    child = ("import sys, time; from ur10fd.jobs import batched_training as bt; "
             "bt._parent_death_signal = lambda: False; bt.die_with(int(sys.argv[1]), every=0.05); "
             "print('watching', flush=True); time.sleep(600)")
    parent = ("import os, subprocess, sys, time; "
              f"c = subprocess.Popen([sys.executable, '-c', {child!r}, str(os.getpid())], stdout=subprocess.PIPE, "
              "text=True); assert c.stdout.readline() == 'watching\\n'; print(c.pid, flush=True); time.sleep(600)")
    p = subprocess.Popen([sys.executable, "-c", parent], env=ENV, stdout=subprocess.PIPE, text=True)
    try:
        pid = int(p.stdout.readline())
        assert alive(pid)
    finally:
        p.kill()
        p.wait(timeout=30)
    all_dead([pid], timeout=10)


# ---- D4: the sweep folder is held while any process of the sweep lives ----------------------------
@pytest.mark.slow  # make test-all (CI): a long end-to-end check (kill -9 and the watchdog stay in make test)
def test_a_sweep_folder_is_held_while_any_process_of_the_sweep_lives(tmp_path):
    """A launcher that holds a sweep folder and shares it with a worker, then dies (kill -9) while
    the worker lives on (as a worker without the parent-death signal would, before its watchdog
    sees it): a rerun into the folder is refused in one line naming the worker, nothing moved."""
    sweep = tmp_path / "s"
    launcher = subprocess.Popen([sys.executable, "-c", f"""
import subprocess, sys, time
from pathlib import Path
from ur10fd.jobs import entry
sweep = Path({str(sweep)!r})
assert entry.claim_folder(sweep, "ur10fd.train", "train", False, sweep=True) is None and entry.share_sweep(sweep)
(sweep / "multirun.yaml").write_text("{{}}\\n")  # the sweep's record: overwrite=true would move it aside
w = subprocess.Popen([sys.executable, "-c", "import sys, time; from ur10fd.jobs import entry; "
                      "print(entry.join_sweep(sys.argv[1]), flush=True); time.sleep(600)", str(sweep)],
                     stdout=subprocess.PIPE, text=True)
assert w.stdout.readline().strip() == "True"
print(w.pid, flush=True)
time.sleep(600)
"""], env=ENV, stdout=subprocess.PIPE, text=True)
    worker = None
    try:
        worker = int(launcher.stdout.readline())
        assert entry.lock_holders(sweep, entry.SWEEP_LOCK) == [launcher.pid, worker]
        launcher.kill()
        launcher.wait(timeout=30)
        assert entry.lock_holders(sweep, entry.SWEEP_LOCK) == [worker]
        r = cli(["-m", "seed=0,1", "trainer.max_epochs=1", "overwrite=true", f"hydra.sweep.dir={sweep}"], tmp_path)
        assert r.returncode == 2, r.stderr[-2000:]
        assert r.stderr.strip() == (f"ur10fd.train: error: {sweep} is in use by a running sweep (pid {worker}): "
                                    "give this one another hydra.sweep.dir (or leave it unset)")
        assert sorted(p.name for p in sweep.iterdir()) == [entry.SWEEP_LOCK, "multirun.yaml"]
        assert not list(tmp_path.glob("s.prev-*"))
    finally:
        launcher.kill()
        launcher.wait(timeout=30)
        if worker is not None and alive(worker):
            os.kill(worker, signal.SIGKILL)
    all_dead([worker], timeout=10)
    # the last process of the sweep gone: the folder is free (the earlier sweep moved aside)
    assert entry.claim_folder(sweep, "ur10fd.train", "train", True, sweep=True) is not None
    entry.release_sweep(sweep)
    assert not (sweep / entry.SWEEP_LOCK).exists() and len(list(tmp_path.glob("s.prev-*"))) == 1


@pytest.mark.slow  # make test-all (CI): ~40 s, the kill -9 above with a whole rerun after it
def test_a_rerun_with_overwrite_right_after_kill_9_never_mixes_with_the_killed_sweep(tmp_path, start):
    sweep = tmp_path / "s"
    proc = start(sweep)
    procs = training(sweep, proc)
    proc.kill()
    proc.wait(timeout=60)
    before = files(sweep)
    r = cli([*SWEEP, "trainer.max_epochs=2", "overwrite=true", f"hydra.sweep.dir={sweep}"], tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "sweep summary of 3 jobs (0 failed)" in r.stdout
    all_dead(procs)
    prev = list(tmp_path.glob("s.prev-*"))
    assert len(prev) == 1
    # the killed sweep, whole and as it was at the kill (but the temporary files of the writes the
    # kill cut short, which the rerun removes, and the lock, which stays with the folder)
    moved = {k: v for k, v in before.items() if not k.startswith(".ur10fd") and not k.endswith(".tmp")}
    assert files(prev[0]) == moved
    jobs = [p for p in sweep.iterdir() if p.is_dir()]
    assert len(jobs) == 3 and all("trainer.max_epochs=2" in p.name for p in jobs)  # no folder of the killed sweep
    for p in jobs:
        assert checkpoint.load(p / "checkpoints" / "last.pt")["epoch"] == 2
        assert json.loads((p / "metrics.json").read_text())["epochs_run"] == 2 and not (p / "error.json").exists()
    assert not [p for p in sweep.rglob(".ur10fd*.lock")]


# ---- D5: SIGTERM / SIGINT -----------------------------------------------------------------------
@pytest.mark.parametrize("sig, status", [pytest.param(signal.SIGTERM, 143, marks=pytest.mark.slow),
                                         pytest.param(signal.SIGINT, 130, marks=pytest.mark.slow)], ids=["SIGTERM", "SIGINT"])
def test_a_signal_reaches_every_worker_and_each_job_stops_as_alone(tmp_path, start, sig, status):
    sweep = tmp_path / "s"
    proc = start(sweep)
    procs = training(sweep, proc)
    workers = sorted(p for p in procs if "popen_loky_posix" in Path(f"/proc/{p}/cmdline").read_text())
    if sig == signal.SIGTERM:  # D4: while the sweep runs its folder is refused, naming its processes
        with pytest.raises(entry.FolderRefused) as refused:
            entry.claim_folder(sweep, "ur10fd.train", "train", True, sweep=True)
        line = str(refused.value)
        assert line.startswith(f"{sweep} is in use by a running sweep (pid ") and "\n" not in line
        pids = [int(x) for x in re.search(r"\(pid ([\d, ]+)\)", line).group(1).split(", ")]
        assert pids[0] == proc.pid and sorted(pids[1:]) == workers
        assert not list(tmp_path.glob("s.prev-*"))
    proc.send_signal(sig)
    t_sig = time.monotonic()
    assert proc.wait(timeout=120) == status
    print(f"sweep ended {time.monotonic() - t_sig:.2f} s after {sig.name}")
    all_dead(procs)
    lines = Path(proc.err_path).read_text().strip().splitlines()
    assert len(lines) == 2, lines  # one line per stopped job, nothing else
    hints = {}
    for ln in lines:
        m = re.fullmatch(rf"ur10fd\.train: interrupted by {sig.name} at epoch (\d+); resume with (\S+)", ln)
        assert m, ln
        value = shlex.split(m.group(2))[0].partition("=")[2]  # the hint pastes into a shell, Hydra reads it quoted
        hints[Path(value.strip('"'))] = int(m.group(1))
    assert job(sweep, QUEUED) is None  # the queued job never started
    for s in RUNNING:
        folder = job(sweep, s)
        last = folder / "checkpoints" / "last.pt"
        n = hints[last]
        record = json.loads((folder / "error.json").read_text())
        assert record["status"] == "interrupted" and record["signal"] == sig.name and record["epoch"] == n
        assert record["resume"] == str(last) and record["resume_epoch"] == n
        ck = checkpoint.load(last)
        assert ck["epoch"] == n and ck["trainer"]["epoch"] == n and 1 <= n < 3000
        assert not (folder / "metrics.json").exists() and not (folder / "checkpoints" / "best.pt").exists()
    assert not list(sweep.rglob("*.tmp"))
    assert not list(sweep.rglob(".ur10fd*.lock"))  # the sweep ended: its folder keeps no lock
