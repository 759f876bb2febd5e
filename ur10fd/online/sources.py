"""Where the monitor's samples come from: a simulated scenario or a recorded log, one sample at a time."""

from __future__ import annotations

from typing import Optional

import numpy as np
import torch

from ur10fd.online.decision import SEVERAL
from ur10fd.online.sample import SampleKinematics
from ur10fd.sim.faults import FaultSpec, inject, joint_mask
from ur10fd.sim.kinematics import Robot
from ur10fd.sim.trajectory import Trajectory, sample_times


# --------------------------------------------------------------------------------------------
# Sources: one sample at a time
# --------------------------------------------------------------------------------------------
def truth_labels(mask: torch.Tensor, t_s: np.ndarray, onset_s: float) -> np.ndarray:
    """(N,) ground truth per sample of a fault on the ``mask`` joints from ``onset_s``: 0 before,
    the faulty joint after, ``SEVERAL`` (-1) when several joints are faulty."""
    faulty = mask.nonzero().flatten().tolist()
    label = 0 if not faulty else (faulty[0] + 1 if len(faulty) == 1 else SEVERAL)
    return np.where(t_s >= onset_s, label, 0).astype(np.int64)


class ScenarioSource:
    """The study's simulated arm: at sample k, the commanded joints of the trajectory at t_k, the
    fault injected (``ur10fd.sim.faults.inject``) and the measured pose by forward kinematics of the
    faulted joints. ``t_s`` is the study's clock (``sample_times``).

    The joint signals are the plant's input, independent of the diagnosis, so they are generated
    once by the batched trajectory and fault stages (as Simulink's source blocks generate theirs);
    the kinematics runs per sample inside the loop, and the diagnosis at sample k sees nothing
    after k."""

    def __init__(self, trajectory: Trajectory, sample_hz: float, joints, spec: FaultSpec, robot: Robot,
                 kinematics: Optional[SampleKinematics] = None):
        if trajectory.dof != robot.dof:
            raise ValueError(f"trajectory has {trajectory.dof} joints but robot {robot.name!r} has {robot.dof}")
        self.trajectory, self.spec, self.robot = trajectory, spec, robot
        self.mask = joint_mask(joints, robot.dof)
        t = sample_times(trajectory.duration_s, sample_hz)
        self.t_s = t.numpy()
        self.n = self.t_s.shape[0]
        self.dof = robot.dof
        self.kin = kinematics or SampleKinematics(robot)
        q_cmd = trajectory.q_rad(t)
        self._q_cmd = np.ascontiguousarray(q_cmd.numpy())
        self._q_act = np.ascontiguousarray(inject(q_cmd, t, self.mask[None], spec).numpy())
        self.needs_nominal = False

    def truth(self) -> np.ndarray:
        """(N,) label per sample: 0 before the onset, the faulty joint after (-1 if several)."""
        return truth_labels(self.mask, self.t_s, self.spec.onset_s)

    def step(self, k: int):
        """Sample k: (t_s, commanded joints (dof,) rad, measured pose (4, 4), nominal pose or None)."""
        q_cmd = self._q_cmd[k]
        nominal = self.kin(q_cmd).copy() if self.needs_nominal else None
        return self.t_s[k], q_cmd, self.kin(self._q_act[k]), nominal


class PoseLogSource:
    """A recorded log (:class:`ur10fd.io.robot_log.RobotLog`): sample k is row k, time relative to the
    first row. Commanded joints from the log; the measured pose as recorded (already in the
    robot's base / tool0 frame)."""

    def __init__(self, robot_log, robot: Optional[Robot] = None, truth_joints=None, onset_s: float = 0.0):
        self.log = robot_log
        self.t_s = (robot_log.t_s - robot_log.t_s[0]).numpy()
        self.n = self.t_s.shape[0]
        self.dof = robot_log.q_cmd_rad.shape[1]
        self._q = robot_log.q_cmd_rad.numpy()
        self._pose = robot_log.pose.numpy()
        self._truth_joints, self._onset = truth_joints, float(onset_s)
        self.needs_nominal = False
        self.kin = SampleKinematics(robot) if robot is not None else None

    def truth(self) -> Optional[np.ndarray]:
        if self._truth_joints is None:
            return None
        return truth_labels(joint_mask(self._truth_joints, self.dof), self.t_s, self._onset)

    def step(self, k: int):
        q = self._q[k]
        nominal = self.kin(q).copy() if self.needs_nominal else None
        return self.t_s[k], q, self._pose[k], nominal


