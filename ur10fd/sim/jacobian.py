"""The pose Jacobian of a serial chain, analytic, in the base frame, in the diagnosers' units.

For ``T(q) = C_0 Rz(q_1) C_1 ... Rz(q_n) C_n`` (the robot's folded constants,
:attr:`ur10fd.sim.robot.Robot.folded_transforms`) joint i turns about the z axis ``z_i`` of the
frame ``F_i = C_0 Rz(q_1) ... C_{i-1} Rz(q_i)`` through its origin ``o_i`` (both in the base
frame), so, with ``p`` the tool position,

- position: ``dp/dq_i = z_i x (p - o_i)``, returned in mm per degree;
- rotation: ``R(q + d e_i) = exp([z_i d]x) R(q)`` to first order (a LEFT, base-frame rotation),
  so ``d rotvec(R(q + d e_i) R(q)^T) / d d = z_i``, returned in degrees per degree.

That is the derivative of the residual ``[p_meas - p(q) (mm), rotvec(R_meas R(q)^T) (deg)]`` the
baselines (:mod:`ur10fd.learn.baselines`) fit, with the sign flipped: ``r(q + d e_i) ~ r(q) - J_i d``.
Tested against central finite differences of :meth:`Robot.fk` (1e-7 relative).
"""

from __future__ import annotations

import math

import torch

#: metres per radian -> millimetres per degree
MM_PER_DEG_PER_M_PER_RAD = 1000.0 * math.pi / 180.0


def chain_frames(robot, q_rad: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The joint axes, joint origins and tool pose of ``q_rad`` (N, dof), float64, base frame:
    (z (N, dof, 3), o (N, dof, 3) metres, T (N, 4, 4) metres)."""
    robot.check_q(q_rad)
    q = q_rad.detach().to(torch.float64)
    C = robot.folded_transforms  # (dof + 1, 4, 4); their bottom rows are [0 0 0 1]
    n, dof = q.shape
    cos, sin = torch.cos(q), torch.sin(q)
    run = C[0, :3, :].expand(n, 3, 4)  # [R | p] of the frame so far
    z = torch.empty(n, dof, 3, dtype=torch.float64)
    o = torch.empty(n, dof, 3, dtype=torch.float64)
    for i in range(dof):
        run = rotate_z(run, cos[:, i], sin[:, i])
        z[:, i], o[:, i] = run[:, :, 2], run[:, :, 3]
        run = run @ C[i + 1]  # [R p] C = [R C_R, R C_p + p]
    T = torch.zeros(n, 4, 4, dtype=torch.float64)
    T[:, :3, :] = run
    T[:, 3, 3] = 1.0
    return z, o, T


def split_frames(robot, q_rad: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The chain split at every joint: ``T(q) = P_i S_i`` with ``P_i = C_0 Rz(q_1) ... C_{i-1}
    Rz(q_i)`` (N, dof, 3, 4) (its columns 2 and 3 are joint i's axis and origin, base frame) and
    ``S_i = C_i Rz(q_{i+1}) ... C_n`` (N, dof, 4, 4); float64, metres. An offset ``d`` on joint i
    alone then moves the tool to ``P_i Rz(d) S_i``: one product, not a chain (Gauss-Newton's
    evaluations in :mod:`ur10fd.learn.baselines`)."""
    robot.check_q(q_rad)
    q = q_rad.detach().to(torch.float64)
    C = robot.folded_transforms
    n, dof = q.shape
    cos, sin = torch.cos(q), torch.sin(q)
    P = torch.empty(n, dof, 3, 4, dtype=torch.float64)
    S = torch.empty(n, dof, 4, 4, dtype=torch.float64)
    run = C[0, :3, :].expand(n, 3, 4)
    for i in range(dof):
        run = rotate_z(run, cos[:, i], sin[:, i])
        P[:, i] = run
        run = run @ C[i + 1]
    S[:, dof - 1] = C[dof]
    for i in range(dof - 2, -1, -1):  # 0-based here: S[i] = C[i + 1] Rz(q[i + 1]) S[i + 1]
        S[:, i] = rotate_z(C[i + 1].expand(n, 4, 4), cos[:, i + 1], sin[:, i + 1]) @ S[:, i + 1]
    return P, S


def rotate_z(F: torch.Tensor, c: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
    """``F @ Rz`` for frames F (..., r, 4) and the angle's cosine and sine (...): only the first
    two columns mix."""
    c, s = c[..., None], s[..., None]
    c0, c1 = F[..., 0], F[..., 1]
    return torch.stack((c * c0 + s * c1, c * c1 - s * c0, F[..., 2], F[..., 3]), dim=-1)


def pose_jacobian(robot, q_rad: torch.Tensor, with_pose: bool = False):
    """(N, 6, dof) float64 base-frame Jacobian of the tool pose at ``q_rad`` (N, dof) radians:
    rows 0-2 ``dp/dq`` in mm/deg, rows 3-5 the base-frame rotation axis in deg/deg (see the
    module). ``with_pose``: also the (N, 4, 4) tool pose of the same product (metres)."""
    z, o, T = chain_frames(robot, q_rad)
    p = T[:, None, :3, 3]  # (N, 1, 3)
    lin = torch.linalg.cross(z, p - o, dim=-1) * MM_PER_DEG_PER_M_PER_RAD  # (N, dof, 3)
    J = torch.cat((lin, z), dim=-1).transpose(1, 2).contiguous()  # (N, 6, dof)
    return (J, T) if with_pose else J
