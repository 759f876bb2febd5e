"""``hydra/launcher=batched``: a sweep's jobs trained as batched groups give every job the outputs
the basic launcher gives it. In float64 each member ends with the same metrics, weights, optimiser
state and history as the job run alone (1e-9, a few hundred epochs, Adam and traingdx, members that
stop early among members that go on); a batched job's ``last.pt`` resumes under the basic launcher
exactly as the basic job's; a member that fails (at setup or mid-fit) records ``error.json`` while
the others finish; the plan groups what can share a computation and runs the rest one by one."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from ur10fd.config.compose import compose_config
from ur10fd.jobs import batched_training as bt
from ur10fd.jobs import training

REPO = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=str(REPO))
QUIET = ["trainer.figures=false", "trainer.progress=none"]
F64 = ["freq=50", "trainer.dtype=float64", "trainer.max_epochs=300", *QUIET]


def cli(args, cwd, timeout=400):
    return subprocess.run([sys.executable, "-m", "ur10fd.train", *args], cwd=cwd, env=ENV, capture_output=True,
                          text=True, timeout=timeout)


def jobs_of(sweep: Path) -> dict:
    return {p.parent.name: p.parent for p in sweep.glob("*/.hydra")}


def numbers(d, prefix=""):
    """Every number in a metrics dict (nested), by its path."""
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(numbers(v, f"{prefix}{k}."))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.update(numbers(v, f"{prefix}{i}."))
    elif isinstance(d, (int, float)) and not isinstance(d, bool):
        out[prefix] = float(d)
    return out


def max_diff(a, b) -> float:
    """Largest absolute difference between two nested structures of tensors / numbers (inf if
    their keys or shapes differ)."""
    if isinstance(a, dict):
        if set(a) != set(b):
            return math.inf
        return max([max_diff(a[k], b[k]) for k in a] or [0.0])
    if isinstance(a, (list, tuple)):
        if len(a) != len(b):
            return math.inf
        return max([max_diff(x, y) for x, y in zip(a, b)] or [0.0])
    if isinstance(a, torch.Tensor):
        if a.shape != b.shape:
            return math.inf
        return float((a.double() - b.double()).abs().max()) if a.numel() else 0.0
    if isinstance(a, (int, float)) and not isinstance(a, bool):
        return abs(float(a) - float(b))
    return 0.0 if a == b else math.inf


def _sweeps(base: Path, args: list) -> dict:
    out = {}
    for launcher in ("basic", "batched"):
        r = cli([*args, f"hydra/launcher={launcher}", f"hydra.sweep.dir={base / launcher}"], base)
        assert r.returncode == 0, r.stderr[-3000:]
        out[launcher] = base / launcher
    return out


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    """One float64 sweep of 2 jobs (traingdx x patience 3 / 10^5: a member that stops early
    beside one that trains to the budget) by both launchers."""
    return _sweeps(tmp_path_factory.mktemp("sweeps"),
                   ["-m", "optim=traingdx", "seed=0", "trainer.patience=3,100000", *F64])


@pytest.fixture(scope="module")
def sweeps8(tmp_path_factory):
    """The same with 8 jobs: Adam and traingdx x 2 seeds x patience 3 / 10^5."""
    return _sweeps(tmp_path_factory.mktemp("sweeps8"),
                   ["-m", "optim=adam,traingdx", "seed=0,1", "trainer.patience=3,100000", *F64])


def _members_equal_their_jobs_alone(sweeps: dict, n_jobs: int) -> None:
    basic, batched = jobs_of(sweeps["basic"]), jobs_of(sweeps["batched"])
    assert len(basic) == n_jobs and set(basic) == set(batched)
@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_batched_last_pt_resumes_under_the_basic_launcher(sweeps, tmp_path):
    name = next(n for n in jobs_of(sweeps["basic"]) if "patience=100000" in n)
    finals = {}
    for launcher in ("basic", "batched"):
        ckpt = jobs_of(sweeps[launcher])[name] / "checkpoints" / "last.pt"
        r = cli([f"resume='{ckpt}'", "trainer.max_epochs=340", f"hydra.run.dir={tmp_path / launcher}"], tmp_path)
        assert r.returncode == 0, r.stderr[-3000:]
        finals[launcher] = torch.load(tmp_path / launcher / "checkpoints" / "last.pt", weights_only=False)
    assert finals["basic"]["epoch"] == finals["batched"]["epoch"] == 340
    assert max_diff(finals["basic"]["model"]["state"], finals["batched"]["model"]["state"]) <= 1e-9


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_a_member_failing_at_setup_records_error_json_the_others_finish(tmp_path):
    r = cli(["-m", "freq=50,0.5", "seed=0", "trainer.max_epochs=2", *QUIET, "trainer.tensorboard=false",
             "hydra/launcher=batched", f"hydra.sweep.dir={tmp_path / 's'}"], tmp_path)
    assert r.returncode == 1, r.stderr[-2000:]  # the sweep summary's exit status: a job failed
    jobs = jobs_of(tmp_path / "s")
    bad = next(p for n, p in jobs.items() if "freq=0.5" in n)
    good = next(p for n, p in jobs.items() if "freq=50" in n)
    err = json.loads((bad / "error.json").read_text())
    assert err["status"] == "failed" and "misses a class" in err["error"]
    assert (good / "metrics.json").is_file() and (good / "checkpoints" / "best.pt").is_file()
    assert "failed" in (tmp_path / "s" / "summary.md").read_text()


def _prepared(tmp_path, n, extra=()):
    jobs = []
    for seed in range(n):
        cfg = compose_config("train", [f"seed={seed}", *F64, "trainer.max_epochs=40", "trainer.tensorboard=false",
                                       *extra])
        jobs.append(training.prepare(cfg, tmp_path / f"m{seed}"))
    return jobs


def test_a_member_diverging_mid_fit_fails_alone(tmp_path):
    alone = _prepared(tmp_path / "alone", 3)
    for job in alone:
        training._fit(job.trainer, job.saver, job.tb)
    group = _prepared(tmp_path / "group", 3)
    with torch.no_grad():
        for p in group[1].learner.model.parameters():
            p.fill_(float("nan"))
    fitted, failed = [], []
    complete = bt.fit_group(group, on_fitted=fitted.append, on_failed=lambda k, exc: failed.append((k, str(exc))))
    assert complete and sorted(fitted) == [0, 2]
    assert len(failed) == 1 and failed[0][0] == 1 and "diverged" in failed[0][1]
    for k in (0, 2):
        assert group[k].trainer.epoch == alone[k].trainer.epoch == 40
        assert max_diff(group[k].learner.model.state_dict(), alone[k].learner.model.state_dict()) <= 1e-9


def test_a_stopped_member_does_not_move(tmp_path):
    group = _prepared(tmp_path, 2, ["trainer.patience=1"])
    group[1].trainer.patience = 10 ** 6  # member 0 stops at its first epoch without a better loss
    states = {}
    bt.fit_group(group, on_fitted=lambda k: states.setdefault(
        k, {n: t.clone() for n, t in group[k].learner.model.state_dict().items()}))
    assert group[0].trainer.stopped_early and group[0].trainer.epoch < 40 and group[1].trainer.epoch == 40
    # member 0's weights when it stopped (best restored) are what its best.pt holds at the end
    best0 = torch.load(tmp_path / "m0" / "checkpoints" / "best.pt", weights_only=False)
    assert max_diff(best0["model"]["state"], states[0]) == 0
    last0 = torch.load(tmp_path / "m0" / "checkpoints" / "last.pt", weights_only=False)
    assert last0["epoch"] == group[0].trainer.epoch


def test_plan_groups_what_shares_a_computation():
    def cfg(*ov):
        return compose_config("train", list(ov))

    configs = [cfg("seed=0"), cfg("seed=1"), cfg("seed=2", "fault_deg=0.1"), cfg("freq=50"),
               cfg("data.source=on_the_fly"), cfg("optim=sgd"), cfg("seed=3", "optim.lr=0.003")]
    assert bt.why_not(cfg("model=window_mlp", "data.window=10")).startswith("model=window_mlp is a sequence model")
    tasks = bt.plan(configs)
    groups = sorted(sorted(t) for t in tasks)
    # same shapes and optimiser kind (seed, fault size, learning rate differ): one group; another
    # rate, another data source or an optimiser without a batched form: alone
    assert [0, 1, 2, 6] in groups and [3] in groups and [4] in groups and [5] in groups
    assert bt.why_not(configs[4]).startswith("data.source=on_the_fly")
    assert bt.why_not(configs[5]).startswith("optim=sgd")
    assert sorted(len(t) for t in bt.plan(configs[:3] + configs[6:], max_group=3)) == [1, 3]
    assert sorted(len(t) for t in bt.plan(configs[:2], n_workers=2)) == [1, 1]
    # two workers: a group holding more than half the work (16 x the samples per epoch) is split,
    # so the workers finish together; the largest task comes first
    fast = [cfg(f"seed={i}", "freq=50") for i in range(4)] + [cfg(f"seed={i}", "freq=800") for i in range(4)]
    tasks = bt.plan(fast, n_workers=2)
    assert sorted(map(sorted, tasks)) == [[0, 1, 2, 3], [4, 5], [6, 7]] and tasks[0] in ([4, 5], [6, 7])
    assert sorted(map(sorted, bt.plan(fast, n_workers=1))) == [[0, 1, 2, 3], [4, 5, 6, 7]]


def test_launcher_options_are_checked():
    from hydra_plugins.ur10fd_batched_launcher.batched_launcher import BatchedLauncher

    for bad in ({"n_jobs": 0}, {"max_group": 0}, {"n_jobs": "2"}):
        with pytest.raises(ValueError, match="hydra.launcher"):
            BatchedLauncher(**bad)


def scg_tolerance(key: str, state: dict, n_train: int, sigma: float, epochs: int) -> float:
    """How far two float64 computations of one SCG state entry may differ when they round
    differently (batched against unbatched, or another CPU's kernels), after the early epochs.

    The state is a few steps of arithmetic on gradients, each a sum over ``n_train`` samples
    (rounding <= n eps sum|terms|, Higham, Accuracy and Stability, sec. 4.2). ``deltak`` is also a
    finite difference of two gradients sigma / |dX| apart times |dX|: that rounding is magnified
    by |dX|^2 / sigma; ``lambdak`` / ``lambdab`` take deltak / |dX|^2. Early on, a difference grows
    about 4x an epoch (measured: 1.6e-12 in the weights after 3 epochs, 1.4e-10 after 6). A wrong
    member, branch or step moves these entries by their own size, far beyond the bound."""
    eps = torch.finfo(torch.float64).eps
    value = state[key]
    scale = max(1.0, float(torch.as_tensor(value, dtype=torch.float64).abs().max()))
    base = 4 ** epochs * n_train * eps * scale
    dX, g = float(state["dX"].norm()), float(state["gX"].norm())
    fd = 4 ** epochs * n_train * eps * dX ** 2 * max(g, 1e-300) / sigma
    if key == "deltak":
        return max(base, fd)
    if key in ("lambdak", "lambdab"):
        return max(base, fd / max(dX ** 2, 1e-300))
    return base


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_trainscg_members_equal_their_jobs_alone_while_scg_is_not_chaotic(tmp_path):
    """trainscg magnifies rounding (one ulp of the starting weights reaches 1e-9 after 10-20
    epochs, unbatched as well, and another CPU's kernels round otherwise), so the launcher check
    runs 3 epochs and bounds each state entry by what its arithmetic can round
    (:func:`scg_tolerance`); the long bit-for-bit comparisons are in test_batched_scg.py."""
    runs = {}
    for launcher in ("basic", "batched"):
        r = cli(["-m", "optim=trainscg", "seed=0,1", *F64, "trainer.max_epochs=3", "trainer.tensorboard=false",
                 f"hydra/launcher={launcher}", f"hydra.sweep.dir={tmp_path / launcher}"], tmp_path)
        assert r.returncode == 0, r.stderr[-3000:]
        runs[launcher] = jobs_of(tmp_path / launcher)
    assert len(runs["basic"]) == 2
    for name, folder in runs["basic"].items():
        cb = torch.load(folder / "checkpoints" / "last.pt", weights_only=False)
        cg = torch.load(runs["batched"][name] / "checkpoints" / "last.pt", weights_only=False)
        n_train = json.loads((folder / "metrics.json").read_text())["n_train"]
        sigma = cb["optimizer"]["param_groups"][0]["sigma"]
        assert cb["epoch"] == cg["epoch"] == 3
        sb, sg = cb["optimizer"]["state"]["scg"], cg["optimizer"]["state"]["scg"]
        w_tol = scg_tolerance("X", sb, n_train, sigma, 3)
        assert max_diff(cb["model"]["state"], cg["model"]["state"]) <= w_tol
        for key, a in sb.items():
            b = sg[key]
            if isinstance(a, torch.Tensor) or isinstance(a, float):
                assert max_diff(a, b) <= scg_tolerance(key, sb, n_train, sigma, 3), key
            else:
                assert a == b, key


@pytest.mark.slow
def test_float32_batched_sweep_agrees_with_basic_on_the_mean_over_seeds(tmp_path):
    """float32 training is chaotic (an ulp moves a run), so the sweeps agree on the mean."""
    means = {}
    for launcher in ("basic", "batched"):
        r = cli(["-m", "experiment=table_v_seed", "freq=50", "fault_deg=1", "seed=0,1,2,3,4,5,6,7",
                 "trainer.max_epochs=300", *QUIET, "trainer.tensorboard=false", f"hydra/launcher={launcher}",
                 f"hydra.sweep.dir={tmp_path / launcher}"], tmp_path, timeout=1200)
        assert r.returncode == 0, r.stderr[-3000:]
        accs = [json.loads((p / "metrics.json").read_text())["test"]["accuracy"]
                for p in jobs_of(tmp_path / launcher).values()]
        assert len(accs) == 8
        means[launcher] = 100 * sum(accs) / len(accs)
    assert abs(means["basic"] - means["batched"]) <= 1.0, means


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_cosine_schedule_members_equal_their_jobs_alone(tmp_path):
    """Each member's own schedule (its scheduler steps its own learning rate, which the batched
    Adam takes per member), with the Adam protocol's 20 mini-batches per epoch."""
    runs = {}
    for launcher in ("basic", "batched"):
        r = cli(["-m", "experiment=table_v_adam", "seed=0,1", *F64, "trainer.max_epochs=20",
                 "trainer.tensorboard=false", f"hydra/launcher={launcher}", f"hydra.sweep.dir={tmp_path / launcher}"],
                tmp_path)
        assert r.returncode == 0, r.stderr[-3000:]
        runs[launcher] = jobs_of(tmp_path / launcher)
    for name, folder in runs["basic"].items():
        cb = torch.load(folder / "checkpoints" / "last.pt", weights_only=False)
        cg = torch.load(runs["batched"][name] / "checkpoints" / "last.pt", weights_only=False)
        lrs = [h["lr"] for h in cb["trainer"]["history"]]
        assert lrs[0] > lrs[-1]  # the schedule ran
        assert max(abs(a["lr"] - b["lr"]) for a, b in zip(cb["trainer"]["history"], cg["trainer"]["history"])) < 1e-15
        assert max_diff(cb["model"]["state"], cg["model"]["state"]) <= 1e-9
        assert max_diff(cb["scheduler"], cg["scheduler"]) <= 1e-12


def test_a_compacted_group_trains_its_survivors_as_the_whole_group_would(tmp_path):
    """Once half the members stopped the group drops their rows; the others go on exactly."""
    runs = {}
    for compact in (False, True):
        group = _prepared(tmp_path / str(compact), 4)
        group[0].trainer.max_epochs, group[1].trainer.max_epochs = 5, 9  # they stop; 2 and 3 go on to 40
        assert bt.fit_group(group, compact=compact)
        runs[compact] = group
    assert [runs[True][k].trainer.epoch for k in range(4)] == [5, 9, 40, 40]
    for k in range(4):
        a, b = runs[False][k], runs[True][k]
        assert a.trainer.epoch == b.trainer.epoch and a.trainer.best_epoch == b.trainer.best_epoch
        assert max_diff(a.learner.model.state_dict(), b.learner.model.state_dict()) <= 1e-12
        assert max_diff(a.learner.optimizer.state_dict()["state"], b.learner.optimizer.state_dict()["state"]) <= 1e-12


def test_select_members_refuses_bad_rows():
    from ur10fd.learn.batched import BatchedAdam, BatchedFeedForward, select_members

    m = BatchedFeedForward(3)
    for rows in ([], [3], [0, 0], [-1]):
        with pytest.raises(ValueError, match="rows must be distinct member indices"):
            select_members(m, BatchedAdam(m), rows)


def test_preflight_takes_a_sweep_of_quoted_values():
    """The preflight sets a plain key's sweep values on one composition: a quoted element is its
    text (make reproduce sweeps evaluate over quoted checkpoint paths)."""
    from ur10fd.config.schema import validate
    from ur10fd.jobs.entry import check_overrides

    seen = []

    def check(cfg):
        validate(cfg)
        seen.append(cfg.tag)

    check_overrides(["-m", "seed=0,1", "tag='a b','c=d'"], "train", check)
    assert sorted(set(seen)) == ["a b", "c=d"]


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_traingdx_checkpoints_load_and_resume(sweeps, tmp_path):
    """A traingdx checkpoint (its optimiser state holds its own "gdx" entry beside the
    parameters') loads for evaluation and resumes, from either launcher; any other named entry is
    still refused."""
    from ur10fd.io import checkpoint

    for launcher in ("basic", "batched"):
        for name, folder in jobs_of(sweeps[launcher]).items():
            checkpoint.load_diagnoser(folder / "checkpoints" / "best.pt")
    name = next(n for n in jobs_of(sweeps["batched"]) if "optim=traingdx" in n and "patience=100000" in n)
    last = jobs_of(sweeps["batched"])[name] / "checkpoints" / "last.pt"
    r = cli([f"resume='{last}'", "trainer.max_epochs=310", f"hydra.run.dir={tmp_path / 'resumed'}"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    ckpt = torch.load(last, weights_only=False)
    ckpt["optimizer"]["state"]["other"] = {"x": 1}
    with pytest.raises(ValueError, match="optimizer state has an entry 'other' for no parameter"):
        checkpoint.check_checkpoint(ckpt)
