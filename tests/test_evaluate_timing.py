"""Evaluation by time and the baselines on every task: metrics.json's ``by_time`` (accuracy by the
samples a decision has seen, detection delays after an onset, false alarms before it),
``baseline.*`` options and ``baseline.task`` (a baseline's answers scored as a task's outputs:
``Task.encode``), and their one-line refusals."""

from types import SimpleNamespace

import pytest
import torch

from ur10fd import jobs
from ur10fd.config.compose import compose_config
from ur10fd.jobs.evaluation import FROM_K, SAMPLE_COUNTS, by_time, detection_delays
from ur10fd.learn.tasks import TASKS, class_log_posteriors

NOISY = ["measurement=noisy", "measurement.position_mm=0.5", "measurement.orientation_deg=0.05"]
FIXED = ["fault=range", "fault.size_deg=[0.1,0.1]", "fault.per=motion"]


def run_eval(overrides, out):
    overrides = list(overrides) + ["figures=false"]
    return jobs.evaluate(compose_config("evaluate", overrides), out, overrides)


def rows_of(runs):
    """Synthetic rows: runs = [(labels, predictions)], 10 Hz, every sample kept."""
    run, k, t, Y, P = [], [], [], [], []
    for i, (y, p) in enumerate(runs):
        n = len(y)
        run += [i] * n
        k += list(range(1, n + 1))
        t += [j / 10 for j in range(n)]
        Y += y
        P += p
    return (SimpleNamespace(run=torch.tensor(run), k=torch.tensor(k), t_s=torch.tensor(t, dtype=torch.float64)),
            torch.tensor(Y), torch.tensor(P))


def test_detection_delays_count_from_the_first_faulty_sample():
    rows, Y, P = rows_of([
        ([0, 0, 0, 2, 2, 2, 2, 2], [0, 1, 0, 0, 2, 0, 2, 2]),  # first right 0.1 s after onset, settled at 0.3 s
        ([0, 0, 3, 3, 3, 3], [0, 0, 3, 3, 3, 3]),  # at once
        ([0, 0, 0, 1, 1, 1], [0, 0, 0, 0, 0, 0]),  # missed
        ([0, 0, 0, 0], [0, 0, 0, 5]),  # a healthy run: not a faulty run, its alarm not before an onset
    ])
    d = detection_delays(P, Y, rows)
    assert d["n_faulty_runs"] == 3 and d["missed"] == 1
    assert d["first"]["median_s"] == pytest.approx(0.05)  # median of 0.1 and 0.0
    assert d["settled"]["median_s"] == pytest.approx(0.15)  # median of 0.3 and 0.0
    assert d["n_healthy_before_onset"] == 3 + 2 + 3 and d["false_alarm_rate"] == pytest.approx(1 / 8)


def test_by_time_scores_the_rows_that_have_seen_k_samples():
    n = 60
    y = [1] * n
    p = [0] * 9 + [1] * (n - 9)  # wrong on the first 9 samples, right from the 10th
    rows, Y, P = rows_of([(y, p), (y, [1] * n)])
    logits = torch.nn.functional.one_hot(P, 7).to(torch.float64)
    out = by_time(TASKS.build("fault_class"), logits, Y, rows, onset_s=0.0)
    assert out["accuracy_at"]["1"] == 0.5 and out["accuracy_at"]["5"] == 0.5 and out["accuracy_at"]["10"] == 1.0
    assert set(out["accuracy_at"]) == {str(k) for k in SAMPLE_COUNTS if k <= n} and out["n_at"]["50"] == 2
    assert out["from_k"] == FROM_K and out["accuracy_from_k"] == 1.0 and "detection" not in out
    assert by_time(TASKS.build("fault_multilabel"), logits[:, :6], torch.zeros(len(Y), 6), rows, 0.0) is None


def test_encode_is_decode_inverted():
    g = torch.Generator().manual_seed(0)
    out = torch.randn(50, 19, generator=g, dtype=torch.float64)
    heads = TASKS.build("fault_heads")
    again = heads.encode(heads.decode(out))
    dec, dec2 = heads.decode(out), heads.decode(again)
    for name in dec:
        assert torch.allclose(dec[name], dec2[name], atol=1e-9), name
    size = TASKS.build("fault_size")
    assert torch.equal(size.encode({"offset_deg": out[:, :6]}), out[:, :6])
    with pytest.raises(ValueError, match="task fault_size scores offset_deg, which these answers do not hold"):
        size.encode({"joint_prob": torch.rand(3, 6)})


def test_class_posteriors_from_independent_joint_probabilities():
    p = torch.tensor([[0.9, 0.1, 0.1], [0.01, 0.02, 0.03]], dtype=torch.float64)
    lp = class_log_posteriors("t", {"joint_prob": p})
    q = 1 - p
    raw = torch.stack([q.prod(1)] + [p[:, j] * q[:, [i for i in range(3) if i != j]].prod(1) for j in range(3)], 1)
    assert torch.allclose(lp.exp(), raw / raw.sum(1, keepdim=True), atol=1e-12)
    assert int(lp[0].argmax()) == 1 and int(lp[1].argmax()) == 0


@pytest.fixture(scope="module")
def evals(tmp_path_factory):
    root = tmp_path_factory.mktemp("evtime")
    base = ["test_set=heldout_random", "test_motions=1", "freq=25"]
    grid = {
        "bayes_w5": ["checkpoint=bayes", *base, *FIXED, *NOISY, "window=5"],
        "bayes_onset": ["checkpoint=bayes", *base, *FIXED, *NOISY, "window=10", "onset_s=4"],
        "ls_all": ["checkpoint=ls", *base, "fault=multi", "fault.n_faulty_probs=[0,0.5,0.5]", "fault.size_deg=[1.0,1.0]",
                   "fault.per=motion", "baseline.joints=all", "baseline.gauss_newton_iters=2",
                   "baseline.offset_prior_deg=100", "baseline.task=fault_heads"],
        "ls_one_linear": ["checkpoint=ls", *base, "fault=multi", "fault.n_faulty_probs=[0,1]", "fault.size_deg=[1.0,1.0]",
                          "fault.per=motion", "baseline.joints=all", "baseline.task=fault_size"],
        "ls_one_gn": ["checkpoint=ls", *base, "fault=multi", "fault.n_faulty_probs=[0,1]", "fault.size_deg=[1.0,1.0]",
                      "fault.per=motion", "baseline.joints=all", "baseline.task=fault_size", "baseline.gauss_newton_iters=2"],
    }
    return {k: run_eval(ov, root / k) for k, ov in grid.items()}


def test_a_windowed_baseline_is_scored_from_its_first_full_window(evals):
    bt = evals["bayes_w5"]["by_time"]
    assert min(int(k) for k in bt["accuracy_at"]) == 5 and bt["n_at"]["5"] == 7  # one motion, 7 runs, each first full at sample 5
    assert 0.0 <= bt["accuracy_from_k"] <= 1.0 and "detection" not in bt


def test_an_onset_gives_detection_delays_and_false_alarms(evals):
    e = evals["bayes_onset"]
    det = e["by_time"]["detection"]
    assert det["n_faulty_runs"] == 6 and det["missed"] <= 1
    assert 0.0 <= det["first"]["median_s"] <= 10 / 25 + 1e-9  # a 10-sample window at 25 Hz sees the fault within 0.4 s
    assert 0.0 <= det["false_alarm_rate"] < 0.5 and det["n_healthy_before_onset"] > 0


def test_ls_fits_every_joint_and_is_scored_as_the_heads_task(evals):
    e = evals["ls_all"]
    assert e["task"] == "fault_heads" and "joints=all" in e["checkpoint"] and "gauss_newton_iters=2" in e["checkpoint"]
    m = e["metrics"]
    assert m["exact_match"] > 0.95 and m["multilabel"]["exact_match_by_n_faulty"]
    lin, gn = evals["ls_one_linear"], evals["ls_one_gn"]
    assert lin["task"] == gn["task"] == "fault_size" and set(lin["metrics"]) >= {"mae_faulty_deg", "mae_healthy_deg"}
    assert gn["metrics"]["mae_faulty_deg"] < 0.5 * lin["metrics"]["mae_faulty_deg"]  # Gauss-Newton fixes the linearisation
    assert "by_time" not in e  # by_time is a classifier's


@pytest.mark.parametrize("ov, match", [
    (["checkpoint=study", "baseline.joints=all"], "baseline.joints is not allowed: baseline.* are the options of"),
    (["checkpoint=ls", "baseline.task=fault_sizes"], "baseline.task must be one of"),
    (["checkpoint=ls", "baseline.max_faulty=2"], "max_faulty"),
    (["checkpoint=bayes", "fault=multi", "fault.size_deg=[0.1,1.0]"], "give fault.size_deg=\\[s, s\\]"),
])
def test_baseline_options_are_refused_in_one_line(tmp_path, ov, match):
    with pytest.raises(ValueError, match=match) as err:
        run_eval(ov + ["freq=25"], tmp_path / "x")
    assert "\n" not in str(err.value)


def test_an_onset_is_checked_against_the_test_sets_motions_not_the_scenarios_own(tmp_path):
    """The scenario's own trajectory (the study's 5 s path for a baseline) does not bound the onset
    when a test set brings its motions; each of those motions does."""
    ov = ["checkpoint=bayes", "freq=25", *FIXED, "figures=false"]
    with pytest.raises(ValueError, match="onset_s=6 is not allowed: must be inside the scenario"):
        run_eval(ov + ["onset_s=6"], tmp_path / "own")
    e = run_eval(ov + ["test_set=heldout_random", "test_motions=1", "onset_s=6"], tmp_path / "set")
    assert e["by_time"]["detection"]["n_faulty_runs"] == 6
    with pytest.raises(ValueError, match="onset_s=500 is not allowed: a motion of test_set=heldout_random lasts"):
        run_eval(ov + ["test_set=heldout_random", "test_motions=1", "onset_s=500"], tmp_path / "late")
