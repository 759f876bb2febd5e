"""The export job: TorchScript and ONNX files of a diagnoser, config in."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ur10fd.io.checkpoint import resolve_checkpoint
from ur10fd.io.export import export


@dataclass
class ExportConfig:
    checkpoint: Optional[str] = None  # required: a ur10fd checkpoint (.pt) or the exported network (.json)
    out_dir: Optional[str] = None  # null: Hydra's run directory
    opset: int = 17
    check: bool = True  # compare the files' outputs with the checkpoint's (onnxruntime for ONNX)


def register_schema() -> None:
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="export_schema", node=ExportConfig)


def run_export(cfg, out_dir: Path) -> dict:
    if not cfg.checkpoint:
        raise ValueError("checkpoint is required: checkpoint=PATH (a ur10fd .pt checkpoint or the exported network .json)")
    resolve_checkpoint(cfg.checkpoint)
    if not 9 <= cfg.opset <= 21:
        raise ValueError(f"opset={cfg.opset!r} is not allowed: must be an ONNX opset in 9..21")
    return export(cfg.checkpoint, Path(cfg.out_dir) if cfg.out_dir else out_dir, cfg.opset, cfg.check)


def closing_line(info: dict, out_dir: Path) -> str:
    c = info.get("check", {})
    diffs = ", ".join(f"{k} {v:.2g}" for k, v in c.items() if isinstance(v, float) and k != "tolerance")
    return f"wrote {Path(info['torchscript']).name} and {Path(info['onnx']).name} ({diffs or 'not checked'}) -> {Path(info['onnx']).parent}"
