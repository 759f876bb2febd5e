"""Run folders that explain themselves and leave nothing behind (issue 21 items 5 and 9, issue 23
D2 and D6): a sweep job whose folder name an earlier job took gets a folder of its own and is
refused there (listed in the summary, the others run), long names hashed; the project's override
hints quoted so Hydra reads them back; no lock in a finished folder; ``resume=`` of a finished run
says "nothing to do" without making a folder; ``train.log`` ending with why the fit stopped and
the result; TensorBoard runs named by what ran; ``summary.md`` sorted numerically, its columns
named with their split.

Everything runs in this process: the pure functions directly, the Hydra entry point
(``ur10fd.train.main``) with a patched ``sys.argv`` on tiny configs (50 Hz, a few epochs)."""

import csv
import hashlib
import json
import logging
import shlex
import shutil
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

from ur10fd import jobs
from ur10fd.config.schema import register_schema
from ur10fd.jobs import entry, sweep
from ur10fd.jobs.entry import LOCK, NAME_MAX, SAME_AS, SWEEP_LOCK, hydra_value, override_arg, sweep_subdir
from ur10fd.jobs.training import closing_line, nothing_to_do, tensorboard_name
from ur10fd.resources import conf_dir

CONF = str(conf_dir())
#: a tiny training job: 50 Hz, 3 epochs, no figures, no early stop
TINY = ["freq=50", "trainer.max_epochs=3", "trainer.patience=100", "trainer.figures=false", "trainer.progress=log",
        "trainer.log_every=1"]
QUIET = ["freq=50", "trainer.max_epochs=1", "trainer.figures=false", "trainer.tensorboard=false",
         "trainer.progress=none"]

from entry_points import main_in_process  # noqa: E402

register_schema()


def make_cfg(overrides=()):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose("train", overrides=list(overrides))


def train_main(args) -> tuple[int, str, str]:
    """``python -m ur10fd.train *args`` in this process (:func:`entry_points.main_in_process`)."""
    return main_in_process("ur10fd.train", args)


def locks(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.name in (LOCK, SWEEP_LOCK)]


def last_lines(log: Path, n: int) -> list[str]:
    """The last ``n`` messages of a Hydra job log (``[time][logger][LEVEL] - message``)."""
    return [ln.split(" - ", 1)[1] for ln in log.read_text().strip().splitlines()[-n:]]


# ---- finished runs (one set per module) --------------------------------------------------------------------
@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A tiny run through the Hydra entry point that ran its 3 epochs (TensorBoard on)."""
    run = tmp_path_factory.mktemp("hygiene") / "run"
    code, out, err = train_main(TINY + ["trainer.tensorboard=true", f"hydra.run.dir={run}"])
    assert code == 0, err[-2000:]
    return run, out


@pytest.fixture(scope="module")
def stopped_early(tmp_path_factory):
    """A tiny run that stopped early (patience 2), trained by the job function directly."""
    out = tmp_path_factory.mktemp("hygiene_es") / "run"
    ov = ["freq=50", "trainer.progress=none", "trainer.figures=false", "trainer.tensorboard=false",
          "trainer.max_epochs=300", "trainer.patience=2", "optim.lr=0.05"]
    result = jobs.train(make_cfg(ov), out, ov)
    assert result["stopped_early"] and result["epochs_run"] < 300, result["epochs_run"]
    return out, result


# ---- sweep_subdir: one folder per job ----------------------------------------------------------
def test_distinct_jobs_keep_their_names(tmp_path):
    names = ["experiment=quick,freq=50", "experiment=quick,freq=80", "experiment=quick,freq=200", "seed=1"]
    assert [sweep_subdir(n, i, tmp_path) for i, n in enumerate(names)] == names
    assert [sweep_subdir(n, i, tmp_path) for i, n in enumerate(names)] == names  # resolved again: the same
    assert sweep_subdir("seed=1", 9) == sweep_subdir("seed=1", 10) == "seed=1"  # without a sweep: no memory


def test_a_name_an_earlier_job_took_gets_a_folder_of_its_own(tmp_path, monkeypatch):
    sd = tmp_path / "sweep"
    name = "experiment=quick,freq=50"
    assert sweep_subdir(name, 0, sd) == name
    assert sweep_subdir("experiment=quick,freq=80", 1, sd) == "experiment=quick,freq=80"
    dup = sweep_subdir(name, 2, sd)
    assert dup == f"{name}{SAME_AS}0" and entry._same_as(Path(dup)) == 0
    assert sweep_subdir(name, 3, sd) == f"{name}{SAME_AS}0"
    assert sweep_subdir(name, 2, sd) == dup and sweep_subdir(name, 0, sd) == name  # stable when resolved again
    assert entry._same_as(Path(name)) is None
    # the same folder named relatively or absolutely is one sweep; another sweep folder starts afresh
    monkeypatch.chdir(tmp_path)
    assert sweep_subdir(name, 4, "sweep") == f"{name}{SAME_AS}0"
    assert sweep_subdir(name, 4, tmp_path / "other") == name
    # no overrides but excluded ones (-m trainer.threads=1,2): the second job still gets its own
    assert sweep_subdir("", 0, tmp_path / "empty") == ""
    assert sweep_subdir("", 1, tmp_path / "empty") == f"job1{SAME_AS}0"
    # a value with '/' nests folders: the repeat differs in its last component only
    assert sweep_subdir("log=/data/a.csv", 0, tmp_path / "nested") == "log=/data/a.csv"
    assert sweep_subdir("log=/data/a.csv", 1, tmp_path / "nested") == f"log=/data/a.csv{SAME_AS}0"


def test_the_resolver_takes_names_with_commas_whole(tmp_path):
    cfg = OmegaConf.create({"name": "experiment=quick,freq=50", "num": 0, "dir": str(tmp_path),
                            "sub": "${ur10fd_subdir:${name},${num},${dir}}"})
    assert cfg.sub == "experiment=quick,freq=50"
    cfg.num = 1
    assert cfg.sub == f"experiment=quick,freq=50{SAME_AS}0"
    hydra_conf = OmegaConf.to_container(OmegaConf.load(Path(CONF) / "hydra" / "default.yaml"), resolve=False)
    assert hydra_conf["sweep"]["subdir"] == ("${ur10fd_subdir:${hydra.job.override_dirname},${hydra.job.num},"
                                             "${hydra.sweep.dir}}")


def _sha(name: str) -> str:
    return hashlib.sha1(name.encode()).hexdigest()[:10]


def test_long_names_become_job_num_and_hash(tmp_path):
    long = ",".join(f"key{i}=value{i:03d}" for i in range(30))
    assert len(long.encode()) > NAME_MAX
    assert sweep_subdir(long, 7) == sweep_subdir(long, 7, tmp_path) == f"job7-{_sha(long)}"
    other = long.replace("value029", "value030")
    assert sweep_subdir(other, 8, tmp_path) == f"job8-{_sha(other)}" != f"job8-{_sha(long)}"
    # the limit is in bytes of each component: 200 non-ASCII letters are too long, '/' parts are not
    wide = "tag=" + "ü" * 200
    assert len(wide) < NAME_MAX < len(wide.encode()) and sweep_subdir(wide, 1) == f"job1-{_sha(wide)}"
    parts = "/".join(["a=" + "x" * 200] * 3)
    assert sweep_subdir(parts, 2) == parts
    # a long name repeated: hashed, marked, and still a valid file name
    dup = sweep_subdir(long, 9, tmp_path)
    assert dup == f"job9-{_sha(long)}{SAME_AS}7" and len(dup.encode()) <= NAME_MAX
    edge = "k=" + "v" * (NAME_MAX - 2)  # fits alone, not with the marker
    assert sweep_subdir(edge, 0, tmp_path / "edge") == edge
    dup = sweep_subdir(edge, 1, tmp_path / "edge")
    assert dup == f"job1-{_sha(edge)}{SAME_AS}0" and len(dup.encode()) <= NAME_MAX


# ---- sweeps through the entry point ------------------------------------------------------------
def test_sweep_refuses_the_job_that_would_share_a_folder_and_runs_the_others(tmp_path):
    sd = tmp_path / "sweep"
    code, out, err = train_main(["-m", *QUIET, "trainer.threads=1,2", "seed=0,1", f"hydra.sweep.dir={sd}"])
    assert code == 1, err[-2000:]  # a job was not run: the sweep says so in its status
    folders = sorted(p.name for p in sd.iterdir() if p.is_dir())
    names = [f"freq=50,seed={s},trainer.figures=False,trainer.max_epochs=1,trainer.tensorboard=False" for s in (0, 1)]
    # job order: threads=1 seed=0 (0), threads=1 seed=1 (1), threads=2 seed=0 (2), threads=2 seed=1 (3)
    assert folders == sorted([names[0], names[1], f"{names[0]}{SAME_AS}0", f"{names[1]}{SAME_AS}1"])
    for n in names:
        m = json.loads((sd / n / "metrics.json").read_text())
        assert m["status"] == "completed" and m["config"]["trainer"]["threads"] == 1
    for n, first in zip(names, (0, 1)):
        rec = json.loads((sd / f"{n}{SAME_AS}{first}" / "error.json").read_text())
        assert rec["status"] == "refused" and "trainer.threads=2" in rec["overrides"]
        assert f"job {first}'s" in rec["error"] and "trainer.threads" in rec["error"]
        assert "hydra.sweep.subdir=job${hydra.job.num}" in rec["error"]
        assert not (sd / f"{n}{SAME_AS}{first}" / "metrics.json").exists()
    md = (sd / "summary.md").read_text()
    assert md.count("| completed |") == 2 and md.count("| refused |") == 2
    assert not locks(sd)  # no lock in the sweep's folder nor in any job's


def test_a_sweep_rerun_in_the_same_process_in_another_order_runs_every_job(tmp_path):
    sd = tmp_path / "sweep"
    code, _, err = train_main(["-m", *QUIET, "seed=1,0", f"hydra.sweep.dir={sd}"])
    assert code == 0, err[-2000:]
    code, _, err = train_main(["-m", *QUIET, "seed=0,1", "overwrite=true", f"hydra.sweep.dir={sd}"])
    assert code == 0, err[-2000:]
    md = (sd / "summary.md").read_text()
    assert md.count("| completed |") == 2 and "refused" not in md
    assert not [p for p in sd.iterdir() if SAME_AS in p.name]


def test_a_refused_job_leaves_no_lock_in_the_folder_it_was_refused(tmp_path):
    sd = tmp_path / "sweep"
    # a fixed subdir: both jobs resolve to one folder; the second finds the first's result there
    code, _, err = train_main(["-m", *QUIET, "seed=0,1", f"hydra.sweep.dir={sd}", "hydra.sweep.subdir=one_folder"])
    assert code == 1, err[-2000:]
    assert json.loads((sd / "one_folder" / "metrics.json").read_text())["config"]["seed"] == 0
    rec = json.loads((sd / "refused" / "job1.json").read_text())
    assert rec["status"] == "refused" and "seed=1" in rec["overrides"] and "already holds" in rec["error"]
    assert "| refused |" in (sd / "summary.md").read_text()
    assert not locks(sd), locks(sd)


# ---- quoting: what the project prints can be pasted --------------------------------------------
VALUES = ["/a/b/last.pt", "/runs/seed=1,freq=50/checkpoints/last.pt", "/x y/z.pt", "/a/~b#c", 'quo"te',
          "back\\slash\\", 'tr\\"ail', "${oops}", "/a/${x}/b", "\\${x}", "a\\\\${x}", "/ü/naïve.pt", "a'b", "[1,2]",
          "k:v", "null", "true", "10", "1e3", "nan", " lead", "trail ", "\\", "${", "$", "/p/(x)/{y}", "a,b",
          "'single'", '"double"', "tab\tx", "new\nline"]


def test_plain_paths_are_left_as_they_are():
    assert override_arg("resume", "/a/b/last.pt") == "resume=/a/b/last.pt"
    plain = "outputs/2026-12-12/10-00-00/checkpoints/last.pt"
    assert hydra_value(plain) == plain
    assert hydra_value("/runs/seed=1/last.pt") == '"/runs/seed=1/last.pt"'


def _read_back(value):
    """What a config holds after the override value ``value`` (Hydra's parsed value, which keeps
    OmegaConf's escapes of ``${``) is put into it, read back (as Hydra's config loader does)."""
    try:
        return OmegaConf.create({"resume": value}).resume
    except Exception as exc:  # noqa: BLE001 - the caller compares and reports
        return f"{type(exc).__name__}: {str(exc).splitlines()[0]}"


def test_override_arg_reads_back_whole_through_the_shell_and_hydra():
    parser = OverridesParser.create()
    wrong = []
    for v in VALUES:
        arg = override_arg("resume", v)
        words = shlex.split(arg)  # pasted into a shell: one word, key=<hydra_value>
        assert words == [f"resume={hydra_value(v)}"], (v, arg)
        ov = parser.parse_override(words[0])
        assert ov.key_or_group == "resume" and not ov.is_sweep_override(), (v, arg)
        if "${" not in v:  # (with ${ the parsed value keeps OmegaConf's escape; the config reads it back)
            assert ov.value() == v, (v, arg, ov.value())
        if _read_back(ov.value()) != v:
            wrong.append((v, arg, _read_back(ov.value())))
    assert not wrong, wrong
    # the real config too, for the values that need Hydra's or OmegaConf's escapes
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        for v in ["/runs/seed=1,freq=50/checkpoints/last.pt", 'tr\\"ail', "/a/${x}/b", "\\${x}", "a\\\\${x}", "10"]:
            got = compose("train", overrides=shlex.split(override_arg("resume", v))).resume
            assert got == v and isinstance(got, str), (v, got)


def test_an_unquoted_path_gets_a_hint_that_pastes(tmp_path):
    path = "/runs/seed=1,trainer.max_epochs=300/checkpoints/last.pt"
    with pytest.raises(ValueError) as info:
        entry.check_overrides([f"resume={path}"], "train")
    line = str(info.value)
    assert "\n" not in line and "quote it" in line and line.endswith(override_arg("resume", path))
    # a path with ',' that exists (a sweep job's folder) is not read as a sweep of values
    job = tmp_path / "runs,2"
    job.mkdir()
    with pytest.raises(ValueError, match="quote it") as info:
        entry.check_overrides([f"resume={job}"], "train")
    hint = shlex.split(str(info.value).rsplit("quote it, ", 1)[1])
    assert OverridesParser.create().parse_override(hint[0]).value() == str(job)


# ---- locks -------------------------------------------------------------------------------------
def test_a_lock_is_removed_when_let_go(tmp_path):
    assert entry._hold(tmp_path, LOCK) and (tmp_path / LOCK).is_file()
    assert entry._hold(tmp_path, LOCK)  # held already, by this process
    entry._release(tmp_path)
    assert not (tmp_path / LOCK).exists() and not entry._held(tmp_path)
    entry._release(tmp_path)  # not held: nothing happens
    assert entry._hold(tmp_path, SWEEP_LOCK)
    entry.release_sweep(tmp_path)
    assert not (tmp_path / SWEEP_LOCK).exists()


def test_a_finished_run_keeps_no_lock(finished, tmp_path):
    run, _ = finished
    assert (run / "metrics.json").is_file() and not locks(run)
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    with pytest.raises(entry.FolderRefused, match="overwrite=true"):  # a rerun into it, refused
        entry.claim_folder(copy, "ur10fd.train", "train", False)
    assert not locks(copy) and not entry._held(copy)


# ---- train.log and TensorBoard -----------------------------------------------------------------
def test_train_log_ends_with_why_it_stopped_and_the_result(finished):
    run, out = finished
    m = json.loads((run / "metrics.json").read_text())
    assert m["epochs_run"] == 3 and not m["stopped_early"]
    assert m["stop_reason"] == f"max epochs reached (3 of 3), best epoch {m['best_epoch']} restored"
    stopped, done = last_lines(run / "train.log", 2)
    assert stopped == f"stopped: {m['stop_reason']}"
    assert done == f"finished: {closing_line(m, run)}"
    assert out.strip().splitlines()[-1] == f"ur10fd.train: {closing_line(m, run)}"


def test_an_early_stop_is_said_with_its_patience(stopped_early):
    _, r = stopped_early
    assert r["stop_reason"] == (f"early stop at epoch {r['epochs_run']} (no validation improvement for 2 epochs), "
                                f"best epoch {r['best_epoch']} restored")
    assert r["best_epoch"] <= r["epochs_run"] - 2


def test_tensorboard_run_is_named_by_what_ran(finished):
    run, _ = finished
    (tb,) = [p for p in (run / "tensorboard").iterdir()]
    overrides = [str(o) for o in OmegaConf.load(run / ".hydra" / "overrides.yaml")]
    assert tb.name == tensorboard_name(OmegaConf.load(run / ".hydra" / "config.yaml"), overrides)
    assert tb.name == "train-freq=50,trainer.max_epochs=3,trainer.patience=100,trainer.log_every=1"
    assert list(tb.glob("events.out.tfevents.*"))


def test_tensorboard_name_skips_what_does_not_change_the_training():
    cfg = make_cfg(["experiment=quick"])
    ov = ["experiment=quick", "freq=50", "overwrite=true", "trainer.progress=none", "trainer.threads=2",
          "trainer.figures=false", "trainer.tensorboard=true", "hydra.run.dir=/x/y", "+seed=3"]
    assert tensorboard_name(cfg, ov) == "train-experiment=quick,freq=50,seed=3"
    assert tensorboard_name(make_cfg(), []) == "train-defaults"
    assert tensorboard_name(make_cfg(), ["trainer.threads=4"]) == "train-defaults"
    resumed = make_cfg(["resume=/runs/a/checkpoints/last.pt"])
    assert tensorboard_name(resumed, ["resume=/runs/a/checkpoints/last.pt", "trainer.max_epochs=9"]) == \
        "train-resume-trainer.max_epochs=9"
    slashed = tensorboard_name(cfg, ["trajectory.file=/data/run 1/q.csv"])
    assert "/" not in slashed and "\\" not in slashed and slashed.startswith("train-trajectory.file=")


def test_a_long_tensorboard_name_is_cut_with_a_hash():
    cfg = make_cfg()
    ov = [f"model.hidden=[{','.join(['64'] * 40)}]", "seed=1"]
    name = tensorboard_name(cfg, ov)
    full = "train-" + ",".join(ov)
    assert len(full) > 120 and len(name) <= 120
    assert name == f"{full[:111]}-{hashlib.sha1(full.encode()).hexdigest()[:8]}"
    other = tensorboard_name(cfg, ov[:1] + ["seed=2"])  # differs only after the cut
    assert other != name and other[:111] == name[:111]
    assert tensorboard_name(cfg, ["freq=50"]) == "train-freq=50"


# ---- resume= of a finished run: nothing to do --------------------------------------------------
def test_nothing_to_do_when_max_epochs_are_reached(finished, tmp_path):
    run, _ = finished
    last = run / "checkpoints" / "last.pt"
    line = nothing_to_do(str(last), [])
    assert line is not None and "\n" not in line
    assert line.startswith(f"nothing to do: {last} is a finished run (max epochs reached: 3 of trainer.max_epochs=3")
    assert str(run / "metrics.json") in line and f"{override_arg('resume', last)} trainer.max_epochs=6" in line
    assert nothing_to_do(str(last), ["trainer.max_epochs=3"]) == line
    assert nothing_to_do(str(last), ["trainer.max_epochs=2"]) is not None  # a smaller budget: spent too
    assert nothing_to_do(str(last), ["trainer.max_epochs=4"]) is None  # a raised budget trains on
    assert nothing_to_do(str(last), ["trainer.max_epochs=9", "trainer.max_epochs=3"]) is not None  # the last wins
    assert nothing_to_do(str(run / "checkpoints" / "best.pt"), []) is None  # not a resume point: the job refuses it
    assert nothing_to_do(str(tmp_path / "none.pt"), []) is None


def test_nothing_to_do_when_it_stopped_early(stopped_early):
    run, r = stopped_early
    last = run / "checkpoints" / "last.pt"
    line = nothing_to_do(str(last), [])
    assert line is not None and "\n" not in line
    assert f"stopped early at epoch {r['epochs_run']}" in line and "trainer.patience=2 " in line
    assert f"best epoch {r['best_epoch']}" in line and line.endswith("raise trainer.patience")
    assert nothing_to_do(str(last), ["trainer.patience=50"]) is None  # more patience: it trains on
    assert nothing_to_do(str(last), ["trainer.patience=50", f"trainer.max_epochs={r['epochs_run']}"]) is not None


def test_an_unfinished_run_has_something_to_do(finished, tmp_path):
    run, _ = finished
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    last = copy / "checkpoints" / "last.pt"
    assert nothing_to_do(str(last), []) is not None  # the copy is finished as well
    m = json.loads((copy / "metrics.json").read_text())
    (copy / "metrics.json").write_text(json.dumps({**m, "epochs_run": 2}))  # last.pt is past what it reports
    assert nothing_to_do(str(last), []) is None
    (copy / "metrics.json").write_text(json.dumps({**m, "status": "interrupted"}))
    assert nothing_to_do(str(last), []) is None
    (copy / "metrics.json").unlink()  # killed before its results: the resume completes it
    assert nothing_to_do(str(last), []) is None


def test_resume_of_a_finished_run_makes_no_folder(finished, tmp_path):
    run, _ = finished
    before = sorted(p.name for p in run.iterdir())
    target = tmp_path / "again"
    last = run / "checkpoints" / "last.pt"
    code, out, err = train_main(["freq=50", "trainer.progress=none", f"resume={last}", f"hydra.run.dir={target}"])
    assert code == 0, err
    assert out.strip() == f"ur10fd.train: {nothing_to_do(str(last), [])}"
    assert not target.exists() and sorted(p.name for p in run.iterdir()) == before and not locks(run)


# ---- the sweep summary -------------------------------------------------------------------------
def _job(sweep_dir: Path, name: str, overrides: list, result: dict) -> None:
    d = sweep_dir / name
    (d / ".hydra").mkdir(parents=True)
    OmegaConf.save(OmegaConf.create(overrides), d / ".hydra" / "overrides.yaml")
    (d / "metrics.json").write_text(json.dumps(result))


def _trained(acc: float) -> dict:
    scores = {"accuracy": acc, "precision": acc, "recall": acc, "auroc": acc, "cross_entropy": 1 - acc}
    return {"status": "completed", "test": scores, "val": scores, "epochs_run": 3, "wall_time_s": 1.0}


def test_summary_rows_sort_numerically_and_name_the_split(tmp_path):
    freqs = ["800", "50", "200", "1000", "125.5"]
    for i, f in enumerate(freqs):  # folder names sort as strings: 1000 < 125.5 < 200 < 50 < 800
        for seed in (10, 2):
            _job(tmp_path, f"freq={f},seed={seed}", [f"freq={f}", f"seed={seed}"],
                 _trained(0.5 + i / 100 + seed / 1000))
    _job(tmp_path, "freq=auto,seed=1", ["freq=auto", "seed=1"], _trained(0.9))  # text after numbers
    (tmp_path / "refused").mkdir()
    (tmp_path / "refused" / "job99.json").write_text(json.dumps(
        {"status": "refused", "error": "a | b", "overrides": ["freq=60", "seed=1"]}))
    rows = sweep.write_summary(tmp_path)
    want = [("50", "2"), ("50", "10"), ("60", "1"), ("125.5", "2"), ("125.5", "10"), ("200", "2"), ("200", "10"),
            ("800", "2"), ("800", "10"), ("1000", "2"), ("1000", "10"), ("auto", "1")]
    assert [tuple(o.split("=")[1] for o in r["override_list"]) for r in rows] == want
    md = (tmp_path / "summary.md").read_text().splitlines()
    assert md[0].startswith("| overrides | status | test accuracy % | test precision % | test recall % | test AUC % "
                            "| test cross-entropy |")
    assert [ln.split(" | ")[0].lstrip("| ") for ln in md[2:]] == [f"freq={f} seed={s}" for f, s in want]
    refused = next(ln for ln in md if "| refused |" in ln)
    assert "a / b" in refused and refused.count("|") == md[0].count("|")  # an error's '|' keeps the table
    with open(tmp_path / "summary.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert list(table[0])[:4] == ["job", "overrides", "status", "split"]
    assert [r["overrides"] for r in table] == [f"freq={f} seed={s}" for f, s in want]
    assert [r["split"] for r in table if r["status"] == "completed"] == ["test"] * 11


def test_sort_key_orders_key_by_key_numbers_before_text():
    rows = [{"job": j, "override_list": ov} for j, ov in [
        ("a", ["fault_deg=1", "model=mlp"]), ("b", ["fault_deg=-0.5", "model=mlp"]),
        ("c", ["fault_deg=0.25", "model=bpnn"]),
        ("d", ["fault_deg=1", "model=bpnn"]), ("e", ["fault_deg=1e-1", "model=bpnn"]), ("f", ["model=gru"])]]
    assert [r["job"] for r in sorted(rows, key=sweep.sort_key(rows))] == ["b", "e", "c", "d", "a", "f"]


def test_summary_of_evaluations_says_what_was_scored(tmp_path):
    scores = {"accuracy": 0.9, "precision": 0.9, "recall": 0.9, "auroc": 0.9, "cross_entropy": 0.1}
    for seed in (3, 1):
        _job(tmp_path, f"seed={seed}", [f"seed={seed}"], {"status": "completed", "metrics": scores, "split": "all",
                                                          "test_set": "default", "wall_time_s": 0.5})
    rows = sweep.write_summary(tmp_path)
    assert [r["job"] for r in rows] == ["seed=1", "seed=3"] and {r["split"] for r in rows} == {"evaluated"}
    assert (tmp_path / "summary.md").read_text().startswith("| overrides | status | evaluated accuracy % |")


# ---- one output tree per entry point; --help (issue 21 items 5, 9) ------------------------------
def test_each_entry_point_writes_below_its_own_folder(tmp_path, monkeypatch):
    """A run without hydra.run.dir lands in outputs/train/<date>/<time>-<id>, and the help of
    every entry point shares the template whose folders name the entry point."""
    monkeypatch.chdir(tmp_path)
    code, out, err = train_main(TINY)
    assert code == 0, err[-2000:]
    (metrics,) = (tmp_path / "outputs").glob("*/*/*/metrics.json")
    assert metrics.relative_to(tmp_path / "outputs").parts[0] == "train"
    assert out.strip().splitlines()[-1].endswith(str(metrics.parent))
    hydra_conf = OmegaConf.load(conf_dir() / "hydra" / "default.yaml")
    for key in ("run", "sweep"):
        assert hydra_conf[key]._get_node("dir")._value().split("/")[1] == "${hydra.job.name}"


def test_help_lists_the_options_a_user_picks_not_the_schemas():
    groups = dict(line.split(": ", 1) for line in entry.config_groups_help().splitlines())
    assert {"fault", "features", "model", "robot", "experiment"} <= set(groups) and "hydra" not in groups
    for group, options in groups.items():
        names = options.split(", ")
        assert names and not [n for n in names if n.endswith("_schema")], group
        on_disk = {f.stem for f in (conf_dir() / group).glob("*.yaml") if not f.stem.endswith("_schema")}
        assert set(names) == on_disk, group
    assert "offset" in groups["fault"].split(", ") and "ur10e" in groups["robot"].split(", ")


def test_help_runs_without_the_checks_of_a_job(capsys):
    """--help prints the groups and exits 0, even for an entry point whose checkpoint= is required."""
    import ur10fd.monitor

    argv, root = sys.argv, logging.getLogger()
    handlers, level = root.handlers[:], root.level
    sys.argv = ["ur10fd.monitor", "--help"]
    try:
        with pytest.raises(SystemExit) as e:
            ur10fd.monitor.main()
    finally:  # Hydra's logging set-up points a handler at this test's captured stderr: take it off
        sys.argv = argv
        GlobalHydra.instance().clear()
        root.handlers[:] = handlers
        root.setLevel(level)
    out = capsys.readouterr().out
    assert e.value.code in (0, None) and "== Configuration groups ==" in out
    assert "fault: " in out and "_schema" not in out.split("== Config ==")[0]


@pytest.mark.slow  # make test-all (CI): a subprocess
def test_the_batched_launcher_is_found_from_any_folder(tmp_path):
    """Issue 23 D1: after an editable install, hydra/launcher=batched composes from a folder that is
    not the repository's, without PYTHONPATH (it used to fail: Could not find 'hydra/launcher/batched')."""
    import os
    import subprocess

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run([sys.executable, "-m", "ur10fd.train", "hydra/launcher=batched", "--cfg", "hydra"], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    launcher = OmegaConf.create(r.stdout)["hydra"]["launcher"]
    assert launcher["_target_"].endswith("ur10fd_batched_launcher.batched_launcher.BatchedLauncher")


def test_an_info_flag_with_a_sweep_is_one_line(capsys):
    """--cfg (or --info) with -m: Hydra raises a traceback; the preflight says it in one line."""
    with pytest.raises(SystemExit) as e:
        entry.preflight("ur10fd.train", ["-m", "seed=0,1", "--cfg", "job"], "train", None)
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1
    assert err.startswith("ur10fd.train: error: --cfg prints the config and runs nothing: give it without -m")
    assert "python -m ur10fd.train seed=0,1 --cfg job" in err
    entry.preflight("ur10fd.train", ["--cfg", "job"], "train", None)  # alone: Hydra answers it
