"""decision=cusum (issue 22, item 2) in the monitor: Page's CUSUM per joint on the per-sample
log-likelihood ratios of the model's posteriors (ur10fd.online.change, ur10fd.online.decision.
CusumDecision), its threshold fitted for the operator's false-alarm rate on simulated healthy
motion of the model's own scenario (ur10fd.jobs.alarms)."""

import math

import numpy as np
import pytest
import torch

from ur10fd.config.compose import compose_config
from ur10fd.jobs.monitoring import run_monitor
from ur10fd.online.change import cusum_batch
from ur10fd.online.decision import CusumDecision, posterior_llr

SCENARIO = ["checkpoint=workspace", "decision=cusum", "freq=125", "trajectory=random", "features=residual_polar",
            "measurement=noisy", "scopes=false"]


def _monitor(tmp_path, name, extra):
    ov = [*SCENARIO, *extra]
    return run_monitor(compose_config("monitor", ov), tmp_path / name, ov)


def test_the_streamed_decision_is_the_batched_cusum_bit_for_bit():
    """CusumDecision over posteriors one sample at a time: the alarm (sample, joint, onset,
    statistic) of cusum_batch on posterior_llr of the same posteriors, exactly (the same float64
    operations in the same order)."""
    g = torch.Generator().manual_seed(3)
    logits = torch.randn(3000, 7, generator=g, dtype=torch.float64) * 2
    logits[:, 0] += 3.0  # mostly healthy ...
    logits[2000:, 4] += 4.5  # ... then joint 4
    post = torch.softmax(logits, -1).numpy()
    prior = np.log(np.array([0.4, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]))
    llr = posterior_llr(post, prior)
    h = 30.0
    ref = cusum_batch(torch.from_numpy(llr), h)
    d = CusumDecision(7, h, prior)
    decided = [d.update(p, int(p.argmax())) for p in post]
    (a,) = d.alarms
    assert (a.index, a.joint, a.onset, a.statistic) == (int(ref["alarm"]), int(ref["joint"]), int(ref["onset"]),
                                                        float(ref["statistic"]))
    assert 2000 <= a.index < 2100 and a.joint == 4
    assert set(decided[:a.index]) == {0} and set(decided[a.index:]) == {4}  # latched from the alarm on


def test_a_fault_is_alarmed_on_its_joint_with_its_onset(tmp_path):
    """A 0.5 deg fault on joint 2 from 6 s: one alarm (latched), on joint 2, after the onset, its
    estimated onset within the detection delay of the true one; the fitted threshold is recorded."""
    s = _monitor(tmp_path, "fault", ["trajectory.seed=5", "joint=2", "onset_s=6", "fault_deg=0.5",
                                     ])
    c = s["change"]
    assert c["threshold_from"] == "fitted" and c["threshold"] == c["fit"]["h"] > 0
    assert c["healthy"]["hours"] >= 1.0 and c["healthy"]["fresh_motions"]
    assert c["n_alarms"] == 1 and c["false_alarms"] == 0
    (e,) = c["episodes"]
    assert e["joint"] == 2 and 6.0 <= e["t_s"] and c["detection_delay_s"] == e["t_s"] - 6.0 < 0.5
    assert e["onset_t_s"] <= e["t_s"] and e["t_s"] - e["onset_t_s"] == pytest.approx(e["delay_s"])
    assert abs(e["onset_t_s"] - 6.0) <= c["detection_delay_s"] + 1 / 125
    assert s["finding"]["faulty_joints"] == [2]


@pytest.mark.slow  # make test-all (CI): 0.65 h of healthy motion simulated and monitored
def test_the_chosen_false_alarm_rate_holds_on_healthy_motion_it_was_not_fitted_on(tmp_path):
    """A rate high enough to count (60 per hour), restarting after each alarm, on 0.15 h of a
    healthy motion the fit never saw: the alarms counted are the chosen rate's, within the Poisson
    error of the count and the fit's own (4 sigma of the log ratio)."""
    rate, hours = 60.0, 0.15
    s = _monitor(tmp_path, "healthy", ["trajectory.seed=77", f"trajectory.duration_s={hours * 3600}", "joint=0",
                                       f"decision.false_alarms_per_hour={rate}", "decision.reset_after_alarm=true",
                                       "decision.healthy_hours=0.5"])
    c = s["change"]
    assert not c["fit"]["extrapolated"] and c["fit"]["estimated_rate"] <= rate
    assert c["fit"]["estimated_rate"] > rate / 2  # attainable: the fit's rate is the asked one (to its grid)
    expected = rate * s["duration_s"] / 3600
    se = math.sqrt(1 / expected + c["fit"]["log_rate_se"] ** 2)
    assert c["false_alarms"] == c["n_alarms"] > 0
    assert abs(math.log(c["n_alarms"] / expected)) <= 4 * se, (c["n_alarms"], expected, se)


@pytest.mark.parametrize("extra, what", [
    (["decision.n=5"], "decision.n=5 is not allowed with decision=cusum: it is decision=kofn's"),
    (["decision=kofn", "decision.false_alarms_per_hour=1"], "decision.false_alarms_per_hour=1"),
    (["decision.false_alarms_per_hour=0"], "decision.false_alarms_per_hour must be > 0"),
    (["decision.threshold=-1"], "decision.threshold must be > 0"),
    (["decision.healthy_hours=0"], "decision.healthy_hours=0.0 is not allowed"),
    (["+decision.name=page"], "decision='page' is not allowed: must be one of kofn, cusum"),
])
def test_a_wrong_cusum_key_is_refused_in_one_line(tmp_path, extra, what):
    ov = [*SCENARIO, *extra]
    if extra[0].startswith("+decision.name"):
        ov = [*SCENARIO, "decision.name=page"]
    with pytest.raises(ValueError) as e:
        run_monitor(compose_config("monitor", ov), tmp_path / "x", ov)
    assert what in str(e.value) and "\n" not in str(e.value)
    assert not (tmp_path / "x" / "summary.json").exists()


def test_a_given_threshold_is_used_as_is(tmp_path):
    s = _monitor(tmp_path, "given", ["trajectory.seed=5", "joint=3", "onset_s=3", "fault_deg=0.5",
                                     "decision.threshold=40"])
    c = s["change"]
    assert c["threshold"] == 40.0 and c["threshold_from"] == "decision.threshold" and "fit" not in c
    assert c["episodes"][0]["statistic"] >= 40.0 and c["episodes"][0]["joint"] == 3


# ---- evaluate decision=cusum -------------------------------------------------------------------------------------
EVAL = ["checkpoint=bayes", "decision=cusum", "test_set=heldout_random", "test_motions=1", "freq=50", "fault=offset",
        "fault_deg=0.5", "measurement=noisy", "figures=false"]


def _evaluate(tmp_path, name, extra):
    from ur10fd.jobs.evaluation import evaluate

    ov = [*EVAL, *extra]
    return evaluate(compose_config("evaluate", ov), tmp_path / name, ov)


def test_evaluate_scores_the_cusum_along_every_run(tmp_path):
    """evaluate decision=cusum: every faulty run alarms on its joint after the onset (0.5 deg at
    0.1 mm is far above the threshold), no healthy run alarms at a threshold of 12 nats, and the
    counts add up; the fitted threshold is recorded when none is given."""
    m = _evaluate(tmp_path, "given", ["onset_s=3", "decision.threshold=12"])
    c = m["change"]
    assert c["threshold"] == 12.0 and c["faulty_runs"] == 6
    assert c["detected"] + c["false_alarm_first"] + c["wrong_joint"] + c["missed"] == c["faulty_runs"]
    assert c["detected"] == 6 and c["healthy_alarms"] == 0 and 0 <= c["delay_s"]["median"] <= c["delay_s"]["max"] < 1
    with pytest.raises(ValueError, match="decision=cusum cannot fit its threshold on decision.healthy_hours=0.05: "
                                         "the healthy llr never make the statistic rise above 0"):
        _evaluate(tmp_path, "exact", ["decision.healthy_hours=0.05"])  # bayes at 0.5 deg: no healthy excursion at all
    ov = ["checkpoint=workspace", "freq=125", "fault_deg=0.1", "decision.false_alarms_per_hour=60",
          "decision.healthy_hours=0.5"]
    f = _evaluate(tmp_path, "fitted", ov)["change"]
    assert f["threshold_from"] == "fitted" and f["threshold"] == f["fit"]["h"] and f["healthy"]["hours"] >= 0.5


@pytest.mark.parametrize("extra, what", [
    (["window=5"], "decision=cusum with window=5 is not allowed"),
    (["decision.healthy_hours=-1"], "decision.healthy_hours=-1.0 is not allowed"),
])
def test_evaluate_refuses_a_cusum_it_cannot_score(tmp_path, extra, what):
    with pytest.raises(ValueError) as e:
        _evaluate(tmp_path, "x", extra)
    assert what in str(e.value) and "\n" not in str(e.value)
