"""From a composed config to the objects it names. Every job builds its scenario and its learner
here, so train, evaluate, monitor and export read the same keys the same way."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Optional

import torch
from omegaconf import DictConfig, OmegaConf

from ur10fd.config.components import build, node_fields
from ur10fd.learn.features import FeatureKind
from ur10fd.learn.tasks import Task
from ur10fd.sim.faults import Fault
from ur10fd.sim.kinematics import Robot, load_robot
from ur10fd.sim.measurement import Measurement
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import Trajectory


@dataclass
class Scenario:
    """What a config's scenario describes: the arm and its motion, the fault, the measurement, the
    sampling rate (``sample_hz``), the features a diagnoser computes, and the plant that runs them."""

    robot: Robot
    trajectory: Trajectory
    fault: Fault
    measurement: Measurement
    features: FeatureKind
    sample_hz: float

    def plant(self, pose_dtype: torch.dtype = torch.float64) -> Plant:
        return Plant(self.robot, self.fault, self.measurement, pose_dtype)


@functools.lru_cache(maxsize=16)
def _robot(urdf: Optional[str], root_link: Optional[str], tip_link: Optional[str]) -> Robot:
    return load_robot(urdf, root_link=root_link, tip_link=tip_link)


def build_robot(node: DictConfig | dict) -> Robot:
    """The ``robot`` node's arm (parsed once per process and node)."""
    try:
        return _robot(node["urdf"], node.get("root_link"), node.get("tip_link"))
    except ValueError as exc:
        raise ValueError(f"robot.urdf={node['urdf']!r}: {exc}") from None


def build_scenario(cfg: DictConfig) -> Scenario:
    """The scenario of a config (``robot``, ``trajectory``, ``fault``, ``measurement``,
    ``features``, ``freq``)."""
    robot = build_robot(cfg.robot)
    traj = build("trajectory", cfg.trajectory)
    if traj.dof != robot.dof:
        raise ValueError(f"trajectory has {traj.dof} joints but robot {robot.name!r} ({cfg.robot.urdf}) has {robot.dof}: "
                         f"give trajectory.start_deg and end_deg {robot.dof} values each")
    return Scenario(robot, traj, build("fault", cfg.fault), build("measurement", cfg.measurement),
                    build("features", cfg.features), float(cfg.freq))


@dataclass
class Learner:
    """What a training config's learner keys describe, built for a scenario: the task, the model
    (with the keyword arguments a checkpoint rebuilds it from), the optimiser and the schedule."""

    task: Task
    model: torch.nn.Module
    model_name: str
    model_kwargs: dict
    n_outputs: int
    optimizer: torch.optim.Optimizer
    scheduler: Any


def build_learner(cfg: DictConfig, sc: Scenario) -> Learner:
    from ur10fd.learn.optim import build_scheduler

    task: Task = build("task", cfg.task)
    n_outputs = task.n_outputs(sc.robot.dof)
    model = build("model", cfg.model, sc.features.dim, n_outputs)
    optimizer = build("optim", cfg.optim, model.parameters())
    scheduler = build_scheduler(cfg.optim.schedule, optimizer, cfg.trainer.max_epochs, cfg.optim.min_lr_ratio)
    return Learner(task, model, cfg.model.name, node_fields("model", cfg.model), n_outputs, optimizer, scheduler)


def feature_name(config: Optional[dict]) -> str:
    """The feature kind a (plain) training config names (a string before the feature groups)."""
    f = (config or {}).get("features", "pose_rpy")
    return f["name"] if isinstance(f, dict) else str(f)


def as_config(plain: dict, schema: type) -> DictConfig:
    """A plain config dict (a checkpoint's) typed by ``schema`` where it has keys."""
    return OmegaConf.merge(OmegaConf.structured(schema), plain)


def upgrade_config(config: dict) -> dict:
    """A plain training config in today's layout. Checkpoints written before the component groups
    kept ``urdf``, ``trajectory.kind``, ``features`` and ``task`` as plain keys and had no
    ``robot``, ``fault`` or ``measurement`` node; their values move to today's nodes (a copy)."""
    import copy

    c = copy.deepcopy(dict(config))
    if "robot" in c:
        return c
    c["robot"] = {"urdf": c.pop("urdf", None) or "ur10", "root_link": None, "tip_link": None}
    traj = dict(c.get("trajectory") or {})
    traj["name"] = traj.pop("kind", "linear")
    c["trajectory"] = traj
    c["fault"] = {"name": "offset", "offset_deg": "${fault_deg}", "amplitude_deg": "${disturbance.amplitude_deg}",
                  "disturbance_hz": "${disturbance.freq_hz}", "onset_s": "${onset_s}"}
    c.setdefault("onset_s", 0.0)
    c["measurement"] = {"name": "exact"}
    c["features"] = {"name": feature_name(config)}
    c["task"] = {"name": c.get("task") if isinstance(c.get("task"), str) else "fault_class"}
    return c
