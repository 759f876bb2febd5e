"""Calibrated posteriors (issue 22 item 1): a temperature fitted on the validation split, kept in
best.pt, served by diagnose, the monitor and export; their ECE.

Temperature / vector scaling of a classifier's posteriors fitted on the validation split and
stored in best.pt, the expected calibration error and the reliability diagram in training's and
evaluate's metrics.json, calibrated posteriors from Diagnoser.diagnose, the monitor and the
exported files.

ur10fd.learn.posterior_calibration, ur10fd.learn.metrics.reliability, the checkpoint's
``calibration`` entry (ur10fd.io.checkpoint), ``posterior_calibration=`` (training) and ``tensorboard=``
(evaluate)."""

import math

import numpy as np
import pytest
import torch

from ur10fd import jobs
from ur10fd.config.compose import compose_config
from ur10fd.config.schema import validate
from ur10fd.io import checkpoint
from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.learn.metrics import ECE_BINS, expected_calibration_error, reliability
from ur10fd.learn.posterior_calibration import (
    CALIBRATION_VERSION,
    T_MAX,
    PosteriorCalibration,
    fit,
    fit_temperature,
    fit_vector,
    nll,
)
from ur10fd.sim.faults import Offset, joint_mask
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

F64 = torch.float64
#: a tiny, under-confident classifier (its validation NLL asks for T well below 1)
TINY = ["freq=50", "fault_deg=1.0", "trainer.max_epochs=40", "trainer.progress=none", "trainer.figures=true",
        "trainer.tensorboard=true", "optim.lr=0.03", "data.batch_size=128"]


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """One intra-op thread, as a training job runs (trainer.threads=1): the fits are passes over
    (N, C) tensors of a few thousand rows, which threads only slow down on a loaded machine."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def synthetic(n: int, C: int = 7, spread: float = 2.0, seed: int = 0):
    """True logits z (n, C) and labels drawn from softmax(z): posteriors softmax(z) are calibrated."""
    g = torch.Generator().manual_seed(seed)
    z = torch.randn(n, C, generator=g, dtype=F64) * spread
    y = torch.multinomial(torch.softmax(z, -1), 1, generator=g).flatten()
    return z, y


def one_line(exc) -> bool:
    return "\n" not in str(exc.value) and len(str(exc.value)) > 10


# ---- temperature and vector scaling on synthetic logits ---------------------------------------------
@pytest.mark.parametrize("T0", [0.4, 1.0, 3.0])
def test_temperature_recovers_a_known_temperature(T0):
    """logits = T0 * true logits, labels from softmax(true logits): the fitted T is T0 within five
    standard errors of the maximum-likelihood estimate, from the Fisher information of beta = 1/T
    on these n samples (var(beta_hat) = 1 / (n * mean Var_p(logits)), by the delta method in T)."""
    n = 20000
    z, y = synthetic(n, seed=int(10 * T0))
    logits = T0 * z
    cal = fit_temperature(logits, y)
    p = torch.softmax(z, -1)  # the model at the true beta = 1 / T0
    var = (p * logits ** 2).sum(-1) - (p * logits).sum(-1) ** 2
    sd_beta = 1.0 / math.sqrt(n * float(var.mean()))
    tol = 5.0 * sd_beta * T0 ** 2
    assert abs(cal.temperature - T0) <= tol, (cal.temperature, T0, tol)
    assert tol < 0.05 * T0  # the tolerance is tight enough to mean something
    assert cal.nll_after <= cal.nll_before + 1e-12 and not cal.at_bound
    assert cal.class_counts == tuple(torch.bincount(y, minlength=7).tolist()) and cal.n_samples == n
    # a different T is measurably worse: the fit is a minimum, not a flat spot
    assert nll(logits / (1.2 * cal.temperature), y) > cal.nll_after + 1e-4
    assert fit_temperature(logits, y).temperature == cal.temperature  # deterministic


def test_calibration_never_changes_the_argmax():
    """Temperature scaling divides every logit by one T > 0: the argmax of every sample, hence the
    accuracy, is unchanged, for under- and over-confident logits alike."""
    z, y = synthetic(5000, seed=1)
    for factor in (0.2, 5.0):
        logits = factor * z + torch.randn(5000, 1, dtype=F64)  # a common offset per sample changes nothing
        cal = fit_temperature(logits, y)
        assert abs(math.log(cal.temperature)) > 0.5  # it moved T far from 1 ...
        assert torch.equal(cal.apply(logits).argmax(-1), logits.argmax(-1))  # ... and no decision
        post = cal.posteriors(logits)
        assert torch.allclose(post.sum(-1), torch.ones(5000, dtype=F64), atol=1e-12)
        assert torch.allclose(cal.log_posteriors(logits).exp(), post, atol=1e-12)


def test_vector_scaling_fits_a_class_dependent_miscalibration():
    """Per-class scales of the log-posteriors: on data whose classes are mis-scaled by different
    factors, vector scaling reaches the true model's NLL where one temperature cannot."""
    z, y = synthetic(20000, C=4, seed=2)
    lp = torch.log_softmax(z, -1)
    factors = torch.tensor([0.5, 1.0, 2.0, 4.0], dtype=F64)
    logits = lp / factors  # class c's log-posterior over-/under-scaled by 1 / factor_c
    temp, vec = fit_temperature(logits, y), fit_vector(logits, y)
    best = nll(z, y)  # the true posteriors' NLL
    assert vec.nll_after <= temp.nll_after - 1e-3
    assert vec.nll_after - best <= 5 * math.sqrt(8 / 20000)  # within the fit's noise of 8 parameters
    # the scales it found undo the factors up to a common scale (the bias takes the rest)
    ratio = torch.tensor(vec.scale) / factors
    assert float(ratio.max() / ratio.min()) < 1.25
    assert fit_vector(logits, y).scale == vec.scale  # deterministic


def test_vector_entry_round_trip_and_numpy_paths():
    z, y = synthetic(3000, C=5, seed=3)
    vec = fit("vector", 2.0 * z, y)
    back = PosteriorCalibration.from_entry(vec.to_entry(), 5)
    assert back.scale == vec.scale and back.bias == vec.bias and back.kind == "vector"
    x = 2.0 * z[:4]
    ref = back.apply(x)
    for k in range(4):  # the monitor's per-sample forms equal the batched one
        np.testing.assert_allclose(back.numpy_apply(x[k].numpy()), ref[k].numpy(), rtol=0, atol=1e-12)
        np.testing.assert_allclose(back.apply_floats(x[k].tolist()), ref[k].numpy(), rtol=0, atol=1e-12)
    llr = back.log_likelihood_ratios(x)
    lp = back.log_posteriors(x)
    prior = torch.log(torch.tensor(vec.class_counts, dtype=F64) / sum(vec.class_counts))
    assert torch.allclose(llr, lp - lp[:, :1] - (prior - prior[0]), atol=1e-12) and bool((llr[:, 0] == 0).all())


# ---- expected calibration error ----------------------------------------------------------------------
def test_ece_is_small_for_calibrated_and_large_for_over_confident_posteriors():
    """Labels drawn from the posteriors themselves: each bin's accuracy is its mean confidence in
    expectation, so the ECE is sampling noise, below three standard deviations per bin
    (sqrt(sum c (1 - c)) / n_b, weighted by n_b / N). The same labels scored with sharpened
    posteriors (the log-posteriors times 3) exceed that bound many times over."""
    n = 30000
    z, y = synthetic(n, seed=4)
    post = torch.softmax(z, -1)
    rel = reliability(post, y)
    assert rel["binning"] == "equal_mass" and rel["n_bins"] == ECE_BINS == 15 and len(rel["bins"]) == 15
    assert all(abs(b["n"] - n / 15) <= 1 for b in rel["bins"]) and sum(b["n"] for b in rel["bins"]) == n
    conf = post.max(-1).values
    order = torch.sort(conf, stable=True).indices
    bound = sum(3.0 * math.sqrt(float((conf[g] * (1 - conf[g])).sum())) / n for g in torch.tensor_split(order, 15))
    assert rel["ece"] <= bound, (rel["ece"], bound)
    sharp = torch.softmax(3.0 * z, -1)
    over = expected_calibration_error(sharp, y)
    assert over > 5 * bound and over > 0.1
    # equal-width bins: the same verdicts
    assert expected_calibration_error(post, y, binning="equal_width") <= 2 * bound
    assert expected_calibration_error(sharp, y, binning="equal_width") > 5 * bound
    # the fitted temperature brings the over-confident posteriors back under the bound
    cal = fit_temperature(3.0 * z, y)
    assert expected_calibration_error(cal.posteriors(3.0 * z), y) <= bound


def test_reliability_refuses_what_it_cannot_score():
    with pytest.raises(ValueError, match="binning='quantile' is not allowed") as e:
        reliability(torch.full((3, 2), 0.5), torch.zeros(3, dtype=torch.int64), binning="quantile")
    assert one_line(e)
    with pytest.raises(ValueError, match="not finite"):
        reliability(torch.tensor([[float("nan"), 1.0]]), torch.zeros(1, dtype=torch.int64))
    assert math.isnan(reliability(torch.zeros(0, 3), torch.zeros(0, dtype=torch.int64))["ece"])


# ---- a tiny training run: T in best.pt, diagnose, evaluate, monitor, export --------------------------
@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("calib") / "run"
    result = jobs.train(compose_config("train", TINY), out, TINY)
    return result, out


def test_training_stores_the_temperature_in_best_pt(run):
    result, out = run
    cal = result["calibration"]
    assert cal["kind"] == "temperature" and cal["fitted_on"] == "the validation split"
    assert cal["n_samples"] == result["n_val"] and sum(cal["class_counts"]) == result["n_val"]
    assert cal["nll_after"] <= cal["nll_before"]
    ck = checkpoint.load(out / "checkpoints" / "best.pt")
    entry = ck["calibration"]
    assert entry["version"] == CALIBRATION_VERSION and entry["temperature"] == cal["temperature"]
    assert "calibration" not in checkpoint.load(out / "checkpoints" / "last.pt")  # its weights are another epoch's
    d = load_diagnoser(out / "checkpoints" / "best.pt")
    assert d.calibration.kind == "temperature" and d.calibration.temperature == cal["temperature"]
    assert "validation" in d.calibration.status
    # the test split's ECE, with and without it, and the figure and TensorBoard image of the bins
    assert result["test"]["ece"] <= result["test"]["ece_uncalibrated"]
    assert result["test"]["accuracy"] == pytest.approx(cal["test_accuracy"], abs=1e-6)  # the argmax unchanged
    rel = result["reliability"]
    assert rel["split"] == "test" and rel["calibrated"]["ece"] == result["test"]["ece"]
    assert sum(b["n"] for b in rel["uncalibrated"]["bins"]) == result["n_test"]
    assert (out / "figures" / "reliability.png").read_bytes()[:4] == b"\x89PNG"
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (tb,) = list((out / "tensorboard").iterdir())
    ea = EventAccumulator(str(tb), size_guidance={"images": 0})
    ea.Reload()
    assert "figures/reliability" in ea.Tags()["images"]


def test_the_checkpoint_round_trip_keeps_T(run, tmp_path):
    _, out = run
    ck = checkpoint.load(out / "checkpoints" / "best.pt")
    ck = {k: v for k, v in ck.items() if k != "digest"}
    ck["calibration"] = {**ck["calibration"], "temperature": 2.5}
    checkpoint.save_atomic(ck, tmp_path / "t.pt")
    d = load_diagnoser(tmp_path / "t.pt")
    assert d.calibration.temperature == 2.5 and checkpoint.load(tmp_path / "t.pt")["calibration"]["temperature"] == 2.5
    # an old checkpoint (no entry) loads uncalibrated and says so
    old = {k: v for k, v in ck.items() if k != "calibration"}
    checkpoint.save_atomic(old, tmp_path / "old.pt")
    d0 = load_diagnoser(tmp_path / "old.pt")
    assert d0.calibration.kind == "none" and d0.calibration.temperature == 1.0
    assert "stores no posterior calibration" in d0.calibration.status and "T = 1" in d0.calibration.status
    q, pose = motion(d0.robot)
    assert torch.equal(d0.diagnose(q, pose), torch.softmax(d0.outputs(q, pose), -1))
    # the study's exported network has none either
    study = load_diagnoser("study")
    assert study.calibration.is_identity and "exported network" in study.calibration.status


@pytest.mark.parametrize("change, message", [
    (lambda e: e.update(version=CALIBRATION_VERSION + 1),
     f"calibration.version is {CALIBRATION_VERSION + 1}; this ur10fd reads <= {CALIBRATION_VERSION}"),
    (lambda e: e.update(kind="platt"), "calibration.kind 'platt' is not allowed"),
    (lambda e: e.update(temperature=-1.0), "calibration.temperature must be a finite number in"),
    (lambda e: e.update(temperature=float("nan")), "calibration.temperature must be a finite number in"),
    (lambda e: e.update(temperature=10 * T_MAX), "calibration.temperature must be a finite number in"),
    (lambda e: e.update(kind="vector", scale=[1.0] * 3, bias=[0.0] * 7), "calibration.scale must be 7 finite numbers"),
    (lambda e: e.update(class_counts=[1, 2]), "calibration.class_counts must be 7 integers"),
    (lambda e: e.clear(), "calibration.version must be an integer"),
], ids=["version", "kind", "negative", "nan", "huge", "vector", "counts", "empty"])
def test_a_bad_calibration_entry_is_refused_in_one_line(run, tmp_path, change, message):
    _, out = run
    ck = {k: v for k, v in checkpoint.load(out / "checkpoints" / "best.pt").items() if k != "digest"}
    entry = dict(ck["calibration"])
    change(entry)
    ck["calibration"] = entry
    checkpoint.save_atomic(ck, tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="checkpoint '.*bad.pt': " + message.replace("(", r"\(")) as e:
        load_diagnoser(tmp_path / "bad.pt")
    assert one_line(e)


def motion(robot, joint=4, hz=50.0):
    s = Plant(robot, Offset(1.0)).along(make_trajectory("linear"), hz, joint_mask(joint, robot.dof)[None],
                                        torch.Generator().manual_seed(0))
    return s.q_cmd_rad, s.pose


def test_diagnose_returns_the_calibrated_posteriors(run):
    _, out = run
    d = load_diagnoser(out / "checkpoints" / "best.pt")
    T = d.calibration.temperature
    assert abs(math.log(T)) > 0.2  # this tiny model is miscalibrated: T is far from 1
    q, pose = motion(d.robot)
    raw = d.outputs(q, pose)  # the network's own outputs, as ever
    X = d.features.compute(q, pose)
    assert torch.equal(raw, d.logits(X).to(F64))
    post = d.diagnose(q, pose)
    assert torch.equal(post, torch.softmax(raw / T, -1))
    assert torch.equal(post.argmax(1), raw.argmax(1))
    assert not torch.allclose(post, torch.softmax(raw, -1), atol=1e-3)  # it does change the probabilities
    lp = d.log_posteriors(q, pose)
    assert torch.allclose(lp, torch.log_softmax(raw / T, -1), atol=1e-12)
    llr = d.log_likelihood_ratios(q, pose)  # a balanced validation split: the prior is uniform
    assert torch.allclose(llr, lp - lp[:, :1], atol=1e-12)


def test_the_monitor_and_the_exported_files_serve_the_calibrated_posteriors(run):
    from ur10fd.io.export import inference_module
    from ur10fd.online import SampleDiagnoser
    from ur10fd.online.streaming import StreamDiagnoser

    _, out = run
    d = load_diagnoser(out / "checkpoints" / "best.pt")
    q, pose = motion(d.robot)
    ref = d.diagnose(q, pose).numpy()
    for diag in (SampleDiagnoser(d), SampleDiagnoser(d, fast=False), StreamDiagnoser(d)):
        for k in range(0, q.shape[0], 97):
            p = diag(pose[k].numpy(), None, q[k].numpy())[0]
            p = p["posteriors"] if isinstance(p, dict) else p
            np.testing.assert_allclose(p, ref[k], rtol=0, atol=1e-5 * d.calibration.gain)  # float32, sharpened by 1/T
    logits, post = inference_module(d)(d.features.compute(q, pose))
    assert torch.equal(logits.to(F64), d.outputs(q, pose))
    np.testing.assert_allclose(post.to(F64).numpy(), ref, rtol=0, atol=1e-6)


def test_evaluate_reports_the_ece_with_and_without_calibration(run, tmp_path):
    """On the training run's held-out test split (neither trained nor calibrated on) and on the
    same arm's motion at 200 Hz: the calibrated ECE is at most the uncalibrated one; the
    figure and (tensorboard=true) its TensorBoard image are written."""
    result, out = run
    ckpt = out / "checkpoints" / "best.pt"
    ov = [f"checkpoint={ckpt}", "split=test", "figures=false"]
    r = jobs.evaluate(compose_config("evaluate", ov), tmp_path / "t", ov)
    m = r["metrics"]
    assert m["ece"] == pytest.approx(result["test"]["ece"], abs=1e-9)  # the same split and calibration
    assert m["ece_uncalibrated"] == pytest.approx(result["test"]["ece_uncalibrated"], abs=1e-9)
    assert m["ece"] <= m["ece_uncalibrated"] and m["cross_entropy"] <= m["cross_entropy_uncalibrated"]
    assert r["calibration"]["kind"] == "temperature"
    ov = [f"checkpoint={ckpt}", "freq=200", "figures=true", "tensorboard=true"]
    r2 = jobs.evaluate(compose_config("evaluate", ov), tmp_path / "a", ov)
    m2 = r2["metrics"]
    assert m2["n_samples"] == 7000 and m2["ece"] <= m2["ece_uncalibrated"]
    assert r2["reliability"]["binning"] == "equal_mass" and len(r2["reliability"]["calibrated"]["bins"]) == 15
    assert (tmp_path / "a" / "figures" / "reliability.png").is_file()
    assert list((tmp_path / "a" / "tensorboard" / "evaluate").glob("events.out.tfevents.*"))


@pytest.mark.parametrize("overrides, message", [
    (["posterior_calibration=platt"], "posterior_calibration='platt' is not allowed: must be one of temperature, vector, none"),
    (["posterior_calibration=1"], "posterior_calibration='1' is not allowed"),
    (["task=fault_size", "fault=range", "posterior_calibration=temperature"],
     "posterior_calibration=temperature is not allowed for task=fault_size"),
    (["task=fault_multilabel", "fault=multi", "posterior_calibration=vector"],
     "posterior_calibration=vector is not allowed for task=fault_multilabel"),
])
def test_bad_calibration_values_are_refused_in_one_line(overrides, message):
    with pytest.raises(ValueError, match=message) as e:
        validate(compose_config("train", overrides))
    assert one_line(e)


def test_other_tasks_and_calibration_none_store_no_temperature(tmp_path):
    """task=fault_size trains without a calibration (none asked for: accepted), and a classifier
    trained with posterior_calibration=none serves its network's own posteriors."""
    quick = ["freq=50", "trainer.max_epochs=2", "trainer.progress=none", "trainer.figures=false",
             "trainer.tensorboard=false"]
    ov = quick + ["task=fault_size", "fault=range", "posterior_calibration=none"]
    r = jobs.train(compose_config("train", ov), tmp_path / "size", ov)
    assert "calibration" not in r and "calibration" not in checkpoint.load(tmp_path / "size" / "checkpoints" / "best.pt")
    ov = quick + ["posterior_calibration=none"]
    r = jobs.train(compose_config("train", ov), tmp_path / "none", ov)
    assert r["calibration"]["kind"] == "none" and r["test"]["ece"] == r["test"]["ece_uncalibrated"]
    d = load_diagnoser(tmp_path / "none" / "checkpoints" / "best.pt")
    assert d.calibration.is_identity and "posterior_calibration=none" in d.calibration.status
