"""The export job: TorchScript and ONNX files of a diagnoser, config in."""

from __future__ import annotations

from pathlib import Path

import torch

from ur10fd.config.schema import TrainConfig, check_keys
from ur10fd.io.checkpoint import Diagnoser, load_diagnoser, resolve_checkpoint
from ur10fd.io.export import write_export


def check_set(diagnoser: Diagnoser) -> torch.Tensor:
    """The raw features to compare the files on: the scenario the checkpoint was trained on (every
    class), or the study's 200 Hz / 0.5 deg data set for the exported network, plus 64 samples far
    outside the training bounds (the clip must be in the graph); (M, F) float64."""
    from ur10fd.config.build import as_config, build_scenario, upgrade_config
    from ur10fd.config.compose import compose_config
    from ur10fd.learn.data import plant_dataset

    plain = diagnoser.config_source or diagnoser.config
    cfg = as_config(upgrade_config(plain), TrainConfig) if plain else compose_config("train")
    sc = build_scenario(cfg)
    ds = plant_dataset(sc.plant(), sc.trajectory, sc.sample_hz, diagnoser.feature)
    g = torch.Generator().manual_seed(0)
    span = ds.X.max(0).values - ds.X.min(0).values
    wide = ds.X[:64] + (torch.rand(64, ds.X.shape[1], generator=g, dtype=torch.float64) - 0.5) * 4 * span
    X = torch.cat((ds.X, wide))
    if not diagnoser.sequence:
        return X
    # a sequence model: windows of consecutive samples (B, T, F), T unlike the export's example (16),
    # so a time length baked into a traced file shows as a difference
    T = SEQUENCE_CHECK_LEN
    n = (ds.X.shape[0] // T) * T
    windows = ds.X[:n].reshape(-1, T, ds.X.shape[1])
    return torch.cat((windows, wide[: (64 // T) * T].reshape(-1, T, ds.X.shape[1])))


#: The time length of a sequence model's check windows, samples.
SEQUENCE_CHECK_LEN = 40


def export(checkpoint: str | Path, out_dir: str | Path, opset: int = 17, check: bool = True) -> dict:
    """TorchScript and ONNX files of ``checkpoint`` (a ``.pt``, the exported JSON or a shipped
    model's name; a per-sample or a sequence ``fault_class`` model) in ``out_dir``, checked against
    it on :func:`check_set` unless ``check=False``; returns the content of ``export.json``."""
    diagnoser = load_diagnoser(checkpoint)
    if diagnoser.task_name != "fault_class":
        raise ValueError(f"checkpoint={str(checkpoint)!r} is a task={diagnoser.task_name} model: export writes "
                         "fault_class models (their logits and class posteriors)")
    return write_export(diagnoser, out_dir, opset, str(checkpoint), check_set(diagnoser) if check else None)


def validate_export(cfg) -> None:
    """The export keys' checks, before any work."""
    if not cfg.checkpoint:
        raise ValueError("checkpoint is required: checkpoint=NAME or PATH (study, a ur10fd .pt checkpoint or an exported .json)")
    resolve_checkpoint(cfg.checkpoint)
    check_keys(cfg)


def run_export(cfg, out_dir: Path) -> dict:
    validate_export(cfg)
    target = Path(cfg.out_dir) if cfg.out_dir else Path(out_dir)
    if cfg.out_dir:
        _check_out_dir(target, bool(cfg.overwrite))
    try:
        return export(cfg.checkpoint, target, cfg.opset, cfg.check)
    except OSError as exc:
        raise ValueError(f"out_dir={str(target)!r}: cannot write there ({exc.strerror or type(exc).__name__})") from None


def _check_out_dir(target: Path, overwrite: bool) -> None:
    """``out_dir=``: never a training run's folder, never an earlier export without overwrite=true."""
    if (target / "checkpoints").is_dir() or (target / "metrics.json").is_file():
        raise ValueError(f"out_dir={str(target)!r} is not allowed: it holds a training or evaluation run; "
                         "export into a folder of its own")
    if (target / "export.json").is_file() and not overwrite:
        raise ValueError(f"out_dir={str(target)!r} holds an earlier export; set overwrite=true to replace it")


def closing_line(info: dict, out_dir: Path) -> str:
    c = info.get("check", {})
    diffs = ", ".join(f"{k} {v:.2g}" for k, v in c.items() if isinstance(v, float) and k != "tolerance")
    return f"wrote {Path(info['torchscript']).name} and {Path(info['onnx']).name} ({diffs or 'not checked'}) -> {Path(info['onnx']).parent}"
