"""Two streams: the joints from the robot, the pose from a tracker (its own file, rate and clock).

An external tracker (laser tracker, motion capture, a camera) measures a *marker*, not ``tool0``,
in *its own frame*, on *its own clock*, at *its own rate*. ``log=joints.csv
recording.pose_log=tracker.csv`` reads the two streams and puts them on one time axis:

- **The joints** (:func:`read_joints`): a ``ur_rtde`` / RTDE client CSV log (``recording.time_column``,
  ``recording.time_unit``; ``recording.joints=actual_q|target_q``, default ``actual_q``: the
  encoders, what the arm did; ``target_q`` leads it by the servo lag) or a ROS 2 bag's JointState
  topic (``recording.bag.joint_topic``: the encoders; ``target_q`` is refused). Time: the robot's
  clock (the controller's ``timestamp``, the bag's header stamps).
- **The pose** (:func:`read_poses`): the tracker's CSV file (``recording.pose_time_column``,
  ``recording.pose_time_unit``, default ``recording.time_unit``; ``recording.pose_columns`` a prefix
  or a list of 6 or 7 column names, ``recording.pose_format=rotvec|quat_wxyz|quat_xyzw``,
  ``recording.position_unit=m|mm``; delimiter detected) or a ROS 2 bag's pose topic
  (``recording.bag.pose_topic``: ``geometry_msgs/PoseStamped``, ``TransformStamped`` or a TF topic,
  frames ``recording.bag.parent_frame`` -> ``child_frame``). The pose is
  ``T_tracker_marker``: the marker in the tracker's frame. Time: the tracker's clock.
- **Clocks** (:func:`align`): ``recording.time_offset_s`` is how far the tracker's clock is ahead of
  the robot's: a pose stamped ``t`` by the tracker was taken at robot time ``t - time_offset_s``
  (default 0: one clock). Every time of the result is robot time.
- **Alignment**: the joints are interpolated at each tracker sample's robot time by the cubic
  Hermite commissioning fits with (:mod:`ur10fd.sim.interpolation`: three-point tangents), between
  the two joint samples around it. Never extrapolated, never across a gap of the joint stream (a
  step longer than ``recording.gap_factor`` of its median periods): such tracker samples are
  dropped, counted (before the joints' first sample, after their last, inside a gap) and said in a
  note (the monitor's warning and ``summary.json`` ``notes``). The tracker's own gaps stay gaps of
  the result (no sample is made up; a sequence model's state restarts there). The interpolation
  errs by at most ``(8/81) h**3 max|q^(3)| + h**4 / 384 max|q^(4)|`` (``h`` the joint period):
  125 Hz and ``|q^(3)| <= 50 rad/s^3``, 2.5e-6 rad (linear: ``h**2 / 8 max|q''|``, 4e-5 rad at 5 rad/s^2).
- **Frames**: ``T_base_tool0 = base_offset @ T_tracker_marker @ inverse(tcp_offset)`` with
  ``recording.base_offset`` the tracker's frame in the robot base and ``recording.tcp_offset`` the
  marker on ``tool0`` (pose vectors ``[x, y, z m, rx, ry, rz rad]``), until a commissioning file
  states them.

The result is a :class:`TrackedLog` (a :class:`~ur10fd.io.robot_log.RobotLog`: ``t_s`` (N,),
``q_cmd_rad`` (N, dof), ``pose`` (N, 4, 4) at the tracker's samples kept), which the monitor reads
as any log. It keeps both streams as read (:attr:`TrackedLog.joints`, :attr:`TrackedLog.tracker`),
so that they can be aligned again under another clock offset or mapping (:func:`align`,
:func:`interpolate_joints`).

Every bad input is one ``ValueError`` line naming the file, the line (or topic and message) and the
key to set: a missing column, time that does not increase, a tracker rate outside 1 Hz .. 10 kHz
(the unit hint), streams that do not overlap under ``time_offset_s`` (with the offset that would
make them start together), fewer than 2 samples left, joints outside the arm's limits, a pose far
from the FK of the joints (the frames).

:func:`simulate_streams` writes the two files of a scenario (the arm's true poses mapped into a
tracker frame through a marker offset, with noise, its own rate, clock offset and dropouts; the
joints' ``target_q`` and the encoders' servo-lagged ``actual_q``), so tests need no robot.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import List, NamedTuple, Optional, Sequence

import numpy as np
import torch

from ur10fd import _checks
from ur10fd.io import robot_log as _rl
from ur10fd.io.robot_log import (
    DELIMITERS,
    GAP_FACTOR,
    PERIOD_RANGE_S,
    POSE_FORMATS,
    POSITION_UNITS,
    TIME_UNITS,
    Gap,
    RobotLog,
    _choice,
    _get,
    _number,
    _pose_vector,
    _reach,
    check_limits,
    check_motion,
    columns_text,
    joint_prefix,
    max_line_bytes,
    pose_column_names,
    read_table,
)
from ur10fd.sim.faults import joint_mask
from ur10fd.sim.interpolation import JointInterpolator
from ur10fd.sim.plant import Plant
from ur10fd.sim.rotations import invert_pose, matrix_to_rotvec, pose_vector_to_matrix, rotvec_to_matrix
from ur10fd.sim.trajectory import Trajectory

log = logging.getLogger("ur10fd.io.tracker")

#: :func:`interpolate_joints`' status of a tracker sample
KEPT, BEFORE, AFTER, IN_GAP = 0, 1, 2, 3
#: The largest ``recording.time_offset_s`` (s): a day; clocks further apart are not one run's.
MAX_TIME_OFFSET_S = 86400.0
#: Rates a tracker can have (what the refusal of an implausible median period says).
TRACKER_RATES = "motion capture and laser trackers: 10 Hz .. 1 kHz"


@dataclass
class JointStream:
    """The joints as the robot recorded them. ``t_s`` (M,) s, robot clock; ``q_rad`` (M, dof);
    ``source``: what they are (``actual_q``, ``target_q``, a bag's JointState topic); ``rows`` (M,)
    the file's line numbers (a bag: the topic's message numbers); ``gaps``: steps longer than
    ``gap_factor`` median periods (:class:`~ur10fd.io.robot_log.Gap`); ``period_s`` the median step."""

    path: str
    t_s: torch.Tensor
    q_rad: torch.Tensor
    source: str
    rows: np.ndarray
    row_kind: str  # "line" | "message"
    gaps: List[Gap]
    period_s: float
    columns: list
    delimiter: str
    topic: str = ""

    def where(self, k: int) -> str:
        """Row k in a refusal: ``line 12`` or ``topic /joint_states, message 12``."""
        return f"line {int(self.rows[k])}" if self.row_kind == "line" else f"topic {self.topic}, message {int(self.rows[k])}"

    def __len__(self) -> int:
        return self.t_s.shape[0]


@dataclass
class PoseStream:
    """The tracker's poses as it recorded them. ``t_s`` (N,) s, the tracker's clock; ``pose`` (N, 4, 4)
    m: the marker (``child``) in the tracker's frame (``frame``); ``rows`` (N,) the file's line
    numbers (a bag: the pose's number on its topic); ``what``: its columns or topic; ``gaps``,
    ``period_s`` as :class:`JointStream`'s."""

    path: str
    t_s: torch.Tensor
    pose: torch.Tensor
    rows: np.ndarray
    row_kind: str  # "line" | "pose"
    what: str
    gaps: List[Gap]
    period_s: float
    frame: str = "tracker"
    child: str = "marker"
    topic: str = ""

    def where(self, k: int) -> str:
        return f"line {int(self.rows[k])}" if self.row_kind == "line" else f"topic {self.topic}, pose {int(self.rows[k])}"

    def __len__(self) -> int:
        return self.t_s.shape[0]


@dataclass
class TrackedLog(RobotLog):
    """A log of two streams (:func:`read_streams`): one row per tracker sample kept, on the robot's
    clock. ``t_s`` (N,) robot time (the tracker's stamp - ``time_offset_s``); ``q_cmd_rad`` (N, dof)
    the joints (``joint_source``) interpolated there; ``pose`` (N, 4, 4) the tracker's pose mapped
    to ur10fd's base -> tool0 (``base_offset``, ``tcp_offset``); ``period_s``, ``gaps``: the
    tracker's. ``path``: the joints' file, ``pose_path`` the tracker's.

    ``tracker_t_s`` (N,) the kept samples' stamps on the tracker's clock; ``tracker_index`` (N,)
    their rows in :attr:`tracker` (``tracker.pose[tracker_index]``: their raw ``T_tracker_marker``);
    ``tracker_rows`` (N,) their lines in the file (or pose numbers); ``qd_rad_s`` (N, dof) the joints' velocity there (the slope of
    the interpolated step); ``dropped_before``, ``dropped_after``, ``dropped_in_gaps``: tracker
    samples dropped (no extrapolation, no interpolation across a joint gap); ``joints``,
    ``tracker``: both streams as read (:class:`JointStream`, :class:`PoseStream`)."""

    pose_path: str = ""
    joint_source: str = ""
    time_offset_s: float = 0.0
    tracker_t_s: torch.Tensor = field(default_factory=lambda: torch.zeros(0, dtype=torch.float64))
    tracker_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    tracker_index: torch.Tensor = field(default_factory=lambda: torch.zeros(0, dtype=torch.int64))
    qd_rad_s: torch.Tensor = field(default_factory=lambda: torch.zeros(0, 0, dtype=torch.float64))
    dropped_before: int = 0
    dropped_after: int = 0
    dropped_in_gaps: int = 0
    base_offset: tuple = (0.0,) * 6
    tcp_offset: tuple = (0.0,) * 6
    joints: Optional[JointStream] = None
    tracker: Optional[PoseStream] = None
    notes: list = field(default_factory=list)

    @property
    def dropped(self) -> int:
        return self.dropped_before + self.dropped_after + self.dropped_in_gaps

    @property
    def streams(self) -> dict:
        """What ``summary.json`` says of the two streams (``streams``)."""
        j, p = self.joints, self.tracker
        return {
            "clock": "robot (tracker stamp - time_offset_s)", "time_offset_s": self.time_offset_s,
            "joints": {"path": self.path, "source": self.joint_source, "n": len(j), "period_s": j.period_s,
                       "t_first_s": float(j.t_s[0]), "t_last_s": float(j.t_s[-1]), "gaps": len(j.gaps)},
            "tracker": {"path": self.pose_path, "what": p.what, "frame": f"{p.frame} -> {p.child}", "n": len(p),
                        "period_s": p.period_s, "t_first_s": float(p.t_s[0]), "t_last_s": float(p.t_s[-1]),
                        "gaps": len(p.gaps)},
            "kept": len(self), "dropped_before": self.dropped_before, "dropped_after": self.dropped_after,
            "dropped_in_gaps": self.dropped_in_gaps,
            "pose_frame": "base -> tool0 = base_offset @ (tracker -> marker) @ inverse(tcp_offset)",
            "base_offset": list(self.base_offset), "tcp_offset": list(self.tcp_offset)}


# --------------------------------------------------------------------------------------------
# Options
# --------------------------------------------------------------------------------------------
def time_offset(fmt) -> float:
    """The checked ``recording.time_offset_s`` (s; how far the tracker's clock is ahead of the robot's)."""
    v = _get(fmt, "time_offset_s", 0.0)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or abs(v) > MAX_TIME_OFFSET_S:
        raise ValueError(f"recording.time_offset_s={v!r} is not allowed: must be a number of seconds within "
                         f"+-{MAX_TIME_OFFSET_S:g} (how far the tracker's clock is ahead of the robot's)")
    return float(v)


def pose_time_unit(fmt) -> str:
    """``recording.pose_time_unit`` (the tracker's time column), or ``recording.time_unit`` if unset."""
    unit = _get(fmt, "pose_time_unit", None)
    if unit is None:
        return _choice("time_unit", _get(fmt, "time_unit", "s"), tuple(TIME_UNITS))
    return _choice("pose_time_unit", unit, tuple(TIME_UNITS))


def _gap_factor(fmt) -> float:
    return _number("gap_factor", _get(fmt, "gap_factor", GAP_FACTOR), 1.0, "a number > 1 (median periods)")


def _is_bag(path: Path) -> bool:
    from ur10fd.io.rosbag import is_bag

    return path.is_dir() or is_bag(path)


def _period_gaps(t_s: torch.Tensor, gap_factor: float) -> tuple[float, List[Gap]]:
    dt = torch.diff(t_s)
    period = float(dt.median())
    big = torch.nonzero(dt > gap_factor * period).flatten().tolist()
    return period, [Gap(i + 1, float(t_s[i]), float(t_s[i + 1]), float(t_s[i + 1] - t_s[i])) for i in big]


def _bag_rate(path: Path, topic: str, period: float, what: str) -> None:
    lo, hi = PERIOD_RANGE_S
    if not lo <= period < hi:
        raise ValueError(f"{path}: topic {topic}: median time step {period:.4g} s ({1 / period:.4g} Hz) of {what}, "
                         f"but it must be sampled at 1 Hz .. 10 kHz")


def _seconds(ns: np.ndarray) -> torch.Tensor:
    return torch.from_numpy((ns // 1_000_000_000).astype(np.float64) + (ns % 1_000_000_000) / 1e9)


# --------------------------------------------------------------------------------------------
# Reading each stream
# --------------------------------------------------------------------------------------------
def read_joints(path: str | Path, fmt=None, dof: int = 6, joint_names: Optional[Sequence[str]] = None,
                robot=None) -> JointStream:
    """The robot's joint stream: an RTDE CSV log's ``recording.time_column`` and
    ``recording.joints`` columns (``<joints>_0 .. <joints>_{dof-1}``, rad; default ``actual_q``), or
    a ROS 2 bag's JointState topic (matched by name; ``recording.joints=target_q`` is refused: a
    JointState holds the encoders' positions). Every joint within the limits of ``robot``."""
    path = Path(path)
    gap_factor = _gap_factor(fmt)
    if _is_bag(path):
        from ur10fd.io.rosbag import _robot_names, bag_options, bag_streams

        if _get(fmt, "joints", None) == "target_q":
            raise ValueError(f"recording.joints=target_q is not allowed with the ROS 2 bag {path}: its JointState "
                             f"positions are the encoders' (actual_q); target_q is in an RTDE CSV log")
        names = _robot_names(joint_names, dof)
        opts = bag_options(_get(fmt, "bag", None))
        st = bag_streams(path, names, opts, joints=True, poses=False)
        t_s = _seconds(st.joint_t_ns)
        rows = np.frombuffer(st.joints.index, dtype=np.int64).copy()
        if len(t_s) < 2:
            raise ValueError(f"{path}: topic {opts.joint_topic}: {len(t_s)} joint state(s); the joints need at least 2")
        period, gaps = _period_gaps(t_s, gap_factor)
        _bag_rate(path, opts.joint_topic, period, "the joint states")
        js = JointStream(str(path), t_s, torch.from_numpy(st.q.copy()), opts.joint_topic, rows, "message", gaps,
                         period, list(st.joints.columns), "bag", opts.joint_topic)
        if st.joints.skipped:
            log.warning("%s: %d JointState messages on %s name none of the arm's joints: skipped", path,
                        st.joints.skipped, opts.joint_topic)
    else:
        if not path.is_file():
            raise ValueError(f"log {str(path)!r} does not exist")
        delim = _choice("delimiter", _get(fmt, "delimiter", "auto"), ("auto", *DELIMITERS))
        unit = _choice("time_unit", _get(fmt, "time_unit", "s"), tuple(TIME_UNITS))
        time_col, prefix = _get(fmt, "time_column", "timestamp"), joint_prefix(fmt)
        wanted = [time_col] + [f"{prefix}_{j}" for j in range(dof)]
        header, split, data, line_no = read_table(path, wanted, unit, delim, max_line_bytes(fmt),
                                                  "check recording.time_column and recording.joints")
        t_s = data[:, 0] if unit == "s" else data[:, 0] / TIME_UNITS[unit]
        period, gaps = _rl._timing(path, t_s, data[:, 0], time_col, unit, gap_factor)
        js = JointStream(str(path), t_s, data[:, 1:].contiguous(), prefix, np.frombuffer(line_no, dtype=np.int64).copy(),
                         "line", gaps, period, header, "comma" if split.delim == "," else "space")
    cols = js.columns if js.row_kind == "message" else [f"{js.source}_{j}" for j in range(dof)]
    check_limits(path, js.q_rad, robot, lambda k, j: f"{js.where(k)}, " + (
        f"the position of {cols[j]}" if js.row_kind == "message" else f"column {cols[j]}"))
    return js


def read_poses(path: str | Path, fmt=None) -> PoseStream:
    """The tracker's pose stream (the marker in the tracker's frame, on its clock): a CSV file
    (``recording.pose_time_column``, ``pose_time_unit``, ``pose_columns``, ``pose_format``,
    ``position_unit``; the delimiter detected) or a ROS 2 bag's ``recording.bag.pose_topic``."""
    path = Path(path)
    gap_factor = _gap_factor(fmt)
    if _is_bag(path):
        from pytorch_kinematics.transforms import quaternion_to_matrix

        from ur10fd.io.rosbag import bag_options, bag_streams

        opts = bag_options(_get(fmt, "bag", None))
        st = bag_streams(path, [], opts, joints=False, poses=True)
        t_s = _seconds(st.pose_t_ns)
        if len(t_s) < 2:
            raise ValueError(f"{path}: topic {opts.pose_topic}: {len(t_s)} pose(s); the tracker needs at least 2")
        period, gaps = _period_gaps(t_s, gap_factor)
        _bag_rate(path, opts.pose_topic, period, "the poses")
        pv = st.pose_rows
        qv = torch.from_numpy(pv[:, [6, 3, 4, 5]].copy())  # w x y z
        T = torch.zeros(len(t_s), 4, 4, dtype=torch.float64)
        T[:, :3, :3] = quaternion_to_matrix(qv / torch.linalg.vector_norm(qv, dim=-1, keepdim=True))
        T[:, :3, 3], T[:, 3, 3] = torch.from_numpy(pv[:, :3].copy()), 1.0
        return PoseStream(str(path), t_s, T, np.arange(1, len(t_s) + 1), "pose", f"topic {opts.pose_topic}", gaps,
                          period, opts.parent_frame or "tracker", opts.child_frame or "marker", opts.pose_topic)
    if not path.is_file():
        raise ValueError(f"recording.pose_log={str(path)!r} does not exist: must be the tracker's file (CSV) or a "
                         f"ROS 2 bag")
    pose_format = _choice("pose_format", _get(fmt, "pose_format", "rotvec"), POSE_FORMATS)
    pos_unit = _choice("position_unit", _get(fmt, "position_unit", "m"), tuple(POSITION_UNITS))
    unit = pose_time_unit(fmt)
    unit_key = "pose_time_unit" if _get(fmt, "pose_time_unit", None) is not None else "time_unit"
    time_col = _get(fmt, "pose_time_column", "time")
    if not isinstance(time_col, str) or not time_col or not time_col.isprintable():
        raise ValueError(f"recording.pose_time_column={time_col!r} is not allowed: must be the tracker file's time "
                         f"column name")
    cols = pose_column_names(_get(fmt, "pose_columns", "actual_TCP_pose"), pose_format)
    header, split, data, line_no = read_table(
        path, [time_col] + cols, unit, "auto", max_line_bytes(fmt),
        f"set recording.pose_time_column and recording.pose_columns to the tracker's columns (a prefix, or a list "
        f"such as [x,y,z,{'qw,qx,qy,qz' if pose_format == 'quat_wxyz' else 'qx,qy,qz,qw' if pose_format == 'quat_xyzw' else 'rx,ry,rz'}]"
        f" in recording.pose_format={pose_format}'s order)", "tracker's file")
    t_s = data[:, 0] if unit == "s" else data[:, 0] / TIME_UNITS[unit]
    period, gaps = _rl._timing(path, t_s, data[:, 0], time_col, unit, gap_factor, "a tracker", unit_key, TRACKER_RATES)
    pv = data[:, 1:]
    raw_p = pv[:, :3]
    if pos_unit == "mm":
        far_raw = float(torch.linalg.vector_norm(raw_p, dim=-1).max())
        if far_raw < _rl.MIN_POSITION_MM:
            raise ValueError(f"{path}: {columns_text(cols[:3])}: every position is within {far_raw:.3g} mm of the "
                             f"tracker's origin with recording.position_unit=mm: looks like m: set "
                             f"recording.position_unit=m")
    R = _rl._rotations(path, pv, pose_format, cols, line_no)
    T = torch.zeros(data.shape[0], 4, 4, dtype=torch.float64)
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, raw_p * POSITION_UNITS[pos_unit], 1.0
    return PoseStream(str(path), t_s, T, np.frombuffer(line_no, dtype=np.int64).copy(), "line", columns_text(cols),
                      gaps, period)


# --------------------------------------------------------------------------------------------
# Alignment
# --------------------------------------------------------------------------------------------
def interpolate_joints(t_joint: np.ndarray, q_joint: np.ndarray, t: np.ndarray,
                       gap_after: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The joints at times ``t`` (N,) s between the joint samples around each (``t_joint`` (M,)
    increasing, ``q_joint`` (M, dof)), by the cubic Hermite commissioning fits with
    (:class:`ur10fd.sim.interpolation.JointInterpolator`): ``(q (N, dof), qd (N, dof) its
    derivative, status (N,))``, status :data:`KEPT`, :data:`BEFORE` (before ``t_joint[0]``),
    :data:`AFTER` (after ``t_joint[-1]``) or :data:`IN_GAP` (strictly inside a step ``i -> i+1``
    with ``gap_after[i]`` True: the tangents never reach across it either). A time on a joint
    sample takes it exactly; q and qd are NaN where status is not KEPT."""
    t_joint, q_joint, t = (np.asarray(a, dtype=np.float64) for a in (t_joint, q_joint, t))
    m = t_joint.shape[0]
    gap_after = np.zeros(m - 1, dtype=bool) if gap_after is None else np.asarray(gap_after, dtype=bool)
    ji = JointInterpolator(t_joint, q_joint, gap_after)
    i = ji.index(t)
    w = (t - t_joint[i]) / (t_joint[i + 1] - t_joint[i])
    status = np.full(t.shape, KEPT, dtype=np.int8)
    status[t < t_joint[0]] = BEFORE
    status[t > t_joint[-1]] = AFTER
    status[(status == KEPT) & (w > 0) & (w < 1) & gap_after[i]] = IN_GAP
    st, tt = ji.stencil(t), torch.from_numpy(t)
    q, qd = ji.at(st, tt).numpy(), ji.rate(st, tt).numpy()
    bad = status != KEPT
    q[bad], qd[bad] = np.nan, np.nan
    return q, qd, status


def _transform(key: str, v) -> tuple[torch.Tensor, tuple]:
    """(the (4, 4) transform, its pose vector) of a pose vector or a (4, 4) rigid transform."""
    if isinstance(v, (torch.Tensor, np.ndarray)) and tuple(v.shape) == (4, 4):
        T = torch.as_tensor(v, dtype=torch.float64).clone()
        try:
            _checks.check_rigid(T[None], key)
        except ValueError as e:
            raise ValueError(f"{key}{str(e)[len(key) + 3:]}") from None  # one transform: no [0]
        vec = torch.cat((T[:3, 3], matrix_to_rotvec(T[:3, :3])))
        return T, tuple(float(x) for x in vec)
    vec = _pose_vector(key, v)
    return pose_vector_to_matrix(vec), tuple(float(x) for x in vec)


def _overlap_message(joints: JointStream, poses: PoseStream, offset: float) -> str:
    a, b = float(poses.t_s[0]) - offset, float(poses.t_s[-1]) - offset
    c, d = float(joints.t_s[0]), float(joints.t_s[-1])
    together = float(poses.t_s[0]) - c
    return (f"{poses.path}: the streams do not overlap: the tracker's samples span robot time {a:.6g} .. {b:.6g} s "
            f"(its stamps minus recording.time_offset_s={offset:g}) and the joints of {joints.path} {c:.6g} .. "
            f"{d:.6g} s; set recording.time_offset_s to how far the tracker's clock is ahead of the robot's (if both "
            f"started together: about {together:.6g})")


def align(joints: JointStream, poses: PoseStream, time_offset_s: float = 0.0,
          base_offset: Sequence[float] = (0.0,) * 6, tcp_offset: Sequence[float] = (0.0,) * 6,
          gap_factor: float = GAP_FACTOR, robot=None, reach_m: Optional[float] = None) -> TrackedLog:
    """The two streams on the robot's clock: each tracker sample at robot time ``stamp -
    time_offset_s``, the joints interpolated there (:func:`interpolate_joints`, no extrapolation,
    not across a joint gap: dropped and counted), the pose mapped to base -> tool0 by
    ``base_offset @ T_tracker_marker @ inverse(tcp_offset)`` (each a pose vector ``[x, y, z m, rx, ry,
    rz rad]`` or a (4, 4) rigid transform). Refused in one line: streams that do
    not overlap, fewer than 2 samples left, positions beyond the arm's reach, a pose far from the FK
    of the joints (``robot``: the rules of :func:`ur10fd.io.robot_log.check_motion`)."""
    B, base_vec = _transform("base_offset", base_offset)
    tool, tcp_vec = _transform("tcp_offset", tcp_offset)
    offset = float(time_offset_s)
    t_robot = poses.t_s - offset
    if float(t_robot[-1]) < float(joints.t_s[0]) or float(t_robot[0]) > float(joints.t_s[-1]):
        raise ValueError(_overlap_message(joints, poses, offset))
    gap_after = np.zeros(len(joints) - 1, dtype=bool)
    gap_after[[g.index - 1 for g in joints.gaps]] = True
    t0 = float(joints.t_s[0])  # relative times: the interpolation weights keep their digits on an epoch clock
    q, qd, status = interpolate_joints((joints.t_s - t0).numpy(), joints.q_rad.numpy(), (t_robot - t0).numpy(),
                                       gap_after)
    keep = status == KEPT
    n_before, n_after, n_gap = (int((status == s).sum()) for s in (BEFORE, AFTER, IN_GAP))
    n_keep = int(keep.sum())
    if n_keep < 2:
        raise ValueError(f"{poses.path}: {n_keep} tracker sample(s) within the joints' time of {joints.path} "
                         f"(recording.time_offset_s={offset:g}; {n_before} before the joints' first sample, {n_after} "
                         f"after their last, {n_gap} inside a gap of theirs); the streams need at least 2 in common")
    idx = torch.from_numpy(np.flatnonzero(keep))
    T = B @ poses.pose[idx] @ invert_pose(tool)
    qk = torch.from_numpy(q[keep])
    trows = poses.rows[keep]
    reach = _reach(robot, reach_m)
    r, far, limit, what = _checks.far_positions(T, reach)
    if far.numel():
        k = int(far[0])
        raise ValueError(f"{poses.path}: {poses.where(int(idx[k]))}: the marker maps to {float(r[k]):.4g} m from the "
                         f"robot base (median {float(r.median()):.4g} m), beyond {what}: check recording.position_unit "
                         f"and recording.base_offset (the tracker's frame in the robot base)")
    left = np.clip(np.searchsorted(joints.t_s.numpy(), t_robot.numpy()[keep], side="right") - 1, 0, len(joints) - 1)
    src = joints.source
    check_motion(poses.path, qk, T, robot,
                 lambda k, j: f"{joints.where(int(left[k]))} of {joints.path} ({src}, joint {j + 1})",
                 lambda k: poses.where(int(idx[k])), f"the joints ({src}) of {joints.path} and the tracker's poses",
                 "recording.base_offset (the tracker's frame in the robot base), recording.tcp_offset (the marker on "
                 "tool0), recording.time_offset_s, recording.joints")
    t_k = t_robot[idx]
    # the tracker's gaps and the holes its dropped samples leave: steps longer than gap_factor of its own periods
    dt = torch.diff(t_k)
    big = torch.nonzero(dt > gap_factor * poses.period_s).flatten().tolist()
    gaps = [Gap(i + 1, float(t_k[i]), float(t_k[i + 1]), float(dt[i])) for i in big]
    notes = []
    dropped = n_before + n_after + n_gap
    if dropped:
        parts = [f"{n} {why}" for n, why in ((n_before, "before the joints' first sample"),
                                             (n_after, "after their last"),
                                             (n_gap, f"inside {len(joints.gaps)} gap(s) of the joint stream"))
                 if n]
        notes.append(f"{dropped} of {len(poses)} tracker samples of {Path(poses.path).name} dropped, with no joints "
                     f"around them to interpolate from ({', '.join(parts)}; recording.time_offset_s={offset:g}): the "
                     f"joints are never extrapolated nor interpolated across a gap")
        log.warning("%s", notes[-1])
    return TrackedLog(joints.path, t_k, qk, T, list(joints.columns), joints.delimiter, gaps, poses.period_s, "s",
                      pose_path=poses.path, joint_source=src, time_offset_s=offset,
                      tracker_t_s=poses.t_s[idx], tracker_rows=trows, tracker_index=idx,
                      qd_rad_s=torch.from_numpy(qd[keep]), dropped_before=n_before, dropped_after=n_after,
                      dropped_in_gaps=n_gap, base_offset=base_vec, tcp_offset=tcp_vec,
                      joints=joints, tracker=poses, notes=notes)


def read_streams(log_path: str | Path, pose_path: str | Path, fmt=None, dof: int = 6, reach_m: Optional[float] = None,
                 joint_names: Optional[Sequence[str]] = None, robot=None) -> TrackedLog:
    """``log=`` (the joints: :func:`read_joints`) and ``recording.pose_log=`` (the tracker:
    :func:`read_poses`) read, checked and aligned (:func:`align`) by ``fmt`` (a
    :class:`ur10fd.config.monitor.RecordingConfig`, a dict or None): ``time_offset_s``,
    ``base_offset``, ``tcp_offset``, ``gap_factor``. Options are checked before either file is read."""
    offset = time_offset(fmt)
    gap_factor = _gap_factor(fmt)
    base = _pose_vector("base_offset", _get(fmt, "base_offset", [0.0] * 6)).tolist()
    tcp = _pose_vector("tcp_offset", _get(fmt, "tcp_offset", [0.0] * 6)).tolist()
    joint_prefix(fmt)
    if not Path(pose_path).exists():
        raise ValueError(f"recording.pose_log={str(pose_path)!r} does not exist: must be the tracker's file (CSV) or "
                         f"a ROS 2 bag")
    if joint_names is None and robot is not None:
        joint_names = robot.joint_names
    joints = read_joints(log_path, fmt, dof, joint_names, robot)
    poses = read_poses(pose_path, fmt)
    return align(joints, poses, offset, base, tcp, gap_factor, robot, reach_m)


# --------------------------------------------------------------------------------------------
# Simulating
# --------------------------------------------------------------------------------------------
@dataclass
class TrackerSpec:
    """A simulated tracker. ``tracker_in_base``: its frame in the robot base, ``marker_in_tool0``: the
    marker on the flange (pose vectors ``[x, y, z m, rx, ry, rz rad]``: what ``recording.base_offset``
    and ``recording.tcp_offset`` must say); ``rate_hz``; ``time_offset_s``: its clock ahead of the
    robot's; ``start_s`` / ``end_s``: the robot time (from the motion's start) of its first / last
    sample (None: the motion's start / end), sampled every ``1 / rate_hz`` from ``start_s``;
    ``position_noise_mm``, ``orientation_noise_deg``: Gaussian, per axis (the orientation's about
    the marker's axes); ``dropout_prob``: each sample lost with this chance; ``dropouts_s``: robot-time
    intervals ``(from, to)`` without samples; the file's ``pose_format``, ``position_unit``,
    ``time_unit``, ``time_column``, ``columns`` (None: x y z and qw qx qy qz, qx qy qz qw or rx ry rz)
    and ``delimiter``; ``seed`` for the noise and the dropouts."""

    tracker_in_base: Sequence[float] = (1.6, -0.9, 0.25, 0.1, -0.2, 2.6)
    marker_in_tool0: Sequence[float] = (0.02, -0.03, 0.06, 0.3, 0.0, 0.5)
    rate_hz: float = 120.0
    time_offset_s: float = 0.0
    start_s: Optional[float] = None
    end_s: Optional[float] = None
    position_noise_mm: float = 0.0
    orientation_noise_deg: float = 0.0
    dropout_prob: float = 0.0
    dropouts_s: Sequence[Sequence[float]] = ()
    pose_format: str = "quat_wxyz"
    position_unit: str = "mm"
    time_unit: str = "s"
    time_column: str = "time"
    columns: Optional[Sequence[str]] = None
    delimiter: str = "comma"
    seed: int = 0

    def column_names(self) -> list[str]:
        if self.columns is not None:
            return list(self.columns)
        rot = {"quat_wxyz": ["qw", "qx", "qy", "qz"], "quat_xyzw": ["qx", "qy", "qz", "qw"],
               "rotvec": ["rx", "ry", "rz"]}[self.pose_format]
        return ["x", "y", "z", *rot]


class SimulatedStreams(NamedTuple):
    """What :func:`simulate_streams` wrote: the two files, the tracker, and the truth."""

    joints_path: Path
    tracker_path: Path
    tracker: TrackerSpec
    servo_lag_s: float
    t0_s: float

    def recording(self) -> dict:
        """The ``recording`` keys that read the two files back (a dict for :func:`read_log`)."""
        tr = self.tracker
        return {"pose_log": str(self.tracker_path), "pose_time_column": tr.time_column,
                "pose_time_unit": tr.time_unit, "pose_columns": tr.column_names(), "pose_format": tr.pose_format,
                "position_unit": tr.position_unit, "time_offset_s": tr.time_offset_s,
                "base_offset": [float(x) for x in tr.tracker_in_base], "tcp_offset": [float(x) for x in tr.marker_in_tool0]}

    def overrides(self) -> list[str]:
        """The same as ``recording.*=`` command-line overrides (with ``log=``)."""
        out = [f"log={self.joints_path}"]
        for k, v in self.recording().items():
            if isinstance(v, list):
                v = "[" + ",".join(repr(x) if isinstance(x, float) else str(x) for x in v) + "]"
            out.append(f"recording.{k}={v}")
        return out


def _write_rows(path: Path, cols: list[str], rows: np.ndarray, sep: str) -> None:
    with open(path, "w", newline="") as fh:
        fh.write(sep.join(cols) + "\n")
        for r in rows:
            fh.write(sep.join(format(float(v), ".17g") for v in r) + "\n")


def simulate_streams(joints_path: str | Path, tracker_path: str | Path, plant: Plant, trajectory: Trajectory,
                     joints_hz: float, joints, tracker: Optional[TrackerSpec] = None, servo_lag_s: float = 0.0,
                     t0_s: float = 0.0, delimiter: str = "comma") -> SimulatedStreams:
    """Write the two files of a scenario: the robot's log and the tracker's.

    The robot's (``joints_path``, as :func:`ur10fd.io.robot_log.simulate_log` writes one, at
    ``joints_hz`` on the study's sample times from ``t0_s`` on the robot's clock): ``timestamp``,
    ``target_q`` (the commanded joints), ``actual_q`` (the encoders: the commanded joints
    ``servo_lag_s`` late; a fault on the ``joints`` (the plant's fault) is one the encoders do not
    see), ``actual_TCP_pose`` (the controller's FK of ``actual_q`` on the nominal arm).

    The tracker's (``tracker_path``, :class:`TrackerSpec`): at its own times, the marker's true pose
    (``plant.true_robot``'s FK of the encoders' joints plus the fault, then the plant's measurement)
    in the tracker's frame, ``inverse(tracker_in_base) @ T_base_tool0 @ marker_in_tool0``, with its
    noise, stamped on its clock (robot time + ``time_offset_s``), without its dropouts. The arm is
    at rest at the motion's ends before its start and after its end."""
    tr = tracker or TrackerSpec()
    _choice("pose_format", tr.pose_format, POSE_FORMATS)
    _choice("position_unit", tr.position_unit, tuple(POSITION_UNITS))
    _choice("time_unit", tr.time_unit, tuple(TIME_UNITS))
    if delimiter not in DELIMITERS or tr.delimiter not in DELIMITERS:
        raise ValueError(f"delimiter={delimiter!r} / tracker.delimiter={tr.delimiter!r} is not allowed: must be one of "
                         f"{', '.join(DELIMITERS)}")
    if not servo_lag_s >= 0 or not tr.rate_hz > 0 or not 0 <= tr.dropout_prob < 1:
        raise ValueError(f"servo_lag_s={servo_lag_s!r} >= 0, tracker.rate_hz={tr.rate_hz!r} > 0 and "
                         f"tracker.dropout_prob={tr.dropout_prob!r} in [0, 1) are required")
    joints_path, tracker_path = Path(joints_path), Path(tracker_path)
    for p in (joints_path, tracker_path):
        p.parent.mkdir(parents=True, exist_ok=True)
    dur = float(trajectory.duration_s)
    mask = joint_mask(joints, plant.dof)

    def encoders(t: torch.Tensor) -> torch.Tensor:  # the joints the encoders read at trajectory time t
        return trajectory.q_rad((t - servo_lag_s).clamp(0.0, dur))

    # ---- the robot's log ----
    t_j, _ = trajectory.sample(joints_hz)
    q_target = trajectory.q_rad(t_j)
    q_actual = encoders(t_j)
    T_ctrl = plant.robot.fk(q_actual)
    tcp = torch.cat((T_ctrl[:, :3, 3], matrix_to_rotvec(T_ctrl[:, :3, :3])), -1)
    dof = plant.dof
    cols = (["timestamp"] + [f"target_q_{j}" for j in range(dof)] + [f"actual_q_{j}" for j in range(dof)]
            + [f"actual_TCP_pose_{j}" for j in range(6)])
    rows = torch.cat(((t_j + t0_s)[:, None], q_target, q_actual, tcp), 1).numpy()
    _write_rows(joints_path, cols, rows, DELIMITERS[delimiter])
    # ---- the tracker's file ----
    start = 0.0 if tr.start_s is None else float(tr.start_s)
    end = dur if tr.end_s is None else float(tr.end_s)
    n = int(math.floor((end - start) * tr.rate_hz + 1e-9)) + 1
    t_k = start + torch.arange(n, dtype=torch.float64) / tr.rate_hz
    rng = np.random.default_rng(tr.seed)
    keep = rng.random(n) >= tr.dropout_prob
    for a, b in tr.dropouts_s:
        keep &= ~((t_k.numpy() >= a) & (t_k.numpy() <= b))
    t_k = t_k[torch.from_numpy(keep)]
    s = plant.run(t_k, encoders(t_k), mask.expand(len(t_k), dof), torch.Generator().manual_seed(tr.seed))
    T_base_tool0 = s.pose.to(torch.float64)
    Bt = pose_vector_to_matrix(torch.tensor([float(x) for x in tr.tracker_in_base], dtype=torch.float64))
    M = pose_vector_to_matrix(torch.tensor([float(x) for x in tr.marker_in_tool0], dtype=torch.float64))
    T = invert_pose(Bt) @ T_base_tool0 @ M
    g = torch.Generator().manual_seed(tr.seed + 1)
    if tr.position_noise_mm:
        T[:, :3, 3] += torch.randn(len(t_k), 3, generator=g, dtype=torch.float64) * tr.position_noise_mm * 1e-3
    if tr.orientation_noise_deg:
        w = torch.randn(len(t_k), 3, generator=g, dtype=torch.float64) * math.radians(tr.orientation_noise_deg)
        T[:, :3, :3] = T[:, :3, :3] @ rotvec_to_matrix(w)
    pos = T[:, :3, 3] / POSITION_UNITS[tr.position_unit]
    if tr.pose_format == "rotvec":
        rot = matrix_to_rotvec(T[:, :3, :3])
    else:
        from pytorch_kinematics.transforms import matrix_to_quaternion

        quat = matrix_to_quaternion(T[:, :3, :3])  # w x y z
        rot = quat if tr.pose_format == "quat_wxyz" else quat[:, [1, 2, 3, 0]]
    stamps = (t_k + t0_s + tr.time_offset_s) * TIME_UNITS[tr.time_unit]
    rows = torch.cat((stamps[:, None], pos, rot), 1).numpy()
    _write_rows(tracker_path, [tr.time_column] + tr.column_names(), rows, DELIMITERS[tr.delimiter])
    return SimulatedStreams(joints_path, tracker_path, tr, float(servo_lag_s), float(t0_s))
