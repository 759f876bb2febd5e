"""The evaluate job: a saved model (or the study's exported network) scored on any scenario, no retraining."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Sequence

import torch
from omegaconf import DictConfig, OmegaConf

from ur10fd import __version__
from ur10fd.config.build import FAULT_KNOBS, build_robot, build_scenario, check_memory, sync_fault_knobs, upgrade_config
from ur10fd.config.components import SCENARIO_GROUPS, build
from ur10fd.config.compose import compose_config
from ur10fd.config.schema import TrainConfig, check_keys, to_plain
from ur10fd.io.checkpoint import resolve_checkpoint
from ur10fd.io import plots
from ur10fd.io.jsonio import write_json
from ur10fd.jobs.training import _per_class_auc
from ur10fd.learn.data import plant_dataset, stratified_split
from ur10fd.learn.metrics import roc_curves

#: Scenario keys that are not inside a component group.
SCENARIO_KNOBS = ("freq", "fault_deg", "disturbance", "onset_s", "seed")


def _scenario_keys(overrides: Sequence[str]) -> set:
    return {k for k in (o.split("=", 1)[0].lstrip("+~") for o in overrides) if _is_scenario_key(k)}


def _is_scenario_key(key: str) -> bool:
    head = key.split(".", 1)[0]
    return head in SCENARIO_KNOBS or head in SCENARIO_GROUPS


def scenario_config(eval_cfg: DictConfig, diag, overrides: Sequence[str]) -> DictConfig:
    """The checkpoint's training config (unresolved, so that ``fault_deg=`` still feeds the fault;
    the study's training defaults for its exported network) with the scenario keys and groups of
    ``overrides`` taken from the composed evaluation config."""
    source = diag.config_source or diag.config
    base = OmegaConf.create(upgrade_config(source) if source else
                            OmegaConf.to_container(compose_config("train"), resolve=False))
    ev = OmegaConf.to_container(eval_cfg, resolve=False)
    keys = [o.split("=", 1)[0].lstrip("+~") for o in overrides]
    for key in sorted((k for k in keys if _is_scenario_key(k)), key=lambda k: "." in k):  # groups first
        OmegaConf.update(base, key, OmegaConf.select(OmegaConf.create(ev), key), merge=False)
    base.resume = None  # the run it came from may have resumed from a file that has moved since
    base.memory_budget_gb = eval_cfg.memory_budget_gb  # this command's budget, not the training run's
    scen = OmegaConf.merge(OmegaConf.structured(TrainConfig), base)
    sync_fault_knobs(scen, given=tuple(k for k in keys if k in FAULT_KNOBS))
    return scen


def check_servable(diag, scen: DictConfig, robot) -> None:
    """Refuse a scenario the model cannot serve: other features, another robot."""
    name = scen.features.name
    if name != diag.feature:
        raise ValueError(f"features={name} cannot be served: {diag.source} was trained on features={diag.feature}")
    if robot.dof + 1 != len(diag.class_names) or robot.dof != diag.robot_dof:
        raise ValueError(f"robot={scen.robot.urdf} has {robot.dof} joints; {diag.source} diagnoses {diag.robot_dof}")
    trained = build_robot(upgrade_config(diag.config)["robot"] if diag.config else {"urdf": "ur10"})
    # the same arm: the same joints and the same poses at a spread of configurations
    q = torch.rand(16, robot.dof, generator=torch.Generator().manual_seed(0), dtype=torch.float64) * 4 - 2
    if trained.joint_names != robot.joint_names or not torch.allclose(trained.fk(q), robot.fk(q), atol=1e-6):
        raise ValueError(f"robot.urdf={scen.robot.urdf} is another robot than the one {diag.source} was trained on "
                         f"({trained.urdf_path})")


def evaluate(cfg: DictConfig, out_dir: Path, overrides: Sequence[str] = ()) -> dict:
    """Score a checkpoint (or the exported network) on a scenario: the checkpoint's own, with the
    scenario keys of ``overrides`` (the command line's) changed; writes metrics.json and figures."""
    from ur10fd.io.checkpoint import load_diagnoser

    validate_eval(cfg)
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.set_flush_denormal(True)
    diag = load_diagnoser(cfg.checkpoint, cfg.which)
    if cfg.which == "last" and diag.kind != "checkpoint":
        raise ValueError(f"which=last needs a ur10fd last.pt checkpoint: {diag.source} is an exported network with one set of weights")
    changed = sorted({o.split("=", 1)[0].lstrip("+~") for o in overrides} & _scenario_keys(overrides))
    if cfg.split == "test" and changed:
        raise ValueError(f"split=test is the training run's own test split; with {', '.join(changed)} changed it is "
                         "another scenario, not held-out data: use split=all")
    scen = scenario_config(cfg, diag, overrides)
    check_keys(scen)
    sc = build_scenario(scen)
    check_memory(scen, sc, sc.robot.dof + 1, "the evaluation data set")
    robot = sc.robot
    check_servable(diag, scen, robot)
    ds = plant_dataset(sc.plant(), sc.trajectory, sc.sample_hz, sc.features.name, seed=scen.seed)
    if cfg.split == "test":
        if diag.config is None:
            raise ValueError("split=test needs a ur10fd checkpoint (the exported network has no recorded split); use split=all")
        _, _, idx = stratified_split(ds.y, scen.data.train_fraction, scen.data.val_fraction, seed=scen.seed)
    else:
        idx = torch.arange(len(ds))
    task = build("task", scen.task)
    Y = task.targets(ds.mask[idx])
    logits = diag.logits(ds.X[idx])
    check_finite_logits(logits, diag.source)
    m = task.scores(logits, Y)
    names = task.output_names(robot.dof)
    result = {
        "status": "completed",
        "checkpoint": diag.source,
        "checkpoint_kind": diag.kind,
        "split": cfg.split,
        "scenario": {"freq": scen.freq, "fault_deg": scen.fault_deg,
                     "amplitude_deg": scen.disturbance.amplitude_deg, "disturbance_hz": scen.disturbance.freq_hz,
                     "onset_s": scen.onset_s, "robot": to_plain(scen.robot), "trajectory": to_plain(scen.trajectory),
                     "fault": to_plain(scen.fault), "measurement": to_plain(scen.measurement),
                     "features": sc.features.name},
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


def check_finite_logits(logits: torch.Tensor, source: str) -> None:
    """Refuse to score non-finite outputs (a model or an input that overflows): one line naming
    how many samples and the first few, instead of metrics over NaN."""
    bad = torch.nonzero(~torch.isfinite(logits).all(dim=-1)).flatten()
    if bad.numel():
        first = ", ".join(str(int(i)) for i in bad[:5]) + (", ..." if bad.numel() > 5 else "")
        raise ValueError(f"{source}: the model's logits are not finite on {bad.numel()} of {logits.shape[0]} samples "
                         f"(sample {first}); refusing to report metrics over them")


def validate_eval(cfg: DictConfig) -> None:
    """The evaluation keys' checks (the scenario is checked whole once the checkpoint's is known)."""
    if OmegaConf.is_missing(cfg, "checkpoint") or not cfg.checkpoint:
        raise ValueError("checkpoint is required: checkpoint=NAME or PATH (study, a ur10fd .pt checkpoint or an exported .json)")
    resolve_checkpoint(cfg.checkpoint)
    check_keys(cfg)
