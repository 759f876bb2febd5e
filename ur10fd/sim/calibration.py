"""Universal Robots arms in UR's own kinematics format: the nominal tables of the shipped UR arms,
an arm's factory calibration file (the ``kinematics:`` YAML ``ur_calibration`` extracts), its
checks, and simulated "true arms" whose deviations from nominal are the size real calibrations show.

The format (Universal Robots' description packages, ``config/<model>/default_kinematics.yaml``):
per joint (``shoulder``, ``upper_arm``, ``forearm``, ``wrist_1``, ``wrist_2``, ``wrist_3``) the
URDF origin of the joint ``x y z`` (m) ``roll pitch yaw`` (rad, fixed axes X then Y then Z, i.e.
``Rz(yaw) Ry(pitch) Rx(roll)``), and a ``hash: calib_...``. The arm's pose is

    T(q) = prod_i Origin_i Rz(q_i)

from the controller's base frame (ROS' ``base``, not the REP-103 ``base_link``, which is turned by
pi about z) to the flange (``tool0``: ROS' ``wrist_3 -> flange -> tool0`` transforms multiply to
the identity), the frame :func:`ur10fd.sim.robot.load_robot` works in. A file's six origins
replace the model's wholesale (absolute values, not deltas).

Nominal values (:data:`UR_ARMS`): the DH lengths of UR's tables (``d1 a2 a3 d4 d5 d6``) laid out as
UR's files lay them out, with exact right angles (UR's files carry the converter's rounding:
``1.570796327``, ``-2.4e-11``). Provenance: ``urdf/README.md``.
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from ur10fd.sim.dh import DH_TABLES, UR_JOINT_NAMES

#: The joints of a ``kinematics:`` block, base to flange (UR's names; the URDF's are ``UR_JOINT_NAMES``).
CALIBRATION_JOINTS = ("shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3")
#: The keys of each joint's origin: metres, then radians.
ORIGIN_KEYS = ("x", "y", "z", "roll", "pitch", "yaw")

#: A real arm's calibration stays this close to its model's nominal, per joint origin (real
#: factory calibrations: up to about 3.5 mm and 1.1 deg; the closest two shipped models, the UR3
#: and the UR3e, differ by 18.7 mm at wrist_1, and a file is attributed to its nearest model first).
MAX_ORIGIN_DEVIATION_M = 0.020
MAX_ORIGIN_DEVIATION_RAD = math.radians(5.0)


class CalibrationError(ValueError):
    """A calibration file that cannot be this arm's: ``str()`` is ``"<file>: <reason>"``, one line."""

    def __init__(self, source, reason: str):
        self.source, self.reason = str(source), " ".join(str(reason).split())
        super().__init__(f"{self.source}: {self.reason}")


# --------------------------------------------------------------------------------------------
# The shipped UR arms' nominal kinematics
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class URArm:
    """A UR model: its DH lengths (m) and, per joint, position limits (rad; ``None``: endless),
    velocity limits (rad/s) and efforts (N m)."""

    name: str
    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float
    limits_rad: tuple = ()
    velocity_rad_s: tuple = ()
    effort_nm: tuple = ()
    source: str = ""

    def origins(self) -> np.ndarray:
        """(6, 6) float64 nominal origins, rows :data:`CALIBRATION_JOINTS`, columns :data:`ORIGIN_KEYS`
        (UR's layout: d1 on the shoulder, a2 on the forearm, a3 and d4 on wrist_1, -d5 and d6 on
        the y of wrist_2 and wrist_3)."""
        h, p = math.pi / 2, math.pi
        return np.array([[0.0, 0.0, self.d1, 0.0, 0.0, 0.0],
                         [0.0, 0.0, 0.0, h, 0.0, 0.0],
                         [self.a2, 0.0, 0.0, 0.0, 0.0, 0.0],
                         [self.a3, 0.0, self.d4, 0.0, 0.0, 0.0],
                         [0.0, -self.d5, 0.0, h, 0.0, 0.0],
                         [0.0, self.d6, 0.0, h, p, p]], dtype=np.float64)


def _from_dh(name: str) -> URArm:
    """A study arm (``DH_TABLES``: the UR10 with the study's d4 = 163.9 mm, the UR5, the UR3) in UR's layout."""
    t = DH_TABLES[name]
    return URArm(name, t.d_m[0], t.a_m[1], t.a_m[2], t.d_m[3], t.d_m[4], t.d_m[5], t.limits_rad,
                 t.velocity_rad_s, t.effort_nm, f"ur10fd.sim.dh.{name.upper()}_DH")


def _deg(*v) -> tuple:
    return tuple(math.radians(x) for x in v)


_FULL = ((-2 * math.pi, 2 * math.pi),) * 6  # +-360 deg (the elbow too: UR's manuals; ROS halves it for planners)
_UR_DESC = "UniversalRobots/Universal_Robots_ROS2_Description config/{}/ (default_kinematics.yaml, joint_limits.yaml)"

#: Every UR arm ``load_robot`` knows in UR's format, by name. ``ur10``, ``ur5``, ``ur3``: the study's
#: DH tables; the others: Universal Robots' published nominal kinematics and joint limits.
UR_ARMS: dict[str, URArm] = {
    "ur10": _from_dh("ur10"),
    "ur5": _from_dh("ur5"),
    "ur3": _from_dh("ur3"),
    "ur3e": URArm("ur3e", 0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921, _FULL[:5] + (None,),
                  _deg(180, 180, 180, 360, 360, 360), (54.0, 54.0, 28.0, 9.0, 9.0, 9.0), _UR_DESC.format("ur3e")),
    "ur5e": URArm("ur5e", 0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996, _FULL,
                  _deg(180, 180, 180, 180, 180, 180), (150.0, 150.0, 150.0, 28.0, 28.0, 28.0), _UR_DESC.format("ur5e")),
    "ur10e": URArm("ur10e", 0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655, _FULL,
                   _deg(120, 120, 180, 180, 180, 180), (330.0, 330.0, 150.0, 54.0, 54.0, 54.0), _UR_DESC.format("ur10e")),
    "ur16e": URArm("ur16e", 0.1807, -0.4784, -0.36, 0.17415, 0.11985, 0.11655, _FULL,
                   _deg(120, 120, 180, 180, 180, 180), (330.0, 330.0, 150.0, 54.0, 54.0, 54.0), _UR_DESC.format("ur16e")),
    "ur20": URArm("ur20", 0.2363, -0.862, -0.7287, 0.201, 0.1593, 0.1543, _FULL,
                  _deg(120, 120, 150, 210, 210, 210), (738.0, 738.0, 433.0, 107.0, 107.0, 107.0), _UR_DESC.format("ur20")),
    "ur30": URArm("ur30", 0.2363, -0.637, -0.5037, 0.201, 0.1593, 0.1543, _FULL,
                  _deg(120, 120, 150, 210, 210, 210), (738.0, 738.0, 433.0, 107.0, 107.0, 107.0), _UR_DESC.format("ur30")),
}

#: The UR arms shipped as ``urdf/<name>.urdf`` written by :func:`ur_urdf` (the study's arms keep
#: their DH-table URDFs, ``scripts/make_ur10_urdf.py``).
UR_URDF_ARMS = tuple(n for n in UR_ARMS if n not in DH_TABLES)


def nominal_origins(name: str) -> np.ndarray:
    """(6, 6) nominal origins of the UR arm ``name``; ValueError naming the UR arms otherwise."""
    if name not in UR_ARMS:
        raise ValueError(f"{name!r} is not a UR arm with nominal kinematics (UR arms: {', '.join(UR_ARMS)})")
    return UR_ARMS[name].origins()


# --------------------------------------------------------------------------------------------
# Origins as transforms (NumPy float64), and how far two sets of origins are apart
# --------------------------------------------------------------------------------------------
def origin_transforms(origins: np.ndarray) -> np.ndarray:
    """(..., 6) ``x y z roll pitch yaw`` -> (..., 4, 4) ``Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll)``."""
    o = np.asarray(origins, dtype=np.float64)
    cr, sr = np.cos(o[..., 3]), np.sin(o[..., 3])
    cp, sp = np.cos(o[..., 4]), np.sin(o[..., 4])
    cy, sy = np.cos(o[..., 5]), np.sin(o[..., 5])
    T = np.zeros(o.shape[:-1] + (4, 4))
    T[..., 0, :3] = np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1)
    T[..., 1, :3] = np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1)
    T[..., 2, :3] = np.stack([-sp, cp * sr, cp * cr], -1)
    T[..., :3, 3] = o[..., :3]
    T[..., 3, 3] = 1.0
    return T


def matrix_to_rpy(R: np.ndarray, near: Optional[np.ndarray] = None) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 3) ``roll pitch yaw`` with ``R = Rz(yaw) Ry(pitch) Rx(roll)``:
    pitch in [-pi/2, pi/2], or (``near``: (..., 3) angles) whichever of the two solutions
    ``(r, p, y)`` and ``(r + pi, pi - p, y + pi)`` is closer to ``near`` (UR writes wrist_3 as
    ``pi/2 pi pi``), each angle then the one of its 2 pi copies nearest ``near``'s. Away from
    pitch = +-pi/2, where no UR origin is."""
    R = np.asarray(R, dtype=np.float64)
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = np.arctan2(-R[..., 2, 0], np.hypot(R[..., 0, 0], R[..., 1, 0]))
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    a = np.stack([roll, pitch, yaw], -1)
    if near is None:
        return a
    near = np.broadcast_to(np.asarray(near, dtype=np.float64), a.shape)
    b = np.stack([roll + math.pi, math.pi - pitch, yaw + math.pi], -1)

    def toward(x):  # each angle's 2 pi copy nearest ``near``
        return x + 2 * math.pi * np.round((near - x) / (2 * math.pi))

    a, b = toward(a), toward(b)
    closer = (np.abs(b - near).sum(-1, keepdims=True) < np.abs(a - near).sum(-1, keepdims=True))
    return np.where(closer, b, a)


def rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """The angle (rad) of ``Ra^T Rb`` from the chord ``||Ra - Rb||_F = 2 sqrt(2) sin(angle / 2)``
    (well conditioned at small angles, unlike arccos of the trace)."""
    chord = np.linalg.norm(np.asarray(Ra) - np.asarray(Rb), axis=(-2, -1))
    return 2.0 * np.arcsin(np.clip(chord / (2.0 * math.sqrt(2.0)), 0.0, 1.0))


def origin_deviations(origins: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per joint origin, (translation distance m, rotation angle rad) between two (6, 6) sets of
    origins; rotations compared as matrices (``roll = pi, pitch = pi`` is ``yaw + pi``, not a 4.4 rad change)."""
    Ta, Tb = origin_transforms(origins), origin_transforms(reference)
    return np.linalg.norm(Ta[:, :3, 3] - Tb[:, :3, 3], axis=-1), rotation_angle(Ta[:, :3, :3], Tb[:, :3, :3])


def chain_pose(origins: np.ndarray, q_rad: np.ndarray) -> np.ndarray:
    """(N, 6) rad -> (N, 4, 4) ``prod_i Origin_i Rz(q_i)`` in NumPy float64 (the plain product, for checks)."""
    q = np.atleast_2d(np.asarray(q_rad, dtype=np.float64))
    O = origin_transforms(origins)
    T = np.broadcast_to(np.eye(4), (q.shape[0], 4, 4)).copy()
    Z = np.broadcast_to(np.eye(4), (q.shape[0], 4, 4)).copy()
    for i in range(O.shape[0]):
        c, s = np.cos(q[:, i]), np.sin(q[:, i])
        Z[:, 0, 0], Z[:, 0, 1], Z[:, 1, 0], Z[:, 1, 1] = c, -s, s, c
        T = T @ O[i] @ Z
    return T


def content_hash(origins: np.ndarray) -> str:
    """``calib_<uint64>`` (ur_calibration's form) from the exact float64 values of ``origins``:
    the same numbers give the same hash on any machine."""
    text = ",".join(repr(float(v)) for v in np.asarray(origins, dtype=np.float64).ravel())
    return f"calib_{int(hashlib.sha256(text.encode()).hexdigest()[:16], 16)}"


# --------------------------------------------------------------------------------------------
# A calibration: six origins and a hash; read, written, checked against a model
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Calibration:
    """An arm's kinematics in UR's format: ``origins`` (6, 6) float64 (rows :data:`CALIBRATION_JOINTS`,
    columns :data:`ORIGIN_KEYS`, m and rad), its ``hash`` and the file it came from (``None``: made here)."""

    origins: np.ndarray
    hash: str
    source: Optional[Path] = field(default=None)

    def as_dict(self) -> dict:
        """``{"kinematics": {joint: {x, y, z, roll, pitch, yaw}, ..., "hash": ...}}`` (plain floats)."""
        kin = {j: {k: float(v) for k, v in zip(ORIGIN_KEYS, row)} for j, row in zip(CALIBRATION_JOINTS, self.origins)}
        kin["hash"] = self.hash
        return {"kinematics": kin}

    def write(self, path: str | Path) -> Path:
        """The calibration as UR's ``kinematics:`` YAML at ``path`` (floats exact: repr round-trips)."""
        import yaml

        path = Path(path)
        path.write_text(yaml.safe_dump(self.as_dict(), sort_keys=False, default_flow_style=False))
        return path


def _number(source, where: str, value) -> float:
    if isinstance(value, bool) or value is None:
        raise CalibrationError(source, f"{where} must be a number (m or rad), got {value!r}")
    if isinstance(value, str):  # YAML 1.1 reads 1e-05 (no dot) as a string
        try:
            value = float(value)
        except ValueError:
            raise CalibrationError(source, f"{where} must be a number (m or rad), got {value!r}") from None
    if not isinstance(value, (int, float)):
        raise CalibrationError(source, f"{where} must be a number (m or rad), got {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise CalibrationError(source, f"{where} must be a finite number, got {value!r}")
    return v


def parse_calibration(data, source="calibration") -> Calibration:
    """A :class:`Calibration` from a loaded ``kinematics:`` document (a dict); :class:`CalibrationError` otherwise."""
    allowed = f"a ur_calibration file has kinematics: with {', '.join(CALIBRATION_JOINTS)} and hash"
    if not isinstance(data, dict) or "kinematics" not in data:
        what = "an empty file" if data is None else (f"top-level keys {', '.join(map(str, data))}" if isinstance(data, dict)
                                                    else f"a {type(data).__name__}")
        raise CalibrationError(source, f"not a UR calibration: no 'kinematics:' block ({what}; {allowed})")
    kin = data["kinematics"]
    if not isinstance(kin, dict):
        raise CalibrationError(source, f"'kinematics' must be a mapping of joints, got {type(kin).__name__} ({allowed})")
    unknown = [str(k) for k in kin if k not in CALIBRATION_JOINTS + ("hash",)]
    if unknown:
        raise CalibrationError(source, f"unknown entries under 'kinematics': {', '.join(unknown)} ({allowed})")
    missing = [j for j in CALIBRATION_JOINTS if j not in kin]
    if missing:
        raise CalibrationError(source, f"missing joints under 'kinematics': {', '.join(missing)} ({allowed})")
    rows = []
    for j in CALIBRATION_JOINTS:
        o = kin[j]
        if not isinstance(o, dict):
            raise CalibrationError(source, f"kinematics.{j} must be a mapping of {' '.join(ORIGIN_KEYS)}, got {o!r}")
        bad = [str(k) for k in o if k not in ORIGIN_KEYS]
        lost = [k for k in ORIGIN_KEYS if k not in o]
        if bad or lost:
            what = "; ".join(s for s in (f"missing {', '.join(lost)}" if lost else "",
                                         f"unknown {', '.join(bad)}" if bad else "") if s)
            raise CalibrationError(source, f"kinematics.{j} must have exactly {' '.join(ORIGIN_KEYS)} ({what})")
        rows.append([_number(source, f"kinematics.{j}.{k}", o[k]) for k in ORIGIN_KEYS])
    h = kin.get("hash")
    if h is None or isinstance(h, bool) or not isinstance(h, (str, int)) or not str(h).strip():
        raise CalibrationError(source, f"kinematics.hash must be the calibration's hash (ur_calibration writes "
                                       f"hash: calib_<number>), got {h!r}")
    return Calibration(np.array(rows, dtype=np.float64), str(h).strip(), None)


def read_calibration(path: str | Path) -> Calibration:
    """The calibration file at ``path`` (UR's ``kinematics:`` YAML), format checks only; one-line
    :class:`CalibrationError` for a missing or unreadable file, malformed YAML, missing joints or
    keys, non-numeric values."""
    import yaml

    p = Path(path)
    if not p.exists():
        raise CalibrationError(p, "the calibration file does not exist")
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(p, f"the calibration file cannot be read ({type(exc).__name__}: {exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise CalibrationError(p, f"not valid YAML ({problem}{where})") from None
    cal = parse_calibration(data, p)
    return Calibration(cal.origins, cal.hash, p)


def file_stamp(path) -> Optional[tuple]:
    """(resolved path, size, mtime ns) of a file, None if ``path`` is None or no file: a cache key
    that changes when the file does."""
    if path is None or isinstance(path, Calibration):
        return None
    try:
        st = Path(path).stat()
        return (str(Path(path).resolve()), st.st_size, st.st_mtime_ns)
    except (OSError, TypeError, ValueError):
        return None


def _score(dev_m: np.ndarray, dev_rad: np.ndarray) -> np.ndarray:
    """Per origin, the larger share of the allowed deviation (1: at the limit)."""
    return np.maximum(dev_m / MAX_ORIGIN_DEVIATION_M, dev_rad / MAX_ORIGIN_DEVIATION_RAD)


def check_calibration(cal: Calibration, model: str) -> None:
    """Refuse (one-line :class:`CalibrationError`) a calibration that is not the UR arm ``model``'s:
    closer to another shipped model's nominal than to ``model``'s ("this looks like a ur10e's
    calibration, not a ur10's"), or a chain no real arm has (an origin beyond
    :data:`MAX_ORIGIN_DEVIATION_M` / :data:`MAX_ORIGIN_DEVIATION_RAD` of every model)."""
    source = cal.source or "calibration"
    scores = {}
    for name, arm in UR_ARMS.items():
        dm, dr = origin_deviations(cal.origins, arm.origins())
        scores[name] = (float(_score(dm, dr).max()), dm, dr)
    own, dm, dr = scores[model]
    best = min(scores, key=lambda n: scores[n][0])
    limit = f"{MAX_ORIGIN_DEVIATION_M * 1e3:g} mm and {math.degrees(MAX_ORIGIN_DEVIATION_RAD):g} deg"
    if best != model and scores[best][0] <= 1.0 and scores[best][0] < own:
        k = int(np.argmax(_score(dm, dr)))
        bdm = scores[best][1]
        raise CalibrationError(source, f"this looks like a {best}'s calibration, not a {model}'s: its {CALIBRATION_JOINTS[k]} "
                                       f"origin is {dm[k] * 1e3:.1f} mm and {math.degrees(dr[k]):.2f} deg from the nominal "
                                       f"{model}'s but {bdm[k] * 1e3:.1f} mm from the {best}'s (load it with robot={best})")
    if own > 1.0:
        k = int(np.argmax(_score(dm, dr)))
        tip = np.linalg.norm(chain_pose(cal.origins, np.zeros(6))[0, :3, 3]
                             - chain_pose(UR_ARMS[model].origins(), np.zeros(6))[0, :3, 3])
        raise CalibrationError(source, f"not a consistent {model} chain: its {CALIBRATION_JOINTS[k]} origin is "
                                       f"{dm[k] * 1e3:.1f} mm and {math.degrees(dr[k]):.2f} deg from the nominal {model}'s "
                                       f"(a real arm's calibration stays within {limit} of its model per origin, and no "
                                       f"shipped UR arm is closer); tool0 at q = 0 is {tip * 1e3:.0f} mm from nominal "
                                       "(files from ur_calibration before its 2024 fix can look like this: extract the "
                                       "calibration again)")


def load_calibration(source, model: str) -> Calibration:
    """A path (read) or a :class:`Calibration`, checked to be the UR arm ``model``'s."""
    cal = source if isinstance(source, Calibration) else read_calibration(source)
    check_calibration(cal, model)
    return cal


# --------------------------------------------------------------------------------------------
# URDFs of UR arms from origins
# --------------------------------------------------------------------------------------------
def ur_urdf(name: str, origins: Optional[np.ndarray] = None, note: str = "") -> str:
    """The URDF of the UR arm ``name`` with ``origins`` (default its nominal ones): ``base_link``
    (the controller's base frame) -> ``link1`` ... ``link6`` -> ``tool0`` (a fixed joint, identity
    origin), joint i rotating about its own z after ``Origin_i``; the model's limits. No meshes."""
    arm = UR_ARMS[name]
    O = arm.origins() if origins is None else np.asarray(origins, dtype=np.float64)
    links = ["base_link"] + [f"link{i + 1}" for i in range(6)] + ["tool0"]
    made = note or f"Generated by ur10fd.sim.calibration.ur_urdf from UR_ARMS[{name!r}] ({arm.source}); do not edit."
    out = ['<?xml version="1.0"?>', f"<!-- {made} -->", f'<robot name="{name}">']
    out += [f'  <link name="{ln}"/>' for ln in links]
    for i in range(6):
        lim = arm.limits_rad[i]
        bounds = "" if lim is None else f'lower="{lim[0]!r}" upper="{lim[1]!r}" '
        x, y, z, r, p, w = (float(v) for v in O[i])
        out += [
            f'  <joint name="{UR_JOINT_NAMES[i]}" type="{"continuous" if lim is None else "revolute"}">',
            f'    <parent link="{links[i]}"/>',
            f'    <child link="{links[i + 1]}"/>',
            f'    <origin xyz="{x!r} {y!r} {z!r}" rpy="{r!r} {p!r} {w!r}"/>',
            '    <axis xyz="0 0 1"/>',
            f'    <limit {bounds}velocity="{arm.velocity_rad_s[i]!r}" effort="{arm.effort_nm[i]!r}"/>',
            "  </joint>",
        ]
    out += ['  <joint name="tool0_fixed_joint" type="fixed">', '    <parent link="link6"/>', '    <child link="tool0"/>',
            '    <origin xyz="0 0 0" rpy="0 0 0"/>', "  </joint>", "</robot>", ""]
    return "\n".join(out)


def write_ur_urdfs(directory: Optional[Path] = None, check: bool = False) -> list[Path]:
    """Write ``urdf/<name>.urdf`` of every :data:`UR_URDF_ARMS` arm; ``check``: write nothing, return
    the stale ones. ``python -m ur10fd.sim.calibration [--check]``."""
    from ur10fd.resources import urdf_dir

    directory = Path(directory) if directory is not None else urdf_dir()
    stale = []
    for name in UR_URDF_ARMS:
        path, text = directory / f"{name}.urdf", ur_urdf(name)
        if check:
            if not (path.is_file() and path.read_text() == text):
                stale.append(path)
        else:
            path.write_text(text)
            stale.append(path)
    return stale


# --------------------------------------------------------------------------------------------
# Simulated real arms (issue 24, part 5): deviations of the sizes real factory calibrations show
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def _lognormal_params(median: float, p90: float, cap: float) -> tuple[float, float]:
    from statistics import NormalDist

    if not 0 < median < p90 < cap:
        raise ValueError(f"a deviation needs 0 < median < p90 < cap, got {median!r}, {p90!r}, {cap!r}")
    nd, below_cap = NormalDist(), 1.0
    for _ in range(60):
        z1, z2 = nd.inv_cdf(0.5 * below_cap), nd.inv_cdf(0.9 * below_cap)
        sigma = (math.log(p90) - math.log(median)) / (z2 - z1)
        mu = math.log(median) - sigma * z1
        below_cap = nd.cdf((math.log(cap) - mu) / sigma)
    return mu, sigma


@dataclass(frozen=True)
class DeviationSpec:
    """Per joint origin, the size of a real arm's deviation from nominal: a log-normal magnitude
    (``median``, 90 % below ``p90``, never above ``cap``; the truncation is accounted for, so the
    median and the 90 % point are the truncated distribution's) in a uniformly random direction."""

    median: float
    p90: float
    cap: float

    def params(self) -> tuple[float, float]:
        """(mu, sigma) of the untruncated log-normal whose truncation below ``cap`` has the given
        median and 90 % point (a fixed point, converged in a few iterations)."""
        return _lognormal_params(self.median, self.p90, self.cap)

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n,) magnitudes (rejection above the cap)."""
        mu, sigma = self.params()
        out = np.exp(mu + sigma * rng.standard_normal(n))
        while True:
            over = out > self.cap
            if not over.any():
                return out
            out[over] = np.exp(mu + sigma * rng.standard_normal(int(over.sum())))


#: Translation of a joint origin, m: typically 0.2 mm, 90 % below 1 mm, a few up to 3.5 mm.
TRANSLATION_DEVIATION = DeviationSpec(0.2e-3, 1.0e-3, 3.5e-3)
#: Rotation of a joint origin, rad: typically 0.05 deg, 90 % below 0.25 deg, a few up to 1.1 deg.
ROTATION_DEVIATION = DeviationSpec(math.radians(0.05), math.radians(0.25), math.radians(1.1))


def _directions(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _rotvec_matrix(r: np.ndarray) -> np.ndarray:
    """(n, 3) rotation vectors -> (n, 3, 3) (Rodrigues; every angle here is > 0)."""
    theta = np.linalg.norm(r, axis=1)[:, None, None]
    k = r / np.maximum(theta[:, :, 0], 1e-300)
    K = np.zeros((r.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * (K @ K)


def draw_origin_deviations(rng: np.random.Generator, n: int, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) translation deviations (m) and (n, 3) rotation vectors (rad) of ``n`` joint origins,
    sizes :data:`TRANSLATION_DEVIATION` / :data:`ROTATION_DEVIATION` times ``scale``."""
    dt = _directions(rng, n) * TRANSLATION_DEVIATION.draw(rng, n)[:, None]
    dr = _directions(rng, n) * ROTATION_DEVIATION.draw(rng, n)[:, None]
    return dt * scale, dr * scale


def draw_true_arm(model: str = "ur10", seed: int = 0, scale: float = 1.0) -> Calibration:
    """A simulated real arm of the UR model ``model``, as its factory calibration would describe
    it: every joint origin moved (``xyz + dt``) and turned (``R exp(dr)``, in the origin's own frame)
    by deviations drawn like real ones (:func:`draw_origin_deviations`, seeded by ``seed``; ``scale``
    shrinks or grows them). ``.write(path)`` writes it as UR's YAML; ``load_robot(model,
    calibration=it)`` is that arm. Its hash is :func:`content_hash` of its origins."""
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale >= 0):
        raise ValueError(f"scale={scale!r} is not allowed: must be a finite factor >= 0")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r} is not allowed: must be an integer >= 0")
    nominal = nominal_origins(model)
    dt, dr = draw_origin_deviations(np.random.default_rng(int(seed)), len(CALIBRATION_JOINTS), float(scale))
    R = origin_transforms(nominal)[:, :3, :3] @ _rotvec_matrix(dr) if scale > 0 else origin_transforms(nominal)[:, :3, :3]
    origins = np.concatenate([nominal[:, :3] + dt, matrix_to_rpy(R, near=nominal[:, 3:])], axis=1)
    return Calibration(origins, content_hash(origins), None)


if __name__ == "__main__":  # python -m ur10fd.sim.calibration [--check]
    import sys

    if "--check" in sys.argv[1:]:
        stale = write_ur_urdfs(check=True)
        for p in stale:
            print(f"{p}: STALE: run python -m ur10fd.sim.calibration")
        sys.exit(1 if stale else 0)
    for p in write_ur_urdfs():
        print(f"wrote {p}")
