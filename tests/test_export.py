"""Export for deployment (ur10fd.io.export): TorchScript and ONNX with the scaler folded in; their
outputs equal the checkpoint's. Needs onnx and onnxruntime (test extras)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
import torch

from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.io.export import ONNX_NAME, TORCHSCRIPT_NAME
from ur10fd.config.schema import ExportConfig
from ur10fd.jobs.exporting import export
from ur10fd.jobs.exporting import run_export as run
from ur10fd.learn.data import seed_dataset

REPO = Path(__file__).resolve().parent.parent
# torch 2.13 deprecates TorchScript (torch.jit.*); the issue asks for a TorchScript file all the same
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")


def outputs(out_dir: Path, X: torch.Tensor):
    ts = torch.jit.load(str(out_dir / TORCHSCRIPT_NAME))
    with torch.no_grad():
        l_ts, p_ts = ts(X)
    sess = ort.InferenceSession(str(out_dir / ONNX_NAME), providers=["CPUExecutionProvider"])
    l_ox, p_ox = sess.run(["logits", "posteriors"], {"features": X.numpy()})
    return l_ts, p_ts, torch.from_numpy(l_ox), torch.from_numpy(p_ox)


def wide_inputs(X: torch.Tensor) -> torch.Tensor:
    """The data set plus samples far outside the training bounds (the clip must be exported)."""
    span = X.max(0).values - X.min(0).values
    g = torch.Generator().manual_seed(7)
    return torch.cat((X, X[:100] + (torch.rand(100, X.shape[1], generator=g, dtype=torch.float64) - 0.5) * 6 * span))


def test_export_study_network_equals_checkpoint(tmp_path, exported_path):
    info = export(exported_path, tmp_path)
    d = load_diagnoser(exported_path)
    X, y = seed_dataset(200, 0.5)
    X = wide_inputs(X)
    ref_l = d.logits(X)
    ref_p = torch.softmax(ref_l, -1)
    l_ts, p_ts, l_ox, p_ox = outputs(tmp_path, X)
    assert l_ts.dtype == torch.float64 and l_ox.dtype == torch.float64
    assert torch.equal(l_ts, ref_l) and torch.equal(p_ts, ref_p)
    assert torch.allclose(l_ox, ref_l, rtol=0, atol=1e-12) and torch.allclose(p_ox, ref_p, rtol=0, atol=1e-12)
    assert (p_ox[:7000].argmax(1) == y).double().mean() >= 0.997
    meta = json.loads((tmp_path / "export.json").read_text())
    assert meta["class_names"][0] == "no_fault" and meta["input"]["name"] == "features"
    assert meta["check"]["onnx_posteriors"] <= 1e-12 and info["check"] == meta["check"]


def test_export_checkpoint_equals_checkpoint(tmp_path, tiny_checkpoint):
    export(tiny_checkpoint, tmp_path)
    d = load_diagnoser(tiny_checkpoint)
    X = wide_inputs(seed_dataset(50, 0.5)[0])
    ref_l = d.logits(X)
    l_ts, p_ts, l_ox, p_ox = outputs(tmp_path, X)
    assert l_ts.dtype == torch.float32 and l_ox.dtype == torch.float32
    assert torch.equal(l_ts, ref_l)
    assert torch.allclose(l_ox, ref_l, rtol=0, atol=1e-5)
    assert d.calibration.kind == "temperature"  # the posteriors are the calibrated ones diagnose() returns
    assert torch.allclose(p_ox, torch.softmax(d.calibrated(ref_l), -1).float(), rtol=0, atol=1e-6)
    assert torch.allclose(p_ts, torch.softmax(d.calibrated(ref_l), -1).float(), rtol=0, atol=1e-6)


def test_onnx_batch_is_dynamic(tmp_path, exported_path):
    export(exported_path, tmp_path, check=False)
    sess = ort.InferenceSession(str(tmp_path / ONNX_NAME), providers=["CPUExecutionProvider"])
    d = load_diagnoser(exported_path)
    X = seed_dataset(50, 0.5)[0]
    for n in (1, 3, 1750):
        (p,) = sess.run(["posteriors"], {"features": X[:n].numpy()})
        np.testing.assert_allclose(p, torch.softmax(d.logits(X[:n]), -1).numpy(), rtol=0, atol=1e-12)


def test_export_config_errors(tmp_path):
    from omegaconf import OmegaConf

    with pytest.raises(ValueError, match="checkpoint is required"):
        run(OmegaConf.structured(ExportConfig), tmp_path)
    with pytest.raises(ValueError, match=r"checkpoint='/nope.pt' is not allowed: must be a shipped model"):
        run(OmegaConf.structured(ExportConfig(checkpoint="/nope.pt")), tmp_path)


def test_export_cli(tmp_path, exported_path):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-m", "ur10fd.export", f"checkpoint={exported_path}",
                        f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "wrote diagnoser.torchscript.pt and diagnoser.onnx" in r.stdout
    assert {TORCHSCRIPT_NAME, ONNX_NAME, "export.json"} <= {p.name for p in (tmp_path / "run").iterdir()}


def test_export_of_a_confident_model_with_large_logits(tmp_path, tiny_checkpoint):
    """Trained nets reach logits of tens: the float32 check is relative to their size."""
    import torch

    from ur10fd.jobs.exporting import export

    ckpt = torch.load(tiny_checkpoint, weights_only=True)
    for state in (ckpt["model"]["state"], ckpt["trainer"]["best_model_state"]):
        last = sorted(k for k in state if k.endswith(".weight"))[-1]
        state[last] = state[last] * 60.0
    big = tmp_path / "big.pt"
    from ur10fd.io.checkpoint import save_atomic

    save_atomic(ckpt, big)  # with a fresh content digest: torch.save would keep the old one, and be refused
    info = export(big, tmp_path / "out")
    assert info["check"]["onnx_logits"] <= info["check"]["tolerance"]
    assert info["check"]["tolerance"] > 1e-5  # scaled with the logits


def test_a_full_disk_during_export_leaves_the_earlier_export_whole(tmp_path, exported_path, monkeypatch):
    """Issue 23: the disk fills while the ONNX file is written (a partial file, then ENOSPC): one
    line, no partial or temporary file, and the earlier export in the folder (overwrite=true)
    still whole, its files matching its export.json's digests."""
    import errno
    import hashlib

    from omegaconf import OmegaConf

    out = tmp_path / "exp"
    export(exported_path, out, check=False)
    before = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in out.iterdir()}

    def full(module, args, f, *a, **kw):
        Path(f).write_bytes(b"\x08\x07partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(torch.onnx, "export", full)
    cfg = OmegaConf.structured(ExportConfig(checkpoint=str(exported_path), out_dir=str(out), overwrite=True))
    with pytest.raises(ValueError) as e:
        run(cfg, tmp_path / "hydra")
    assert "No space left on device" in str(e.value) and "\n" not in str(e.value)
    assert {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in out.iterdir()} == before
    meta = json.loads((out / "export.json").read_text())
    assert meta["sha256"]["onnx"] == before[ONNX_NAME] and meta["sha256"]["torchscript"] == before[TORCHSCRIPT_NAME]


@pytest.mark.slow  # make test-all (CI): the shipped sequence model's scenario data set is built for the check
def test_a_sequence_model_exports_with_digests_and_a_time_axis(tmp_path):
    """Issue 23: a sequence model (the shipped workspace_seq) exports like a per-sample one:
    export.json with each file's SHA-256, the files loaded through the digest check, their
    outputs over (batch, time, F) windows of another length than the export's example equal the
    checkpoint's causal run of each window."""
    from ur10fd.io.export import load_torchscript, onnx_session

    info = export("workspace_seq", tmp_path, check=True)
    assert info["sequence"] and info["input"]["shape"][:2] == ["batch", "time"] and info["sample_hz"] == 125.0
    assert info["check"]["n_samples"] > 1000
    d = load_diagnoser("workspace_seq")
    F = info["input"]["shape"][2]
    X = torch.randn(3, 57, F, generator=torch.Generator().manual_seed(2), dtype=torch.float64) * 0.1
    X = X + d.scaler.mean if hasattr(d.scaler, "mean") else X
    ts = load_torchscript(tmp_path / TORCHSCRIPT_NAME, export_json=tmp_path / "export.json")
    with torch.no_grad():
        l_ts, _ = ts(X)
    ref = torch.stack([d.logits(x) for x in X])  # each window as one motion, causal from its first sample
    tol = 1e-5 * max(1.0, float(ref.abs().max()))
    assert l_ts.shape == (3, 57, len(d.class_names)) and float((l_ts - ref).abs().max()) <= tol
    sess = onnx_session(tmp_path / ONNX_NAME, export_json=tmp_path / "export.json")
    l_ox, _ = sess.run(["logits", "posteriors"], {"features": X.numpy()})
    assert float((torch.from_numpy(l_ox) - ref).abs().max()) <= tol  # float32: ~7 digits of the largest logit
