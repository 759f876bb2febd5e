"""ROS 2 bags as robot logs: read the joint states and the measured pose that a ROS 2 system
records (``ros2 bag record``), and write such bags.

A bag is a directory holding ``metadata.yaml`` and ``.db3`` (sqlite3 storage) or ``.mcap`` files,
or a single ``.mcap`` (or ``.db3``) file. It is read with `rosbags <https://gitlab.com/ternaris/rosbags>`_
(pure Python: reads both storages and deserialises CDR without a ROS installation). The monitor
takes, from the bag (keys ``recording.bag.*``, :class:`BagOptions`):

- the joints from a ``sensor_msgs/msg/JointState`` topic (``joint_topic``, default
  ``/joint_states``: ur_robot_driver's joint_state_broadcaster), positions in rad, matched by
  NAME to the robot's joint names and put in the chain's order (the driver's order is not always
  the chain's). ``joint_prefix``: the driver's prefix (its ``tf_prefix``, e.g. ``ur_``) before each
  name; with the default ``""`` a name that ends with the robot's joint name (and no other does)
  matches too. Other joints (a gripper's) are ignored: a message that names the arm's joints and
  others is read by name, and a message that names none of the arm's joints (a gripper's own
  JointState on the same topic) is skipped, counted (:attr:`BagLog.skipped_joint_messages`) and
  said in a note (:attr:`BagLog.notes`: the monitor's warning and ``summary.json`` notes).
- the measured pose from a ``geometry_msgs/msg/PoseStamped``, ``geometry_msgs/msg/TransformStamped``
  or ``tf2_msgs/msg/TFMessage`` topic (``pose_topic``, default ``/tf``), position in m and a unit
  quaternion (REP 103); the transforms of a TFMessage are filtered by ``parent_frame`` ->
  ``child_frame`` (default ``base`` -> ``tool0_controller``: the controller's own pose of tool0
  that ur_robot_driver broadcasts, as ``actual_TCP_pose`` in an RTDE log; an external tracker
  publishes its own topic and frames). On the other types the frames are checked if not ``""``.

Both streams are timed by their header stamps (integer ns, kept exact in :attr:`BagLog.stamp_ns`).
Each pose message is a sample; it takes the joint state nearest to it in time, if that one is
within ``tolerance_s`` (default 2 ms); pose samples without one are dropped and counted
(:attr:`BagLog.dropped`), and a bag with none left is refused. The JointState positions are what
the driver reads from the encoders: for a fault the encoders cannot see (a calibration offset,
what an external measurement of the pose is for) they are the commanded joints to within the
controller's tracking error, and they stand for ``RobotLog.q_cmd_rad``.

As for a CSV log, ``recording.base_offset`` and ``recording.tcp_offset`` bring the pose to
ur10fd's base -> tool0 frame and ``recording.gap_factor`` flags gaps; every bad input (a missing
topic, a wrong message type, an empty topic, stamps that do not increase, a NaN, a missing joint,
no sample within the tolerance, more messages than :data:`ur10fd.io.robot_log.MAX_ROWS`, counted as
they are read whatever ``metadata.yaml`` claims, a joint outside the arm's limits or joints whose FK
is far from the measured pose: the rules of :mod:`ur10fd._checks`) is one ``ValueError`` line naming
the bag, the topic, the message and the key to set.

:func:`write_bag` writes what ur_robot_driver (``/joint_states``) and a tracker (a pose topic)
would record, optionally with the joints in another order, a prefix, extra joints and a time
offset / jitter between the streams; :func:`simulate_bag` writes the bag of a scenario, the
counterpart of :func:`ur10fd.io.robot_log.simulate_log`.
"""

from __future__ import annotations

import logging
import math
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple, Optional, Sequence

import numpy as np
import torch

from ur10fd import _checks
from ur10fd.io import robot_log as _robot_log
from ur10fd.io.robot_log import (
    GAP_FACTOR,
    PERIOD_RANGE_S,
    Gap,
    RobotLog,
    _get,
    _number,
    _pose_vector,
    _reach,
    check_motion,
)
from ur10fd.sim.dh import UR_JOINT_NAMES
from ur10fd.sim.faults import joint_mask
from ur10fd.sim.plant import Plant
from ur10fd.sim.rotations import invert_pose, pose_vector_to_matrix
from ur10fd.sim.trajectory import Trajectory

log = logging.getLogger("ur10fd.io.rosbag")

JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TRANSFORM_STAMPED = "geometry_msgs/msg/TransformStamped"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
POSE_TYPES = (POSE_STAMPED, TRANSFORM_STAMPED, TF_MESSAGE)
#: ``write_bag(pose_type=...)``: the short names of :data:`POSE_TYPES`
POSE_TYPE_NAMES = {"PoseStamped": POSE_STAMPED, "TransformStamped": TRANSFORM_STAMPED, "TFMessage": TF_MESSAGE}
STORAGES = ("sqlite3", "mcap")
#: ``write_bag``'s pose topic for each pose type (``pose_topic=None``)
DEFAULT_POSE_TOPICS = {"PoseStamped": "/tcp_pose_broadcaster/pose", "TransformStamped": "/tracker/tcp",
                       "TFMessage": "/tf"}
#: A larger ``recording.bag.tolerance_s`` is refused: no robot log is sampled slower than 1 Hz.
MAX_TOLERANCE_S = 1.0
#: A quaternion whose norm is farther than this from 1 is refused (as in a CSV log).
QUAT_NORM_TOL = 1e-3
_MCAP_MAGIC = b"\x89MCAP0\r\n"
_SQLITE_MAGIC = b"SQLite format 3\x00"
_BAG_FILES = {".mcap": _MCAP_MAGIC, ".db3": _SQLITE_MAGIC}


class BagOptions(NamedTuple):
    """``recording.bag``: where the joints and the pose are in a bag (see the module's doc)."""

    joint_topic: str = "/joint_states"
    joint_prefix: str = ""
    pose_topic: str = "/tf"
    parent_frame: str = "base"
    child_frame: str = "tool0_controller"
    tolerance_s: float = 0.002


@dataclass
class BagLog(RobotLog):
    """A :class:`~ur10fd.io.robot_log.RobotLog` read from a ROS 2 bag: one row per pose sample that
    has a joint state within the tolerance. ``t_s``: the pose's header stamps (s, as recorded);
    ``columns``: the JointState names used, in the chain's order; ``delimiter``: ``"bag"``.

    ``stamp_ns`` (N,) int64: the pose stamps, exact; ``joint_stamp_ns`` (N,): the stamps of the
    joint states they took; ``dropped``: pose samples without a joint state within
    ``tolerance_s``; ``max_offset_s``: the largest |pose stamp - joint stamp| kept;
    ``skipped_joint_messages``: JointState messages that name none of the arm's joints (a
    gripper's), skipped; ``notes``: what the monitor says about the bag before it streams."""

    stamp_ns: torch.Tensor = field(default_factory=lambda: torch.zeros(0, dtype=torch.int64))
    joint_stamp_ns: torch.Tensor = field(default_factory=lambda: torch.zeros(0, dtype=torch.int64))
    dropped: int = 0
    max_offset_s: float = 0.0
    joint_topic: str = ""
    pose_topic: str = ""
    pose_type: str = ""
    tolerance_s: float = 0.0
    skipped_joint_messages: int = 0
    notes: list = field(default_factory=list)


# --------------------------------------------------------------------------------------------
# Options and paths
# --------------------------------------------------------------------------------------------
def _bad(key: str, value, allowed: str) -> ValueError:
    return ValueError(f"recording.bag.{key}={value!r} is not allowed: must be {allowed}")


def _topic(key: str, value) -> str:
    if not isinstance(value, str) or not value.strip() or any(c.isspace() for c in value) or not value.isprintable():
        raise _bad(key, value, "a ROS 2 topic name such as /joint_states (no blanks)")
    return value if value.startswith("/") else "/" + value


def _frame(key: str, value) -> str:
    if not isinstance(value, str) or any(c.isspace() for c in value) or not value.isprintable():
        raise _bad(key, value, "a tf frame name such as base (no blanks), or '' for any")
    return value.lstrip("/")


def bag_options(bag=None) -> BagOptions:
    """The checked ``recording.bag`` node (a config node, a dict, a :class:`BagOptions` or None for
    the defaults); a bad value raises one line naming the key."""
    d = BagOptions()
    prefix = _get(bag, "joint_prefix", d.joint_prefix)
    if not isinstance(prefix, str) or any(c.isspace() for c in prefix) or not prefix.isprintable():
        raise _bad("joint_prefix", prefix, "the text before each joint name (ur_robot_driver's tf_prefix), no blanks")
    tol = _get(bag, "tolerance_s", d.tolerance_s)
    ok = isinstance(tol, (int, float)) and not isinstance(tol, bool) and math.isfinite(tol) and 0 <= tol <= MAX_TOLERANCE_S
    if not ok:
        raise _bad("tolerance_s", tol, f"a time in 0 .. {MAX_TOLERANCE_S:g} s (the largest pose-to-joint-state "
                                       f"offset kept)")
    return BagOptions(_topic("joint_topic", _get(bag, "joint_topic", d.joint_topic)), prefix,
                      _topic("pose_topic", _get(bag, "pose_topic", d.pose_topic)),
                      _frame("parent_frame", _get(bag, "parent_frame", d.parent_frame)),
                      _frame("child_frame", _get(bag, "child_frame", d.child_frame)), float(tol))


def is_bag(path) -> bool:
    """A ROS 2 bag: a directory holding ``metadata.yaml``, or a ``.mcap`` or ``.db3`` file."""
    p = Path(path)
    try:
        return (p.is_dir() and (p / "metadata.yaml").is_file()) or (p.is_file() and p.suffix.lower() in _BAG_FILES)
    except (OSError, ValueError):
        return False


def _check_path(path: Path) -> None:
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            inside = sorted(p.name for p in path.iterdir())[:6]
            raise ValueError(f"{path}: a directory without metadata.yaml is not a ROS 2 bag (a bag directory holds "
                             f"metadata.yaml and .db3 or .mcap files; found: {', '.join(inside) or 'nothing'})")
        return
    if not path.is_file():
        raise ValueError(f"log {str(path)!r} does not exist")
    magic = _BAG_FILES.get(path.suffix.lower())
    if magic is None:
        raise ValueError(f"{path}: not a ROS 2 bag: must be a bag directory (with metadata.yaml), a .mcap or a .db3 file")
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(magic))
    except OSError as e:
        raise ValueError(f"{path}: cannot read the bag: {e.strerror or type(e).__name__}") from None
    if head != magic:
        raise ValueError(f"{path}: not a {path.suffix.lower()[1:]} file (it starts with {head[:8]!r}, not {magic[:8]!r})")


_one_line = _checks.one_line  # the one exception-to-line rule (ur10fd._checks)


def _robot_names(joints, dof: Optional[int]) -> list[str]:
    if joints is None:
        if dof not in (None, 6):
            raise ValueError(f"a ROS 2 bag's joints are matched by name: give the robot's {dof} joint names "
                             f"(joint_names=robot.joint_names)")
        return list(UR_JOINT_NAMES)
    names = list(getattr(joints, "joint_names", joints))
    if not names or not all(isinstance(n, str) and n for n in names) or len(set(names)) != len(names):
        raise ValueError(f"joint_names={names!r} is not allowed: must be the robot's distinct joint names")
    if dof is not None and len(names) != dof:
        raise ValueError(f"joint_names has {len(names)} names but the robot has {dof} joints")
    return names


def _short(names, n: int = 8) -> str:
    names = list(names)
    return ", ".join(map(str, names[:n])) + (f" ... ({len(names)} in all)" if len(names) > n else "")


def match_joints(names: Sequence[str], robot_names: Sequence[str], prefix: str = "") -> list[int]:
    """The index in ``names`` (a JointState's) of each of ``robot_names``, in the robot's order:
    ``prefix + name`` exactly; with ``prefix=""`` also the one name that ends with it. Raises a
    ``ValueError`` (without the bag's name) naming the joints not found and the names there are."""
    pos = {}
    for i, n in enumerate(names):
        pos.setdefault(n, []).append(i)
    idx, missing = [], []
    for r in robot_names:
        exact = pos.get(prefix + r, [])
        if len(exact) > 1:
            raise ValueError(f"joint {prefix + r!r} is named {len(exact)} times in the JointState ({_short(names)})")
        if exact:
            idx.append(exact[0])
            continue
        ends = [i for i, n in enumerate(names) if not prefix and n.endswith(r)]
        if len(ends) > 1:
            raise ValueError(f"joint {r!r} matches several names ({', '.join(names[i] for i in ends)}): set "
                             f"recording.bag.joint_prefix to the arm's prefix")
        if ends:
            idx.append(ends[0])
        else:
            missing.append(prefix + r)
    if missing:
        hint = ""
        if prefix and all(r in pos for r in robot_names):
            hint = ": the names have no prefix, set recording.bag.joint_prefix=''"
        elif not names:
            hint = ": the JointState has no names"
        else:
            hint = f" (recording.bag.joint_prefix={prefix!r})"
        raise ValueError(f"no joint named {', '.join(missing)} in the JointState, which has "
                         f"{_short(names) or 'no names'}{hint}")
    return idx


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------
def _rosbags():
    try:
        from rosbags.rosbag2 import Reader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ValueError("reading a ROS 2 bag needs the rosbags package: pip install 'rosbags>=0.11,<0.12'") from None
    return Reader, get_typestore(Stores.ROS2_HUMBLE)


def _stamp(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _connections(path: Path, conns, topic: str, allowed: tuple, key: str) -> list:
    mine = [c for c in conns if c.topic == topic]
    if not mine:
        have = sorted({f"{c.topic} ({c.msgtype})" for c in conns})
        raise ValueError(f"{path}: no topic {topic} in the bag (recording.bag.{key}); it has "
                         f"{_short(have) if have else 'no topics'}")
    wrong = [c.msgtype for c in mine if c.msgtype not in allowed]
    if wrong:
        raise ValueError(f"{path}: topic {topic} is {wrong[0]}, but recording.bag.{key} must be a topic of "
                         f"{' or '.join(allowed)}")
    return mine


class _Stream:
    """The numbers of one topic, in bag order: stamps (ns) and rows (packed: 8 bytes a number)."""

    def __init__(self, topic: str, width: int):
        self.topic, self.width = topic, width
        self.stamps = array("q")
        self.rows = array("d")
        self.n_messages = 0
        self.index = array("q")  # the topic's message number (1-based) of each row
        self.skipped = 0  # messages skipped (a JointState naming none of the arm's joints)
        self.first_skipped: Optional[tuple[int, str, tuple]] = None  # (message number, why, its names)
        self.columns: Optional[list] = None  # a JointState's names used, in the chain's order (the first message's)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        t = np.frombuffer(self.stamps, dtype=np.int64).copy()
        return t, np.frombuffer(self.rows, dtype=np.float64).reshape(len(t), self.width).copy()


class BagStreams(NamedTuple):
    """The two topics of a bag as read and checked (:func:`bag_streams`): ``joint_t_ns`` (M,) int64
    header stamps and ``q`` (M, dof) rad in the chain's order, ``joints`` the joint stream (its
    JointState names ``joints.columns``, each row's message number ``joints.index``, the skipped
    messages); ``pose_t_ns`` (N,) and ``pose_rows`` (N, 7) ``x y z`` m and a unit quaternion
    ``x y z w``; ``pose_type`` the pose topic's message type. A stream not asked for is empty."""

    joints: "_Stream"
    joint_t_ns: np.ndarray
    q: np.ndarray
    pose_t_ns: np.ndarray
    pose_rows: np.ndarray
    pose_type: str
    opts: BagOptions


def bag_streams(path: str | Path, names: Sequence[str], opts: BagOptions, joints: bool = True,
                poses: bool = True) -> BagStreams:
    """Read a bag's joint topic (``joints``) and pose topic (``poses``) in one pass, each checked
    as :func:`read_bag` checks it (a missing topic, a wrong type, no messages, stamps that do not
    increase, a NaN, a missing joint, a quaternion that is not unit, more than ``MAX_ROWS``): one
    ``ValueError`` line naming the bag, the topic and the message. No alignment, no frames."""
    path = Path(path)
    _check_path(path)
    Reader, store = _rosbags()
    try:
        reader = Reader(path)
        reader.open()
    except Exception as e:  # rosbags' ReaderError, a YAML or sqlite error, ...: one line
        raise ValueError(f"{path}: cannot read the bag: {_one_line(e)}") from None
    try:
        jconns = _connections(path, reader.connections, opts.joint_topic, (JOINT_STATE,), "joint_topic") \
            if joints else []
        pconns = _connections(path, reader.connections, opts.pose_topic, POSE_TYPES, "pose_topic") if poses else []
        pose_type = pconns[0].msgtype if pconns else ""
        if len({c.msgtype for c in pconns}) > 1:
            raise ValueError(f"{path}: topic {opts.pose_topic} has messages of several types "
                             f"({', '.join(sorted({c.msgtype for c in pconns}))}): record one")
        if pose_type == TF_MESSAGE and not (opts.parent_frame and opts.child_frame):
            raise ValueError(f"{path}: topic {opts.pose_topic} is {TF_MESSAGE}: recording.bag.parent_frame and "
                             f"recording.bag.child_frame must name the transform to take (e.g. base, tool0_controller)")
        # what the bag's index (metadata.yaml) claims refuses early; the rows are counted as read (_read)
        counts = {"joint_topic": sum(c.msgcount for c in jconns), "pose_topic": sum(c.msgcount for c in pconns)}
        max_rows = _robot_log.MAX_ROWS
        for key, n in counts.items():
            if n > max_rows:
                raise ValueError(f"{path}: topic {getattr(opts, key)} has {n} messages by the bag's metadata, more "
                                 f"than {max_rows} (ur10fd.io.robot_log.MAX_ROWS): split the bag")
        joints_s, poses_s, pairs = _read(path, reader, store, jconns, pconns, names, opts, pose_type)
    finally:
        reader.close()
    jt, q = _checked(path, joints_s, "joint") if joints else (np.zeros(0, np.int64), np.zeros((0, len(names))))
    pt, pv = _checked(path, poses_s, "pose") if poses else (np.zeros(0, np.int64), np.zeros((0, 7)))
    if poses and pose_type == TF_MESSAGE and not len(pt):
        raise ValueError(f"{path}: topic {opts.pose_topic} has no transform {opts.parent_frame} -> {opts.child_frame} "
                         f"(recording.bag.parent_frame, recording.bag.child_frame); it has "
                         f"{_short(f'{a} -> {b}' for a, b in sorted(pairs)) or 'no transforms'}")
    # ---- the quaternions ----
    quat = pv[:, 3:7]  # x y z w
    norm = np.linalg.norm(quat, axis=1)
    bad = np.flatnonzero(~(np.abs(norm - 1) <= QUAT_NORM_TOL))
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"{path}: topic {opts.pose_topic}, pose {k + 1} of {len(pt)}: quaternion norm {norm[k]:.4g} "
                         f"is not 1 (a ROS orientation is a unit quaternion x, y, z, w)")
    return BagStreams(joints_s, jt, q, pt, pv, pose_type, opts)


def read_bag(path: str | Path, joints=None, fmt=None, reach_m: Optional[float] = None,
             dof: Optional[int] = None, robot=None) -> BagLog:
    """Read a ROS 2 bag (a directory with ``metadata.yaml``, sqlite3 or mcap storage, or a single
    ``.mcap`` / ``.db3`` file) as a :class:`BagLog`.

    ``joints``: the robot (its ``joint_names``) or its joint names, in the chain's order (None: the
    UR names, for a 6-joint arm); ``fmt``: a :class:`ur10fd.config.monitor.RecordingConfig` (or a
    dict / None): its ``bag`` node (:func:`bag_options`), ``base_offset``, ``tcp_offset`` and
    ``gap_factor`` are read; ``reach_m`` and ``robot`` (the arm's limits, reach and FK: the rules of
    :func:`ur10fd.io.robot_log.check_motion`) as in :func:`ur10fd.io.robot_log.read_log`."""
    path = Path(path)
    names = _robot_names(joints, dof)
    opts = bag_options(_get(fmt, "bag", None))
    gap_factor = _number("gap_factor", _get(fmt, "gap_factor", GAP_FACTOR), 1.0, "a number > 1 (median periods)")
    B = pose_vector_to_matrix(_pose_vector("base_offset", _get(fmt, "base_offset", [0.0] * 6)))
    tool = pose_vector_to_matrix(_pose_vector("tcp_offset", _get(fmt, "tcp_offset", [0.0] * 6)))
    reach_m = _reach(robot, reach_m)
    st = bag_streams(path, names, opts)
    joints_s, jt, q, pt, pv, pose_type = st.joints, st.joint_t_ns, st.q, st.pose_t_ns, st.pose_rows, st.pose_type
    # ---- alignment: each pose takes the nearest joint state within the tolerance ----
    tol_ns = int(round(opts.tolerance_s * 1e9))
    hi = np.searchsorted(jt, pt).clip(1, len(jt) - 1) if len(jt) > 1 else np.zeros(len(pt), dtype=np.int64)
    lo = np.maximum(hi - 1, 0)
    near = np.where(np.abs(pt - jt[lo]) <= np.abs(jt[hi] - pt), lo, hi)
    off = np.abs(pt - jt[near])
    keep = off <= tol_ns
    n_keep, dropped = int(keep.sum()), int((~keep).sum())
    if n_keep == 0:
        raise ValueError(f"{path}: no pose of {opts.pose_topic} has a joint state of {opts.joint_topic} within "
                         f"recording.bag.tolerance_s={opts.tolerance_s:g} s (the nearest is {off.min() / 1e6:.4g} ms "
                         f"away, the median {np.median(off) / 1e6:.4g} ms): the streams do not overlap or their clocks "
                         f"differ; raise recording.bag.tolerance_s")
    if n_keep < 2:
        raise ValueError(f"{path}: {n_keep} pose sample(s) with a joint state within recording.bag.tolerance_s="
                         f"{opts.tolerance_s:g} s ({dropped} dropped); a log needs at least 2")
    if dropped:
        log.warning("%s: %d of %d pose samples of %s have no joint state of %s within %g s: dropped", path, dropped,
                    len(pt), opts.pose_topic, opts.joint_topic, opts.tolerance_s)
    pt_k, jt_k = pt[keep], jt[near[keep]]
    q_k, pv_k = q[near[keep]], pv[keep]
    t_s = torch.from_numpy((pt_k // 1_000_000_000).astype(np.float64) + (pt_k % 1_000_000_000) / 1e9)
    # ---- timing (from the exact integer stamps) ----
    dt = torch.from_numpy(np.diff(pt_k).astype(np.float64) / 1e9)
    period = float(dt.median())
    lo_p, hi_p = PERIOD_RANGE_S
    if not lo_p <= period < hi_p:
        raise ValueError(f"{path}: topic {opts.pose_topic}: median time step {period:.4g} s ({1 / period:.4g} Hz) of "
                         f"the pose samples, but a robot log is sampled at 1 Hz .. 10 kHz (UR: 125 or 500 Hz)")
    big = torch.nonzero(dt > gap_factor * period).flatten().tolist()
    gaps = [Gap(i + 1, float(t_s[i]), float(t_s[i + 1]), float(dt[i])) for i in big]
    # ---- the pose ----
    from pytorch_kinematics.transforms import quaternion_to_matrix

    qv = torch.from_numpy(pv_k[:, [6, 3, 4, 5]].copy())  # w x y z
    T = torch.zeros(n_keep, 4, 4, dtype=torch.float64)
    T[:, :3, :3] = quaternion_to_matrix(qv / torch.linalg.vector_norm(qv, dim=-1, keepdim=True))
    T[:, :3, 3], T[:, 3, 3] = torch.from_numpy(pv_k[:, :3].copy()), 1.0
    T = B @ T @ invert_pose(tool)
    rows = np.flatnonzero(keep)
    _check_reach(path, opts.pose_topic, T, reach_m, rows)
    jmsg, cols = np.frombuffer(joints_s.index, dtype=np.int64)[near[keep]], list(joints_s.columns)
    check_motion(path, torch.from_numpy(q_k), T, robot,
                 lambda k, j: f"topic {opts.joint_topic}, message {int(jmsg[k])}, the position of {cols[j]}",
                 lambda k: f"pose {int(rows[k]) + 1}", f"topics {opts.joint_topic} and {opts.pose_topic}",
                 "recording.bag.joint_topic, recording.bag.pose_topic, recording.bag.child_frame, "
                 "recording.base_offset, recording.tcp_offset")
    notes = []
    if joints_s.skipped:
        no, _, first = joints_s.first_skipped
        notes.append(f"{joints_s.skipped} of {joints_s.n_messages} JointState messages on {opts.joint_topic} name "
                     f"none of the arm's joints (the first, message {no}: {_short(first, 4) or 'no names'}): skipped, "
                     f"as another device's (a gripper's) joints")
        log.warning("%s: %s", path, notes[-1])
    return BagLog(str(path), t_s, torch.from_numpy(q_k.copy()), T, list(joints_s.columns), "bag", gaps, period, "ns",
                  stamp_ns=torch.from_numpy(pt_k.copy()), joint_stamp_ns=torch.from_numpy(jt_k.copy()),
                  dropped=dropped, max_offset_s=float(off[keep].max()) / 1e9, joint_topic=opts.joint_topic,
                  pose_topic=opts.pose_topic, pose_type=pose_type, tolerance_s=opts.tolerance_s,
                  skipped_joint_messages=joints_s.skipped, notes=notes)


def _read(path: Path, reader, store, jconns, pconns, names, opts: BagOptions, pose_type: str):
    """One pass over the two topics: (joint stream, pose stream, the tf frame pairs seen)."""
    joints_s, poses_s = _Stream(opts.joint_topic, len(names)), _Stream(opts.pose_topic, 7)
    index_of: dict = {}  # JointState names -> their indices in the chain's order
    pairs: set = set()
    jids = {c.id for c in jconns}
    max_rows = _robot_log.MAX_ROWS  # counted as read: a bag's metadata.yaml may under-claim
    it = reader.messages(connections=jconns + pconns)
    while True:
        try:
            conn, _, raw = next(it)
        except StopIteration:
            break
        except Exception as e:
            raise ValueError(f"{path}: cannot read the bag: {_one_line(e)}") from None
        s = joints_s if conn.id in jids else poses_s
        s.n_messages += 1
        if s.n_messages > max_rows:
            _too_many(path, s, max_rows, jconns if s is joints_s else pconns)
        try:
            msg = store.deserialize_cdr(raw, conn.msgtype)
        except Exception as e:
            raise ValueError(f"{path}: topic {s.topic}, message {s.n_messages}: cannot be deserialised as "
                             f"{conn.msgtype}: {_one_line(e)}") from None
        if s is joints_s:
            key = tuple(msg.name)
            idx = index_of.get(key, False)
            if idx is False:
                try:
                    idx = match_joints(key, names, opts.joint_prefix)
                except ValueError as e:
                    if _names_arm_joint(key, names, opts.joint_prefix):
                        raise ValueError(f"{path}: topic {s.topic}, message {s.n_messages}: {e}") from None
                    idx = None  # none of the arm's joints: another device's (a gripper's) JointState
                    if s.first_skipped is None:
                        s.first_skipped = (s.n_messages, str(e), key)
                if len(index_of) < 1000:
                    index_of[key] = idx
            if idx is None:
                s.skipped += 1
                continue
            if joints_s.columns is None:
                joints_s.columns = [key[i] for i in idx]
            pos = msg.position
            if len(pos) != len(key):
                raise ValueError(f"{path}: topic {s.topic}, message {s.n_messages}: {len(pos)} position(s) for "
                                 f"{len(key)} joint name(s); a JointState has one position per name")
            s.stamps.append(_stamp(msg.header))
            s.index.append(s.n_messages)
            s.rows.frombytes(np.asarray(pos, dtype=np.float64)[idx].tobytes())
        elif pose_type == TF_MESSAGE:
            for tr in msg.transforms:
                parent, child = tr.header.frame_id.lstrip("/"), tr.child_frame_id.lstrip("/")
                if parent == opts.parent_frame and child == opts.child_frame:
                    _pose_row(s, tr.header, tr.transform.translation, tr.transform.rotation)
                elif len(pairs) < 1000:
                    pairs.add((parent, child))
            if len(s.stamps) > max_rows:  # a TFMessage may hold several transforms of the frames
                _too_many(path, s, max_rows, pconns)
        else:
            if pose_type == POSE_STAMPED:
                frames = ((msg.header.frame_id, opts.parent_frame, "parent_frame"),)
                p, o = msg.pose.position, msg.pose.orientation
            else:
                frames = ((msg.header.frame_id, opts.parent_frame, "parent_frame"),
                          (msg.child_frame_id, opts.child_frame, "child_frame"))
                p, o = msg.transform.translation, msg.transform.rotation
            for got, want, key in frames:
                if want and got.lstrip("/") != want:
                    have = got.lstrip("/") or "''"
                    raise ValueError(f"{path}: topic {s.topic}, message {s.n_messages}: frame {got!r} is not "
                                     f"recording.bag.{key}={want!r}: set recording.bag.{key}={have} "
                                     f"(and recording.base_offset / tcp_offset to bring it to the robot's base / "
                                     f"tool0), or '' for any frame")
            _pose_row(s, msg.header, p, o)
    if not len(joints_s.stamps) and joints_s.first_skipped is not None:  # no message named the arm's joints
        no, why, _ = joints_s.first_skipped
        raise ValueError(f"{path}: topic {joints_s.topic}, message {no}: {why}")
    return joints_s, poses_s, pairs


def _too_many(path: Path, s: _Stream, max_rows: int, conns) -> None:
    claimed = sum(c.msgcount for c in conns)
    what = "messages" if s.n_messages > max_rows else "samples"
    raise ValueError(f"{path}: topic {s.topic}, message {s.n_messages}: more than {max_rows} {what} "
                     f"(ur10fd.io.robot_log.MAX_ROWS; the bag's metadata counts {claimed} messages): split the bag")


def _names_arm_joint(names: Sequence[str], robot_names: Sequence[str], prefix: str) -> bool:
    """Whether a JointState's ``names`` hold any of the arm's joints by :func:`match_joints`' rule
    (``prefix + name``; with ``prefix=""`` also a name that ends with it)."""
    want = {prefix + r for r in robot_names}
    return any(n in want or (not prefix and any(n.endswith(r) for r in robot_names)) for n in names)


def _pose_row(s: _Stream, header, p, o) -> None:
    s.stamps.append(_stamp(header))
    s.rows.extend((p.x, p.y, p.z, o.x, o.y, o.z, o.w))


def _checked(path: Path, s: _Stream, what: str) -> tuple[np.ndarray, np.ndarray]:
    """The stream's stamps and rows, refusing an empty topic, a stamp that does not increase and
    a number that is not finite."""
    key = "joint_topic" if what == "joint" else "pose_topic"
    t, v = s.arrays()
    if s.n_messages == 0:
        raise ValueError(f"{path}: topic {s.topic} (recording.bag.{key}) has no messages")
    if not len(t):
        return t, v  # a /tf without the frames: refused by the caller, naming the frames there are
    unit = "message" if what == "joint" else "pose"
    # a row's number: the topic's message for the joints (skipped messages counted), the pose's for the poses
    index = np.frombuffer(s.index, dtype=np.int64) if what == "joint" else None
    of = s.n_messages if what == "joint" else len(t)

    def no(k: int) -> int:
        return int(index[k]) if index is not None else k + 1

    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        k = int(back[0]) + 1
        raise ValueError(f"{path}: topic {s.topic}, {unit} {no(k)} of {of}: header stamp {_ns(t[k])} does not "
                         f"increase (the previous one: {_ns(t[k - 1])}); the stamps must increase strictly")
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if bad.size:
        k = int(bad[0])
        col = int(np.flatnonzero(~np.isfinite(v[k]))[0])
        if what == "joint":
            field_ = f"the position of {s.columns[col]}" if s.columns else f"joint {col + 1}"
        else:
            field_ = ("position.x", "position.y", "position.z", "orientation.x", "orientation.y", "orientation.z",
                      "orientation.w")[col]
        raise ValueError(f"{path}: topic {s.topic}, {unit} {no(k)} of {of}: {field_} is {float(v[k, col])!r}, not a "
                         f"finite number")
    return t, v


def _ns(ns) -> str:
    ns = int(ns)
    return f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d} s"


def _check_reach(path: Path, topic: str, T: torch.Tensor, reach_m: Optional[float], rows: np.ndarray) -> None:
    r, far, limit, what = _checks.far_positions(T, reach_m)  # the rule of diagnose() and the CSV logs
    if far.numel():
        k = int(far[0])
        med = float(r.median())
        hint = ("; a ROS pose is in metres (REP 103): is it mm? check recording.base_offset" if med > limit else "")
        raise ValueError(f"{path}: topic {topic}, pose {int(rows[k]) + 1}: position {float(r[k]):.4g} m from the robot "
                         f"base is beyond {what} (median {med:.4g} m){hint}")


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------
def _stamps_ns(t: np.ndarray) -> np.ndarray:
    sec = np.floor(t)
    return sec.astype(np.int64) * 1_000_000_000 + np.rint((t - sec) * 1e9).astype(np.int64)


def write_bag(path: str | Path, t_s, q_rad, pose, joint_names: Sequence[str] = UR_JOINT_NAMES, *,
              storage: str = "sqlite3", joint_order: Optional[Sequence] = None, joint_prefix: str = "",
              extra_joints: Sequence[str] = (), pose_type: str = "PoseStamped", joint_topic: str = "/joint_states",
              pose_topic: Optional[str] = None, parent_frame: str = "base", child_frame: str = "tool0_controller",
              time_offset_s=0.0, jitter_s: float = 0.0, seed: int = 0, receive_delay_s: float = 5e-4) -> Path:
    """Write a ROS 2 bag (a directory) of what ur_robot_driver and a tracker would record: a
    ``sensor_msgs/msg/JointState`` on ``joint_topic`` per sample (names ``joint_prefix + name``, in
    ``joint_order`` (indices or names of ``joint_names``; default the chain's), then ``extra_joints``
    at 0; positions ``q_rad`` (N, dof) rad, velocities their finite differences, efforts 0) stamped
    ``t_s`` (N,) s, and a pose per sample on ``pose_topic`` (default by ``pose_type``:
    :data:`DEFAULT_POSE_TOPICS`): ``pose`` (N, 4, 4) m as a ``PoseStamped`` (frame_id
    ``parent_frame``), a ``TransformStamped`` (``parent_frame`` -> ``child_frame``) or a
    ``TFMessage`` (that transform and a static-looking ``base_link`` -> ``base`` in each message),
    stamped ``t_s + time_offset_s`` (a number or (N,) s) plus a uniform jitter in
    ``[-jitter_s, jitter_s]`` (``seed``). Both messages of sample k are received (the bag's time)
    ``receive_delay_s`` after ``t_s[k]``, in the samples' order. ``storage``: sqlite3 (``.db3``) or mcap. Returns ``path``."""
    _, store = _rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = Path(path)
    if path.exists():
        raise ValueError(f"path {str(path)!r} exists: write_bag writes a new bag directory")
    if storage not in STORAGES:
        raise ValueError(f"storage={storage!r} is not allowed: must be one of {', '.join(STORAGES)}")
    if pose_type not in POSE_TYPE_NAMES:
        raise ValueError(f"pose_type={pose_type!r} is not allowed: must be one of {', '.join(POSE_TYPE_NAMES)}")
    t = np.asarray(torch.as_tensor(t_s, dtype=torch.float64), dtype=np.float64).reshape(-1)
    q = np.asarray(torch.as_tensor(q_rad, dtype=torch.float64), dtype=np.float64)
    T = np.asarray(torch.as_tensor(pose, dtype=torch.float64), dtype=np.float64)
    names = list(joint_names)
    n, dof = t.shape[0], len(names)
    if q.shape != (n, dof) or T.shape != (n, 4, 4):
        raise ValueError(f"q_rad {tuple(q.shape)} and pose {tuple(T.shape)} must be ({n}, {dof}) and ({n}, 4, 4) for "
                         f"{n} times and {dof} joint names")
    if n < 1 or not np.all(np.diff(t) > 0):
        raise ValueError("t_s must be at least one strictly increasing time (s)")
    order = list(range(dof)) if joint_order is None else [names.index(j) if isinstance(j, str) and j in names else j
                                                          for j in joint_order]
    if sorted(order) != list(range(dof)):
        raise ValueError(f"joint_order={list(joint_order)!r} is not allowed: must order all {dof} joints "
                         f"(indices 0..{dof - 1} or joint names)")
    offset = np.broadcast_to(np.asarray(time_offset_s, dtype=np.float64), (n,))
    jitter = np.random.default_rng(seed).uniform(-jitter_s, jitter_s, n) if jitter_s else np.zeros(n)
    jt = _stamps_ns(t)
    pt = jt + np.rint((offset + jitter) * 1e9).astype(np.int64)
    delay = int(round(receive_delay_s * 1e9))
    qd = np.gradient(q, t, axis=0) if n > 1 else np.zeros_like(q)
    from pytorch_kinematics.transforms import matrix_to_quaternion

    quat = matrix_to_quaternion(torch.from_numpy(T[:, :3, :3].copy())).numpy()  # w x y z
    ty = store.types
    Time, Header = ty["builtin_interfaces/msg/Time"], ty["std_msgs/msg/Header"]
    JointState = ty[JOINT_STATE]
    Vector3, Quaternion, Point = ty["geometry_msgs/msg/Vector3"], ty["geometry_msgs/msg/Quaternion"], \
        ty["geometry_msgs/msg/Point"]
    Pose, PoseStamped, Transform = ty["geometry_msgs/msg/Pose"], ty[POSE_STAMPED], ty["geometry_msgs/msg/Transform"]
    TransformStamped, TFMessage = ty[TRANSFORM_STAMPED], ty[TF_MESSAGE]

    def header(ns: int, frame: str):
        return Header(stamp=Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000)), frame_id=frame)

    js_names = [joint_prefix + names[i] for i in order] + list(extra_joints)
    zeros = np.zeros(len(extra_joints))
    msgtype = POSE_TYPE_NAMES[pose_type]
    topic = pose_topic or DEFAULT_POSE_TOPICS[pose_type]
    # received (the bag's time) in the order of the samples, each ``receive_delay_s`` after its nominal
    # time ``t_s``: an offset or a jitter is the pose stamps' (a tracker's clock), not the order
    events = [(int(jt[k]) + delay, which, k) for k in range(n) for which in (0, 1)]
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    flip = Quaternion(x=0.0, y=0.0, z=1.0, w=0.0)  # base_link -> base: pi about z (ur_description)
    with Writer(path, version=9, storage_plugin=plugin) as w:
        cj = w.add_connection(joint_topic, JOINT_STATE, typestore=store)
        cp = w.add_connection(topic, msgtype, typestore=store)
        for recv, which, k in events:
            if which == 0:
                msg = JointState(header=header(int(jt[k]), ""), name=js_names,
                                 position=np.concatenate((q[k, order], zeros)),
                                 velocity=np.concatenate((qd[k, order], zeros)), effort=np.zeros(len(js_names)))
                w.write(cj, recv, store.serialize_cdr(msg, JOINT_STATE))
                continue
            x, y, z = (float(v) for v in T[k, :3, 3])
            qw, qx, qy, qz = (float(v) for v in quat[k])
            h = header(int(pt[k]), parent_frame)
            if pose_type == "PoseStamped":
                msg = PoseStamped(header=h, pose=Pose(position=Point(x=x, y=y, z=z),
                                                       orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)))
            else:
                tr = TransformStamped(header=h, child_frame_id=child_frame,
                                      transform=Transform(translation=Vector3(x=x, y=y, z=z),
                                                          rotation=Quaternion(x=qx, y=qy, z=qz, w=qw)))
                if pose_type == "TFMessage":
                    other = TransformStamped(header=header(int(pt[k]), "base_link"), child_frame_id="base",
                                             transform=Transform(translation=Vector3(x=0.0, y=0.0, z=0.0),
                                                                 rotation=flip))
                    msg = TFMessage(transforms=[other, tr])
                else:
                    msg = tr
            w.write(cp, recv, store.serialize_cdr(msg, msgtype))
    return path


def simulate_bag(path: str | Path, plant: Plant, trajectory: Trajectory, sample_hz: float, joints, t0_s: float = 0.0,
                 tcp_offset: Sequence[float] = (0.0,) * 6, base_offset: Sequence[float] = (0.0,) * 6,
                 **write_kw) -> Path:
    """The bag of a scenario, as :func:`ur10fd.io.robot_log.simulate_log` writes its CSV log (the
    same plant output, times ``t0_s`` + the study's sample times): the JointState holds the
    commanded joints (what the encoders read for a fault they cannot see), the pose topic the
    plant's measured pose through the given offsets. ``write_kw``: :func:`write_bag`'s options."""
    s = plant.along(trajectory, sample_hz, joint_mask(joints, plant.dof)[None], torch.Generator().manual_seed(0))
    B = pose_vector_to_matrix(torch.tensor(list(base_offset), dtype=torch.float64))
    tool = pose_vector_to_matrix(torch.tensor(list(tcp_offset), dtype=torch.float64))
    T_log = invert_pose(B) @ s.pose.to(torch.float64) @ tool
    t = s.t_s.to(torch.float64) + t0_s
    return write_bag(path, t, s.q_cmd_rad, T_log, plant.robot.joint_names, **write_kw)
