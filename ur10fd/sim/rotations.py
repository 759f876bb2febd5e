"""Rotations and rigid transforms, in one place: URDF origins (xyz + rpy), joint axes, ZYX Euler
angles (the study's roll / pitch / yaw), rotation vectors (UR's pose vectors) and homogeneous
poses. Batched over leading dimensions where the input is a tensor of rotations.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import torch


def origin_matrix(xyz: Optional[Sequence[float]], rpy: Optional[Sequence[float]]) -> torch.Tensor:
    """URDF ``<origin xyz rpy>`` (metres, rad; None: zeros) as a float64 (4, 4):
    ``Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll)``."""
    T = torch.eye(4, dtype=torch.float64)
    r, p, y = [float(v) for v in (rpy or (0.0, 0.0, 0.0))]
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    T[:3, :3] = torch.tensor(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ],
        dtype=torch.float64,
    )
    T[:3, 3] = torch.tensor([float(v) for v in (xyz or (0.0, 0.0, 0.0))], dtype=torch.float64)
    return T


def unit_axis(axis: Sequence[float]) -> torch.Tensor:
    """(3,) float64 unit vector along ``axis``; ValueError for a zero axis."""
    a = torch.tensor([float(v) for v in axis], dtype=torch.float64)
    norm = torch.linalg.norm(a)
    if not norm > 0:
        raise ValueError(f"joint axis {tuple(axis)} has no direction")
    return a / norm


def z_alignment(axis: Sequence[float]) -> torch.Tensor:
    """A rotation (float64 (4, 4)) whose third column is the unit ``axis``: a rotation q about
    the axis is then ``A Rz(q) A^T``."""
    a = unit_axis(axis)
    A = torch.eye(4, dtype=torch.float64)
    if torch.equal(a, torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)):
        return A
    if torch.equal(a, torch.tensor([0.0, 0.0, -1.0], dtype=torch.float64)):
        A[1, 1] = A[2, 2] = -1.0
        return A
    helper = torch.tensor([1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0], dtype=torch.float64)
    x = helper - (helper @ a) * a
    x = x / torch.linalg.norm(x)
    y = torch.linalg.cross(a, x)
    A[:3, 0], A[:3, 1], A[:3, 2] = x, y, a
    return A


def zyx_euler_deg(R: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotation -> (..., 3) ZYX [roll, pitch, yaw] in degrees, as the study:
    roll = atan2(r32, r33), pitch = atan2(-r31, sqrt(r11^2 + r21^2)), yaw = atan2(r21, r11)."""
    roll = torch.atan2(R[..., 2, 1], R[..., 2, 2])
    pitch = torch.atan2(-R[..., 2, 0], torch.sqrt(R[..., 0, 0] ** 2 + R[..., 1, 0] ** 2))
    yaw = torch.atan2(R[..., 1, 0], R[..., 0, 0])
    return torch.rad2deg(torch.stack((roll, pitch, yaw), dim=-1))


def rotvec_to_matrix(r: torch.Tensor) -> torch.Tensor:
    """(..., 3) rotation vectors (axis * angle, rad) -> (..., 3, 3) rotations (Rodrigues; a
    second-order series below 1e-8 rad)."""
    theta = torch.linalg.vector_norm(r, dim=-1, keepdim=True)[..., None]  # (..., 1, 1)
    zero = torch.zeros_like(r[..., 0])
    x, y, z = r.unbind(-1)
    K = torch.stack((torch.stack((zero, -z, y), -1), torch.stack((z, zero, -x), -1),
                     torch.stack((-y, x, zero), -1)), -2)
    small = theta < 1e-8
    safe = torch.where(small, torch.ones_like(theta), theta)
    a = torch.where(small, 1 - theta**2 / 6, torch.sin(safe) / safe)
    b = torch.where(small, 0.5 - theta**2 / 24, (1 - torch.cos(safe)) / safe**2)
    eye = torch.eye(3, dtype=r.dtype).expand_as(K)
    return eye + a * K + b * (K @ K)


def matrix_to_rotvec(R: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotations -> (..., 3) rotation vectors, angle in [0, pi] (as UR reports)."""
    from pytorch_kinematics.transforms import matrix_to_quaternion

    q = matrix_to_quaternion(R)  # w-first
    q = torch.where(q[..., :1] < 0, -q, q)
    w, xyz = q[..., :1], q[..., 1:]
    s = torch.linalg.vector_norm(xyz, dim=-1, keepdim=True)
    angle = 2 * torch.atan2(s, w)
    small = s < 1e-12
    scale = torch.where(small, 2 / w, angle / torch.where(small, torch.ones_like(s), s))
    return xyz * scale


def pose_vector_to_matrix(v: torch.Tensor) -> torch.Tensor:
    """(..., 6) ``[x, y, z, rx, ry, rz]`` -> (..., 4, 4) homogeneous."""
    T = torch.zeros(*v.shape[:-1], 4, 4, dtype=v.dtype)
    T[..., :3, :3] = rotvec_to_matrix(v[..., 3:])
    T[..., :3, 3] = v[..., :3]
    T[..., 3, 3] = 1.0
    return T


def invert_pose(T: torch.Tensor) -> torch.Tensor:
    R, p = T[..., :3, :3], T[..., :3, 3:]
    out = torch.zeros_like(T)
    out[..., :3, :3] = R.transpose(-1, -2)
    out[..., :3, 3:] = -R.transpose(-1, -2) @ p
    out[..., 3, 3] = 1.0
    return out


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------
