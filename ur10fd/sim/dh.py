"""Published standard-DH tables of the shipped arms, their closed-form FK and their URDFs.

``DH_TABLES`` is the single source of the shipped URDFs (``urdf/<name>.urdf``, written by
``scripts/make_ur10_urdf.py``) and of the closed-form reference the tests check them against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import torch

#: Joint names of the UR arms (ROS-Industrial's); other arms use ``joint1 .. jointN``.
UR_JOINT_NAMES = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                  "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


@dataclass(frozen=True)
class DHTable:
    """Standard DH parameters, ``T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, and the arm's
    joint data for its URDF: names, position limits (rad; ``None``: a continuous joint),
    velocity limits (rad/s) and efforts (N m), one entry per joint."""

    a_m: tuple[float, ...]
    alpha_rad: tuple[float, ...]
    d_m: tuple[float, ...]
    joint_names: tuple[str, ...] = ()
    limits_rad: tuple[Optional[tuple[float, float]], ...] = ()
    velocity_rad_s: tuple[float, ...] = ()
    effort_nm: tuple[float, ...] = ()

    @property
    def dof(self) -> int:
        return len(self.a_m)


_UR_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
_TWO_PI = ((-2 * math.pi, 2 * math.pi),) * 6

#: The study's UR10 (Table I). Velocities 120 deg/s (base, shoulder) and 180 deg/s (others), as
#: the data sheet's 4-decimal roundings (2.0944, 3.1416) that urdf/ur10.urdf has always carried.
UR10_DH = DHTable(
    a_m=(0.0, -0.6120, -0.5723, 0.0, 0.0, 0.0),
    alpha_rad=_UR_ALPHA,
    d_m=(0.1273, 0.0, 0.0, 0.1639, 0.1157, 0.0922),
    joint_names=UR_JOINT_NAMES,
    limits_rad=_TWO_PI,
    velocity_rad_s=(2.0944, 2.0944, 3.1416, 3.1416, 3.1416, 3.1416),
    effort_nm=(330.0, 330.0, 150.0, 56.0, 56.0, 56.0),
)

#: UR5 (Universal Robots' published DH table): +-360 deg and 180 deg/s on every joint.
UR5_DH = DHTable(
    a_m=(0.0, -0.425, -0.39225, 0.0, 0.0, 0.0),
    alpha_rad=_UR_ALPHA,
    d_m=(0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823),
    joint_names=UR_JOINT_NAMES,
    limits_rad=_TWO_PI,
    velocity_rad_s=(math.radians(180),) * 6,
    effort_nm=(150.0, 150.0, 150.0, 28.0, 28.0, 28.0),
)

#: UR3 (published DH table): +-360 deg, the last joint endless; 180 deg/s base, shoulder,
#: elbow, 360 deg/s wrists.
UR3_DH = DHTable(
    a_m=(0.0, -0.24365, -0.21325, 0.0, 0.0, 0.0),
    alpha_rad=_UR_ALPHA,
    d_m=(0.1519, 0.0, 0.0, 0.11235, 0.08535, 0.0819),
    joint_names=UR_JOINT_NAMES,
    limits_rad=_TWO_PI[:5] + (None,),
    velocity_rad_s=(math.radians(180),) * 3 + (math.radians(360),) * 3,
    effort_nm=(56.0, 56.0, 28.0, 12.0, 12.0, 12.0),
)

#: KUKA LBR iiwa 14 R820 (published standard DH table and data sheet limits).
IIWA14_DH = DHTable(
    a_m=(0.0,) * 7,
    alpha_rad=(-math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, 0.0),
    d_m=(0.36, 0.0, 0.42, 0.0, 0.4, 0.0, 0.126),
    joint_names=tuple(f"joint{i}" for i in range(1, 8)),
    limits_rad=tuple((-math.radians(v), math.radians(v)) for v in (170, 120, 170, 120, 170, 120, 175)),
    velocity_rad_s=tuple(math.radians(v) for v in (85, 85, 100, 75, 130, 135, 135)),
    effort_nm=(320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0),
)

#: Shipped robot name -> its DH table; ``urdf/<name>.urdf`` is generated from it.
DH_TABLES = {"ur10": UR10_DH, "ur5": UR5_DH, "ur3": UR3_DH, "iiwa14": IIWA14_DH}


def dh_fk(q_rad: torch.Tensor, dh: DHTable = UR10_DH) -> torch.Tensor:
    """Closed-form DH product ``prod_i Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``.

    q_rad: (N, dof) radians. Returns (N, 4, 4), metres, in q's dtype. The reference the URDF is
    checked against; not the fast path.
    """
    n = q_rad.shape[0]
    T = torch.eye(4, dtype=q_rad.dtype).expand(n, 4, 4).clone()
    for i in range(dh.dof):
        c, s = torch.cos(q_rad[:, i]), torch.sin(q_rad[:, i])
        ca, sa = math.cos(dh.alpha_rad[i]), math.sin(dh.alpha_rad[i])
        A = torch.zeros(n, 4, 4, dtype=q_rad.dtype)
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = c, -s * ca, s * sa, dh.a_m[i] * c
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = s, c * ca, -c * sa, dh.a_m[i] * s
        A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, dh.d_m[i]
        A[:, 3, 3] = 1.0
        T = T @ A
    return T


def dh_to_urdf(
    dh: DHTable,
    robot_name: str = "ur10",
    limits_rad: Optional[Sequence[Optional[tuple[float, float]]]] = None,
    velocity_rad_s: Optional[Sequence[float]] = None,
    effort_nm: Optional[Sequence[float]] = None,
) -> str:
    """A URDF whose FK equals the DH product exactly: joint i rotates about its own z; the fixed
    part ``Tz(d) Tx(a) Rx(alpha)`` of row i is the origin of joint i+1 (translation (a, 0, d),
    rpy (alpha, 0, 0)); the last row's fixed part is the fixed joint to ``tool0``. No meshes.
    Limits, velocities and efforts default to the table's; a ``None`` limit is a continuous
    joint. The header names ``ur10fd.sim.kinematics.<ROBOT_NAME>_DH`` as the source."""
    limits_rad = dh.limits_rad if limits_rad is None else limits_rad
    velocity_rad_s = dh.velocity_rad_s if velocity_rad_s is None else velocity_rad_s
    effort_nm = dh.effort_nm if effort_nm is None else effort_nm
    names = dh.joint_names or tuple(f"joint{i + 1}" for i in range(dh.dof))
    if not len(names) == len(limits_rad) == len(velocity_rad_s) == len(effort_nm) == dh.dof:
        raise ValueError(f"{robot_name}: the DH table has {dh.dof} rows but joint names, limits, velocities "
                         f"and efforts have {len(names)}, {len(limits_rad)}, {len(velocity_rad_s)}, {len(effort_nm)}")
    links = ["base_link"] + [f"link{i + 1}" for i in range(dh.dof)] + ["tool0"]
    out = [
        '<?xml version="1.0"?>',
        f"<!-- Generated by scripts/make_ur10_urdf.py from ur10fd.sim.kinematics.{robot_name.upper()}_DH; do not edit. -->",
        f'<robot name="{robot_name}">',
    ]
    out += [f'  <link name="{ln}"/>' for ln in links]

    def origin(i: int) -> str:
        if i < 0:
            return '<origin xyz="0 0 0" rpy="0 0 0"/>'
        return f'<origin xyz="{dh.a_m[i]!r} 0 {dh.d_m[i]!r}" rpy="{dh.alpha_rad[i]!r} 0 0"/>'

    for i in range(dh.dof):
        lim = limits_rad[i]
        bounds = "" if lim is None else f'lower="{lim[0]!r}" upper="{lim[1]!r}" '
        out += [
            f'  <joint name="{names[i]}" type="{"continuous" if lim is None else "revolute"}">',
            f'    <parent link="{links[i]}"/>',
            f'    <child link="{links[i + 1]}"/>',
            f"    {origin(i - 1)}",
            '    <axis xyz="0 0 1"/>',
            f'    <limit {bounds}velocity="{velocity_rad_s[i]!r}" effort="{effort_nm[i]!r}"/>',
            "  </joint>",
        ]
    out += [
        '  <joint name="tool0_fixed_joint" type="fixed">',
        f'    <parent link="{links[dh.dof]}"/>',
        f'    <child link="{links[dh.dof + 1]}"/>',
        f"    {origin(dh.dof - 1)}",
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(out)
