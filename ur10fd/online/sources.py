"""Where the monitor's samples come from: a simulated scenario or a recorded log, one sample at a time."""

from __future__ import annotations

from typing import Optional

import numpy as np
import torch

from ur10fd.online.decision import SEVERAL
from ur10fd.online.sample import SampleKinematics
from ur10fd.sim.faults import joint_mask
from ur10fd.sim.kinematics import Robot
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import Trajectory


# --------------------------------------------------------------------------------------------
# Sources: one sample at a time
# --------------------------------------------------------------------------------------------
def truth_mask(mask: torch.Tensor, t_s: np.ndarray, onset_s: float) -> np.ndarray:
    """(N, dof) bool ground truth per sample and joint of a fault on the ``mask`` joints from
    ``onset_s`` (the per-joint form of :func:`truth_labels`)."""
    return mask.numpy().astype(bool)[None, :] & (np.asarray(t_s) >= onset_s)[:, None]


def truth_labels(mask: torch.Tensor, t_s: np.ndarray, onset_s: float) -> np.ndarray:
    """(N,) ground truth per sample of a fault on the ``mask`` joints from ``onset_s``: 0 before,
    the faulty joint after, ``SEVERAL`` (-1) when several joints are faulty."""
    faulty = mask.nonzero().flatten().tolist()
    label = 0 if not faulty else (faulty[0] + 1 if len(faulty) == 1 else SEVERAL)
    return np.where(t_s >= onset_s, label, 0).astype(np.int64)


class ScenarioSource:
    """The study's simulated arm: sample k is the plant's output at t_k of the study's clock
    (``sample_times``): the commanded joints and the measured pose of the faulted arm.

    The arm's signals do not depend on the diagnosis, so the plant produces them once, batched (as
    Simulink's source blocks generate theirs); the loop hands them out one sample at a time, and
    the diagnosis at sample k sees nothing after k."""

    def __init__(self, plant: Plant, trajectory: Trajectory, sample_hz: float, joints,
                 kinematics: Optional[SampleKinematics] = None):
        self.plant, self.robot = plant, plant.robot
        self.mask = joint_mask(joints, plant.dof)
        s = plant.along(trajectory, sample_hz, self.mask[None], torch.Generator().manual_seed(0))
        self.t_s = s.t_s.numpy()
        self.n = self.t_s.shape[0]
        self.dof = plant.dof
        self.kin = kinematics or SampleKinematics(self.robot)
        self._q_cmd = np.ascontiguousarray(s.q_cmd_rad.numpy())
        self._pose = np.ascontiguousarray(s.pose.to(torch.float64).numpy())
        self._offset_rad = s.offset_rad  # each joint's true offset (truth_offset_deg), not read in the loop
        self.needs_nominal = False

    def truth(self) -> np.ndarray:
        """(N,) label per sample: 0 before the onset, the faulty joint after (-1 if several)."""
        return truth_labels(self.mask, self.t_s, self.plant.fault.onset_s)

    def truth_mask(self) -> np.ndarray:
        """(N, dof) bool: the joints faulty at each sample (the configured ones from the onset)."""
        return truth_mask(self.mask, self.t_s, self.plant.fault.onset_s)

    def truth_offset_deg(self) -> np.ndarray:
        """(N, dof) each joint's true offset, true minus commanded angle, deg (0 on a healthy joint)."""
        return torch.rad2deg(self._offset_rad).numpy()

    def step(self, k: int):
        """Sample k: (t_s, commanded joints (dof,) rad, measured pose (4, 4), nominal pose (the FK of
        the commanded joints, when ``needs_nominal``) or None)."""
        q_cmd = self._q_cmd[k]
        nominal = self.kin(q_cmd).copy() if self.needs_nominal else None
        return self.t_s[k], q_cmd, self._pose[k], nominal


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

    def truth_mask(self) -> Optional[np.ndarray]:
        """(N, dof) bool per-joint ground truth of a labelled log, or None."""
        if self._truth_joints is None:
            return None
        return truth_mask(joint_mask(self._truth_joints, self.dof), self.t_s, self._onset)

    def truth_offset_deg(self) -> None:
        """A log does not state its joints' offsets."""
        return None

    def step(self, k: int):
        """As :meth:`ScenarioSource.step`; without a robot no nominal pose (the diagnoser then
        computes it from the commanded joints)."""
        q = self._q[k]
        nominal = self.kin(q).copy() if self.needs_nominal and self.kin is not None else None
        return self.t_s[k], q, self._pose[k], nominal


