"""Feature stage: end-effector poses (N, 4, 4) metres -> feature vectors (N, F).

A feature kind is a registered :class:`FeatureKind`: its column names and a function of the
measured pose and, for residual features, the nominal pose of the commanded joints. ``pose_rpy``
is the study's ``[x, y, z] mm + ZYX [roll, pitch, yaw] deg``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import torch

from ur10fd.registry import Registry
from ur10fd.sim.rotations import zyx_euler_deg

FEATURES: Registry = Registry("feature kind")


@dataclass(frozen=True)
class FeatureKind:
    name: str
    names: tuple[str, ...]
    fn: Callable[[torch.Tensor, Optional[torch.Tensor]], torch.Tensor]
    needs_nominal: bool = False

    @property
    def dim(self) -> int:
        return len(self.names)

    def __call__(self, pose: torch.Tensor, nominal: Optional[torch.Tensor] = None) -> torch.Tensor:
        if pose.ndim < 3 or pose.shape[-2:] != (4, 4):
            raise ValueError(f"pose must have shape (..., 4, 4), got {tuple(pose.shape)}")
        if self.needs_nominal and nominal is None:
            raise ValueError(f"feature kind {self.name!r} needs the nominal pose of the commanded joints")
        return self.fn(pose, nominal)

    def compute(self, q_cmd_rad: torch.Tensor, pose: torch.Tensor, robot=None) -> torch.Tensor:
        """Features of the plant's output: q_cmd_rad (N, dof), pose (N, 4, 4) -> (N, F) in pose's
        dtype; the nominal pose (FK of the commanded joints, by ``robot``) only where needed."""
        if self.needs_nominal and robot is None:
            raise ValueError(f"feature kind {self.name!r} needs the robot for the nominal pose of the commanded joints")
        nominal = robot.fk(q_cmd_rad.to(pose.dtype)) if self.needs_nominal else None
        return self(pose, nominal)


def register_feature(name: str, names: tuple[str, ...], needs_nominal: bool = False):
    def deco(fn):
        FEATURES.register(name)(FeatureKind(name, names, fn, needs_nominal))
        return fn

    return deco


@register_feature("pose_rpy", ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"))
def pose_rpy(pose: torch.Tensor, nominal: Optional[torch.Tensor] = None) -> torch.Tensor:
    """The study's features: position in mm and ZYX Euler angles in degrees; (..., 6)."""
    return torch.cat((pose[..., :3, 3] * 1000.0, zyx_euler_deg(pose[..., :3, :3])), dim=-1)


def get_features(name: str) -> FeatureKind:
    return FEATURES.get(name)


@register_feature("pose_quat", ("x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz"))
def pose_quat(pose: torch.Tensor, nominal: Optional[torch.Tensor] = None) -> torch.Tensor:
    """Position in mm and the unit quaternion (w first, w >= 0): no Euler singularity; (..., 7)."""
    from pytorch_kinematics.transforms import matrix_to_quaternion

    q = matrix_to_quaternion(pose[..., :3, :3])
    q = torch.where(q[..., :1] < 0, -q, q)  # one of the two equivalent signs
    return torch.cat((pose[..., :3, 3] * 1000.0, q), dim=-1)
