"""python -m ur10fd.evaluate on named test sets, over causal windows, with the model-based baselines
(checkpoint=bayes / ls), and experiments/workspace.md generated from those runs."""

import json

import pytest
from ur10fd import jobs
from ur10fd.config.compose import compose_config as compose_cfg
from ur10fd.jobs.evaluation import validate_eval
from ur10fd.jobs.report import load_runs
from ur10fd.jobs.workspace_report import workspace_md
FIXED_01 = ["fault=range", "fault.size_deg=[0.1,0.1]", "fault.per=motion"]  # 0.1 deg, a sign per run
FIXED_05 = ["fault=range", "fault.size_deg=[0.5,0.5]", "fault.per=motion"]


def run_eval(overrides, out):
    return jobs.evaluate(compose_cfg("evaluate", overrides), out, overrides)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A small grid of evaluations, as experiments/workspace.sh runs them."""
    root = tmp_path_factory.mktemp("ws")
    grid = {
        "bayes_free": ["checkpoint=bayes", "test_set=heldout_random", "test_motions=1", "freq=50", *FIXED_01],
        "ls_free": ["checkpoint=ls", "test_set=heldout_random", "test_motions=1", "freq=50", *FIXED_01],
        "bayes_noisy": ["checkpoint=bayes", "test_set=heldout_random", "test_motions=1", "freq=50", *FIXED_01,
                        "measurement=noisy", "measurement.position_mm=0.5", "measurement.orientation_deg=0.05"],
        "bayes_noisy_w10": ["checkpoint=bayes", "test_set=heldout_random", "test_motions=1", "freq=50", *FIXED_01,
                            "measurement=noisy", "measurement.position_mm=0.5", "measurement.orientation_deg=0.05",
                            "window=10"],
        "study_shifted": ["checkpoint=study", "test_set=shifted_study", "test_motions=2", "freq=50", *FIXED_05],
        "study_path": ["checkpoint=study", "test_set=study_path", "freq=50"],
    }
    out = {k: run_eval(ov + ["figures=false"], root / k) for k, ov in grid.items()}
    return root, out


def test_bayes_is_exact_noise_free_and_windows_help_under_noise(runs):
    _, r = runs
    assert r["bayes_free"]["metrics"]["accuracy"] == 1.0 and r["bayes_free"]["checkpoint_kind"] == "baseline"
    assert r["bayes_free"]["n_motions"] == 1 and r["bayes_free"]["test_set"] == "heldout_random"
    noisy, w10 = r["bayes_noisy"]["metrics"]["accuracy"], r["bayes_noisy_w10"]["metrics"]["accuracy"]
    assert 0.3 < noisy < 0.9 and w10 > noisy + 0.15  # 0.1 deg under 0.5 mm / 0.05 deg: one look is not enough
    # scored only where the window is full: 9 rows fewer per (motion, class) run
    assert r["bayes_noisy"]["metrics"]["n_samples"] - r["bayes_noisy_w10"]["metrics"]["n_samples"] == 7 * 9
    assert r["ls_free"]["metrics"]["accuracy"] > 0.99
    cond = r["bayes_noisy"]["by_conditioning"]
    assert len(cond["accuracy"]) == 5 and sum(cond["n"]) == r["bayes_noisy"]["metrics"]["n_samples"]
    assert cond["edges"] == sorted(cond["edges"])


def test_the_study_network_memorised_its_path(runs):
    _, r = runs
    assert r["study_path"]["metrics"]["accuracy"] > 0.95
    assert r["study_shifted"]["metrics"]["accuracy"] < 0.4  # near chance (1/7) off its path
    assert r["study_shifted"]["n_motions"] == 2


def test_workspace_md_is_generated_from_the_runs(runs):
    root, r = runs
    train, evals = load_runs(root)
    md = workspace_md(evals, train)
    assert "## heldout_random" in md and "## shifted_study" in md
    acc = r["bayes_noisy_w10"]["metrics"]["accuracy"]
    assert "| 0.1 | 0.5 mm / 0.05 deg | 10 |" in md and f"{100 * acc:.2f}" in md
    assert "Where the near-singular configurations cost" in md
    # the study's positive-offset runs on its path are Table VI's, not the either-sign tables'
    assert "## Table VI redone" in md and "## study_path" not in md


@pytest.mark.parametrize("overrides, message", [
    (["checkpoint=bayes", "fault=range", "fault.size_deg=[0.1,1]"], "checkpoint=bayes knows one constant fault size"),
    (["checkpoint=bayes", "measurement=noisy", "measurement.position_mm=[0,0.5]"], "is a range: a baseline needs one"),
    (["checkpoint=ls", "measurement=noisy", "measurement.quantisation_deg=0.01"], "measurement.quantisation_deg is set"),
    (["checkpoint=bayes", "disturbance.amplitude_deg=0.1"], "the fault has a disturbance"),
])
def test_baselines_refuse_what_they_cannot_know(tmp_path, overrides, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[")):
        run_eval(overrides + ["figures=false"], tmp_path / "e")
    assert not (tmp_path / "e" / "metrics.json").exists()


@pytest.mark.parametrize("overrides, message", [
    (["checkpoint=study", "test_set=nope"], "test_set='nope' is not allowed"),
    (["checkpoint=study", "window=0"], "window must be an integer in 1..100000"),
    (["checkpoint=study", "test_set=heldout_random", "test_motions=0"], "test_motions must be an integer in 1..1000"),
    (["checkpoint=study", "test_seed=-3", "test_set=heldout_random"], "test_seed must be an integer in 0..9999"),
])
def test_evaluation_keys_refused_before_work(overrides, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        validate_eval(compose_cfg("evaluate", overrides))


def test_split_test_refuses_test_sets_and_windows(tmp_path):
    with pytest.raises(ValueError, match="test_set= and window= need split=all"):
        run_eval(["checkpoint=study", "split=test", "window=5"], tmp_path / "e")


def test_metrics_json_records_the_test_set(runs):
    root, _ = runs
    m = json.loads((root / "study_shifted" / "metrics.json").read_text())
    assert m["test_set"] == "shifted_study" and m["window"] == 1 and m["scenario"]["fault_text"] == "+-0.5 deg per motion"


def test_report_keeps_the_two_studies_apart(runs, tmp_path):
    from ur10fd.jobs.report import write_report

    root, _ = runs
    written = write_report(root, tmp_path / "a", only="workspace")
    assert [p.name for p in written] == ["workspace.md"]
    # the reproduction's tables never take an evaluation over a test set
    written = write_report(root, tmp_path / "c")
    assert "table_vi.md" not in [p.name for p in written]
    with pytest.raises(ValueError, match="--only 'x' is not allowed"):
        write_report(root, tmp_path / "d", only="x")


@pytest.mark.parametrize("overrides, message", [
    (["checkpoint=bayes", "window=5", "fault=range", "fault.size_deg=[0.1,0.1]"],
     "window=5 with fault.per=sample is not allowed"),
    (["checkpoint=bayes", "window=100000", *FIXED_01], "window=100000 is not allowed here: it is longer than every run"),
    (["checkpoint=study", "test_motions=3"], "test_motions= is not allowed without test_set="),
    (["checkpoint=study", "test_set=heldout_random", "trajectory.duration_s=2"], "trajectory= is not allowed with test_set"),
    (["checkpoint=workspace", "test_set=shifted_study", "test_motions=1", "onset_s=6"], "onset_s=6 is not allowed: a motion of"),
])
def test_evaluations_that_would_not_mean_what_they_say(tmp_path, overrides, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[")):
        run_eval(overrides + ["figures=false"], tmp_path / "e")
