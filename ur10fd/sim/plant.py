"""The plant: the simulated arm, from commanded joints to what a diagnoser is given.

One place for trajectory -> fault injection -> kinematics -> measurement. Every data set, the
on-the-fly generator, the monitor's simulated arm, the log simulator, export's check set and the
benchmark run it; features are computed after it from ``(q_cmd_rad, pose)``.

- :meth:`Plant.run`: commanded joints at given times and the faulty-joint masks -> a
  :class:`PlantSamples` batch (any batch size, one row per sample);
- :meth:`Plant.along`: every given mask over a whole sampled trajectory (the study's data set:
  rows by mask, then time);
- :meth:`Plant.draw`: ``n`` fresh samples at uniform random times with uniform random classes (no
  fault or one faulty joint), for the on-the-fly generator; with a multi-joint fault kind
  (``multi``) the fault draws each sample's faulty joints instead (several at once).

One call of any of them is one *motion*: a fault drawn per motion (``range`` with ``per:
motion``) is drawn once per call. Every random draw (classes and times, the fault's, the
measurement's, in this order) comes from the call's ``generator``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import torch

from ur10fd.sim.faults import Fault, inject, label_from_mask
from ur10fd.sim.kinematics import Robot
from ur10fd.sim.measurement import Exact, Measurement
from ur10fd.sim.trajectory import Trajectory


@dataclass
class PlantSamples:
    """One batch of the plant's output, one row per sample.

    t_s (N,) float64 seconds; q_cmd_rad (N, dof) float64, the commanded joints as measured;
    q_true_rad (N, dof) float64, the joints the arm actually has (commanded + fault); pose
    (N, 4, 4) metres, base -> tool, as measured, in the plant's ``pose_dtype``; mask (N, dof) bool,
    the joints whose fault acts at t_s (before the onset a faulty joint is not yet faulty);
    offset_rad (N, dof) float64, ``q_true - q_cmd`` before the measurement (each joint's fault;
    :attr:`offset_deg` in degrees: a joint that lags reads negative).
    """

    t_s: torch.Tensor
    q_cmd_rad: torch.Tensor
    q_true_rad: torch.Tensor
    pose: torch.Tensor
    mask: torch.Tensor
    known_label: Optional[torch.Tensor] = None  # the single-fault class, where the plant drew it
    offset_rad: Optional[torch.Tensor] = None  # q_true - q_cmd, the commanded joints before the measurement

    def __len__(self) -> int:
        return self.t_s.shape[0]

    @property
    def label(self) -> torch.Tensor:
        """(N,) int64 single-fault class: 0 = no fault, j = joint j (raises if several are faulty)."""
        return self.known_label if self.known_label is not None else label_from_mask(self.mask)

    @property
    def offset_deg(self) -> torch.Tensor:
        """(N, dof) float64: each joint's offset, true minus commanded angle, degrees (0 on healthy joints)."""
        return torch.rad2deg(self.offset_rad if self.offset_rad is not None else self.q_true_rad - self.q_cmd_rad)


class Plant:
    """A robot with a fault kind and a measurement kind.

    ``robot`` is the nominal arm (the one a diagnoser knows); the kinematics run on
    ``true_robot = measurement.true_robot(robot)``, the arm itself (the same object unless the
    measurement has model mismatch). ``pose_dtype``: the kinematics' dtype (float32 halves the
    generator's cost; its error, about 1e-3 mm, is a thousandth of what a 0.1 deg fault moves the
    tool). Joint angles and the fault are always computed in float64.
    """

    def __init__(self, robot: Robot, fault: Fault, measurement: Optional[Measurement] = None,
                 pose_dtype: torch.dtype = torch.float64):
        self.robot, self.fault = robot, fault
        fault.check_dof(robot.dof)
        self.measurement = measurement if measurement is not None else Exact()
        self.true_robot = self.measurement.true_robot(robot)
        self.pose_dtype = pose_dtype

    @property
    def dof(self) -> int:
        return self.robot.dof

    def run(self, t_s: torch.Tensor, q_cmd_rad: torch.Tensor, faulty: torch.Tensor,
            generator: Optional[torch.Generator] = None) -> PlantSamples:
        """t_s (N,), q_cmd_rad (N, dof) float64, faulty (N, dof) or (dof,) bool -> the batch."""
        if q_cmd_rad.shape[-1] != self.dof:
            raise ValueError(f"commanded joints have {q_cmd_rad.shape[-1]} columns but robot {self.robot.name!r} "
                             f"has {self.dof} joints")
        faulty = faulty.expand(q_cmd_rad.shape)
        q_true = inject(q_cmd_rad, t_s, faulty, self.fault, generator)
        pose = self.true_robot.fk(q_true.to(self.pose_dtype))
        q_meas, pose_meas = self.measurement(q_cmd_rad, pose, generator)
        mask = faulty & self.fault.active(t_s)[:, None] if self.fault.onset_s > 0 else faulty
        return PlantSamples(t_s, q_meas, q_true, pose_meas, mask, offset_rad=q_true - q_cmd_rad)

    def along(self, trajectory: Trajectory, sample_hz: float, masks: torch.Tensor,
              generator: Optional[torch.Generator] = None) -> PlantSamples:
        """Every mask of ``masks`` (C, dof) over the whole trajectory sampled at ``sample_hz`` (the
        study's clock, :func:`ur10fd.sim.trajectory.sample_times`): C * T rows, by mask then time."""
        self._check_dof(trajectory)
        t, q = trajectory.sample(sample_hz)  # (T,), (T, dof)
        C, T = masks.shape[0], t.shape[0]
        faulty = masks[:, None, :].expand(C, T, self.dof).reshape(C * T, self.dof)
        return self.run(t.repeat(C), q.repeat(C, 1), faulty, generator)

    def draw(self, trajectory: Trajectory, n: int, generator: torch.Generator,
             classes: Optional[Sequence[int]] = None) -> PlantSamples:
        """``n`` samples at uniform random times on the trajectory, each of a uniform random class
        (0 = no fault, j = joint j faulty; ``classes`` restricts them). A multi-joint fault kind
        draws the faulty joints itself (:meth:`ur10fd.sim.faults.Multi.draw_masks`, in place of
        the classes; ``classes`` is then refused)."""
        self._check_dof(trajectory)
        if self.fault.multi_joint:
            if classes is not None:
                raise ValueError(f"classes={list(classes)!r} is not allowed with fault kind {self.fault.kind}: it "
                                 "draws each sample's faulty joints itself (fault.n_faulty_probs)")
            faulty = self.fault.draw_masks(n, self.dof, generator)
            t = torch.rand(n, generator=generator, dtype=torch.float64) * trajectory.duration_s
            return self.run(t, trajectory.q_rad(t), faulty, generator)
        if classes is None:
            y = torch.randint(0, self.dof + 1, (n,), generator=generator)
        else:
            pool = torch.as_tensor(list(classes), dtype=torch.int64)
            y = pool[torch.randint(0, len(pool), (n,), generator=generator)]
        t = torch.rand(n, generator=generator, dtype=torch.float64) * trajectory.duration_s
        faulty = torch.nn.functional.one_hot(y, self.dof + 1)[:, 1:].bool()  # class j -> joint j
        s = self.run(t, trajectory.q_rad(t), faulty, generator)
        if self.fault.onset_s <= 0:  # every drawn fault acts, whatever size it drew: the drawn class is the label
            s.known_label = y
        return s

    def _check_dof(self, trajectory: Trajectory) -> None:
        if trajectory.dof != self.dof:
            raise ValueError(f"trajectory has {trajectory.dof} joints but robot {self.robot.name!r} has {self.dof}")
