"""Hostile models: whatever a ``.pt`` checkpoint or an exported-network JSON holds, loading it
either gives a sound model or refuses it with a one-line ``ValueError`` naming the file (a
non-finite weight or bound, a flipped bit, a truncated file, a declared shape that is not what is
stored or that would not fit in memory, a wrong value type); and a model that outputs NaN at run
time is a diagnosis failure (monitor) or a refusal (evaluate, export), never class 0."""

import copy
import json
import math
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import event, given, settings

from fuzz import examples
from hypothesis import strategies as st

from ur10fd import jobs
from ur10fd.io import checkpoint
from ur10fd.io.checkpoint import Diagnoser, load_diagnoser, save_atomic
from ur10fd.io.export import max_diff, verify, write_export
from ur10fd.jobs.exporting import export
from ur10fd.jobs.monitoring import run_monitor
from ur10fd.learn import models
from ur10fd.learn.metrics import classification_metrics
from ur10fd.learn.models import load_exported_bpnn
from ur10fd.online import (DecisionLogic, DecisionParams, SampleDiagnoser, ScenarioSource, read_trace_csv, run_stream,
                           summarise)
from ur10fd.online.decision import DIAGNOSIS_FAILED, NO_FAULT
from ur10fd.resources import SHIPPED_MODELS, SHIPPED_SHA256, conf_dir
from ur10fd.sim.faults import FaultSpec
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

REPO = Path(__file__).resolve().parent.parent
FUZZ = settings(max_examples=examples(40), deadline=None)
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")


# ---- helpers -----------------------------------------------------------------------------------
def compose(name: str, overrides: list):
    from hydra import compose as hcompose
    from hydra import initialize_config_dir

    from ur10fd.config.schema import register_schema

    register_schema()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return hcompose(config_name=name, overrides=list(overrides))


def refused(fn, *args, match: str = "", path=None, **kw) -> str:
    """``fn(*args)`` raises a plain one-line ``ValueError`` (naming ``path``); its message."""
    with pytest.raises(ValueError) as info:
        fn(*args, **kw)
    msg = str(info.value)
    assert type(info.value) is ValueError, f"{type(info.value).__name__}: {msg}"
    assert "\n" not in msg and "\r" not in msg and len(msg) < 700, msg
    if path is not None:
        assert str(path) in msg, msg
    if match:
        assert match in msg, msg
    return msg


def tampered(src: Path, dst: Path, edit, redigest: bool = True) -> Path:
    """A copy of checkpoint ``src`` changed by ``edit(ckpt)``; written with a fresh content digest
    (``redigest``: the change is one the digest cannot catch, a deliberate one) or as is."""
    ckpt = torch.load(src, weights_only=True)
    edit(ckpt)
    if redigest:
        save_atomic(ckpt, dst)
    else:
        torch.save(ckpt, dst)
    return dst


def states(ckpt: dict) -> list:
    return [ckpt["model"]["state"], ckpt["trainer"]["best_model_state"]]


def write_json(path: Path, spec: dict) -> Path:
    path.write_text(json.dumps(spec, allow_nan=True))  # NaN / Infinity literals, as Python's json reads them
    return path


def flat(x, prefix=""):
    if isinstance(x, dict):
        for k in sorted(x, key=repr):
            yield from flat(x[k], f"{prefix}/{k!r}")
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            yield from flat(v, f"{prefix}[{i}]")
    else:
        yield prefix, x


def identical(a: dict, b: dict) -> bool:
    """Every value equal, tensors bit for bit (dtype, shape and bytes)."""
    fa, fb = list(flat(a)), list(flat(b))
    if [p for p, _ in fa] != [p for p, _ in fb]:
        return False
    for (_, x), (_, y) in zip(fa, fb):
        if isinstance(x, torch.Tensor):
            if not (isinstance(y, torch.Tensor) and x.dtype == y.dtype and x.shape == y.shape
                    and torch.equal(x.reshape(-1).view(torch.uint8), y.reshape(-1).view(torch.uint8))):
                return False
        elif type(x) is not type(y) or x != y:
            return False
    return True


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("hostile_models")


@pytest.fixture(scope="module")
def original(tiny_checkpoint):
    return checkpoint.load(tiny_checkpoint)


def overflow_checkpoint(tiny_checkpoint: Path, dst: Path) -> Path:
    """The tiny float32 checkpoint with finite weights that overflow for every input: the second
    hidden layer saturates at tanh = 1 and class 0's logit is 13 x 3e38 = inf in float32 (the
    posteriors NaN). (An exported JSON cannot: its weights are float32 numbers in a float64 net.)"""
    def edit(c):
        for st_ in states(c):
            st_["net.2.weight"] = torch.zeros_like(st_["net.2.weight"])
            st_["net.2.bias"] = torch.full_like(st_["net.2.bias"], 50.0)
            st_["net.4.weight"] = st_["net.4.weight"].clone()
            st_["net.4.weight"][0] = 3e38
    return tampered(tiny_checkpoint, dst, edit)


# ---- 1. finite or refused: at load ------------------------------------------------------------
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("where", ["net.0.weight", "net.4.bias", "in_gain", "best:net.2.weight", "scaler:xmin",
                                   "scaler:xmax"])
def test_nonfinite_checkpoint_is_refused_at_load(tiny_checkpoint, tmp_path, where, value):
    def edit(ckpt):
        if where.startswith("scaler:"):
            ckpt["scaler"][where[7:]][2] = value
            return
        for i, state in enumerate(states(ckpt)):
            if where.startswith("best:") and i == 0:
                continue
            t = state[where.removeprefix("best:")].clone()
            t.view(-1)[:3] = value
            state[where.removeprefix("best:")] = t

    bad = tampered(tiny_checkpoint, tmp_path / "bad.pt", edit)
    msg = refused(checkpoint.load, bad, path=bad, match="non-finite values; refusing a broken model")
    assert where.split(":")[-1] in msg
    refused(load_diagnoser, bad, path=bad, match="non-finite")


@pytest.mark.parametrize("value", [math.nan, math.inf])
@pytest.mark.parametrize("where", ["layers.0.weight", "layers.1.bias", "layers.2.weight", "xmin", "xmax", "gain",
                                   "xoffset", "ymin", "eps"])
def test_nonfinite_exported_json_is_refused_at_load(exported_json, tmp_path, where, value):
    spec = copy.deepcopy(exported_json)
    net, norm = spec["network"], spec["normalisation"]
    if where.startswith("layers."):
        _, i, key = where.split(".")
        target = net["layers"][int(i)][key]
        if isinstance(target[0], list):
            target[3][2] = value
        else:
            target[3] = value
    elif where in ("xmin", "xmax"):
        norm[where][1] = value
    elif where == "eps":
        norm["eps"] = value
    elif where == "ymin":
        net["input_mapminmax"]["ymin"] = value
    else:
        net["input_mapminmax"][where][4] = value
    bad = write_json(tmp_path / "bad.json", spec)
    msg = refused(load_exported_bpnn, bad, path=bad)
    assert "non-finite" in msg or "refusing a broken model" in msg, msg
    refused(load_diagnoser, bad, path=bad)


def test_nonfinite_models_are_refused_by_every_job(tiny_checkpoint, exported_json, tmp_path):
    """evaluate, monitor and export refuse a NaN model before any work (no output folder content)."""
    pt = tampered(tiny_checkpoint, tmp_path / "nan.pt",
                  lambda c: [s["net.0.weight"].view(-1).__setitem__(0, math.nan) for s in states(c)])
    spec = copy.deepcopy(exported_json)
    spec["network"]["layers"][2]["weight"][0][0] = math.nan
    js = write_json(tmp_path / "nan.json", spec)
    for bad in (pt, js):
        out = tmp_path / f"out_{bad.suffix[1:]}"
        refused(jobs.evaluate, compose("evaluate", [f"checkpoint={bad}"]), out / "ev", [], path=bad)
        refused(run_monitor, compose("monitor", [f"checkpoint={bad}", "freq=50"]), out / "mon", path=bad)
        refused(export, bad, out / "exp", path=bad)
        assert not (out / "mon" / "summary.json").exists() and not (out / "exp").exists()


def test_export_refuses_a_nonfinite_model_in_memory(exported_path, tmp_path):
    d = load_diagnoser(exported_path)
    with torch.no_grad():
        d.model.net[0].weight[0, 0] = math.nan
    refused(write_export, d, tmp_path / "out", match="non-finite")
    assert not (tmp_path / "out").exists()


# ---- 1. finite or refused: at run time ---------------------------------------------------------
def nan_after_load(exported_path) -> Diagnoser:
    """The study's network, fine on disk, its output bias patched to NaN in memory after load."""
    d = load_diagnoser(exported_path)
    with torch.no_grad():
        d.model.net[-1].bias[2] = math.nan
    return d


def test_monitor_records_diagnosis_failures_and_fails_after_writing(exported_path, tmp_path, monkeypatch):
    import ur10fd.jobs.monitoring as monitoring

    monkeypatch.setattr(monitoring, "load_diagnoser", lambda *a, **k: nan_after_load(exported_path))
    cfg = compose("monitor", [f"checkpoint={exported_path}", "freq=50", "onset_s=2.0", "joint=3", "scopes=false"])
    msg = refused(run_monitor, cfg, tmp_path, match="diagnosis failed on 250 of 250 samples")
    assert str(tmp_path) in msg
    tr = read_trace_csv(tmp_path / "trace.csv")
    assert (tr["decision"] == DIAGNOSIS_FAILED).all() and (tr["predicted"] == DIAGNOSIS_FAILED).all()
    assert not (tr["decision"] == NO_FAULT).any()
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["diagnosis_failures"] == 250 and s["first_diagnosis_failure_t_s"] == 0.0
    assert s["accuracy_decision"] == 0.0 and s["alarms"] == [] and s["posterior_mean"] is None
    assert s["false_alarms"]["decision_events"] == 0 and s["false_alarms"]["decision_sample_fraction"] == 0.0


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_monitor_cli_exits_2_on_a_model_that_overflows(tiny_checkpoint, tmp_path):
    """Finite weights (load accepts them) whose logits overflow: one line, status 2, outputs written."""
    path = overflow_checkpoint(tiny_checkpoint, tmp_path / "overflow.pt")
    assert load_diagnoser(path).kind == "checkpoint"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-m", "ur10fd.monitor", f"checkpoint={path}", "freq=50", "scopes=false",
                        f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "diagnosis failed on 250 of 250 samples" in r.stderr, r.stderr
    assert "fault not detected" not in r.stdout + r.stderr
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["diagnosis_failures"] == 250
    assert (read_trace_csv(tmp_path / "run" / "trace.csv")["decision"] == DIAGNOSIS_FAILED).all()


class Flaky:
    """A SampleDiagnoser whose posteriors are NaN at the samples ``bad`` (counted per call)."""

    def __init__(self, inner: SampleDiagnoser, bad: set):
        self.inner, self.bad, self.k = inner, bad, 0
        self.n_features, self.n_classes = inner.n_features, inner.n_classes
        self.features, self.diagnoser = inner.features, inner.diagnoser

    def __call__(self, pose, nominal=None):
        p, f, u = self.inner(pose, nominal)
        k, self.k = self.k, self.k + 1
        return (np.full_like(p, np.nan) if k in self.bad else p), f, u


@pytest.mark.parametrize("smoothing", ["kofn", "ema", "none"])
def test_stream_marks_failures_and_keeps_the_decision(exported_path, robot, smoothing):
    diag = SampleDiagnoser(load_diagnoser(exported_path))
    spec = FaultSpec(offset_deg=0.5, onset_s=1.0)
    bad = {0, 1, 150, 151, 152, 400}
    src = ScenarioSource(Plant(robot, spec), make_trajectory("linear"), 100, 3)
    tr = run_stream(src, Flaky(diag, bad), DecisionLogic(7, DecisionParams(smoothing=smoothing)))
    failed = set(np.nonzero(tr.decision == DIAGNOSIS_FAILED)[0].tolist())
    assert failed == bad and set(np.nonzero(tr.predicted == DIAGNOSIS_FAILED)[0].tolist()) == bad
    # the alarm raised before the failures at 150-152 and 400 holds on both sides of them
    assert tr.decision[149] == 3 and tr.decision[153] == 3 and tr.decision[399] == 3 and tr.decision[401] == 3
    s = summarise(tr, src.truth(), 1.0, 100.0)
    assert s["diagnosis_failures"] == 6 and s["first_diagnosis_failure_t_s"] == 0.0
    assert [a["class"] for a in s["alarms"]] == [3]  # one alarm: a failure is no alarm, nor a new one after it


def test_decision_logic_failure_state():
    logic = DecisionLogic(3, DecisionParams(smoothing="kofn", n=5, enter=0.8, exit=0.5))
    nan = np.array([np.nan, np.nan, np.nan])
    out = [logic.update(np.eye(3)[1], 1) for _ in range(5)]
    assert out[-1] == 1
    assert logic.update(nan, int(nan.argmax())) == DIAGNOSIS_FAILED and logic.decision == DIAGNOSIS_FAILED
    assert logic.update(np.array([0.2, np.inf, 0.1]), 1) == DIAGNOSIS_FAILED
    assert logic.update(np.array([0.2, 0.7, np.nan]), 2) == DIAGNOSIS_FAILED  # argmax of a NaN vector: the NaN
    assert logic.failures == 3 and logic.held == 1
    assert logic.update(np.eye(3)[1], 1) == 1  # the votes were not touched by the failures
    logic.reset()
    assert logic.failures == 0 and logic.update(nan, 0) == DIAGNOSIS_FAILED


def test_evaluate_refuses_nonfinite_logits(tiny_checkpoint, tmp_path):
    path = overflow_checkpoint(tiny_checkpoint, tmp_path / "overflow.pt")
    msg = refused(jobs.evaluate, compose("evaluate", [f"checkpoint={path}", "split=all"]), tmp_path / "ev", [],
                  match="logits are not finite on 1750 of 1750 samples (sample 0, 1, 2, 3, 4, ...)")
    assert str(path) in msg and not (tmp_path / "ev" / "metrics.json").exists()
    logits = torch.zeros(4, 3)
    logits[2, 1] = math.nan
    refused(classification_metrics, logits, torch.tensor([0, 1, 2, 0]), match="not finite on 1 of 4 samples")


# ---- 1c. export's verification is NaN-aware ----------------------------------------------------
def test_export_check_fails_on_a_nan(exported_path, tiny_checkpoint, tmp_path):
    assert max_diff(torch.tensor([1.0, math.nan]), torch.tensor([1.0, 2.0])) == math.inf
    assert max_diff(torch.tensor([1.0]), torch.tensor([1.0, 2.0])) == math.inf
    d = load_diagnoser(exported_path)
    write_export(d, tmp_path, check_features=None)

    class NaNs(torch.nn.Module):
        def forward(self, x):
            z = torch.full((x.shape[0], 7), math.nan, dtype=torch.float64) + x[:, :1]
            return z, z

    ts = tmp_path / "nan.torchscript.pt"
    torch.jit.trace(NaNs(), (torch.zeros(2, 6, dtype=torch.float64),)).save(str(ts))
    X = d.scaler.xmin[None].repeat(5, 1)
    refused(verify, d, ts, tmp_path / "diagnoser.onnx", X, match="exported outputs differ")
    # a model that overflows on the check set: its own outputs cannot be verified
    path = overflow_checkpoint(tiny_checkpoint, tmp_path / "overflow.pt")
    refused(export, path, tmp_path / "ov", match="the checkpoint's own logits are not finite")


# ---- 2. integrity ------------------------------------------------------------------------------
def test_every_checkpoint_carries_a_verified_digest(tiny_checkpoint, original, tmp_path):
    assert original["format_version"] == checkpoint.FORMAT_VERSION == 2
    assert original["digest"] == checkpoint.content_digest(original)
    # one weight changed by 1 ulp, written without a new digest: refused
    def edit(c):
        w = c["model"]["state"]["net.0.weight"]
        w.view(-1)[0] = torch.nextafter(w.view(-1)[0], torch.tensor(math.inf, dtype=w.dtype))
    bad = tampered(tiny_checkpoint, tmp_path / "ulp.pt", edit, redigest=False)
    refused(checkpoint.load, bad, path=bad, match="does not match its digest")
    for key in ("optimizer", "rng", "config", "scaler"):  # every part is covered
        def edit_part(c, key=key):
            if key == "optimizer":
                c["optimizer"]["state"][0]["exp_avg"].view(-1)[0] += 1
            elif key == "rng":
                c["rng"]["torch"][100] ^= 1
            elif key == "config":
                c["config"]["seed"] = c["config"]["seed"] + 1
            else:
                c["scaler"]["xmax"][0] += 1e-9
        bad = tampered(tiny_checkpoint, tmp_path / f"{key}.pt", edit_part, redigest=False)
        refused(checkpoint.load, bad, path=bad, match="does not match its digest")
    # no digest in a format-2 file: refused; a format-1 file (none written then) still loads
    bad = tampered(tiny_checkpoint, tmp_path / "nodigest.pt", lambda c: c.pop("digest"), redigest=False)
    refused(checkpoint.load, bad, path=bad, match="no content digest")
    old = tampered(tiny_checkpoint, tmp_path / "v1.pt", lambda c: (c.pop("digest"), c.update(format_version=1)),
                   redigest=False)
    assert checkpoint.load(old)["format_version"] == 1 and load_diagnoser(old).kind == "checkpoint"


def test_digest_is_canonical(original):
    shuffled = {k: original[k] for k in reversed(list(original))}
    shuffled["config"] = {k: original["config"][k] for k in reversed(list(original["config"]))}
    assert checkpoint.content_digest(shuffled) == original["digest"]
    noncontig = dict(original, model=dict(original["model"], state=dict(original["model"]["state"])))
    w = original["model"]["state"]["net.2.weight"]
    noncontig["model"]["state"]["net.2.weight"] = w.t().contiguous().t()  # same values, other strides
    assert checkpoint.content_digest(noncontig) == original["digest"]
    as_double = dict(original, scaler=dict(original["scaler"], xmin=original["scaler"]["xmin"].float()))
    assert checkpoint.content_digest(as_double) != original["digest"]  # the dtype is content


@FUZZ
@given(where=st.integers(min_value=0, max_value=2 ** 32 - 1))  # (not floats: the suite flushes denormals)
def test_a_flipped_bit_is_refused_or_changes_nothing(tiny_checkpoint, original, scratch, where):
    data = tiny_checkpoint.read_bytes()
    bit = where * len(data) * 8 >> 32  # anywhere in the file: zip headers, pickle, tensor bytes
    mutant = bytearray(data)
    mutant[bit // 8] ^= 1 << (bit % 8)
    path = scratch / "flip.pt"
    path.write_bytes(bytes(mutant))
    try:
        got = checkpoint.load(path)
    except ValueError as exc:
        assert type(exc) is ValueError and "\n" not in str(exc) and str(path) in str(exc), str(exc)
        event("refused")
        return
    event("loaded identical")
    assert identical(got, original), f"bit {bit} changed the checkpoint silently"


@FUZZ
@given(where=st.integers(min_value=0, max_value=2 ** 32 - 1))
def test_a_truncated_checkpoint_is_refused(tiny_checkpoint, scratch, where):
    data = tiny_checkpoint.read_bytes()
    path = scratch / "cut.pt"
    path.write_bytes(data[:where * len(data) >> 32])
    refused(checkpoint.load, path, path=path)


@FUZZ
@given(blob=st.binary(max_size=2048), zip_head=st.booleans())
def test_random_bytes_are_refused(scratch, blob, zip_head):
    path = scratch / "random.pt"
    path.write_bytes((b"PK\x03\x04" if zip_head else b"") + blob)
    refused(checkpoint.load, path, path=path)
    js = scratch / "random.json"
    js.write_bytes(blob)
    refused(load_exported_bpnn, js, path=js)


def test_shipped_models_are_verified(exported_path, tmp_path, monkeypatch):
    import hashlib

    import ur10fd.resources as resources

    assert set(SHIPPED_SHA256) == set(SHIPPED_MODELS)
    for name, path in SHIPPED_MODELS.items():
        assert hashlib.sha256(path.read_bytes()).hexdigest() == SHIPPED_SHA256[name]
    assert SHIPPED_SHA256["study"] == "54621b21eeed9ffb9ce720a160a5408d55da5845de8cee6ca9d6e17c2bcfd54c"
    damaged = tmp_path / "study.json"
    damaged.write_bytes(exported_path.read_bytes().replace(b"0.", b"1.", 1))  # one digit of the file
    monkeypatch.setitem(resources.SHIPPED_MODELS, "study", damaged)
    refused(load_diagnoser, "study", path=damaged, match="differs from the 54621b21")
    refused(export, "study", tmp_path / "out", match="differs from the")


# ---- 3. shapes before allocation ---------------------------------------------------------------
def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: kilobytes


@pytest.mark.parametrize("hidden, match", [([20000, 20000], "over MAX_WIDTH=4096"),
                                           ([4000, 4000], "over MAX_PARAMETERS=10000000"),
                                           ([1] * 65, "over MAX_LAYERS=64"),
                                           ([3000, 3000], "has shape (13, 6) but the declared model has (3000, 6)")])
def test_giant_declared_shapes_in_a_checkpoint_are_refused_without_allocating(tiny_checkpoint, tmp_path, monkeypatch,
                                                                              hidden, match):
    def edit(c):
        c["model"]["kwargs"]["hidden"] = hidden
        c["config"]["model"]["hidden"] = hidden

    bad = tampered(tiny_checkpoint, tmp_path / "giant.pt", edit)
    built = []
    real_init = models.FeedForward.__init__

    def spy(self, *a, **k):  # a real (not meta) model of the declared size would be built here
        if torch.empty(0).device.type != "meta":
            built.append(a)
        real_init(self, *a, **k)

    monkeypatch.setattr(models.FeedForward, "__init__", spy)
    before = peak_rss_mb()
    refused(checkpoint.load, bad, path=bad, match=match)
    refused(load_diagnoser, bad, path=bad, match=match)
    assert built == [] and peak_rss_mb() - before < 200


def test_giant_exported_network_is_refused_before_building(exported_json, tmp_path, monkeypatch):
    spec = copy.deepcopy(exported_json)
    width = models.MAX_WIDTH + 1
    spec["network"]["layers"][0]["weight"] = [[0.1] * 6 for _ in range(width)]
    spec["network"]["layers"][0]["bias"] = [0.0] * width
    spec["network"]["layers"][1]["weight"] = [[0.1] * width for _ in range(13)]
    path = write_json(tmp_path / "wide.json", spec)

    def no_build(self, *a, **k):
        raise AssertionError("a FeedForward was built from unchecked sizes")

    monkeypatch.setattr(models.FeedForward, "__init__", no_build)
    refused(load_exported_bpnn, path, path=path, match=f"a layer of {width} units, over MAX_WIDTH")
    monkeypatch.setattr(models, "MAX_PARAMETERS", 300)  # the study's 6-13-13-7 has 371
    refused(load_exported_bpnn, REPO / "ur10fd" / "assets" / "models" / "study.json", match="371 parameters, over "
            "MAX_PARAMETERS=300")


@pytest.mark.parametrize("edit, match", [
    (lambda s: s["network"]["layers"][1].update(weight=[row[:12] for row in s["network"]["layers"][1]["weight"]]),
     "do not chain"),
    (lambda s: s["network"]["layers"][1]["weight"][4].pop(), "has a row of 12, expected rows of 13"),
    (lambda s: s["network"]["layers"][0].update(bias=s["network"]["layers"][0]["bias"][:-1]), "has 12 entries"),
    (lambda s: s["normalisation"].update(xmin=s["normalisation"]["xmin"][:5]), "normalisation.xmin has 5 entries"),
    (lambda s: s.update(feature_order=s["feature_order"][:5]), "feature_order has 5 names but the model has 6"),
    (lambda s: s["network"]["layers"][0].update(weight="abc"), "network.layers[0].weight must be a list"),
    (lambda s: s["network"].update(layers="abc"), "network.layers must be a list"),
    (lambda s: s["network"].update(input_mapminmax=[1, 2]), "network.input_mapminmax must be an object"),
    (lambda s: s.update(network="abc"), "network must be an object"),
    (lambda s: s["normalisation"].update(xmax="abc"), "normalisation.xmax must be a list"),
    (lambda s: s["network"]["layers"][2]["bias"].__setitem__(0, "1.0"), "must hold numbers only"),
    (lambda s: s["network"]["layers"][2]["bias"].__setitem__(0, 10 ** 400), "beyond float64's range"),
    (lambda s: s["network"]["layers"][2]["bias"].__setitem__(0, 1e300), "beyond float32's range"),
    (lambda s: s["network"]["input_mapminmax"].update(ymin="-1"), "ymin must be a number"),
    (lambda s: s["network"]["layers"][0].update(activation="softmax"), "one activation and a softmax output"),
    (lambda s: s.update(class_order="abcdefg"), "class_order must be a list"),
    (lambda s: s.update(format_version="1"), "format_version must be an integer, got '1'"),
    (lambda s: s.update(format_version=2), "has format_version 2; this ur10fd reads 1 to 1"),
    (lambda s: s["normalisation"].update(xmin=s["normalisation"]["xmax"], xmax=s["normalisation"]["xmin"]),
     "xmax < xmin"),
    (lambda s: s.pop("normalisation"), "it has no normalisation"),
])
def test_malformed_exported_json_is_one_line(exported_json, tmp_path, edit, match):
    spec = copy.deepcopy(exported_json)
    edit(spec)
    path = write_json(tmp_path / "bad.json", spec)
    refused(load_exported_bpnn, path, path=path, match=match)


@pytest.mark.parametrize("edit, match", [
    (lambda c: c.update(format_version="2"), "format_version must be an integer, got '2'"),
    (lambda c: c.update(format_version=3), "has format_version 3; this ur10fd reads <= 2"),
    (lambda c: [s.__setitem__("net.2.weight", s["net.2.weight"][:, :12].clone()) for s in states(c)],
     "net.2.weight has shape (13, 12) but the declared model has (13, 13)"),
    (lambda c: [s.pop("net.4.bias", None) for s in states(c)], "missing ['net.4.bias']"),  # (one dict in a best.pt)
    (lambda c: [s.__setitem__("net.0.weight", s["net.0.weight"].to(torch.int32)) for s in states(c)],
     "net.0.weight is a torch.int32 tensor"),
    (lambda c: c["model"].update(in_features=7), "in_gain has shape (6,) but the declared model has (7,)"),
    (lambda c: c.update(class_names=c["class_names"][:6]), "class_names has 6 names but the model has 7"),
    (lambda c: c.update(feature_names=c["feature_names"] + ["w"]), "feature_names has 7 names but the model has 6"),
    (lambda c: c["scaler"].update(xmin=c["scaler"]["xmin"][:5]), "scaler xmin has shape (5,); the model has 6"),
    (lambda c: c["scaler"].update(xmin="abc"), "scaler xmin must be a floating-point tensor"),
    (lambda c: c["model"]["kwargs"].update(hidden="13"), "model.kwargs.hidden must be a list of integers"),
    (lambda c: c["model"].update(n_classes="7"), "model.n_classes must be an integer"),
    (lambda c: c["config"]["model"].update(hidden=[13, 14]), "its config's model"),
    (lambda c: c["optimizer"]["state"][0].update(exp_avg=torch.zeros(3)), "optimizer state exp_avg of net.0.weight"),
    (lambda c: c.update(model="bpnn"), "model must hold name, kwargs"),
])
def test_malformed_checkpoint_is_one_line(tiny_checkpoint, tmp_path, edit, match):
    bad = tampered(tiny_checkpoint, tmp_path / "bad.pt", edit)
    refused(checkpoint.load, bad, path=bad, match=match)


def test_rebuild_model_errors_are_one_line(original):
    ckpt = copy.deepcopy(original)
    ckpt["trainer"]["best_model_state"]["net.2.weight"] = torch.zeros(13, 12)
    refused(checkpoint.rebuild_model, ckpt, "best", "checkpoint 'x.pt'", match="checkpoint 'x.pt': its weights do not "
                                                                            "fit its declared model")
    ckpt["model"]["kwargs"]["hidden"] = [20000, 20000]
    refused(checkpoint.rebuild_model, ckpt, "best", "checkpoint 'x.pt'", match="over MAX_WIDTH")


def test_five_outputs_with_seven_class_names_are_refused_by_export(exported_json, exported_path, tiny_checkpoint,
                                                                   tmp_path):
    spec = copy.deepcopy(exported_json)
    out = spec["network"]["layers"][2]
    out["weight"], out["bias"] = out["weight"][:5], out["bias"][:5]
    js = write_json(tmp_path / "five.json", spec)
    refused(export, js, tmp_path / "a", path=js, match="class_order has 7 names but the model has 5")

    def five(c):
        c["model"]["n_classes"] = 5
        for s in states(c):
            s["net.4.weight"], s["net.4.bias"] = s["net.4.weight"][:5].clone(), s["net.4.bias"][:5].clone()
        for i in (4, 5):
            for k in ("exp_avg", "exp_avg_sq"):
                c["optimizer"]["state"][i][k] = c["optimizer"]["state"][i][k][:5].clone()
    pt = tampered(tiny_checkpoint, tmp_path / "five.pt", five)
    refused(export, pt, tmp_path / "b", path=pt, match="class_names has 7 names but the model has 5")
    # and in memory, past every loader: write_export itself refuses before writing a file
    d = load_diagnoser(exported_path)
    d.model.net[-1] = torch.nn.Linear(13, 5).double()
    refused(write_export, d, tmp_path / "c", match="the network has 5 outputs but 7 class names")
    assert not (tmp_path / "c").exists()
