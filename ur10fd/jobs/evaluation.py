"""The evaluate job: a saved model (or the study's exported network) scored on any scenario, no retraining."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import torch
from omegaconf import DictConfig, OmegaConf

from ur10fd import __version__
from ur10fd.config.build import build_scenario
from ur10fd.config.schema import TrainConfig, to_plain, validate
from ur10fd.io import plots
from ur10fd.io.jsonio import write_json
from ur10fd.jobs.training import _per_class_auc
from ur10fd.learn.data import plant_dataset, stratified_split
from ur10fd.learn.metrics import roc_curves
from ur10fd.learn.tasks import get_task
from ur10fd.sim.kinematics import load_robot

# --------------------------------------------------------------------------------------------
# Evaluation of a saved model on any scenario
# --------------------------------------------------------------------------------------------
SCENARIO_KEYS = ("freq", "fault_deg", "disturbance.amplitude_deg", "disturbance.freq_hz", "features", "urdf",
                 "trajectory.kind", "trajectory.start_deg", "trajectory.end_deg", "trajectory.duration_s", "seed")


def scenario_config(eval_cfg: DictConfig, train_config: Optional[dict]) -> DictConfig:
    """The training config the evaluation scenario differs from (the checkpoint's, or the study's
    defaults for its exported network), with every non-null evaluation key applied."""
    base = OmegaConf.structured(TrainConfig)
    if train_config is not None:
        base = OmegaConf.merge(base, train_config)
    for key in SCENARIO_KEYS:
        v = OmegaConf.select(eval_cfg, key)
        if v is not None:
            OmegaConf.update(base, key, v, merge=False)
    return base


def check_servable(diag, scen: DictConfig, robot) -> None:
    """Refuse a scenario the model cannot serve: other features, another robot."""
    if scen.features != diag.feature:
        raise ValueError(f"features={scen.features} cannot be served: {diag.source} was trained on features={diag.feature}")
    trained_urdf = (diag.config or {}).get("urdf")
    if robot.dof + 1 != len(diag.class_names) or robot.dof != diag.robot_dof:
        raise ValueError(f"urdf={scen.urdf} has {robot.dof} joints; {diag.source} diagnoses {diag.robot_dof}")
    if scen.urdf != trained_urdf:
        trained = load_robot(trained_urdf)
        if trained.joint_names != robot.joint_names or not torch.allclose(
                trained.fk(torch.zeros(1, robot.dof, dtype=torch.float64)),
                robot.fk(torch.zeros(1, robot.dof, dtype=torch.float64))):
            raise ValueError(f"urdf={scen.urdf} is another robot than the one {diag.source} was trained on "
                             f"({trained_urdf or 'urdf/ur10.urdf'})")


def evaluate(cfg: DictConfig, out_dir: Path) -> dict:
    """Score a checkpoint (or the exported network) on a scenario; writes metrics.json and figures."""
    from ur10fd.io.checkpoint import load_diagnoser

    validate_eval(cfg)
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.set_flush_denormal(True)
    diag = load_diagnoser(cfg.checkpoint, cfg.which)
    scen = scenario_config(cfg, diag.config)
    scen.resume = None  # the run it came from may have resumed from a file that has moved since
    validate(scen)
    sc = build_scenario(scen)
    robot = sc.robot
    check_servable(diag, scen, robot)
    ds = plant_dataset(sc.plant(), sc.trajectory, sc.sample_hz, scen.features, seed=scen.seed)
    if cfg.split == "test":
        if diag.config is None:
            raise ValueError("split=test needs a ur10fd checkpoint (the exported network has no recorded split); use split=all")
        _, _, idx = stratified_split(ds.y, scen.data.train_fraction, scen.data.val_fraction, seed=scen.seed)
    else:
        idx = torch.arange(len(ds))
    task = get_task(scen.task)
    Y = task.targets(ds.mask[idx])
    logits = diag.logits(ds.X[idx])
    m = task.scores(logits, Y)
    names = task.output_names(robot.dof)
    result = {
        "status": "completed",
        "checkpoint": diag.source,
        "checkpoint_kind": diag.kind,
        "split": cfg.split,
        "scenario": {"freq": scen.freq, "fault_deg": scen.fault_deg,
                     "amplitude_deg": scen.disturbance.amplitude_deg, "disturbance_hz": scen.disturbance.freq_hz,
                     "trajectory": to_plain(scen.trajectory), "features": scen.features, "urdf": scen.urdf},
        "metrics": m,
        "per_class_recall": dict(zip(names, m["per_class_recall"])),
        "class_names": names,
        "trained_on": None if diag.config is None else {k: diag.config.get(k) for k in
                                                        ("freq", "fault_deg", "disturbance", "seed", "tag")},
        "config": to_plain(cfg),
        "output_dir": str(out_dir),
        "ur10fd_version": __version__,
    }
    if cfg.figures:
        fpr, tpr = roc_curves(logits, Y)
        plots.save(plots.confusion_figure(m["confusion_matrix"], names, "Confusion matrix"), out_dir / "figures" / "confusion_matrix.png")
        plots.save(plots.roc_figure(fpr, tpr, names, _per_class_auc(fpr, tpr)), out_dir / "figures" / "roc.png")
    result["wall_time_s"] = time.perf_counter() - t0
    write_json(out_dir / "metrics.json", result)
    return result


def validate_eval(cfg: DictConfig) -> None:
    from ur10fd.config.schema import CHECKS, check_value

    if OmegaConf.is_missing(cfg, "checkpoint") or not cfg.checkpoint:
        raise ValueError("checkpoint is required: checkpoint=PATH (a ur10fd .pt checkpoint or the study's exported .json)")
    for key in CHECKS:
        v = OmegaConf.select(cfg, key, default=None)
        check_value(key, v)
