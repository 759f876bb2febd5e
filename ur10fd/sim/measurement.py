"""Measurement stage: what the diagnoser is given of the arm, from what the arm did.

A measurement kind is a registered callable ``(q_cmd_rad (N, dof), pose (N, 4, 4) m, generator)
-> (q_cmd_rad, pose)``: the commanded joints as the controller reports them and the end-effector
pose as a sensor measures it, in the robot's base frame. ``exact`` is the study's: both exactly.
Pose noise, encoder quantisation, a constant pose bias and nominal-model mismatch are further
kinds; they draw their randomness from the generator the plant passes in, so a seeded scenario
stays reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import torch

from ur10fd.registry import Registry

MEASUREMENTS: Registry = Registry("measurement kind")


class Measurement:
    """Base of a measurement kind."""

    def __call__(self, q_cmd_rad: torch.Tensor, pose: torch.Tensor,
                 generator: Optional[torch.Generator] = None) -> tuple[torch.Tensor, torch.Tensor]:
        raise NotImplementedError


@MEASUREMENTS.register("exact")
@dataclass(frozen=True)
class Exact(Measurement):
    """The study's measurement: the commanded joints and the pose, exactly (the same tensors)."""

    def __call__(self, q_cmd_rad, pose, generator=None):
        return q_cmd_rad, pose


def make_measurement(kind: str = "exact", **params) -> Measurement:
    """A registered measurement kind by name with its parameters (one-line ``ValueError`` otherwise)."""
    return MEASUREMENTS.build(kind, **params)
