"""Checkpoints: written atomically, loadable with ``torch.load(weights_only=True)``.

A checkpoint is a plain dict of tensors and Python containers::

    format_version, ur10fd_version, epoch,
    model: {name, kwargs, in_features, n_classes, state}, optimizer: state,
    trainer: {best_val_loss, best_epoch, bad_epochs, history, best_model_state},
    rng: {torch, python, numpy, source}, config (plain dict), scaler (state dict),
    feature_names, class_names

:func:`rebuild_model` turns one back into a ready model and scaler for a later experiment.
"""

from __future__ import annotations

import os
import random
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np
import torch

from ur10fd.learn.models import build_model
from ur10fd.learn.normalisation import MinMaxScaler

FORMAT_VERSION = 1
REQUIRED = ("format_version", "model", "config", "scaler", "feature_names", "class_names", "epoch")


def save_atomic(obj: Any, path: Path) -> None:
    """torch.save to a temp file in the same folder, fsync, then rename over ``path``: a crash
    leaves either the old file or the new one, never half of one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            torch.save(obj, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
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


def load(path: str | Path) -> dict:
    """Load and check a ur10fd checkpoint; one-line ValueError for anything wrong with it."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"checkpoint {str(path)!r} does not exist")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ValueError(f"checkpoint {str(path)!r} cannot be read as a ur10fd checkpoint: {type(exc).__name__}") from None
    if not isinstance(ckpt, dict) or any(k not in ckpt for k in REQUIRED):
        missing = [k for k in REQUIRED if not isinstance(ckpt, dict) or k not in ckpt]
        raise ValueError(f"checkpoint {str(path)!r} is not a ur10fd checkpoint (missing {', '.join(missing)})")
    if ckpt["format_version"] > FORMAT_VERSION:
        raise ValueError(
            f"checkpoint {str(path)!r} has format_version {ckpt['format_version']}; this ur10fd reads <= {FORMAT_VERSION}"
        )
    return ckpt


def rebuild_model(ckpt: dict, which: str = "best") -> tuple[torch.nn.Module, MinMaxScaler]:
    """The checkpoint's model (``best`` weights, or ``last``) in eval mode, and its scaler.
    ``last`` needs a ``last.pt``: a ``best.pt`` holds the best weights only."""
    spec = ckpt["model"]
    if which == "last" and ckpt.get("weights") == "best":
        raise ValueError("which=last needs a last.pt checkpoint: this best.pt holds the best-validation weights only")
    model = build_model(spec["name"], spec["in_features"], spec["n_classes"], **spec["kwargs"])
    state = ckpt["trainer"]["best_model_state"] if which == "best" and ckpt["trainer"].get("best_model_state") else spec["state"]
    model.load_state_dict(state)
    model.eval()
    return model, MinMaxScaler.from_state_dict(ckpt["scaler"])


@dataclass
class Diagnoser:
    """A trained classifier ready to use: ``model`` maps scaled features to logits, ``scaler``
    maps raw features (``feature``) to [0, 1]. ``config`` is the training config (plain dict;
    the scenario it was trained on) or None for the study's exported network."""

    model: torch.nn.Module
    scaler: MinMaxScaler
    feature: str
    class_names: list
    config: Optional[dict]
    source: str
    kind: str  # "checkpoint" | "exported"
    robot_dof: int = 6
    config_source: Optional[dict] = None  # the training config unresolved (interpolations kept), if recorded

    @torch.no_grad()
    def logits(self, X_raw: torch.Tensor) -> torch.Tensor:
        """(N, F) raw features (feature units) -> (N, C) logits, in the model's dtype."""
        dtype = next(self.model.parameters()).dtype
        return self.model(self.scaler(X_raw.to(torch.float64)).to(dtype))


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
    return path


def load_diagnoser(path: str | Path, which: str = "best") -> Diagnoser:
    """A ur10fd checkpoint (``.pt``), the study's exported-network JSON, or a shipped model by name
    (``"study"``), as a :class:`Diagnoser`."""
    path = resolve_checkpoint(path)
    if path.suffix == ".json":
        from ur10fd.learn.models import load_exported_bpnn

        model, scaler, meta = load_exported_bpnn(path)
        order = meta.get("feature_order") or []
        if list(order) != ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"]:
            raise ValueError(f"exported network {str(path)!r} has feature_order {order}; ur10fd serves pose_rpy only")
        model.eval()
        return Diagnoser(model, scaler, "pose_rpy", list(meta.get("class_order") or []), None, str(path), "exported")
    ckpt = load(path)
    model, scaler = rebuild_model(ckpt, which)
    feature = ckpt["config"].get("features", "pose_rpy")  # a string before the feature groups
    return Diagnoser(model, scaler, feature["name"] if isinstance(feature, dict) else str(feature),
                     list(ckpt["class_names"]), ckpt["config"], str(path), "checkpoint",
                     int(ckpt.get("robot", {}).get("dof", 6)), ckpt.get("config_unresolved"))
