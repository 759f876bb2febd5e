"""Fault-injection stage: commanded joint angles -> actual (faulted) joint angles.

A fault kind is a registered :class:`Fault` whose ``delta_deg(t_s)`` is the angle error in
degrees added to every faulty joint at times ``t_s``. ``offset`` is the study's fault: a constant
offset plus an optional ``A sin(2 pi f t)`` disturbance, from ``onset_s`` on. Drift and
intermittent faults are further kinds.

Labels: 0 = no fault, j = joint j (1-based) faulty. Several faulty joints at once are a boolean
mask (..., dof); a single-label class exists only where at most one joint is faulty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence, Union

import torch

from ur10fd import _checks
from ur10fd.registry import Registry

FAULT_KINDS: Registry = Registry("fault kind")


class Fault:
    """Base of a fault kind: ``delta_deg(t_s)`` is the angle error (degrees, t_s's shape, float64)
    added to every faulty joint; it is zero before ``onset_s``."""

    onset_s: float = 0.0

    def delta_deg(self, t_s: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def active(self, t_s: torch.Tensor) -> torch.Tensor:
        """(...) bool: the fault acts at t_s (t >= onset)."""
        return t_s >= self.onset_s

    @property
    def is_null(self) -> bool:
        """True if the fault never moves a joint (a faulty class would equal no fault)."""
        return False

    @property
    def highest_hz(self) -> float:
        """The highest frequency in the fault's signal, Hz (must stay below the sampling Nyquist rate)."""
        return 0.0


@FAULT_KINDS.register("offset")
@dataclass(frozen=True)
class Offset(Fault):
    """The study's fault: a constant ``offset_deg`` plus an optional ``amplitude_deg``
    ``sin(2 pi disturbance_hz t)``, from ``onset_s`` on."""

    offset_deg: float = 0.5
    amplitude_deg: float = 0.0
    disturbance_hz: float = 1.0
    onset_s: float = 0.0

    def __post_init__(self):
        _checks.finite("offset_deg", self.offset_deg)
        _checks.non_negative("amplitude_deg", self.amplitude_deg)
        _checks.non_negative("disturbance_hz", self.disturbance_hz)
        _checks.non_negative("onset_s", self.onset_s)

    @property
    def kind(self) -> str:
        return "offset"

    @property
    def is_null(self) -> bool:
        return self.offset_deg == 0.0 and self.amplitude_deg == 0.0

    @property
    def highest_hz(self) -> float:
        return self.disturbance_hz if self.amplitude_deg > 0 else 0.0

    def delta_deg(self, t_s: torch.Tensor) -> torch.Tensor:
        t = t_s.to(torch.float64)
        if self.amplitude_deg == 0.0:  # the common case, on the on-the-fly generator's hot path
            delta = torch.full_like(t, self.offset_deg)
        else:
            delta = self.offset_deg + self.amplitude_deg * torch.sin(2 * math.pi * self.disturbance_hz * t)
        return delta if self.onset_s <= 0.0 else torch.where(t >= self.onset_s, delta, torch.zeros_like(delta))


#: The study's fault under the name the first releases used.
FaultSpec = Offset


def make_fault(kind: str = "offset", **params) -> Fault:
    """A registered fault kind by name with its parameters (one-line ``ValueError`` otherwise)."""
    return FAULT_KINDS.build(kind, **params)


JointsLike = Union[int, Sequence[int], torch.Tensor]


def joint_mask(joints: JointsLike, dof: int) -> torch.Tensor:
    """Faulty joints -> bool mask (dof,). ``joints``: 0 for no fault, a 1-based joint number, or a
    list of them (several faulty joints at once)."""
    if isinstance(joints, torch.Tensor):
        joints = joints.tolist()
    items = list(joints) if isinstance(joints, (list, tuple)) else [joints]
    mask = torch.zeros(dof, dtype=torch.bool)
    for j in items:
        if isinstance(j, bool) or not isinstance(j, int) or not 0 <= j <= dof or (j == 0 and len(items) > 1):
            raise ValueError(f"joint must be in 1..{dof} (or 0 alone for no fault), got {j!r}")
        if j:
            mask[j - 1] = True
    return mask


def label_from_mask(mask: torch.Tensor) -> torch.Tensor:
    """Single-label class of a (..., dof) mask: 0 if no joint is faulty, else the 1-based joint.
    Raises if any row has several faulty joints (that task is multi-label)."""
    count = mask.sum(-1)
    if (count > 1).any():
        raise ValueError("several faulty joints in one sample: use a multi-label task")
    return torch.where(count == 0, 0, mask.to(torch.int64).argmax(-1) + 1).to(torch.int64)


def inject(q_rad: torch.Tensor, t_s: torch.Tensor, mask: torch.Tensor, fault: Fault) -> torch.Tensor:
    """Add the fault to the faulty joints, elementwise over any leading dimensions.

    q_rad: (..., dof) commanded angles, radians; t_s: seconds, broadcastable to q_rad.shape[:-1];
    mask: bool, broadcastable to q_rad.shape, True on faulty joints. Returns the actual angles.
    """
    if q_rad.shape[-1] != mask.shape[-1]:
        raise ValueError(f"mask has {mask.shape[-1]} joints but q_rad has {q_rad.shape[-1]}")
    delta_rad = torch.deg2rad(fault.delta_deg(t_s)).to(q_rad.dtype)
    return q_rad + delta_rad[..., None] * mask.to(q_rad.dtype)
