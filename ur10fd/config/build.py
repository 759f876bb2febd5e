"""From a composed config to the objects it names. Every job builds its scenario and its learner
here, so train, evaluate, monitor and export read the same keys the same way."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Optional

import torch
from omegaconf import DictConfig, OmegaConf

from ur10fd.config.components import build, node_fields
from ur10fd.io.checkpoint import feature_name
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
    traj = build("trajectory", cfg.trajectory, robot=robot)
    if traj.dof != robot.dof:
        raise ValueError(f"trajectory has {traj.dof} joints but robot {cfg.robot.urdf!r} has {robot.dof}: give "
                         f"trajectory.start_deg and end_deg {robot.dof} values each, or a motion made for the arm "
                         "(trajectory=random)")
    sc = Scenario(robot, traj, build("fault", cfg.fault), build("measurement", cfg.measurement),
                  build("features", cfg.features), float(cfg.freq))
    check_meaningful(sc)
    return sc


def check_meaningful(sc: Scenario) -> None:
    """Refuse a scenario whose numbers cannot mean what they say: a disturbance at or above the
    Nyquist rate of the sampling clock, a fault that starts after the motion has ended."""
    nyquist = sc.sample_hz / 2
    if sc.fault.highest_hz >= nyquist:
        raise ValueError(f"disturbance.freq_hz={sc.fault.highest_hz:g} is not allowed at freq={sc.sample_hz:g}: must be "
                         f"below the Nyquist rate freq / 2 = {nyquist:g} Hz (raise freq or lower the frequency)")
    if not sc.fault.onset_s < sc.trajectory.duration_s:
        raise ValueError(f"onset_s={sc.fault.onset_s:g} is not allowed: must be inside the scenario, "
                         f"0 <= onset_s < trajectory.duration_s = {sc.trajectory.duration_s:g} s")


#: Bytes a sample costs while a data set is built (commanded and true joints, the pose, the
#: kinematics' working columns, raw and scaled features), a generous bound.
_BYTES_PER_ROW = 1024


def memory_budget_bytes(cfg) -> float:
    """The configured ``memory_budget_gb`` in bytes; null: half the machine's memory."""
    import os

    gb = cfg.get("memory_budget_gb")
    if gb is not None:
        return float(gb) * 2 ** 30
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2
    except (ValueError, OSError, AttributeError):
        return 8 * 2 ** 30


def check_memory(cfg, sc: Scenario, classes: int, what: str, extra_bytes: float = 0.0) -> None:
    """Refuse, before allocating, a job whose data would not fit the memory budget: ``classes``
    copies of the trajectory sampled at ``freq`` (plus ``extra_bytes``, e.g. a model's)."""
    rows = classes * float(sc.trajectory.duration_s) * float(sc.sample_hz)  # a float: no overflow for 1e308 Hz
    need = rows * _BYTES_PER_ROW + extra_bytes
    budget = memory_budget_bytes(cfg)
    if need > budget:
        raise ValueError(f"freq={sc.sample_hz:g} x trajectory.duration_s={sc.trajectory.duration_s:g} gives {rows:.3g} "
                         f"samples for {what} (about {need / 2 ** 30:.3g} GB) over the memory budget "
                         f"memory_budget_gb={budget / 2 ** 30:.3g}: lower freq or trajectory.duration_s, or raise "
                         "memory_budget_gb")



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
    """The task, the model (its size checked first, the bounds a checkpoint is loaded with), the
    optimiser and the schedule."""
    from ur10fd.learn.models import check_widths
    from ur10fd.learn.optim import build_scheduler

    task: Task = build("task", cfg.task)
    n_outputs = task.n_outputs(sc.robot.dof)
    if cfg.model.get("hidden") is not None:  # a fully connected net: its size is known before it is built
        hidden = [int(h) for h in cfg.model.hidden]
        check_widths([sc.features.dim, *hidden, n_outputs], f"model.hidden={hidden}")
    model = build("model", cfg.model, sc.features.dim, n_outputs)
    optimizer = build("optim", cfg.optim, model.parameters())
    scheduler = build_scheduler(cfg.optim.schedule, optimizer, cfg.trainer.max_epochs, cfg.optim.min_lr_ratio)
    return Learner(task, model, cfg.model.name, node_fields("model", cfg.model), n_outputs, optimizer, scheduler)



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
    c["features"] = {"name": str(feature_name(config))}
    c["task"] = {"name": c.get("task") if isinstance(c.get("task"), str) else "fault_class"}
    return c


#: The study's knobs and the field of the ``offset`` fault each one feeds.
FAULT_KNOBS = {"fault_deg": "offset_deg", "disturbance.amplitude_deg": "amplitude_deg",
               "disturbance.freq_hz": "disturbance_hz", "onset_s": "onset_s"}


def sync_fault_knobs(cfg: DictConfig, given: tuple[str, ...] = ()) -> None:
    """Make the top-level knobs say what the fault does. The fault node is the truth (a user may
    set ``fault.offset_deg`` directly, or a checkpoint's config may have): each knob is set to its
    fault field, so metrics, tables and closing lines report the fault that ran. A knob in
    ``given`` (the user typed it) that does not reach the fault is refused in one line."""
    if cfg.fault.get("name") != "offset":
        return
    for knob, field in FAULT_KNOBS.items():
        actual = cfg.fault[field]
        if float(OmegaConf.select(cfg, knob)) == float(actual):
            continue
        if knob in given:
            raise ValueError(f"{knob}={OmegaConf.select(cfg, knob)} does not reach the fault: its fault sets "
                             f"fault.{field}={actual} directly; give fault.{field}= instead")
        OmegaConf.update(cfg, knob, actual, merge=False)


def absolute_paths(cfg: DictConfig) -> None:
    """File paths of a config (``robot.urdf`` when it names a file, ``trajectory.path``) made
    absolute, so a checkpoint still finds them from another working folder."""
    from pathlib import Path

    from ur10fd.sim.robot import shipped_robots

    urdf = cfg.robot.get("urdf")
    if urdf and urdf not in shipped_robots() and Path(urdf).is_file():
        cfg.robot.urdf = str(Path(urdf).resolve())
    path = cfg.trajectory.get("path")
    if path and Path(path).is_file():
        cfg.trajectory.path = str(Path(path).resolve())
