"""One-line input checks shared by every stage: each raises ``ValueError`` naming the argument,
the value and what is allowed."""

from __future__ import annotations

import math
import operator
from typing import Any, Optional


def positive(name: str, value: Any) -> float:
    v = finite(name, value)
    if v <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


def non_negative(name: str, value: Any) -> float:
    v = finite(name, value)
    if v < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def is_number(value: Any) -> bool:
    """A finite real number (an ``int`` or ``float``, never a ``bool``)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def names(value: Any, n: int, what: str, where: str, allow_empty: bool = False) -> list:
    """A list of ``n`` strings (or none, with ``allow_empty``): ``where: what ...`` in one line otherwise."""
    if not isinstance(value, (list, tuple)) or not all(isinstance(s, str) for s in value):
        raise ValueError(f"{where}: {what} must be a list of strings")
    if len(value) != n and not (allow_empty and len(value) == 0):
        raise ValueError(f"{where}: {what} has {len(value)} names but the model has {n}")
    return list(value)


def finite(name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def probabilities(name: str, value: Any, most: int) -> tuple[float, ...]:
    """A list of 1..``most`` finite numbers >= 0 summing to 1 (to 1e-6), one line naming ``name``."""
    from collections.abc import Sequence

    if (isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or not 1 <= len(value) <= most
            or any(isinstance(v, bool) for v in value)):
        raise ValueError(f"{name} must be a list of 1 to {most} probabilities [p0, p1, ...], got {value!r}")
    p = tuple(finite(name, v) for v in value)
    if min(p) < 0:
        raise ValueError(f"{name} must hold probabilities >= 0, got {list(value)!r}")
    if abs(sum(p) - 1.0) > 1e-6:
        raise ValueError(f"{name} must sum to 1, got {list(value)!r} (sum {sum(p):.9g})")
    return p


def one_line(exc: BaseException, with_type: bool = False, limit: int = 200) -> str:
    """An exception's text as one line (whitespace runs joined, cut to ``limit`` characters with
    "..."), for the tail of a refusal; its type's name when it has no text (``with_type``: always,
    as ``Type: text``)."""
    text = " ".join(str(exc).split())
    if len(text) > limit:
        text = text[:limit] + "..."
    name = type(exc).__name__
    if not text:
        return name
    return f"{name}: {text}" if with_type else text


def one_of(name: str, value: Any, allowed) -> Any:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(str, allowed))}; got {value!r}")
    return value


def integer(name: str, value: Any, low: int, high: int) -> int:
    """An integer (not a bool; anything with ``__index__``) in ``[low, high]``."""
    try:
        if isinstance(value, bool):
            raise TypeError
        v = operator.index(value)
    except TypeError:
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {value!r}") from None
    if not low <= v <= high:
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    return v


# --------------------------------------------------------------------------------------------
# Plausibility of a motion where it enters (``Diagnoser.diagnose``, the CSV log and bag readers):
# one rule each, the caller naming the place (a row, a file's line, a bag's message).
# --------------------------------------------------------------------------------------------
#: Without the arm's reach, a position farther than this from the robot base (m) is refused.
MAX_POSITION_M = 5.0
#: With the arm's reach, a position farther than ``REACH_MARGIN * reach`` is refused.
REACH_MARGIN = 1.5
#: A pose's rotation part may differ from an orthonormal matrix by this much (entries of R^T R - I).
ORTHONORMAL_TOL = 1e-3
#: A commanded joint may lie this far outside the arm's limits (rad): rounding at a limit.
JOINT_LIMIT_TOL_RAD = 1e-6
#: Without the arm's limits, a commanded joint beyond +-this (rad) is refused: every revolute joint
#: of ur10fd's arms with limits stays within one turn each way (UR: +-2 pi).
MAX_JOINT_RAD = 2 * math.pi
#: The measured positions are inconsistent with the commanded joints when the median distance
#: between them and the FK of the commanded joints exceeds this fraction of the arm's reach (a
#: fault of a few degrees moves the tool by centimetres; joints in degrees, a pose in another frame
#: by about the reach).
CONSISTENCY_FRACTION = 0.5
#: The consistency check looks at this many samples of a motion (evenly spread): it is cheap.
CONSISTENCY_SAMPLES = 256


def position_limit(reach_m: Any = None) -> tuple[float, str]:
    """(the farthest allowed distance from the robot base in m, its description) of a motion's
    positions: :data:`REACH_MARGIN` x the arm's reach, or :data:`MAX_POSITION_M` without one."""
    if reach_m is None:
        return MAX_POSITION_M, f"{MAX_POSITION_M:g} m"
    return REACH_MARGIN * float(reach_m), f"{REACH_MARGIN:g} x the arm's reach of {float(reach_m):.4g} m"


def far_positions(pose, reach_m: Any = None):
    """(distances from the base (N,), indices of the positions beyond :func:`position_limit` (NaN
    included), the limit, its description) of poses (N, 4, 4)."""
    import torch

    limit, what = position_limit(reach_m)
    r = torch.linalg.vector_norm(pose[:, :3, 3], dim=-1)
    return r, torch.nonzero(~(r <= limit)).flatten(), limit, what


def reach_bound_m(robot) -> float:
    """An upper bound of the distance from the base to the tip of ``robot`` in any configuration:
    the sum of the lengths of its fixed translations (rotations keep lengths)."""
    import torch

    return float(torch.linalg.vector_norm(robot.folded_transforms[:, :3, 3], dim=-1).sum())


def check_rigid(pose, name: str = "pose", offset: int = 0) -> None:
    """(N, 4, 4) finite homogeneous rigid transforms: bottom row [0 0 0 1], the rotation part
    orthonormal to :data:`ORTHONORMAL_TOL` with det +1 (a rotation, not a reflection); one
    ``ValueError`` line naming the first bad row (``offset``: the index of ``pose[0]``)."""
    import torch

    if pose.shape[0] == 0:
        return
    bottom = pose[:, 3, :] - torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=pose.dtype)
    off = bottom.abs().amax(1) > 1e-6
    if bool(off.any()):
        k = int(off.nonzero()[0])
        raise ValueError(f"{name}[{k + offset}] is not a homogeneous transform: its bottom row is {pose[k, 3].tolist()}, "
                         "must be [0, 0, 0, 1] (poses are (N, 4, 4) matrices [R p; 0 1], p in metres)")
    R = pose[:, :3, :3]
    err = (R.transpose(1, 2) @ R - torch.eye(3, dtype=pose.dtype)).abs().amax((1, 2))
    bad = err > ORTHONORMAL_TOL
    if bool(bad.any()):
        k = int(bad.nonzero()[0])
        raise ValueError(f"{name}[{k + offset}] is not a rigid transform: its rotation part is not orthonormal "
                         f"(max |R^T R - I| = {float(err[k]):.3g} > {ORTHONORMAL_TOL})")
    det = torch.linalg.det(R)
    refl = det <= 0
    if bool(refl.any()):
        k = int(refl.nonzero()[0])
        raise ValueError(f"{name}[{k + offset}] has a reflection, not a rotation, in its upper-left 3x3 "
                         f"(det = {float(det[k]):.3g}; a rigid transform's rotation has det +1)")


def joint_limits(robot=None, dof: Optional[int] = None):
    """(lower (dof,), upper (dof,)) float64 rad the commanded joints must lie within: the arm's
    (``robot.lower_rad`` / ``upper_rad``; a continuous joint: unbounded), or without an arm
    +-:data:`MAX_JOINT_RAD` for each of ``dof`` joints."""
    import torch

    if robot is not None:
        return robot.lower_rad.to(torch.float64), robot.upper_rad.to(torch.float64)
    return (torch.full((dof,), -MAX_JOINT_RAD, dtype=torch.float64),
            torch.full((dof,), MAX_JOINT_RAD, dtype=torch.float64))


def outside_limits(q, lower, upper) -> Optional[tuple[int, int]]:
    """(row, joint) of the first commanded joint of ``q`` (N, dof) outside ``[lower, upper]``
    (within :data:`JOINT_LIMIT_TOL_RAD`), or None."""
    import torch

    lo, hi = lower.to(q.dtype) - JOINT_LIMIT_TOL_RAD, upper.to(q.dtype) + JOINT_LIMIT_TOL_RAD
    bad = ~((q >= lo) & (q <= hi))
    if not bool(bad.any()):
        return None
    k = int(bad.any(1).nonzero()[0])
    return k, int(bad[k].nonzero()[0])


def limits_message(q, k: int, j: int, lower, upper, robot=None) -> str:
    """The tail of a refusal of joint ``j`` of row ``k``: its value, what is allowed, a hint."""
    v = float(q[k, j])
    name = f"joint {j + 1} ({robot.joint_names[j]})" if robot is not None else f"joint {j + 1}"
    whose = f"of robot {robot.name!r}" if robot is not None else "(no arm given: one turn each way)"
    big = float(q.abs().max())
    hint = ("looks like degrees: joint angles must be in rad" if 2 * math.pi < big <= 361.0 else
            "joint angles must be in rad within the arm's limits")
    return (f"{v:.6g} rad is outside {name}'s limits [{float(lower[j]):.6g}, {float(upper[j]):.6g}] rad {whose}: "
            f"{hint}")


def check_joints(q, robot=None, name: str = "q_cmd_rad", offset: int = 0) -> None:
    """Every commanded joint of ``q`` (N, dof) within the arm's limits (:func:`joint_limits`); one
    ``ValueError`` line naming the first that is not (``offset``: the index of ``q[0]``)."""
    lower, upper = joint_limits(robot, q.shape[1])
    hit = outside_limits(q, lower, upper)
    if hit is not None:
        k, j = hit
        raise ValueError(f"{name}[{k + offset}, {j}] = {limits_message(q, k, j, lower, upper, robot)}")


def inconsistency(q, pose, robot) -> Optional[tuple[float, float, int]]:
    """(median distance m, its limit m, the sample with the largest one) when the measured
    positions of ``pose`` (N, 4, 4) are far from the FK of the commanded joints ``q`` (N, dof)
    (:data:`CONSISTENCY_FRACTION` of the arm's reach, on :data:`CONSISTENCY_SAMPLES` evenly spread
    samples), else None."""
    import torch

    n = q.shape[0]
    if n == 0:
        return None
    idx = torch.linspace(0, n - 1, min(n, CONSISTENCY_SAMPLES), dtype=torch.float64).round().long().unique()
    nominal = robot.fk(q[idx].to(torch.float64))
    d = torch.linalg.vector_norm(nominal[:, :3, 3] - pose[idx, :3, 3].to(torch.float64), dim=-1)
    limit = CONSISTENCY_FRACTION * reach_bound_m(robot)
    med = float(d.median())
    if not med <= limit:
        return med, limit, int(idx[int(d.argmax())])
    return None


def consistency_message(med: float, limit: float, robot) -> str:
    return (f"the measured positions are a median {med:.3g} m from the FK of the commanded joints on robot "
            f"{robot.name!r}, over {limit:.3g} m ({CONSISTENCY_FRACTION:g} x its reach): the joints are not in rad, "
            "or the poses are not the tool0 pose in the robot's base frame")


def memory_budget_bytes() -> float:
    """The memory a call may use without a configured budget: half the machine's (8 GB where the
    machine does not say)."""
    import os

    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2
    except (ValueError, OSError, AttributeError):
        return 8 * 2 ** 30


def check_memory(n: int, bytes_per_sample: float, what: str, budget: Optional[float] = None) -> None:
    """Refuse, before allocating, ``n`` samples of ``bytes_per_sample`` over the memory budget
    (default :func:`memory_budget_bytes`), in one line naming ``what``."""
    budget = memory_budget_bytes() if budget is None else float(budget)
    need = float(n) * float(bytes_per_sample)
    if need > budget:
        raise ValueError(f"{what}: {n} samples need about {need / 2 ** 30:.3g} GB, over the memory budget of "
                         f"{budget / 2 ** 30:.3g} GB (half the machine's memory): split the motion")
