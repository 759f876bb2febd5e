"""The commissioning job: config in, ``commissioning.yaml`` / ``commissioning.md`` /
``commissioning.png`` / ``summary.json`` out (``python -m ur10fd.commission``)."""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import OmegaConf

from ur10fd.config.commission import CommissionNode, validate
from ur10fd.io.commissioning import FIGURE_NAME, REPORT_NAME, YAML_NAME, commission


def validate_commission(cfg) -> None:
    """The commissioning keys' checks, before any work (``preflight``'s and the job's)."""
    validate(cfg)


def run_commission(cfg, out_dir: Path) -> dict:
    """Commission the arm from ``cfg.log`` and ``cfg.recording.pose_log`` into ``out_dir``; returns
    ``summary.json``'s content (the closing line's facts). A run that cannot identify what it must
    is refused in one line (a ``ValueError``: exit status 2) and nothing is written."""
    from ur10fd.io.jsonio import write_json

    validate(cfg)
    out_dir = Path(out_dir)
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    node = OmegaConf.to_object(cfg.commission)
    if isinstance(node, dict):
        node = CommissionNode(**node)
    recording = OmegaConf.to_container(cfg.recording, resolve=True)
    run = commission(cfg.log, cfg.recording.pose_log, robot=cfg.robot.urdf, calibration=cfg.robot.calibration,
                     recording=recording, options=node.options(cfg.recording.time_offset_s))
    out_dir.mkdir(parents=True, exist_ok=True)
    run.write(out_dir)
    r = run.result
    summary = {"commissioning": str(out_dir / YAML_NAME), "report": str(out_dir / REPORT_NAME),
               "figure": str(out_dir / FIGURE_NAME), "robot": run.model, "kinematics_hash": run.calibration.hash,
               "prior_kinematics_hash": run.prior_kinematics_hash, "time_offset_s": r.time_offset_s,
               "time_offset_stderr_s": r.stderr["time_offset_ms"] * 1e-3, "residuals": r.residuals, "noise": r.noise,
               "condition_number": r.observability["condition_number"],
               "identifiable": r.observability["identifiable"], "parameters": r.observability["parameters"],
               "notes": run.notes, "finding": run.closing_line()}
    write_json(out_dir / "summary.json", summary)
    return summary


def closing_line(summary: dict, out_dir: Path) -> str:
    return f"{summary['finding']} -> {summary['commissioning']}"
