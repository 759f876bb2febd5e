"""The scenario a config describes: robot, motion and fault, shared by every job."""

from __future__ import annotations

from omegaconf import DictConfig

from ur10fd.sim.faults import FaultSpec
from ur10fd.sim.kinematics import load_robot
from ur10fd.sim.trajectory import make_trajectory


def scenario_motion_and_fault(cfg: DictConfig, onset_s: float = 0.0):
    """(trajectory, fault spec) of a config's scenario keys (``trajectory.*``, ``fault_deg``,
    ``disturbance.*``); shared by training, evaluation and the monitor."""
    traj = make_trajectory(cfg.trajectory.kind, start_deg=list(cfg.trajectory.start_deg),
                           end_deg=list(cfg.trajectory.end_deg), duration_s=cfg.trajectory.duration_s)
    spec = FaultSpec("offset", cfg.fault_deg, cfg.disturbance.amplitude_deg, cfg.disturbance.freq_hz, onset_s)
    return traj, spec


def build_scenario(cfg: DictConfig):
    """(robot, trajectory, fault spec) of a config's scenario keys."""
    return (load_robot(cfg.urdf), *scenario_motion_and_fault(cfg))


