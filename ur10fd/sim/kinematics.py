"""Kinematics stage: joint angles (rad) -> end-effector pose (4x4 homogeneous, metres).

The names live in :mod:`ur10fd.sim.robot` (URDF -> :class:`Robot`, ``load_robot``),
:mod:`ur10fd.sim.dh` (the shipped arms' DH tables, ``dh_fk``, ``dh_to_urdf``) and
:mod:`ur10fd.sim.fk` (the FK engine and its per-sample twin) and :mod:`ur10fd.sim.rotations`
(transforms); this module re-exports them.
"""

from ur10fd.sim.dh import (
    DH_TABLES,
    IIWA14_DH,
    UR3_DH,
    UR5_DH,
    UR10_DH,
    UR_JOINT_NAMES,
    DHTable,
    dh_fk,
    dh_to_urdf,
)
from ur10fd.sim.robot import DEFAULT_URDF, Robot, load_robot, resolve_urdf, shipped_robots
from ur10fd.sim.fk import _FK_CHUNK_N, _FK_SCALAR_MAX_N, _FK_ZERO, FkProgram, SampleKinematics, fold_chain  # noqa: F401
from ur10fd.sim.rotations import origin_matrix, z_alignment

__all__ = [
    "DEFAULT_URDF", "DH_TABLES", "DHTable", "FkProgram", "IIWA14_DH", "Robot", "SampleKinematics", "UR10_DH", "UR3_DH", "UR5_DH", "UR_JOINT_NAMES",
    "dh_fk", "dh_to_urdf", "fold_chain", "load_robot", "origin_matrix", "resolve_urdf", "shipped_robots",
    "z_alignment",
]
