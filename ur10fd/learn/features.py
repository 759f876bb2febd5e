"""Feature stage: end-effector poses (N, 4, 4) metres -> feature vectors (N, F).

A feature kind is a registered :class:`FeatureKind`: its column names and a function
``fn(pose, nominal, q_cmd)`` of the measured pose, the nominal pose of the commanded joints (FK of
``q_cmd``; kinds with ``needs_nominal``) and the commanded joints themselves. The names of a kind
may depend on the arm's number of joints: :meth:`FeatureKind.feature_names` / :meth:`FeatureKind.dim_for`
take the dof (``names`` / ``dim`` serve the fixed-size pose kinds only).

- ``pose_rpy``: the study's ``[x, y, z] mm + ZYX [roll, pitch, yaw] deg`` of the measured pose (6);
- ``pose_quat``: position mm + unit quaternion (w >= 0) (7);
- ``pose_rotvec``: position mm + rotation vector in deg (UR's pose vector, angle in [0, 180]) (6);
- ``residual``: the measured pose against the nominal one, in the base frame, ``p_meas - p_nom``
  in mm and the rotation vector of ``R_meas R_nom^T`` in deg, then ``sin(q_cmd)`` and
  ``cos(q_cmd)`` (3 + 3 + 2 dof: 18 on the UR10);
- ``residual_6d``: the same with ``R_meas R_nom^T`` in the 6D representation (its first two
  columns) instead of the rotation vector (3 + 6 + 2 dof).

Rotation vectors come from the skew part of the rotation (:func:`rotvec`), so a residual rotation
of 1e-4 deg keeps its digits in float32 and float64 (an ``acos`` of the trace loses them all).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Union

import torch

from ur10fd.registry import Registry
from ur10fd.sim.jacobian import pose_jacobian
from ur10fd.sim.rotations import zyx_euler_deg

FEATURES: Registry = Registry("feature kind")

#: A kind's column names: fixed, or a function of the arm's dof.
Columns = Union[tuple[str, ...], Callable[[int], tuple[str, ...]]]


def _check_dof(dof) -> int:
    if isinstance(dof, bool) or not isinstance(dof, int) or dof < 1:
        raise ValueError(f"dof must be an integer >= 1, got {dof!r}"[:200])
    return dof


@dataclass(frozen=True)
class FeatureKind:
    """A registered feature kind. ``columns``: the names (a tuple), or a function of the dof for
    kinds with per-joint columns. ``needs_nominal``: ``fn`` needs the nominal pose (FK of the
    commanded joints); ``needs_q_cmd``: it needs the commanded joints."""

    name: str
    columns: Columns
    fn: Callable[[torch.Tensor, Optional[torch.Tensor], Optional[torch.Tensor]], torch.Tensor]
    needs_nominal: bool = False
    needs_q_cmd: bool = False
    needs_robot: bool = False

    @property
    def per_dof(self) -> bool:
        """Whether the names (and their number) depend on the arm's dof."""
        return callable(self.columns)

    def feature_names(self, dof: int) -> tuple[str, ...]:
        """The column names for an arm of ``dof`` joints."""
        dof = _check_dof(dof)
        return tuple(self.columns(dof)) if self.per_dof else tuple(self.columns)

    def dim_for(self, dof: int) -> int:
        """The number of features for an arm of ``dof`` joints."""
        return len(self.feature_names(dof))

    @property
    def names(self) -> tuple[str, ...]:
        """The names of a fixed-size kind (a per-joint kind: use :meth:`feature_names`)."""
        if self.per_dof:
            raise ValueError(f"feature kind {self.name!r} has columns per joint: use feature_names(dof) / dim_for(dof)")
        return tuple(self.columns)

    @property
    def dim(self) -> int:
        return len(self.names)

    def __call__(self, pose: torch.Tensor, nominal: Optional[torch.Tensor] = None,
                 q_cmd: Optional[torch.Tensor] = None, robot=None) -> torch.Tensor:
        """pose (..., 4, 4) [, nominal (..., 4, 4), q_cmd (..., dof)] -> (..., F) in pose's dtype;
        ``robot``: the arm, for the kinds that need its Jacobian (``needs_robot``)."""
        if pose.ndim < 3 or pose.shape[-2:] != (4, 4):
            raise ValueError(f"pose must have shape (..., 4, 4), got {tuple(pose.shape)}")
        if self.needs_nominal:
            if nominal is None:
                raise ValueError(f"feature kind {self.name!r} needs the nominal pose of the commanded joints")
            if nominal.shape != pose.shape:
                raise ValueError(f"nominal pose has shape {tuple(nominal.shape)} but pose {tuple(pose.shape)}")
        if self.needs_q_cmd:
            if q_cmd is None:
                raise ValueError(f"feature kind {self.name!r} needs the commanded joints q_cmd")
            if q_cmd.ndim != pose.ndim - 1 or q_cmd.shape[:-1] != pose.shape[:-2]:
                raise ValueError(f"q_cmd has shape {tuple(q_cmd.shape)}; pose {tuple(pose.shape)} needs "
                                 f"{tuple(pose.shape[:-2])} + (dof,)")
        if self.needs_robot:
            if robot is None:
                raise ValueError(f"feature kind {self.name!r} needs the robot (its pose Jacobian)")
            if q_cmd.shape[-1] != robot.dof:
                raise ValueError(f"q_cmd has {q_cmd.shape[-1]} joints but robot {robot.name!r} {robot.dof}")
            return self.fn(pose, nominal, q_cmd, robot)
        return self.fn(pose, nominal, q_cmd)

    def compute(self, q_cmd_rad: torch.Tensor, pose: torch.Tensor, robot=None) -> torch.Tensor:
        """Features of the plant's output: q_cmd_rad (N, dof), pose (N, 4, 4) -> (N, F) in pose's
        dtype; the nominal pose (FK of the commanded joints, by ``robot``) only where needed."""
        if self.needs_nominal and robot is None:
            raise ValueError(f"feature kind {self.name!r} needs the robot for the nominal pose of the commanded joints")
        q = q_cmd_rad.to(pose.dtype) if self.needs_nominal or self.needs_q_cmd else None
        nominal = robot.fk(q) if self.needs_nominal else None
        return self(pose, nominal, q, robot)


def register_feature(name: str, columns: Columns, needs_nominal: bool = False, needs_q_cmd: bool = False,
                     needs_robot: bool = False):
    def deco(fn):
        FEATURES.register(name)(FeatureKind(name, columns, fn, needs_nominal, needs_q_cmd, needs_robot))
        return fn

    return deco


def get_features(name: str) -> FeatureKind:
    return FEATURES.get(name)


# --------------------------------------------------------------------------------------------
# Rotation vectors accurate for tiny angles, and the 6D representation
# --------------------------------------------------------------------------------------------
def rotvec(R: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotations -> (..., 3) rotation vectors (axis * angle, rad, angle in [0, pi]).

    From the skew part ``v = vee(R - R^T) / 2 = sin(theta) n`` and ``c = (tr R - 1) / 2 =
    cos(theta)``: ``theta = atan2(|v|, c)``, ``r = v theta / |v|``, which keeps the relative
    precision of ``v`` for any small angle (an ``acos(c)`` loses it: c is 1 to within float
    precision below ~0.03 deg in float32). For theta > 90 deg (where ``theta / sin(theta)``
    amplifies the error of ``v``) the axis comes from the symmetric part
    ``(R + R^T) / 2 - c I = (1 - c) n n^T`` instead, its sign from ``v``."""
    v = 0.5 * torch.stack((R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]), -1)
    s = torch.linalg.vector_norm(v, dim=-1)
    c = 0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0)
    theta = torch.atan2(s, c)
    pos = s > 0
    ratio = torch.where(pos, theta / torch.where(pos, s, torch.ones_like(s)), torch.ones_like(s))
    r = v * ratio[..., None]
    wide = c < 0
    if bool(wide.any()):
        B = 0.5 * (R + R.transpose(-1, -2)) - c[..., None, None] * torch.eye(3, dtype=R.dtype)
        diag = torch.diagonal(B, dim1=-2, dim2=-1)
        k = diag.argmax(-1, keepdim=True)  # (..., 1): the best-conditioned column of n n^T
        col = torch.gather(B, -1, k[..., None].expand(*B.shape[:-1], 1))[..., 0]  # (..., 3) = (1 - c) n_k n
        n = col / torch.sqrt(torch.gather(diag, -1, k)[..., 0].clamp_min(torch.finfo(R.dtype).tiny)
                             * (1.0 - c)).unsqueeze(-1)
        n = torch.where(((n * v).sum(-1) < 0)[..., None], -n, n)
        r = torch.where(wide[..., None], n * theta[..., None], r)
    return r


def rotvec_deg(R: torch.Tensor) -> torch.Tensor:
    """:func:`rotvec` in degrees."""
    return rotvec(R) * (180.0 / math.pi)


def rotation_6d(R: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 6): the first two columns of R minus the identity's, times 180 / pi.
    For a small rotation ``R = I + [theta]_x + O(theta^2)`` this is ``(0, tz, -ty, -tz, 0, tx)``
    in degrees, so the values compare with the rotation vector's in deg; for any rotation the
    map is continuous (no wrap at 180 deg, unlike a rotation vector)."""
    eye = torch.eye(3, dtype=R.dtype)
    return torch.cat((R[..., :, 0] - eye[:, 0], R[..., :, 1] - eye[:, 1]), -1) * (180.0 / math.pi)


def relative_rotation(pose: torch.Tensor, nominal: torch.Tensor) -> torch.Tensor:
    """``R_meas R_nom^T`` (..., 3, 3): the measured orientation relative to the nominal one, in
    the base frame."""
    return pose[..., :3, :3] @ nominal[..., :3, :3].transpose(-1, -2)


def pose_residual(pose: torch.Tensor, model: torch.Tensor) -> torch.Tensor:
    """(..., 6) the measured pose against a model pose, in the base frame: ``p_meas - p`` mm and
    the rotation vector of ``R_meas R^T`` deg (the residual kinds' first 6 values, and what the
    ``ls`` / ``bayes`` baselines fit)."""
    dp = (pose[..., :3, 3] - model[..., :3, 3]) * 1000.0
    return torch.cat((dp, rotvec_deg(relative_rotation(pose, model))), dim=-1)


# --------------------------------------------------------------------------------------------
# The kinds
# --------------------------------------------------------------------------------------------
@register_feature("pose_rpy", ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"))
def pose_rpy(pose: torch.Tensor, nominal: Optional[torch.Tensor] = None,
             q_cmd: Optional[torch.Tensor] = None) -> torch.Tensor:
    """The study's features: position in mm and ZYX Euler angles in degrees; (..., 6)."""
    return torch.cat((pose[..., :3, 3] * 1000.0, zyx_euler_deg(pose[..., :3, :3])), dim=-1)


@register_feature("pose_quat", ("x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz"))
def pose_quat(pose: torch.Tensor, nominal: Optional[torch.Tensor] = None,
              q_cmd: Optional[torch.Tensor] = None) -> torch.Tensor:
    """Position in mm and the unit quaternion (w first, w >= 0): no Euler singularity; (..., 7)."""
    from pytorch_kinematics.transforms import matrix_to_quaternion

    q = matrix_to_quaternion(pose[..., :3, :3])
    q = torch.where(q[..., :1] < 0, -q, q)  # one of the two equivalent signs
    return torch.cat((pose[..., :3, 3] * 1000.0, q), dim=-1)


@register_feature("pose_rotvec", ("x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg"))
def pose_rotvec(pose: torch.Tensor, nominal: Optional[torch.Tensor] = None,
                q_cmd: Optional[torch.Tensor] = None) -> torch.Tensor:
    """Position in mm and the rotation vector in degrees (UR's pose vector; angle in [0, 180],
    so it flips sign across 180 deg); (..., 6)."""
    return torch.cat((pose[..., :3, 3] * 1000.0, rotvec_deg(pose[..., :3, :3])), dim=-1)


def _joint_columns(dof: int) -> tuple[str, ...]:
    return tuple(f"sin_q{j}" for j in range(1, dof + 1)) + tuple(f"cos_q{j}" for j in range(1, dof + 1))


RESIDUAL_POSITION = ("dx_mm", "dy_mm", "dz_mm")
RESIDUAL_ROTVEC = ("rx_deg", "ry_deg", "rz_deg")
#: (R_meas R_nom^T - I)'s first two columns, x 180 / pi (:func:`rotation_6d`).
RESIDUAL_6D = ("c1x_deg", "c1y_deg", "c1z_deg", "c2x_deg", "c2y_deg", "c2z_deg")


def residual_names(dof: int) -> tuple[str, ...]:
    """``residual``'s columns: dx_mm, dy_mm, dz_mm, rx_deg, ry_deg, rz_deg, sin_q1.., cos_q1.."""
    return RESIDUAL_POSITION + RESIDUAL_ROTVEC + _joint_columns(dof)


def residual_6d_names(dof: int) -> tuple[str, ...]:
    return RESIDUAL_POSITION + RESIDUAL_6D + _joint_columns(dof)


@register_feature("residual", residual_names, needs_nominal=True, needs_q_cmd=True)
def residual(pose: torch.Tensor, nominal: torch.Tensor, q_cmd: torch.Tensor) -> torch.Tensor:
    """The measured pose against the nominal pose of the commanded joints, in the base frame:
    ``p_meas - p_nom`` mm (3), the rotation vector of ``R_meas R_nom^T`` deg (3), then
    ``sin(q_cmd)``, ``cos(q_cmd)`` (dof each); (..., 6 + 2 dof)."""
    return torch.cat((pose_residual(pose, nominal), torch.sin(q_cmd), torch.cos(q_cmd)), dim=-1)


@register_feature("residual_6d", residual_6d_names, needs_nominal=True, needs_q_cmd=True)
def residual_6d(pose: torch.Tensor, nominal: torch.Tensor, q_cmd: torch.Tensor) -> torch.Tensor:
    """``residual`` with ``R_meas R_nom^T`` as :func:`rotation_6d` (6 values, deg-comparable)
    instead of its rotation vector; (..., 9 + 2 dof)."""
    dp = (pose[..., :3, 3] - nominal[..., :3, 3]) * 1000.0
    return torch.cat((dp, rotation_6d(relative_rotation(pose, nominal)), torch.sin(q_cmd), torch.cos(q_cmd)), dim=-1)


#: Floors of the magnitudes in ``residual_polar``: below the float32 kinematics' error (about 1e-3 mm).
POLAR_FLOOR_MM, POLAR_FLOOR_DEG = 1e-3, 1e-4
RESIDUAL_POLAR = ("log_dp_mm", "ux_p", "uy_p", "uz_p", "log_dr_deg", "ux_r", "uy_r", "uz_r",
                  "tx_p", "ty_p", "tz_p", "tx_r", "ty_r", "tz_r")


def residual_polar_names(dof: int) -> tuple[str, ...]:
    return RESIDUAL_POLAR + _joint_columns(dof)


@register_feature("residual_polar", residual_polar_names, needs_nominal=True, needs_q_cmd=True)
def residual_polar(pose: torch.Tensor, nominal: torch.Tensor, q_cmd: torch.Tensor) -> torch.Tensor:
    """``residual`` in polar form, so that a fault's size and its lever arm are sums, not ratios:
    ``log(|dp| + 1e-3)`` (mm) and the unit direction ``u_p = dp / (|dp| + 1e-3)``, the same of
    the rotation vector (deg, floor 1e-4), both directions again in the nominal tool frame
    (``R_nom^T u``: a wrist joint's axis is fixed there), then ``sin(q_cmd)``, ``cos(q_cmd)``;
    (..., 14 + 2 dof). A fault on joint j moves the tool by ``J_j delta``: its direction names the
    joint's axis and lever, its log-magnitudes ``log|delta| + log|J_j|`` separate a joint whose
    axis is parallel to another's (the UR10's wrist 2 and base) by the difference of their lever
    arms."""
    r = pose_residual(pose, nominal)
    dp, dr = r[..., :3], r[..., 3:]
    np_, nr = dp.norm(dim=-1, keepdim=True), dr.norm(dim=-1, keepdim=True)
    up, ur = dp / (np_ + POLAR_FLOOR_MM), dr / (nr + POLAR_FLOOR_DEG)
    Rt = nominal[..., :3, :3].transpose(-1, -2)
    tp, tr = (Rt @ up[..., None])[..., 0], (Rt @ ur[..., None])[..., 0]
    return torch.cat((torch.log(np_ + POLAR_FLOOR_MM), up, torch.log(nr + POLAR_FLOOR_DEG), ur, tp, tr,
                      torch.sin(q_cmd), torch.cos(q_cmd)), dim=-1)


# --------------------------------------------------------------------------------------------
# Model-based evidence: the residual projected on the arm's pose Jacobian
# --------------------------------------------------------------------------------------------
#: The weights of the Jacobian kinds: ``W = diag(1 / EVIDENCE_MM^2 x3, 1 / EVIDENCE_DEG^2 x3)``,
#: a pose noise of 1 mm and 0.1 deg (the 10 mm per deg ratio of the noise the sequence models are
#: trained and judged on, 0.5 mm / 0.05 deg), so the statistics are those of that noise up to scale.
EVIDENCE_MM, EVIDENCE_DEG = 1.0, 0.1
#: The Gaussian prior (deg) that keeps ``joint_ls``'s all-joint fit defined at a singular pose.
JOINT_LS_PRIOR_DEG = 100.0
#: Gauss-Newton steps of ``joint_ls`` (at 1 deg the linear fit is off by a few hundredths of a degree).
JOINT_LS_ITERS = 2


def _weights(dtype) -> torch.Tensor:
    return torch.tensor([EVIDENCE_MM ** -2] * 3 + [EVIDENCE_DEG ** -2] * 3, dtype=dtype)


def _jacobian(robot, q: torch.Tensor, with_pose: bool = False):
    """pose_jacobian over any leading shape: q (..., dof) -> (..., 6, dof) float64 [, (..., 4, 4)]."""
    lead = q.shape[:-1]
    out = pose_jacobian(robot, q.reshape(-1, q.shape[-1]), with_pose=with_pose)
    if with_pose:
        return out[0].reshape(*lead, 6, -1), out[1].reshape(*lead, 4, 4)
    return out.reshape(*lead, 6, -1)


def evidence_names(dof: int) -> tuple[str, ...]:
    return (RESIDUAL_POSITION + RESIDUAL_ROTVEC + tuple(f"s_q{j}" for j in range(1, dof + 1))
            + tuple(f"n_q{j}" for j in range(1, dof + 1)) + _joint_columns(dof))


@register_feature("evidence", evidence_names, needs_nominal=True, needs_q_cmd=True, needs_robot=True)
def evidence(pose: torch.Tensor, nominal: torch.Tensor, q_cmd: torch.Tensor, robot) -> torch.Tensor:
    """``residual``'s 6 values ``r``, then per joint the matched-filter statistics of a fault on
    that joint alone: ``s_j = J_j^T W r`` (1/deg) and ``n_j = J_j^T W J_j`` (1/deg^2), ``J`` the
    pose Jacobian of the commanded joints (mm/deg, deg/deg) and ``W`` :data:`EVIDENCE_MM` /
    :data:`EVIDENCE_DEG`'s weights; then ``sin(q_cmd)``, ``cos(q_cmd)``; (..., 6 + 4 dof).

    Under Gaussian pose noise of that shape, the log-likelihood ratio of "joint j is off by d"
    against "no fault" is ``d s_j - d^2 n_j / 2`` to first order, and over a window the sums of
    ``s_j`` and ``n_j``: they are the sufficient statistics of the single-fault question, so a
    sequence model need only add them up and compare, not learn the arm's Jacobian."""
    r = pose_residual(pose, nominal)
    J = _jacobian(robot, q_cmd).to(pose.dtype)
    WJ = J * _weights(pose.dtype)[:, None]
    s = (WJ * r[..., :, None]).sum(-2)
    n = (WJ * J).sum(-2)
    return torch.cat((r, s, n, torch.sin(q_cmd), torch.cos(q_cmd)), dim=-1)


def joint_ls_names(dof: int) -> tuple[str, ...]:
    return RESIDUAL_POSITION + RESIDUAL_ROTVEC + tuple(f"d_q{j}_deg" for j in range(1, dof + 1)) + _joint_columns(dof)


@register_feature("joint_ls", joint_ls_names, needs_nominal=True, needs_q_cmd=True, needs_robot=True)
def joint_ls(pose: torch.Tensor, nominal: torch.Tensor, q_cmd: torch.Tensor, robot) -> torch.Tensor:
    """``residual``'s 6 values ``r``, then every joint's offset (deg) fitted together from this one
    pose: ``d = argmin |W^1/2 r(q_cmd + d)|^2 + |d|^2 / prior^2`` (:data:`JOINT_LS_PRIOR_DEG`;
    the weights of :func:`evidence`), linear at ``q_cmd`` and then :data:`JOINT_LS_ITERS`
    Gauss-Newton steps with the true kinematics, float64 (the ``ls`` baseline with
    ``joints=all``, window 1); then ``sin(q_cmd)``, ``cos(q_cmd)``; (..., 6 + 3 dof). ``d`` is
    true minus commanded; where the pose does not pin every joint down (a singular configuration,
    an arm of more than 6 joints) the prior pulls the unobserved part to zero."""
    r = pose_residual(pose, nominal)
    q = q_cmd.to(torch.float64)
    T_meas = pose.to(torch.float64)
    w = _weights(torch.float64)
    dof = q.shape[-1]
    P = torch.eye(dof, dtype=torch.float64) / JOINT_LS_PRIOR_DEG ** 2
    d = torch.zeros_like(q)
    for _ in range(1 + JOINT_LS_ITERS):
        J, T = _jacobian(robot, q + torch.deg2rad(d), with_pose=True)
        WJ = J * w[:, None]
        A = WJ.transpose(-1, -2) @ J
        b = (WJ * pose_residual(T_meas, T)[..., :, None]).sum(-2)
        d = d + torch.linalg.solve(A + P, (b - d @ P)[..., None])[..., 0]
    return torch.cat((r, d.to(pose.dtype), torch.sin(q_cmd), torch.cos(q_cmd)), dim=-1)
