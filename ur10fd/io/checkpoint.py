"""Checkpoints: written atomically, loadable with ``torch.load(weights_only=True)``, verified on load.

A checkpoint is a plain dict of tensors and Python containers::

    format_version, ur10fd_version, epoch,
    model: {name, kwargs, in_features, n_classes, state}, optimizer: state,
    trainer: {best_val_loss, best_epoch, bad_epochs, history, best_model_state},
    rng: {torch, python, numpy, source}, config (plain dict), scaler (state dict),
    feature_names, class_names, digest, calibration (optional)

``digest`` (format 2) is the SHA-256 of everything else (:func:`content_digest`), written by
:func:`save_atomic` and verified by :func:`load`: ``torch.load`` does not check the zip's CRCs,
so without it one flipped bit loads as a silently changed model. :func:`load` also checks the
declared architecture against the stored tensors and the size bounds of
:mod:`ur10fd.learn.models` before anything is built, and refuses a model with a non-finite
weight, buffer or scaler bound. Every refusal is a one-line ``ValueError`` naming the file.

:func:`rebuild_model` turns one back into a ready model and scaler for a later experiment;
:func:`load_diagnoser` into a :class:`Diagnoser` (``diagnose(q_cmd_rad, pose)`` -> posteriors for
a per-sample ``fault_class`` model; for a sequence model or another task a mapping of
``posteriors`` / ``joint_prob`` / ``offset_deg``).
The scaler's state names its ``kind`` (``minmax``, ``zscore``); a state without one is min-max
(every checkpoint written before the ``scaler/`` group).

``calibration`` (a ``fault_class`` model's ``best.pt``): the posterior calibration fitted on the
validation split at the end of training, a small versioned entry
(:meth:`ur10fd.learn.posterior_calibration.PosteriorCalibration.to_entry`: ``version``, ``kind``
temperature / vector / none, ``temperature``, ``scale`` / ``bias``, what it was fitted on),
checked by :func:`load`; a checkpoint without one (written before it, a ``last.pt``) is served
uncalibrated (``T = 1``), and :attr:`Diagnoser.calibration` says so.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import math
import os
import random
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np
import torch

from ur10fd import _checks
from ur10fd.learn.models import MAX_PARAMETERS, build_model, check_widths, nonfinite
from ur10fd.learn.normalisation import SCALERS, Scaler, scaler_from_state
from ur10fd.learn.posterior_calibration import PosteriorCalibration, uncalibrated

#: 2: a content digest (``digest``) in every file; 1 (read still): none.
FORMAT_VERSION = 2
REQUIRED = ("format_version", "model", "config", "scaler", "feature_names", "class_names", "epoch")
#: Floating dtypes a stored model tensor may have.
MODEL_DTYPES = (torch.float16, torch.bfloat16, torch.float32, torch.float64)


# --------------------------------------------------------------------------------------------
# The content digest
# --------------------------------------------------------------------------------------------
def _put(h, tag: bytes, data: bytes) -> None:
    h.update(tag + len(data).to_bytes(8, "little") + data)


def _leaf_json(x) -> bytes:
    return json.dumps(x, sort_keys=True, separators=(",", ":"), allow_nan=True).encode()


def _feed(h, x) -> None:
    """Hash ``x`` canonically: dicts by sorted key, lists and tuples in order, tensors as dtype,
    shape and bytes, other leaves as canonical JSON (their type and repr if JSON has none)."""
    if isinstance(x, torch.Tensor):
        t = x.detach()
        if t.layout != torch.strided:
            raise TypeError(f"a {t.layout} tensor cannot be digested")
        t = t.cpu().contiguous().reshape(-1)
        _put(h, b"T", f"{t.dtype}|{tuple(x.shape)}".encode())
        _put(h, b"B", t.view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    elif isinstance(x, dict):
        keys = sorted(((_leaf_json(k) if isinstance(k, (str, int, float, bool)) or k is None
                        else f"{type(k).__qualname__}:{k!r}".encode()), k) for k in x)
        _put(h, b"D", str(len(keys)).encode())
        for enc, k in keys:
            _put(h, b"K", enc)
            _feed(h, x[k])
    elif isinstance(x, (list, tuple)):
        _put(h, b"L", str(len(x)).encode())
        for v in x:
            _feed(h, v)
    elif isinstance(x, (str, int, float, bool)) or x is None:
        _put(h, b"J", _leaf_json(x))
    elif isinstance(x, (bytes, bytearray)):
        _put(h, b"Y", bytes(x))
    else:  # torch.dtype, torch.device, ...: what weights_only can hold besides the above
        _put(h, b"O", f"{type(x).__module__}.{type(x).__qualname__}:{x!r}".encode())


def content_digest(ckpt: dict) -> str:
    """SHA-256 (hex) of every entry of ``ckpt`` but ``digest``: the model and best-model states,
    the optimiser state, the RNG states, the scaler, the config and every other value, in a
    canonical order (sorted keys; tensors by dtype, shape and bytes; other leaves as JSON)."""
    h = hashlib.sha256()
    _feed(h, {k: v for k, v in ckpt.items() if k != "digest"})
    return h.hexdigest()


def save_atomic(obj: Any, path: Path) -> None:
    """torch.save to a temp file in the same folder, fsync, then rename over ``path``: a crash
    leaves either the old file or the new one, never half of one. A checkpoint (a dict with a
    ``format_version``) is written with its :func:`content_digest` as ``digest`` (``obj`` itself
    is not changed)."""
    path = Path(path)
    if isinstance(obj, dict) and "format_version" in obj:
        obj = {**obj, "digest": content_digest(obj)}
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            torch.save(obj, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename in (None, tmp):  # e.g. ENOSPC: name the checkpoint
            exc.filename = str(path)
        raise
    try:  # make the rename itself durable
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass


def rng_state(source_state: dict | None = None) -> dict:
    np_state = np.random.get_state()
    return {
        "torch": torch.get_rng_state(),
        "python": random.getstate(),
        "numpy": {"kind": np_state[0], "keys": torch.from_numpy(np_state[1].astype(np.int64)), "pos": int(np_state[2]),
                  "has_gauss": int(np_state[3]), "cached": float(np_state[4])},
        "source": source_state,
    }


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    py = state["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))
    n = state["numpy"]
    np.random.set_state((n["kind"], n["keys"].numpy().astype(np.uint32), n["pos"], n["has_gauss"], n["cached"]))


# --------------------------------------------------------------------------------------------
# Loading and checking
# --------------------------------------------------------------------------------------------
def _first_line(exc: BaseException) -> str:
    return _checks.one_line(exc, with_type=True)


def load(path: str | Path, sha256: Optional[str] = None) -> dict:
    """Load and check a ur10fd checkpoint; one-line ValueError for anything wrong with it.

    Checked, in this order: it reads (any error of ``torch.load`` is one line); it is a ur10fd
    checkpoint of a format this ur10fd reads; its ``digest`` matches its content (format >= 2;
    format 1 has none); the declared model (``model.kwargs``, ``in_features``, ``n_classes``) is
    within the size bounds and is what the stored states hold, tensor by tensor, before any model
    is built; names and scaler bounds have one entry per feature / class; every model weight,
    buffer and scaler bound is finite. ``sha256``: the file's expected SHA-256 (a shipped model's).
    """
    path = Path(path)
    where = f"checkpoint {str(path)!r}"
    if not path.is_file():
        raise ValueError(f"{where} does not exist")
    try:
        if sha256 is not None:
            data = path.read_bytes()
            got = hashlib.sha256(data).hexdigest()
            if got != sha256:
                raise ValueError(f"{where}: its sha256 {got} differs from the {sha256} recorded for this shipped "
                                 "model (the package's file is damaged or was changed: reinstall ur10fd)")
            ckpt = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
        else:
            ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # zip, unpickling, decoding errors ...: whatever a damaged file raises
        if type(exc) is ValueError and str(exc).startswith(where):
            raise
        raise ValueError(f"{where} cannot be read as a ur10fd checkpoint: {_first_line(exc)}") from None
    if not isinstance(ckpt, dict) or any(k not in ckpt for k in REQUIRED):
        missing = [k for k in REQUIRED if not isinstance(ckpt, dict) or k not in ckpt]
        raise ValueError(f"{where} is not a ur10fd checkpoint (missing {', '.join(missing)})")
    version = ckpt["format_version"]
    if not isinstance(version, int) or isinstance(version, bool):
        raise ValueError(f"{where}: format_version must be an integer, got {repr(version)[:60]}")
    if version > FORMAT_VERSION:
        raise ValueError(f"{where} has format_version {version}; this ur10fd reads <= {FORMAT_VERSION}")
    try:
        verify_digest(ckpt, where)
        check_checkpoint(ckpt, where)
    except Exception as exc:
        if type(exc) is ValueError:
            raise
        # a value of a type no check expected: still one line
        raise ValueError(f"{where} is not a well-formed ur10fd checkpoint: {_first_line(exc)}") from None
    return ckpt


def verify_digest(ckpt: dict, where: str = "checkpoint") -> None:
    """The recorded ``digest`` equals the content's (required from format 2 on)."""
    recorded = ckpt.get("digest")
    if recorded is None:
        if ckpt["format_version"] >= 2:
            raise ValueError(f"{where} has format_version {ckpt['format_version']} but no content digest; "
                             "refusing an unverifiable file")
        return
    if not isinstance(recorded, str) or content_digest(ckpt) != recorded:
        raise ValueError(f"{where}: its content does not match its digest (the file is damaged or was changed "
                         "after it was written); refusing it")


def _int(x, what: str, where: str) -> int:
    if not isinstance(x, int) or isinstance(x, bool):
        raise ValueError(f"{where}: {what} must be an integer, got {x!r}"[:300])
    return x


def declared_shapes(spec: dict, where: str = "checkpoint") -> tuple[dict, list]:
    """The state-dict shapes ``{key: torch.Size}`` and parameter names of the model ``spec``
    (``{name, kwargs, in_features, n_classes}``) declares, built on the meta device (no memory)
    after its widths were checked against the size bounds; one-line ``ValueError`` otherwise."""
    if not isinstance(spec, dict) or not {"name", "kwargs", "in_features", "n_classes", "state"} <= set(spec):
        raise ValueError(f"{where}: model must hold name, kwargs, in_features, n_classes, state")
    name, kwargs = spec["name"], spec["kwargs"]
    if not isinstance(name, str) or not isinstance(kwargs, dict) or not all(isinstance(k, str) for k in kwargs):
        raise ValueError(f"{where}: model.name must be a string and model.kwargs a dict of named values")
    F = _int(spec["in_features"], "model.in_features", where)
    C = _int(spec["n_classes"], "model.n_classes", where)
    if F < 1 or C < 2:
        raise ValueError(f"{where}: model declares in_features={F}, n_classes={C}; need >= 1 and >= 2")
    hidden = kwargs.get("hidden")
    if hidden is not None:
        ints = isinstance(hidden, (list, tuple)) and all(isinstance(h, int) and not isinstance(h, bool) for h in hidden)
        if not ints:
            raise ValueError(f"{where}: model.kwargs.hidden must be a list of integers, got {hidden!r}"[:300])
        if any(h < 1 for h in hidden):
            raise ValueError(f"{where}: model.kwargs.hidden widths must be >= 1, got {list(hidden)}"[:300])
        check_widths([F, *hidden, C], where)  # arithmetic only: before anything of those sizes exists
    else:
        check_widths([F, C], where)
    try:
        with torch.device("meta"):
            meta = build_model(name, F, C, **kwargs)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    n_params = sum(p.numel() for p in meta.parameters())
    if n_params > MAX_PARAMETERS:
        raise ValueError(f"{where}: model has {n_params} parameters, over MAX_PARAMETERS={MAX_PARAMETERS} "
                         "(ur10fd.learn.models); refusing to build it")
    return {k: v.shape for k, v in meta.state_dict().items()}, [k for k, _ in meta.named_parameters()]


def _check_state(state, shapes: dict, what: str, where: str) -> None:
    if not isinstance(state, dict) or not all(isinstance(k, str) for k in state):
        raise ValueError(f"{where}: {what} must be a dict of named tensors")
    missing, extra = [k for k in shapes if k not in state], [k for k in state if k not in shapes]
    if missing or extra:
        raise ValueError(f"{where}: {what} does not match the declared model (missing {missing or 'none'}, "
                         f"unexpected {extra or 'none'})"[:400])
    for k, shape in shapes.items():
        t = state[k]
        if not isinstance(t, torch.Tensor) or t.layout != torch.strided or t.dtype not in MODEL_DTYPES:
            got = f"a {t.dtype} tensor" if isinstance(t, torch.Tensor) else f"a {type(t).__name__}"
            raise ValueError(f"{where}: {what} {k} is {got}; expected a dense floating-point tensor")
        if t.shape != shape:
            raise ValueError(f"{where}: {what} {k} has shape {tuple(t.shape)} but the declared model has "
                             f"{tuple(shape)}")
        bad = nonfinite(t)
        if bad:
            raise ValueError(f"{where}: {what} {k} has {bad} non-finite values; refusing a broken model")


def check_checkpoint(ckpt: dict, where: str = "checkpoint") -> None:
    """The structural, size and finiteness checks of :func:`load` (after the digest)."""
    spec = ckpt["model"]
    shapes, param_names = declared_shapes(spec, where)
    F, C = spec["in_features"], spec["n_classes"]
    _check_state(spec["state"], shapes, "model weight", where)
    trainer = ckpt.get("trainer")
    if trainer is not None and not isinstance(trainer, dict):
        raise ValueError(f"{where}: trainer must be a dict")
    if trainer and trainer.get("best_model_state"):
        _check_state(trainer["best_model_state"], shapes, "best-model weight", where)
    _checks.names(ckpt["class_names"], C, "class_names", where)
    _checks.names(ckpt["feature_names"], F, "feature_names", where)
    _check_scaler(ckpt["scaler"], F, where)
    _check_optimizer(ckpt.get("optimizer"), spec["state"], param_names, where)
    _check_config(ckpt, where)
    stored_calibration(ckpt, where)


#: :attr:`Diagnoser.calibration`'s status for a checkpoint that stores none.
NO_CALIBRATION = ("this checkpoint stores no posterior calibration (written before calibrations were fitted, a "
                  "last.pt, or another task): served uncalibrated, T = 1")


def stored_calibration(ckpt: dict, where: str = "checkpoint") -> PosteriorCalibration:
    """The checkpoint's posterior calibration (its ``calibration`` entry, checked against the
    model's outputs); none stored: uncalibrated (``T = 1``, status :data:`NO_CALIBRATION`)."""
    entry = ckpt.get("calibration")
    if entry is None:
        return uncalibrated(NO_CALIBRATION)
    try:
        return PosteriorCalibration.from_entry(entry, int(ckpt["model"]["n_classes"]))
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}"[:400]) from None


def _float_tensor(t, key: str, F: int, where: str) -> torch.Tensor:
    if not isinstance(t, torch.Tensor) or t.layout != torch.strided or not t.is_floating_point():
        raise ValueError(f"{where}: scaler {key} must be a floating-point tensor, got {type(t).__name__}")
    if t.shape != (F,):
        raise ValueError(f"{where}: scaler {key} has shape {tuple(t.shape)}; the model has {F} features")
    bad = nonfinite(t)
    if bad:
        raise ValueError(f"{where}: scaler {key} has {bad} non-finite values; refusing a broken model")
    return t


def _positive_number(x, what: str, where: str) -> None:
    if not isinstance(x, (int, float)) or isinstance(x, bool) or not math.isfinite(x) or x <= 0:
        raise ValueError(f"{where}: scaler {what} must be a finite number > 0, got {x!r}"[:300])


def _check_scaler(sc, F: int, where: str) -> None:
    """The scaler state, per ``kind`` (none: ``minmax``): (F,) finite floating-point tensors,
    ``xmax >= xmin`` / ``std > 0``, a finite ``eps > 0``, a valid ``clip``, F names or none."""
    if not isinstance(sc, dict):
        raise ValueError(f"{where}: scaler must hold xmin and xmax (minmax) or kind, mean and std (zscore)")
    kind = sc.get("kind", "minmax")
    if not isinstance(kind, str) or kind not in SCALERS:
        raise ValueError(f"{where}: scaler kind {kind!r} is not allowed: must be one of "
                         f"{', '.join(SCALERS.names())}"[:300])
    if kind == "minmax":
        if "xmin" not in sc or "xmax" not in sc:
            raise ValueError(f"{where}: scaler must hold xmin and xmax")
        for key in ("xmin", "xmax"):
            _float_tensor(sc[key], key, F, where)
        below = torch.nonzero(sc["xmax"].double() < sc["xmin"].double()).flatten().tolist()
        if below:
            raise ValueError(f"{where}: scaler xmax < xmin for feature(s) {below}; refusing a broken model")
        _positive_number(sc.get("eps", 1e-9), "eps", where)
        if not isinstance(sc.get("clip", True), bool):
            raise ValueError(f"{where}: scaler clip must be true or false")
    else:  # zscore
        if "mean" not in sc or "std" not in sc:
            raise ValueError(f"{where}: a zscore scaler must hold mean and std")
        for key in ("mean", "std"):
            _float_tensor(sc[key], key, F, where)
        low = torch.nonzero(~(sc["std"].double() > 0)).flatten().tolist()
        if low:
            raise ValueError(f"{where}: scaler std <= 0 for feature(s) {low}; refusing a broken model")
        _positive_number(sc.get("eps", 1e-6), "eps", where)
        if sc.get("clip") is not None:
            _positive_number(sc["clip"], "clip (null: no clipping)", where)
    _checks.names(sc.get("feature_names", ()), F, "scaler feature_names", where, allow_empty=True)


#: Optimiser state entries keyed by name rather than by parameter: ``TrainGDX``'s and ``TrainSCG``'s
#: own (loss, step counts, search direction), checked by the optimiser when it loads them.
OPTIMIZER_OWN_STATE = ("gdx", "scg")


def _check_optimizer(opt, state: dict, param_names: list, where: str) -> None:
    """The optimiser's per-parameter tensors (a resume loads them) have their parameter's shape."""
    if opt is None:
        return
    if not isinstance(opt, dict) or not isinstance(opt.get("state", {}), dict):
        raise ValueError(f"{where}: optimizer must be an optimiser state dict")
    for idx, entry in opt.get("state", {}).items():
        if idx in OPTIMIZER_OWN_STATE and isinstance(entry, dict):  # traingdx's / trainscg's own, not a parameter's
            continue
        if not isinstance(idx, int) or not 0 <= idx < len(param_names) or not isinstance(entry, dict):
            raise ValueError(f"{where}: optimizer state has an entry {idx!r} for no parameter of the model"[:300])
        shape = state[param_names[idx]].shape
        for key, t in entry.items():
            if isinstance(t, torch.Tensor) and t.ndim > 0 and t.shape != shape:
                raise ValueError(f"{where}: optimizer state {key} of {param_names[idx]} has shape {tuple(t.shape)}, "
                                 f"the parameter {tuple(shape)}")


def _check_config(ckpt: dict, where: str) -> None:
    """The training config the evaluate / monitor / export / resume paths rebuild from agrees with
    the stored model: the same model node, features of ``in_features`` values."""
    cfg, spec = ckpt["config"], ckpt["model"]
    if not isinstance(cfg, dict):
        raise ValueError(f"{where}: config must be a dict")
    model = cfg.get("model")
    if isinstance(model, dict) and "name" in model:
        fields = {k: v for k, v in model.items() if k != "name"}
        if model["name"] != spec["name"] or any(fields.get(k) != v for k, v in spec["kwargs"].items()):
            raise ValueError(f"{where}: its config's model ({model['name']}, {fields}) is not the model it stores "
                             f"({spec['name']}, {spec['kwargs']})"[:400])
    name = feature_name(cfg)
    if isinstance(name, str):
        from ur10fd.learn.features import FEATURES

        dof = checkpoint_dof(ckpt, where)
        if name in FEATURES and FEATURES.get(name).dim_for(dof) != spec["in_features"]:
            raise ValueError(f"{where}: features={name} has {FEATURES.get(name).dim_for(dof)} values "
                             f"{'for ' + str(dof) + ' joints ' if FEATURES.get(name).per_dof else ''}"
                             f"but the model takes {spec['in_features']}")


def checkpoint_dof(ckpt: dict, where: str = "checkpoint") -> int:
    """The trained arm's number of joints: ``robot.dof`` (a checkpoint from before it was recorded:
    6, the UR10's); one line for anything but an integer >= 1."""
    robot = ckpt.get("robot") or {}
    dof = robot.get("dof", 6) if isinstance(robot, dict) else None
    if not isinstance(dof, int) or isinstance(dof, bool) or dof < 1:
        raise ValueError(f"{where}: robot.dof must be an integer >= 1, got {dof!r}"[:300])
    return dof


def rebuild_model(ckpt: dict, which: str = "best", source: str = "checkpoint") -> tuple[torch.nn.Module, Scaler]:
    """The checkpoint's model (``best`` weights, or ``last``) in eval mode, and its scaler.
    ``last`` needs a ``last.pt``: a ``best.pt`` holds the best weights only. ``source`` names the
    file in the one-line errors."""
    spec = ckpt["model"]
    if which == "last" and ckpt.get("weights") == "best":
        raise ValueError("which=last needs a last.pt checkpoint: this best.pt holds the best-validation weights only")
    declared_shapes(spec, source)  # the size bounds, before a real model is built
    model = build_model(spec["name"], spec["in_features"], spec["n_classes"], **spec["kwargs"])
    best = (ckpt.get("trainer") or {}).get("best_model_state")
    state = best if which == "best" and best else spec["state"]
    try:
        model.load_state_dict(state)
    except (RuntimeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{source}: its weights do not fit its declared model: {_first_line(exc)}") from None
    model.eval()
    try:
        scaler = scaler_from_state(ckpt["scaler"])  # by its kind; none recorded: min-max
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    return model, scaler


@functools.lru_cache(maxsize=8)
def _load_robot(urdf: Optional[str], root_link: Optional[str], tip_link: Optional[str]):
    from ur10fd.sim.robot import load_robot

    return load_robot(urdf, root_link, tip_link)


def robot_node(config: Optional[dict]) -> dict:
    """``{urdf, root_link, tip_link}`` of the arm a training config names: its ``robot`` node, a
    config from before the robot group its ``urdf`` key, none (the study's exported network) the UR10."""
    config = config or {}
    node = config.get("robot")
    if isinstance(node, dict):
        return {"urdf": node.get("urdf") or "ur10", "root_link": node.get("root_link"), "tip_link": node.get("tip_link")}
    return {"urdf": config.get("urdf") or "ur10", "root_link": None, "tip_link": None}


def _as_input(x, name: str) -> torch.Tensor:
    """A NumPy array or torch tensor of float32 / float64 as a CPU tensor of its own dtype (a view
    where it can be: :meth:`Diagnoser.diagnose` converts to float64 a chunk at a time); one line
    for another type, dtype, a sparse layout or a tensor without data (the ``meta`` device)."""
    if isinstance(x, np.ndarray):
        if x.dtype not in (np.float32, np.float64):
            raise ValueError(f"{name} must be float32 or float64, got a numpy array of {x.dtype}")
        if any(s < 0 for s in x.strides):
            x = np.ascontiguousarray(x)
        with warnings.catch_warnings():  # a read-only array: never written to
            warnings.simplefilter("ignore", UserWarning)
            return torch.from_numpy(x)
    if isinstance(x, torch.Tensor):
        if x.dtype not in (torch.float32, torch.float64):
            raise ValueError(f"{name} must be float32 or float64, got a torch tensor of {x.dtype}")
        if x.layout != torch.strided:
            raise ValueError(f"{name} must be a dense tensor, got a {x.layout} one; call .to_dense() first")
        if x.is_meta:
            raise ValueError(f"{name} is a tensor on the meta device (a shape without data): give its values, "
                             "a CPU or GPU tensor or a numpy array")
        x = x.detach()
        return x if x.device.type == "cpu" else x.to("cpu")
    raise ValueError(f"{name} must be a numpy array or a torch tensor (float32 or float64), got {type(x).__name__}")


def _check_finite(t: torch.Tensor, name: str, offset: int = 0, whole: Optional[torch.Tensor] = None) -> None:
    """``t``, rows ``offset``.. of ``whole`` (if given: the count is of all of it), finite."""
    bad = ~torch.isfinite(t)
    if bool(bad.any()):
        row = int(bad.reshape(t.shape[0], -1).any(1).nonzero()[0])
        n = int(bad.sum()) if whole is None else sum(int((~torch.isfinite(whole[s:s + DIAGNOSE_CHUNK])).sum())
                                                     for s in range(0, whole.shape[0], DIAGNOSE_CHUNK))
        raise ValueError(f"{name} has {n} non-finite values (first in row {row + offset}); all must be finite")


#: A pose's rotation part may differ from an orthonormal matrix by this much (entries of R^T R - I).
POSE_ORTHONORMAL_TOL = _checks.ORTHONORMAL_TOL


def check_poses(pose: torch.Tensor, name: str = "pose") -> None:
    """(N, 4, 4) finite homogeneous rigid transforms (:func:`ur10fd._checks.check_rigid`: bottom row
    [0 0 0 1], rotation part orthonormal to :data:`POSE_ORTHONORMAL_TOL` with det +1); one line
    naming the first bad row otherwise."""
    _checks.check_rigid(pose, name)


#: :meth:`Diagnoser.diagnose` works through a motion this many samples at a time (the checks, the
#: features, the network): its working memory is bounded by the chunk, not by the motion (the
#: answers are per sample or causal; a sequence model's state or window is carried across chunks).
DIAGNOSE_CHUNK = 32768
#: Bytes a sample of a motion costs :meth:`Diagnoser.diagnose` beyond its chunk: its answers and
#: raw outputs (float64), the sample times and their steps; checked against the memory budget.
_BYTES_PER_OUTPUT = 8


#: A sequence model refuses a log whose sample rate (1 / the median step of ``t_s``) differs from
#: the rate it was trained at (the training config's ``freq``) by more than this fraction.
RATE_TOLERANCE = 0.05


@dataclass
class Diagnoser:
    """A trained diagnoser ready to use: ``model`` maps scaled features to outputs, ``scaler``
    maps raw features (``feature``) to the model's input. ``config`` is the training config (plain
    dict; the scenario it was trained on) or None for the study's exported network.

    :meth:`diagnose` is the call for a user's own motion: commanded joints and measured poses in,
    the answers out; the diagnoser computes its own features (the nominal pose of residual
    features with :attr:`robot`, the trained arm, built on first use). ``task`` is the training
    config's task node (None: ``fault_class``); ``sequence``: a causal sequence model (it runs over
    the whole motion at once, at the rate ``sample_hz`` it was trained at).

    ``calibration`` (:class:`~ur10fd.learn.posterior_calibration.PosteriorCalibration`): the
    posterior calibration of a ``fault_class`` model (temperature or vector scaling, fitted on
    the validation split at training), applied by :meth:`diagnose`, :meth:`log_posteriors`
    and :meth:`calibrated`; :meth:`logits` and :meth:`outputs` stay the network's raw outputs."""

    model: torch.nn.Module
    scaler: Scaler
    feature: str
    class_names: list
    config: Optional[dict]
    source: str
    kind: str  # "checkpoint" | "exported"
    robot_dof: int = 6
    config_source: Optional[dict] = None  # the training config unresolved (interpolations kept), if recorded
    _robot: Any = field(default=None, repr=False, compare=False)
    task: Optional[dict] = None  # the training config's task node (None: fault_class)
    sequence: bool = False  # a causal sequence model: (1, N, F) -> (1, N, C) over the whole motion
    sample_hz: Optional[float] = None  # the rate a sequence model was trained at (the config's freq)
    _task: Any = field(default=None, repr=False, compare=False)
    #: the posterior calibration :meth:`diagnose` applies (a ``fault_class`` model's; none: T = 1,
    #: its ``status`` says why: an old checkpoint, the exported network, calibration=none)
    calibration: PosteriorCalibration = field(default_factory=lambda: uncalibrated("none given"))

    @property
    def task_kind(self):
        """The :class:`ur10fd.learn.tasks.Task` the model was trained for (built on first use)."""
        if self._task is None:
            from ur10fd.learn.tasks import task_from_node

            try:
                self._task = task_from_node(self.task)
            except ValueError as exc:
                raise ValueError(f"{self.source}: {exc}"[:400]) from None
        return self._task

    @property
    def task_name(self) -> str:
        return self.task_kind.name

    @property
    def returns_posteriors(self) -> bool:
        """:meth:`diagnose` returns the posteriors tensor (a per-sample ``fault_class`` model, the
        study's); otherwise a mapping of named results."""
        return not self.sequence and self.task_name == "fault_class"

    @property
    def answers(self) -> tuple[str, ...]:
        """The names :meth:`diagnose` answers under (``posteriors``, ``joint_prob``, ``offset_deg``)."""
        return tuple(self.task_kind.decode(torch.zeros(1, len(self.class_names), dtype=torch.float64)))

    @property
    def dof(self) -> int:
        """The trained arm's number of joints (``robot_dof``): the posteriors have ``dof + 1`` columns."""
        return self.robot_dof

    @property
    def robot(self):
        """The trained arm (:class:`ur10fd.sim.robot.Robot`), from the config's ``robot`` node via
        ``load_robot(urdf, root_link, tip_link)`` on first use (the exported network and old
        checkpoints: the UR10); the nominal poses of residual features are its FK."""
        if self._robot is None:
            node = robot_node(self.config)
            try:
                robot = _load_robot(node["urdf"], node["root_link"], node["tip_link"])
            except ValueError as exc:
                raise ValueError(f"{self.source}: robot.urdf={node['urdf']!r}: {exc}"[:400]) from None
            self.robot = robot
        return self._robot

    @robot.setter
    def robot(self, robot) -> None:
        if robot is not None and robot.dof != self.robot_dof:
            raise ValueError(f"{self.source}: robot {robot.name!r} has {robot.dof} joints but the model diagnoses "
                             f"{self.robot_dof}")
        self._robot = robot

    @property
    def features(self):
        """The :class:`ur10fd.learn.features.FeatureKind` the model was trained on."""
        from ur10fd.learn.features import get_features

        return get_features(self.feature)

    @property
    def feature_names(self) -> tuple[str, ...]:
        return self.features.feature_names(self.dof)

    @torch.no_grad()
    def logits(self, X_raw: torch.Tensor) -> torch.Tensor:
        """(N, F) raw features (feature units) -> (N, C) logits (the model's outputs), in the
        model's dtype; a sequence model runs causally over the N samples as one motion."""
        dtype = next(self.model.parameters()).dtype
        U = self.scaler(X_raw.to(torch.float64)).to(dtype)
        if not self.sequence:
            return self.model(U)
        if U.shape[0] == 0:
            return U.new_zeros((0, len(self.class_names)))
        return self.model(U[None])[0]

    def check_rate(self, t_s: Optional[torch.Tensor]) -> None:
        """A sequence model's refusal of a log at another rate than it was trained at: the rate
        ``1 / median(diff(t_s))`` must be within :data:`RATE_TOLERANCE` of ``sample_hz``, and time
        must increase (one motion, in order). ``t_s`` None: the samples are taken as at the
        trained rate."""
        if not self.sequence or t_s is None or t_s.shape[0] < 2 or not self.sample_hz:
            return
        dt = t_s[1:] - t_s[:-1]
        if bool((dt <= 0).any()):
            k = int((dt <= 0).nonzero()[0]) + 1
            raise ValueError(f"t_s[{k}] = {float(t_s[k]):.6g} s does not come after t_s[{k - 1}] = "
                             f"{float(t_s[k - 1]):.6g} s: a sequence model runs over one motion in time order")
        rate = 1.0 / float(dt.median())
        if abs(rate / self.sample_hz - 1.0) > RATE_TOLERANCE:
            raise ValueError(f"t_s is sampled at {rate:.4g} Hz but {self.source} was trained at {self.sample_hz:g} Hz "
                             f"(a sequence model takes its training rate to within {100 * RATE_TOLERANCE:g} %): "
                             f"resample the log to {self.sample_hz:g} Hz or train at freq={rate:.4g}")

    def calibrated(self, outputs: torch.Tensor) -> torch.Tensor:
        """Raw outputs (N, C) (:meth:`logits`, :meth:`outputs`) -> the outputs :meth:`diagnose`
        decodes: a ``fault_class`` model's calibrated logits (:attr:`calibration`; uncalibrated:
        the outputs themselves), any other task's outputs as they are."""
        return outputs if self.calibration.is_identity else self.calibration.apply(outputs)

    @torch.no_grad()
    def log_posteriors(self, q_cmd_rad, pose, t_s=None) -> torch.Tensor:
        """(N, dof + 1) float64 calibrated class log-posteriors of a motion (a ``fault_class``
        model, per-sample or sequence; log_softmax of :meth:`calibrated`, finite wherever the
        network's outputs are), with every check of :meth:`diagnose`, a chunk at a time."""
        self._needs_classes("log_posteriors")
        q, P = self.check_inputs(q_cmd_rad, pose, t_s)
        out = torch.empty((q.shape[0], len(self.class_names)), dtype=torch.float64)
        for s, e, y in self._output_chunks(q, P):
            out[s:e] = self.calibration.log_posteriors(y)
        return out

    @torch.no_grad()
    def log_likelihood_ratios(self, q_cmd_rad, pose, t_s=None) -> torch.Tensor:
        """(N, dof + 1) float64 per-sample log-likelihood ratios of each class against class 0 (no
        fault) from the calibrated posteriors, the training prior divided out
        (:meth:`~ur10fd.learn.posterior_calibration.PosteriorCalibration.log_likelihood_ratios`);
        column 0 is 0. A sequence model's posteriors already combine the samples before: its ratios
        are not independent per sample."""
        self._needs_classes("log_likelihood_ratios")
        q, P = self.check_inputs(q_cmd_rad, pose, t_s)
        out = torch.empty((q.shape[0], len(self.class_names)), dtype=torch.float64)
        for s, e, y in self._output_chunks(q, P):
            out[s:e] = self.calibration.log_likelihood_ratios(y)
        return out

    def _needs_classes(self, what: str) -> None:
        if self.task_name != "fault_class":
            raise ValueError(f"{self.source}: {what}() is a fault_class model's (class posteriors); this model's task "
                             f"is {self.task_name}")

    @torch.no_grad()
    def outputs(self, q_cmd_rad, pose, t_s=None) -> torch.Tensor:
        """The model's raw outputs (N, C) float64 of a motion (logits, offsets: what the task's
        scores take), with every check of :meth:`diagnose`, a chunk at a time."""
        q, P = self.check_inputs(q_cmd_rad, pose, t_s, answers=False)
        out = torch.empty((q.shape[0], len(self.class_names)), dtype=torch.float64)
        for s, e, y in self._output_chunks(q, P):
            out[s:e] = y
        return out

    @torch.no_grad()
    def diagnose(self, q_cmd_rad, pose, t_s=None):
        """The diagnosis of a motion: ``q_cmd_rad`` (N, dof) commanded joints in rad, ``pose`` (N, 4, 4)
        measured end-effector poses in metres in the robot's base frame (NumPy or torch, float32
        or float64), ``t_s`` (N,) sample times in s (optional).

        A per-sample ``fault_class`` model (the study's) returns the posteriors, a (N, dof + 1)
        float64 tensor, column 0 no fault, column j joint j faulty, calibrated by
        :attr:`calibration` (the raw network outputs: :meth:`outputs`). Any other model returns a
        dict of float64 tensors under fixed names, those its task answers (:attr:`answers`):
        ``posteriors`` (N, dof + 1), ``joint_prob`` (N, dof: each joint's probability of being
        faulty), ``offset_deg`` (N, dof: true minus commanded angle, a lagging joint reads
        negative). A sequence model runs causally over the N samples as one motion (the answer at
        k sees samples 0..k) and checks ``t_s``'s rate against the rate it was trained at
        (:meth:`check_rate`; without ``t_s`` the samples are taken as at that rate). N = 0: the
        answers of the same kind with no rows.

        Every input is checked first (:meth:`check_inputs`), then the features are computed in
        float64 and the network run :data:`DIAGNOSE_CHUNK` samples at a time (a sequence model's
        state or window carried across the chunks: the answers equal those of one call on the
        whole motion), so the memory a call needs beyond its answers is bounded."""
        q, P = self.check_inputs(q_cmd_rad, pose, t_s)
        N = q.shape[0]
        if self.returns_posteriors:
            post = torch.empty((N, len(self.class_names)), dtype=torch.float64)
            for s, e, y in self._output_chunks(q, P):
                post[s:e] = torch.softmax(self.calibrated(y), dim=-1)
            return post
        task = self.task_kind
        widths = {k: v.shape[1] for k, v in task.decode(torch.zeros(1, len(self.class_names),
                                                                    dtype=torch.float64)).items()}
        res = {k: torch.empty((N, w), dtype=torch.float64) for k, w in widths.items()}
        for s, e, y in self._output_chunks(q, P):
            for k, v in task.decode(self.calibrated(y)).items():
                res[k][s:e] = v
        return res

    def check_inputs(self, q_cmd_rad, pose, t_s=None, answers: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
        """Every check of :meth:`diagnose`, before any work, each refusal one ``ValueError`` line:
        types, dtypes (float32 / float64) and shapes; the motion's size against the memory budget
        (its answers); then, a chunk at a time, finite values, rigid transforms (det +1), positions
        within reach (:func:`ur10fd._checks.far_positions`: the log readers' rule, with the arm's
        reach), commanded joints within the arm's limits; the FK of the commanded joints near the
        measured positions (:func:`ur10fd._checks.inconsistency`); ``t_s`` finite, increasing at the
        trained rate (a sequence model). Returns q (N, dof), pose (N, 4, 4) as CPU tensors of their
        own dtype (views where they can be)."""
        dof = self.dof
        q = _as_input(q_cmd_rad, "q_cmd_rad")
        P = _as_input(pose, "pose")
        if q.ndim != 2 or q.shape[1] != dof:
            raise ValueError(f"q_cmd_rad must have shape (N, {dof}) for this {dof}-joint model, got {tuple(q.shape)}")
        if P.ndim != 3 or P.shape[1:] != (4, 4):
            raise ValueError(f"pose must have shape (N, 4, 4), got {tuple(P.shape)}")
        N = q.shape[0]
        if P.shape[0] != N:
            raise ValueError(f"pose has {P.shape[0]} samples but q_cmd_rad {N}; give one pose per command")
        t = None
        if t_s is not None:
            t = _as_input(t_s, "t_s")
            if t.shape != (N,):
                raise ValueError(f"t_s must have shape ({N},) (one time per sample), got {tuple(t.shape)}")
        width = len(self.class_names) * (2 if answers else 1) + (4 if t is not None else 0)
        _checks.check_memory(N, _BYTES_PER_OUTPUT * width, f"{self.source}: diagnose()")
        if t is not None:
            t = t.to(torch.float64)
            _check_finite(t, "t_s")
        robot = self.robot
        reach = _checks.reach_bound_m(robot)
        for s in range(0, N, DIAGNOSE_CHUNK):
            e = min(N, s + DIAGNOSE_CHUNK)
            qc, Pc = q[s:e].to(torch.float64), P[s:e].to(torch.float64)
            _check_finite(qc, "q_cmd_rad", s, q)
            _check_finite(Pc, "pose", s, P)
            _checks.check_rigid(Pc, "pose", s)
            r, far, _, what = _checks.far_positions(Pc, reach)
            if far.numel():
                k = int(far[0])
                hint = (": poses must be in metres (these look like mm)" if float(r[k]) > 100 * reach else
                        ": poses must be the tool0 pose in metres in the robot's base frame")
                raise ValueError(f"pose[{k + s}]: position {float(r[k]):.4g} m from the robot base is beyond {what} "
                                 f"of robot {robot.name!r}{hint}")
            _checks.check_joints(qc, robot, "q_cmd_rad", s)
        bad = _checks.inconsistency(q, P, robot)
        if bad is not None:
            med, limit, k = bad
            raise ValueError(f"q_cmd_rad and pose disagree: {_checks.consistency_message(med, limit, robot)} "
                             f"(worst: sample {k})")
        self.check_rate(t)
        return q, P

    def _output_chunks(self, q: torch.Tensor, P: torch.Tensor, chunk: Optional[int] = None):
        """(start, end, raw outputs (end - start, C) float64) of checked inputs, :data:`DIAGNOSE_CHUNK`
        samples at a time: a per-sample model chunk by chunk; a sequence model with a finite
        receptive field R (TCN, window MLP) each chunk with the R - 1 samples before it (the
        outputs of those dropped); a GRU with its hidden state carried from chunk to chunk; any
        other sequence model in one call."""
        N = q.shape[0]
        chunk = int(chunk or DIAGNOSE_CHUNK)
        feats = self.features
        robot = self.robot if feats.needs_nominal else None

        def features(lo: int, hi: int) -> torch.Tensor:
            return feats.compute(q[lo:hi].to(torch.float64).contiguous(), P[lo:hi].to(torch.float64).contiguous(),
                                 robot)

        if N == 0:
            return
        model = self.model
        if not self.sequence:
            for s in range(0, N, chunk):
                e = min(N, s + chunk)
                yield s, e, self.logits(features(s, e)).to(torch.float64)
            return
        from ur10fd.learn.sequence import GRUModel

        span = getattr(model, "receptive_field", None)
        if isinstance(span, int) and span >= 1:
            for s in range(0, N, chunk):
                e, lo = min(N, s + chunk), max(0, s - (span - 1))
                yield s, e, self.logits(features(lo, e))[s - lo:].to(torch.float64)
        elif isinstance(model, GRUModel):
            dtype = next(model.parameters()).dtype
            h = None
            for s in range(0, N, chunk):
                e = min(N, s + chunk)
                U = self.scaler(features(s, e)).to(dtype)
                y, h = model.gru(model._mapped(U[None]), h)
                yield s, e, model.head(y)[0].to(torch.float64)
        else:  # a sequence model of unknown memory: one call (the budget was checked)
            yield 0, N, self.logits(features(0, N)).to(torch.float64)


def resolve_checkpoint(name_or_path: str | Path, key: str = "checkpoint") -> Path:
    """A shipped model's name (``study``; :data:`ur10fd.resources.SHIPPED_MODELS`) or a path, as an
    existing file; a one-line ``ValueError`` naming ``key`` and what is allowed otherwise."""
    from ur10fd.resources import SHIPPED_MODELS

    if isinstance(name_or_path, str) and name_or_path in SHIPPED_MODELS:
        return SHIPPED_MODELS[name_or_path]
    path = Path(name_or_path)
    if not path.is_file():
        raise ValueError(f"{key}={str(name_or_path)!r} is not allowed: must be a shipped model "
                         f"({', '.join(sorted(SHIPPED_MODELS))}) or an existing .pt checkpoint or exported-network .json file")
    _refuse_deployment_file(path, key)
    return path


def _refuse_deployment_file(path: Path, key: str) -> None:
    """A file of ``python -m ur10fd.export`` (the TorchScript or ONNX diagnoser, its ``export.json``)
    given where a checkpoint is expected: refused in one line naming the checkpoint it came from
    (``export.json``'s ``source``); the files are for deployment, loaded with
    :func:`ur10fd.io.export.load_torchscript` / ``onnx_session``, which check their SHA-256."""
    from ur10fd.io.export import ONNX_NAME, TORCHSCRIPT_NAME

    if path.suffix != ".onnx" and not path.name.endswith(".torchscript.pt") and path.name != "export.json":
        return
    record = path if path.name == "export.json" else path.parent / "export.json"
    try:
        meta = json.loads(record.read_text())
        source = meta.get("source") if isinstance(meta, dict) and {"torchscript", "onnx"} <= set(meta) else None
    except (OSError, ValueError):
        source = None
    if path.name == "export.json" and source is None:
        return  # not ur10fd's export record: read as an exported-network JSON (and refused there if it is not one)
    came = f" (exported from {source})" if isinstance(source, str) and source else ""
    raise ValueError(f"{key}={str(path)!r} is not allowed: it is a deployment file of python -m ur10fd.export "
                     f"({TORCHSCRIPT_NAME}, {ONNX_NAME}, export.json){came}; give the .pt checkpoint (or shipped "
                     "model) it was exported from")


def load_diagnoser(path: str | Path, which: str = "best", commissioning=None) -> Diagnoser:
    """A ur10fd checkpoint (``.pt``), the study's exported-network JSON, or a shipped model by name
    (``"study"``, its file's SHA-256 verified), as a :class:`Diagnoser`; every check of :func:`load`
    (or of :func:`ur10fd.learn.models.load_exported_bpnn`) first, one-line ``ValueError``.

    ``commissioning``: a ``commissioning.yaml`` (a path or a loaded
    :class:`~ur10fd.io.commissioning.CommissioningFile`) of an arm of the model's own UR model: the
    diagnoser serves that arm (:attr:`Diagnoser.robot` its commissioned kinematics, the nominal
    poses its features need that arm's FK); map a tracker's poses with the file's
    ``base_tool0(T)`` and its clock with ``robot_time(t)`` before :meth:`Diagnoser.diagnose`."""
    diag = _load_diagnoser(path, which)
    if commissioning is not None:
        diag.robot = commissioned_arm(commissioning, diag)
    return diag


def commissioned_arm(commissioning, diag: "Diagnoser"):
    """The commissioned arm of ``commissioning`` (a path or a loaded file) for ``diag``: refused in one
    line unless it is the same UR model the diagnoser was trained on."""
    from ur10fd.io.commissioning import CommissioningFile, CommissioningFileError, load_commissioning

    try:
        cf = commissioning if isinstance(commissioning, CommissioningFile) else load_commissioning(commissioning)
        if cf.robot != diag.robot.name or diag.robot.dof != 6:
            raise CommissioningFileError(cf.source or "commissioning",
                                         f"this is a {cf.robot}'s commissioning, but {diag.source} diagnoses a "
                                         f"{diag.robot.name}")
    except CommissioningFileError as exc:
        raise ValueError(f"commissioning: {exc}") from None
    return cf.commissioned_robot()


def _load_diagnoser(path: str | Path, which: str = "best") -> Diagnoser:
    from ur10fd.resources import shipped_sha256

    path = resolve_checkpoint(path)
    expected = shipped_sha256(path)
    if path.suffix == ".json":
        from ur10fd.learn.models import load_exported_bpnn

        model, scaler, meta = load_exported_bpnn(path, sha256=expected)
        order = meta.get("feature_order") or []
        if list(order) != ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"]:
            raise ValueError(f"exported network {str(path)!r} has feature_order {order}; ur10fd serves pose_rpy only")
        model.eval()
        return Diagnoser(model, scaler, "pose_rpy", list(meta.get("class_order") or []), None, str(path), "exported",
                         calibration=uncalibrated("the study's exported network carries no posterior calibration: T = 1"))
    ckpt = load(path, sha256=expected)
    where = f"checkpoint {str(path)!r}"
    model, scaler = rebuild_model(ckpt, which, where)
    feature = feature_name(ckpt["config"])
    if not isinstance(feature, str):
        raise ValueError(f"{where}: its config's features must name a feature kind, got {feature!r}"[:300])
    from ur10fd.learn.features import FEATURES

    if feature not in FEATURES:
        raise ValueError(f"{where}: features={feature!r} is not a feature kind of this ur10fd: must be one of "
                         f"{', '.join(FEATURES.names())}"[:300])
    dof = checkpoint_dof(ckpt, where)
    config = ckpt["config"]
    from ur10fd.learn.tasks import task_from_node

    node = config.get("task")
    try:
        task = task_from_node(node)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}"[:400]) from None
    if task.n_outputs(dof) != spec_outputs(ckpt):
        raise ValueError(f"{where}: task={task.name} has {task.n_outputs(dof)} outputs for {dof} joints but the model "
                         f"has {spec_outputs(ckpt)}")
    calibration = stored_calibration(ckpt, where)
    if not calibration.is_identity and task.name != "fault_class":
        raise ValueError(f"{where}: a {calibration.kind} posterior calibration is stored for a task={task.name} model; "
                         "only a fault_class model's class posteriors are calibrated")
    sequence = bool(getattr(model, "sequence", False))
    hz = config.get("freq")
    if sequence and not (isinstance(hz, (int, float)) and not isinstance(hz, bool) and math.isfinite(hz) and hz > 0):
        raise ValueError(f"{where}: a sequence model needs its training rate: config freq must be a number > 0, "
                         f"got {hz!r}"[:300])
    return Diagnoser(model, scaler, feature, list(ckpt["class_names"]), config, str(path), "checkpoint",
                     dof, ckpt.get("config_unresolved"), task={"name": node} if isinstance(node, str) else node,
                     sequence=sequence, sample_hz=float(hz) if sequence else None, _task=task,
                     calibration=calibration)


def spec_outputs(ckpt: dict) -> int:
    """The stored model's number of outputs (``model.n_classes``)."""
    return int(ckpt["model"]["n_classes"])


def feature_name(config: Optional[dict]):
    """The feature kind a (plain) training config names: ``features.name``, or the plain string
    of a config from before the feature groups (anything else is returned as is, for the caller
    to refuse)."""
    f = (config or {}).get("features", "pose_rpy")
    return f.get("name") if isinstance(f, dict) else f
