"""From a composed config to the objects it names: the scenario's robot, motion, fault,
measurement and plant. Every job builds its scenario here, so train, evaluate, monitor and
export read the same keys the same way."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ur10fd.sim.faults import Fault, Offset
from ur10fd.sim.kinematics import Robot, load_robot
from ur10fd.sim.measurement import Exact, Measurement
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import Trajectory, make_trajectory


@dataclass
class Scenario:
    """What a config's scenario keys describe: the arm and its motion, the fault, the measurement,
    the sampling rate (``sample_hz``) and the plant that runs them."""

    robot: Robot
    trajectory: Trajectory
    fault: Fault
    measurement: Measurement
    sample_hz: float

    def plant(self, pose_dtype: torch.dtype = torch.float64) -> Plant:
        return Plant(self.robot, self.fault, self.measurement, pose_dtype)


def build_scenario(cfg, onset_s: float = 0.0) -> Scenario:
    """The scenario of a config (``freq``, ``fault_deg``, ``disturbance.*``, ``trajectory.*``,
    ``urdf``), with the fault acting from ``onset_s``."""
    traj = make_trajectory(cfg.trajectory.kind, start_deg=list(cfg.trajectory.start_deg),
                           end_deg=list(cfg.trajectory.end_deg), duration_s=cfg.trajectory.duration_s)
    fault = Offset(cfg.fault_deg, cfg.disturbance.amplitude_deg, cfg.disturbance.freq_hz, onset_s)
    return Scenario(load_robot(cfg.urdf), traj, fault, Exact(), float(cfg.freq))
