"""Export for deployment: ``python -m ur10fd.io.export checkpoint=PATH`` writes the diagnoser as
TorchScript and ONNX, the scaler (``minmax`` or ``zscore``) folded in, so a deployment needs neither
ur10fd nor its fitted values: raw features ``(N, F)`` float64 in feature units -> ``logits`` and
``posteriors`` ``(N, C)``. (Residual feature kinds need the nominal pose of the commanded joints
to compute those features: the files take the features, not the poses.)

- ``diagnoser.torchscript.pt``: ``torch.jit.load(path)(features) -> (logits, posteriors)``;
- ``diagnoser.onnx``: input ``features``, outputs ``logits``, ``posteriors``, dynamic batch;
- ``export.json``: feature and class names, dtypes, the source checkpoint, each file's SHA-256
  (``sha256``: ``torchscript``, ``onnx``), and the largest difference of each file's outputs from
  the checkpoint's on the scenario's data set.

The project loads the files with :func:`load_torchscript` and :func:`onnx_session`, which check
the file against the SHA-256 the ``export.json`` beside it records (or one given) and refuse a
file that differs in one line naming it and both digests. The TorchScript module's parameters do
not require grad: its outputs convert with ``.numpy()`` outside ``torch.no_grad()``.

The graph is the checkpoint's own computation (:meth:`ur10fd.io.checkpoint.Diagnoser.logits`): scale
in float64 with the training values, ``(f - offset) / scale`` (min-max: ``xmin`` and the span,
clipped to [0, 1]; z-score: the mean and std, clipped to [-clip, clip] if the scaler clips), cast
to the network's dtype, network, softmax; a ``fault_class`` checkpoint's posterior calibration
(:attr:`Diagnoser.calibration`) is folded in too: ``logits`` stay the network's raw outputs,
``posteriors`` are the calibrated ones :meth:`Diagnoser.diagnose` returns (computed in float64,
given in the network's dtype), and ``export.json`` records it (``calibration``).
"""

from __future__ import annotations

import copy
import hashlib
import io
import json
import warnings
from pathlib import Path
from typing import Optional

import torch
from torch import nn

from ur10fd.io.checkpoint import Diagnoser
from ur10fd.io.jsonio import write_json
from ur10fd.learn.normalisation import MinMaxScaler, ZScoreScaler

TORCHSCRIPT_NAME = "diagnoser.torchscript.pt"
ONNX_NAME = "diagnoser.onnx"


def folded_scaler(diagnoser: Diagnoser) -> tuple[torch.Tensor, torch.Tensor, Optional[tuple[float, float]]]:
    """The diagnoser's scaler as ``(offset (F,), scale (F,), (lo, hi) or None)`` float64, the
    arithmetic of its ``transform``: ``u = (f - offset) / scale``, clipped to [lo, hi]; a scaler
    of another kind is refused in one line."""
    sc = diagnoser.scaler
    if isinstance(sc, MinMaxScaler):
        return sc.xmin, torch.clamp(sc.xmax - sc.xmin, min=sc.eps), (0.0, 1.0) if sc.clip else None
    if isinstance(sc, ZScoreScaler):
        return sc.mean, torch.clamp(sc.std, min=sc.eps), None if sc.clip is None else (-sc.clip, sc.clip)
    raise ValueError(f"{diagnoser.source or 'the diagnoser'}: a {getattr(sc, 'kind', type(sc).__name__)} scaler "
                     "cannot be exported (minmax and zscore can)")


class DeployedDiagnoser(nn.Module):
    """Raw features (N, F) float64 -> (logits (N, C), posteriors (N, C)) in the network's dtype,
    the scaler folded in as buffers (``offset``, ``scale``)."""

    def __init__(self, diagnoser: Diagnoser):
        super().__init__()
        offset, scale, clip = folded_scaler(diagnoser)
        self.register_buffer("offset", offset.to(torch.float64).clone())
        self.register_buffer("scale", scale.to(torch.float64).clone())
        self.clip = clip is not None
        self.lo, self.hi = clip if clip is not None else (0.0, 0.0)
        self.model = diagnoser.model
        self.dtype = next(diagnoser.model.parameters()).dtype
        cal = getattr(diagnoser, "calibration", None)  # the posterior calibration diagnose() applies
        self.calibration = "none" if cal is None or cal.is_identity else cal.kind
        if self.calibration == "temperature":
            self.register_buffer("cal_temperature", torch.tensor(cal.temperature, dtype=torch.float64))
        elif self.calibration == "vector":
            self.register_buffer("cal_scale", torch.tensor(cal.scale, dtype=torch.float64))
            self.register_buffer("cal_bias", torch.tensor(cal.bias, dtype=torch.float64))

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        u = (features.to(torch.float64) - self.offset) / self.scale
        if self.clip:
            u = u.clamp(self.lo, self.hi)
        logits = self.model(u.to(self.dtype))
        if self.calibration == "temperature":
            return logits, torch.softmax(logits.to(torch.float64) / self.cal_temperature, dim=-1).to(self.dtype)
        if self.calibration == "vector":
            z = self.cal_scale * torch.log_softmax(logits.to(torch.float64), dim=-1) + self.cal_bias
            return logits, torch.softmax(z, dim=-1).to(self.dtype)
        return logits, torch.softmax(logits, dim=-1)


def max_diff(a: torch.Tensor, b: torch.Tensor) -> float:
    """Largest absolute difference; ``inf`` if a value of either is NaN or infinite (a NaN
    difference is a failure, never smaller than a tolerance), or if the shapes differ."""
    a, b = a.to(torch.float64), b.to(torch.float64)
    if a.shape != b.shape:
        return float("inf")
    if a.numel() == 0:
        return 0.0
    if not (bool(torch.isfinite(a).all()) and bool(torch.isfinite(b).all())):
        return float("inf")
    return float((a - b).abs().max())


def write_export(diagnoser: Diagnoser, out_dir: str | Path, opset: int = 17, source: str = "",
                 check_features: Optional[torch.Tensor] = None) -> dict:
    """Write the TorchScript and ONNX files of ``diagnoser`` into ``out_dir``, checked on
    ``check_features`` (raw features (M, F), a sequence model's (B, T, F); None: not checked);
    returns the content of ``export.json``. A sequence model's files take ``features`` (batch,
    time, F), each row one motion run causally from its first sample, and give (batch, time, C).

    The files are written under temporary names, hashed, checked and only then renamed into place,
    ``export.json`` last: a failure (a full disk, a check that fails) leaves no partial file and
    no earlier export's files mixed with new ones (the temporary files are removed)."""
    out_dir = Path(out_dir)
    module = inference_module(diagnoser)
    F = module.offset.shape[0]
    sequence = bool(getattr(diagnoser, "sequence", False))
    example = torch.zeros((2, 16, F) if sequence else (2, F), dtype=torch.float64)
    check_diagnoser(diagnoser, module, example)
    try:
        import onnx  # noqa: F401  (the exporter needs it)
    except ImportError:
        raise ValueError("ONNX export needs the onnx package (pip install onnx onnxruntime)") from None
    out_dir.mkdir(parents=True, exist_ok=True)
    ts_path, onnx_path = out_dir / TORCHSCRIPT_NAME, out_dir / ONNX_NAME
    ts_tmp, onnx_tmp = out_dir / f".{TORCHSCRIPT_NAME}.tmp", out_dir / f".{ONNX_NAME}.tmp"
    axes = {0: "batch", 1: "time"} if sequence else {0: "batch"}
    try:
        with torch.no_grad(), warnings.catch_warnings():
            # torch 2.13 deprecates TorchScript (it still works); a sequence model's shape checks warn when traced
            warnings.simplefilter("ignore")
            scripted = torch.jit.trace(module, (example,), check_trace=False)
            scripted.save(str(ts_tmp))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                torch.onnx.export(module, (example,), str(onnx_tmp), dynamo=False, opset_version=int(opset),
                                  input_names=["features"], output_names=["logits", "posteriors"],
                                  dynamic_axes={"features": axes, "logits": axes, "posteriors": axes})
        digests = {"torchscript": file_sha256(ts_tmp), "onnx": file_sha256(onnx_tmp)}
        check = (verify(diagnoser, ts_tmp, onnx_tmp, check_features, sha256=digests)
                 if check_features is not None else None)
        ts_tmp.replace(ts_path)
        onnx_tmp.replace(onnx_path)
    finally:
        for p in (ts_tmp, onnx_tmp):
            p.unlink(missing_ok=True)
    shape = ["batch", "time", F] if sequence else ["batch", F]
    info = {
        "source": source or diagnoser.source, "kind": diagnoser.kind, "feature": diagnoser.feature,
        "feature_names": list(diagnoser.scaler.feature_names) or None, "class_names": diagnoser.class_names,
        "sequence": sequence,
        "input": {"name": "features", "shape": shape, "dtype": "float64", "units": "feature units (raw)"},
        "outputs": {"logits": str(module.dtype).replace("torch.", ""), "posteriors": str(module.dtype).replace("torch.", "")},
        "torchscript": str(ts_path), "onnx": str(onnx_path),
        "sha256": digests, "opset": int(opset),
        "scaler": _scaler_info(diagnoser.scaler),
        "calibration": diagnoser.calibration.summary(),
    }
    if sequence:
        info["sample_hz"] = diagnoser.sample_hz  # the rate its time axis must have (the training rate)
    if check is not None:
        info["check"] = check
    write_json(out_dir / "export.json", info)
    return info


def reference_logits(diagnoser: Diagnoser, X: torch.Tensor) -> torch.Tensor:
    """The checkpoint's own logits of raw features ``X``: (M, F) -> (M, C) (:meth:`Diagnoser.logits`),
    or a sequence model's (B, T, F) -> (B, T, C), each row one motion from its first sample."""
    if X.ndim == 3:
        dtype = next(diagnoser.model.parameters()).dtype
        with torch.no_grad():
            return diagnoser.model(diagnoser.scaler(X.to(torch.float64)).to(dtype))
    return diagnoser.logits(X)


def inference_module(diagnoser: Diagnoser) -> DeployedDiagnoser:
    """The :class:`DeployedDiagnoser` that is exported: in eval mode, on a copy of the network whose
    parameters do not require grad (the files' outputs then need no ``torch.no_grad()``; the
    diagnoser's own model is left as it was)."""
    module = DeployedDiagnoser(diagnoser)
    module.model = copy.deepcopy(diagnoser.model)
    return module.eval().requires_grad_(False)


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _role(path: Path) -> str:
    return "onnx" if path.suffix == ".onnx" else "torchscript"


def expected_sha256(path: str | Path, export_json: Optional[str | Path] = None) -> tuple[str, str]:
    """(the SHA-256 the export's ``export.json`` records for the exported file ``path``, where it is
    recorded); ``export_json`` defaults to the one beside the file. A one-line ``ValueError`` if
    there is none or it records no digest (an export of an older ur10fd)."""
    path = Path(path)
    meta_path = Path(export_json) if export_json is not None else path.parent / "export.json"
    if not meta_path.is_file():
        raise ValueError(f"{path}: no export.json beside it records its SHA-256, so it cannot be checked: give "
                         "sha256= (or export_json=), or export it again (python -m ur10fd.export)")
    try:
        meta = json.loads(meta_path.read_text())
        digest = meta["sha256"][_role(path)] if isinstance(meta, dict) and "sha256" in meta else None
    except (OSError, ValueError, TypeError, KeyError) as exc:
        raise ValueError(f"{meta_path}: cannot be read as an export.json ({type(exc).__name__}): export "
                         f"{path.name} again") from None
    if not isinstance(digest, str):
        raise ValueError(f"{meta_path} records no SHA-256 for {path.name} (an export of an older ur10fd): export it "
                         "again (python -m ur10fd.export)")
    return digest.lower(), str(meta_path)


def checked_bytes(path: str | Path, sha256: Optional[str] = None, export_json: Optional[str | Path] = None) -> bytes:
    """The bytes of the exported file ``path`` once their SHA-256 is the one expected (``sha256``,
    else :func:`expected_sha256`); a file that differs is refused in one line naming it, the
    expected and the found digest. The bytes checked are the bytes loaded (read once)."""
    path = Path(path)
    if sha256 is not None:
        expected, where = str(sha256).lower(), "given as sha256="
    else:
        expected, meta_path = expected_sha256(path, export_json)
        where = f"recorded in {meta_path}"
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the exported file ({exc.strerror or type(exc).__name__})") from None
    found = hashlib.sha256(data).hexdigest()
    if found != expected:
        raise ValueError(f"{path}: SHA-256 {found} does not match {expected} ({where}): the file changed after it "
                         "was exported; export it again")
    return data


def load_torchscript(path: str | Path, sha256: Optional[str] = None, export_json: Optional[str | Path] = None):
    """The exported TorchScript diagnoser (``features -> (logits, posteriors)``), its SHA-256
    checked first (:func:`checked_bytes`)."""
    data = checked_bytes(path, sha256, export_json)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # torch 2.13 deprecates TorchScript; it still works
        return torch.jit.load(io.BytesIO(data))


def onnx_session(path: str | Path, sha256: Optional[str] = None, export_json: Optional[str | Path] = None,
                 providers: tuple[str, ...] = ("CPUExecutionProvider",)):
    """An ONNX Runtime session of the exported ONNX diagnoser (input ``features``, outputs
    ``logits``, ``posteriors``), its SHA-256 checked first (:func:`checked_bytes`)."""
    data = checked_bytes(path, sha256, export_json)
    try:
        import onnxruntime as ort
    except ImportError:
        raise ValueError("running the ONNX file needs onnxruntime (pip install onnxruntime)") from None
    return ort.InferenceSession(data, providers=list(providers))


def _scaler_info(sc) -> dict:
    """export.json's ``scaler``: min-max ``{xmin, xmax, clip}`` as before, z-score ``{kind, mean, std, clip}``."""
    if isinstance(sc, ZScoreScaler):
        return {"kind": "zscore", "mean": sc.mean.tolist(), "std": torch.clamp(sc.std, min=sc.eps).tolist(),
                "clip": sc.clip}
    return {"xmin": sc.xmin.tolist(), "xmax": sc.xmax.tolist(), "clip": sc.clip}


def check_diagnoser(diagnoser: Diagnoser, module: DeployedDiagnoser, example: torch.Tensor) -> None:
    """Before a file is written: one output per class name, finite bounds and weights."""
    where = diagnoser.source or "the diagnoser"
    names = list(diagnoser.class_names or [])
    with torch.no_grad():
        try:
            logits, _ = module(example)
        except RuntimeError as exc:
            raise ValueError(f"{where}: the network does not take its scaler's {example.shape[1]} features: "
                             f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    if logits.shape[-1] != len(names):
        raise ValueError(f"{where}: the network has {logits.shape[-1]} outputs but {len(names)} class names "
                         f"({', '.join(map(str, names)) or 'none'}); refusing to export it")
    tensors = {"scaler offset": module.offset, "scaler scale": module.scale,
               **{f"model {k}": v for k, v in diagnoser.model.state_dict().items()}}
    for name, t in tensors.items():
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            raise ValueError(f"{where}: {name} has {int((~torch.isfinite(t)).sum())} non-finite values; "
                             "refusing to export a broken model")


def verify(diagnoser: Diagnoser, ts_path: Path, onnx_path: Path, X: torch.Tensor,
           sha256: Optional[dict] = None) -> dict:
    """Largest differences of the exported files' outputs from the checkpoint's, on the raw
    features ``X`` (M, F); raises if one exceeds 1e-12 (float64 network) or 1e-5 (float32), relative
    to the size of the logits (a trained net's logits reach tens; float32 keeps ~7 digits). A NaN
    or infinite output, the checkpoint's or a file's, is a failure (:func:`max_diff`: ``inf``).
    ``sha256`` (``{"torchscript": ..., "onnx": ...}``, as :func:`write_export` records them): each
    file is checked against its digest before it is run (:func:`checked_bytes`)."""
    ref_logits = reference_logits(diagnoser, X)
    bad = torch.nonzero(~torch.isfinite(ref_logits).reshape(-1, ref_logits.shape[-1]).all(dim=-1)).flatten()
    if bad.numel():
        raise ValueError(f"the checkpoint's own logits are not finite on {bad.numel()} of {X.shape[0]} check samples "
                         f"(sample {int(bad[0])} first); the files are written but cannot be verified")
    ref_post = torch.softmax(diagnoser.calibrated(ref_logits), -1)
    dtype = ref_logits.dtype
    tol = (1e-12 if dtype == torch.float64 else 1e-5) * max(1.0, float(ref_logits.abs().max()))
    if sha256 is not None:
        ts = load_torchscript(ts_path, sha256=sha256["torchscript"])
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            ts = torch.jit.load(str(ts_path))
    with torch.no_grad():
        l_ts, p_ts = ts(X)
    out = {"n_samples": int(X.shape[:-1].numel()), "tolerance": tol,
           "torchscript_logits": max_diff(l_ts, ref_logits), "torchscript_posteriors": max_diff(p_ts, ref_post)}
    try:
        import onnxruntime as ort
    except ImportError:
        out["onnx"] = "not checked: onnxruntime is not installed"
    else:
        if sha256 is not None:
            sess = onnx_session(onnx_path, sha256=sha256["onnx"])
        else:
            sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
        l_ox, p_ox = sess.run(["logits", "posteriors"], {"features": X.numpy()})
        out["onnx_logits"] = max_diff(torch.from_numpy(l_ox), ref_logits)
        out["onnx_posteriors"] = max_diff(torch.from_numpy(p_ox), ref_post)
    worst = max(v for k, v in out.items() if k.endswith(("_logits", "_posteriors")))
    if not worst <= tol:  # NaN-proof: a NaN is not <= anything
        raise ValueError(f"exported outputs differ from the checkpoint's by {worst:.3g} (> {tol:.3g}); "
                         f"the files are written but do not reproduce it: {out}")
    return out


