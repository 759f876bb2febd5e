"""Robot logs: read the recordings of ``ur_rtde`` and of UR's RTDE client, and simulate them.

Both write one header line of column names then one line per sample, vectors spread over
``<name>_0 .. <name>_k`` columns: ``ur_rtde``'s ``RTDEReceiveInterface.startFileRecording`` with
commas, UR's own RTDE client (``record.py``, ``csv_writer``) with spaces. The monitor takes

- the time from ``timestamp`` (seconds, strictly increasing; or ``time_unit`` ms, us, ns),
- the commanded joints from ``target_q_0..5`` (rad),
- the measured pose from ``actual_TCP_pose_0..5`` (x, y, z in m and a rotation vector in rad),
  or from another column set (an external tracker) with its own format: ``rotvec``,
  ``quat_wxyz`` or ``quat_xyzw``, position in m or mm.

``actual_TCP_pose`` is the controller's own forward kinematics of ``actual_q``: it shows a fault
that the joint encoders see; a fault the encoders cannot see (a calibration offset) needs an
external measurement of the pose, which is what the tracker column set is for.

The pose is brought to the frame the network was trained in (ur10fd's base -> tool0):
``T = base_offset @ T_log @ inverse(tcp_offset)``, both pose vectors ``[x, y, z m, rx, ry, rz]``,
identity by default.

A tracker that writes its own file (``recording.pose_log``: its own rate and clock) is read with
the joints of this log by :func:`ur10fd.io.tracker.read_streams` (``read_log`` hands it over): the
joints interpolated at the tracker's times.

A log is read one line at a time (a line longer than :data:`MAX_LINE_BYTES` is refused before it
is read whole, the data lines are bounded by :data:`MAX_ROWS`) and checked for what a log from the
wrong recorder or with the wrong settings looks like: a byte that is not UTF-8, positions beyond
the arm's reach (mm read as m) or all within a few mm (m read as mm), a median period outside
1 Hz .. 10 kHz (ms, us or ns read as s), a rotation vector longer than 2 pi (degrees). Each
refusal is one ``ValueError`` line naming the file (and the line, the column or the key to set).
A gap in time (a step longer than ``gap_factor`` median periods) is recorded, not refused:
:attr:`RobotLog.gaps`, :meth:`RobotLog.gap_spanning`.

:func:`simulate_log` writes such a log from a scenario, through the package's own stages
(trajectory -> fault injection -> ``robot.fk`` of the faulted joints), so tests need no robot.
"""

from __future__ import annotations

import io
import math
import re
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, List, NamedTuple, Optional, Sequence

import numpy as np
import torch

from ur10fd import _checks
from ur10fd.sim.faults import joint_mask
from ur10fd.sim.rotations import invert_pose, matrix_to_rotvec, pose_vector_to_matrix, rotvec_to_matrix
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import Trajectory

DELIMITERS = {"comma": ",", "space": " "}
POSE_FORMATS = ("rotvec", "quat_wxyz", "quat_xyzw")
#: ``recording.joints``: the RTDE joints read (the encoders' ``actual_q``, the commanded ``target_q``)
JOINT_SOURCES = ("actual_q", "target_q")
#: ``recording.position_unit``: metres per unit
POSITION_UNITS = {"m": 1.0, "mm": 1e-3}
#: ``recording.time_unit``: ticks per second
TIME_UNITS = {"s": 1.0, "ms": 1e3, "us": 1e6, "ns": 1e9}

#: Longest line read (bytes, line ending excluded; ``recording.max_line_bytes``): a UR log line of
#: 100 columns is ~2 KB; a longer line is refused before it is read whole.
MAX_LINE_BYTES = 64 * 1024
#: Most data lines read: 5.5 h at 500 Hz, ~1 GB of parsed numbers for the monitor's 13 columns.
MAX_ROWS = 10_000_000
#: A time step longer than this many median periods is a gap (``recording.gap_factor``).
GAP_FACTOR = 5.0
#: Median sample periods a robot log can have (s): 10 kHz .. 1 Hz; UR controllers record at
#: 125 Hz (CB3) or 500 Hz (e-Series). Outside it the time unit is wrong (``recording.time_unit``).
PERIOD_RANGE_S = (1e-4, 1.0)
#: Without ``reach_m``, a position farther than this from the robot base (m) is refused (the rule's
#: home: :mod:`ur10fd._checks`, shared with ``Diagnoser.check_inputs``).
MAX_POSITION_M = _checks.MAX_POSITION_M
#: With ``reach_m``, a position farther than ``REACH_MARGIN * reach_m`` is refused.
REACH_MARGIN = _checks.REACH_MARGIN
#: With ``position_unit=mm``, a log whose positions all lie within this many units of its origin
#: is in metres.
MIN_POSITION_MM = 5.0
#: A rotation vector (rad) longer than this is not one (any rotation has one of norm <= pi).
MAX_ROTVEC_RAD = 2 * math.pi + 1e-6

_BOM = b"\xef\xbb\xbf"
_NOT_UTF8 = re.compile("[\udc80-\udcff]")  # the bytes surrogateescape could not decode


class Gap(NamedTuple):
    """A gap in a log's time stamps: no sample between row ``index - 1`` and row ``index``."""

    index: int  # row (0-based, as in RobotLog.t_s) of the first sample after the gap
    t_before_s: float  # time of the last sample before it (s, as recorded)
    t_after_s: float  # time of the first sample after it
    length_s: float  # t_after_s - t_before_s


@dataclass
class RobotLog:
    """A recorded log. t_s (N,) seconds as recorded (``recording.time_unit`` applied); q_cmd_rad
    (N, dof); pose (N, 4, 4) metres in ur10fd's base -> tool0 frame (offsets applied); float64.

    ``gaps``: every time step longer than ``gap_factor`` median periods, as :class:`Gap` tuples
    ``(index, t_before_s, t_after_s, length_s)`` in row order (empty for a regular log); such a log
    is read, not refused: a detection delay or a window that spans a gap is not the diagnoser's
    (:meth:`gap_spanning`). ``period_s``: the median time step (s)."""

    path: str
    t_s: torch.Tensor
    q_cmd_rad: torch.Tensor
    pose: torch.Tensor
    columns: list
    delimiter: str
    gaps: List[Gap] = field(default_factory=list)
    period_s: float = float("nan")
    time_unit: str = "s"

    @property
    def sample_hz(self) -> float:
        """Mean rate of the time stamps (gaps included; ``1 / period_s`` is the median rate)."""
        n = self.t_s.shape[0]
        return float((n - 1) / (self.t_s[-1] - self.t_s[0])) if n > 1 else float("nan")

    def gap_spanning(self, t0_s: float, t1_s: float, relative: bool = False) -> Optional[Gap]:
        """The first gap that the interval ``[t0_s, t1_s]`` overlaps (a time without samples inside
        it), or None. Times as recorded, or from the first sample with ``relative=True`` (the
        monitor's time, :class:`ur10fd.online.sources.PoseLogSource`)."""
        lo, hi = sorted((float(t0_s), float(t1_s)))
        if relative and len(self):
            lo, hi = lo + float(self.t_s[0]), hi + float(self.t_s[0])
        return next((g for g in self.gaps if g.t_before_s < hi and g.t_after_s > lo), None)

    def __len__(self) -> int:
        return self.t_s.shape[0]


def _get(fmt, key, default):
    if fmt is None:
        return default
    if isinstance(fmt, dict):
        return fmt.get(key, default)
    return getattr(fmt, key, default)


def _choice(key: str, value, allowed) -> str:
    if value not in allowed:
        raise ValueError(f"recording.{key}={value!r} is not allowed: must be one of {', '.join(allowed)}")
    return value


def _number(key: str, value, low: float, allowed: str) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > low
    if not ok:
        raise ValueError(f"recording.{key}={value!r} is not allowed: must be {allowed}")
    return value


def _show(s: str, n: int = 40) -> str:
    """A column name for a one-line message: as is if printable and short, else its repr."""
    short = s if len(s) <= n else s[:n] + "..."
    return short if short.isprintable() else repr(short)


def _cell(s: str, n: int = 40) -> str:
    """A cell for a one-line message: its repr, cut to ``n`` characters."""
    return repr(s) if len(s) <= n else repr(s[:n]) + "..."


def pose_column_names(value, pose_format: str, key: str = "pose_columns") -> list[str]:
    """The pose's columns: a prefix ``p`` (``p_0 .. p_5``, ``.. p_6`` for a quaternion) or a list of
    the 6 (``rotvec``: x y z rx ry rz) or 7 (a quaternion: x y z then its 4 numbers in
    ``pose_format``'s order) column names; a bad value raises one line naming ``recording.<key>``."""
    n = 6 if pose_format == "rotvec" else 7
    if isinstance(value, str) and value and value.isprintable():
        return [f"{value}_{j}" for j in range(n)]
    items = list(value) if isinstance(value, (list, tuple)) or hasattr(value, "__iter__") and not isinstance(
        value, (str, bytes, dict)) else None
    if items is None or len(items) != n or not all(isinstance(c, str) and c and c.isprintable() for c in items) \
            or len(set(items)) != n:
        order = "x, y, z, rx, ry, rz" if n == 6 else f"x, y, z, {'qw, qx, qy, qz' if pose_format == 'quat_wxyz' else 'qx, qy, qz, qw'}"
        shown = items if items is not None else value
        raise ValueError(f"recording.{key}={shown!r} is not allowed with recording.pose_format={pose_format}: must be a "
                         f"column prefix (p: p_0 .. p_{n - 1}) or a list of {n} distinct column names ({order})")
    return items


def joint_prefix(fmt) -> str:
    """The joints' column prefix: ``recording.joints`` (``actual_q`` | ``target_q``) if set, else
    ``actual_q`` with a tracker's file (``recording.pose_log``), else ``recording.q_columns``.
    ``joints`` and a ``q_columns`` other than the default that disagree are refused in one line."""
    joints, q_cols = _get(fmt, "joints", None), _get(fmt, "q_columns", "target_q")
    if joints is None:
        return "actual_q" if _get(fmt, "pose_log", None) else q_cols
    _choice("joints", joints, JOINT_SOURCES)
    if q_cols not in ("target_q", joints):
        raise ValueError(f"recording.joints={joints} and recording.q_columns={q_cols} disagree: set one of them")
    return joints


def read_log(path: str | Path, fmt=None, dof: int = 6, reach_m: Optional[float] = None,
             joint_names: Optional[Sequence[str]] = None, robot=None) -> RobotLog:
    """Read a ``ur_rtde`` (comma) or RTDE client (space) recording.

    A directory or a ``.mcap`` / ``.db3`` file is a ROS 2 bag, read by :func:`ur10fd.io.rosbag.read_bag`
    (``fmt.bag``: its topics, frames and tolerance), its joints matched by ``joint_names`` (the
    robot's; None: the UR names).

    ``fmt``: a :class:`ur10fd.config.monitor.RecordingConfig` (or a dict / None for the defaults);
    besides its keys, ``time_unit`` (s | ms | us | ns), ``gap_factor`` and ``max_line_bytes`` are read
    if present. ``reach_m``: the arm's reach (UR10: 1.3 m); a position farther than 1.5 times it from
    the base is refused (without it: farther than 5 m).

    The file is read one line at a time, never more than :data:`MAX_LINE_BYTES` of a line. A bad log
    raises a one-line ``ValueError`` naming the file and, where there is one, the line and the
    column: a cell that is not a finite number, time that does not increase, a line too long, a byte
    that is not UTF-8, positions in mm read as m (or m as mm), time in ms/us/ns read as s. A gap in
    time is not refused: it is recorded in :attr:`RobotLog.gaps`.

    The joints and the pose are checked by the rules of :mod:`ur10fd._checks` that
    ``Diagnoser.check_inputs`` applies (:func:`check_motion`): every commanded joint within the
    limits of ``robot`` (a :class:`ur10fd.sim.robot.Robot`; without one, one turn each way), with a
    "looks like degrees" hint; with ``robot``, its reach bounds the positions (unless ``reach_m`` is
    given) and the FK of the commanded joints must be near the measured positions.
    """
    path = Path(path)
    if _get(fmt, "pose_log", None):  # the pose from a tracker's own file: two streams
        from ur10fd.io.tracker import read_streams

        return read_streams(path, _get(fmt, "pose_log", None), fmt, dof=dof, reach_m=reach_m,
                            joint_names=joint_names, robot=robot)
    from ur10fd.io.rosbag import is_bag, read_bag  # here: rosbag imports this module

    if path.is_dir() or is_bag(path):
        return read_bag(path, joint_names, fmt, reach_m, dof=dof, robot=robot)
    if not path.is_file():
        raise ValueError(f"log {str(path)!r} does not exist")
    delim_name = _choice("delimiter", _get(fmt, "delimiter", "auto"), ("auto", *DELIMITERS))
    pose_format = _choice("pose_format", _get(fmt, "pose_format", "rotvec"), POSE_FORMATS)
    pos_unit = _choice("position_unit", _get(fmt, "position_unit", "m"), tuple(POSITION_UNITS))
    time_unit = _choice("time_unit", _get(fmt, "time_unit", "s"), tuple(TIME_UNITS))
    gap_factor = _number("gap_factor", _get(fmt, "gap_factor", GAP_FACTOR), 1.0, "a number > 1 (median periods)")
    max_line = max_line_bytes(fmt)
    reach_m = _reach(robot, reach_m)
    time_col = _get(fmt, "time_column", "timestamp")
    q_col = joint_prefix(fmt)
    pose_value = _get(fmt, "pose_columns", "actual_TCP_pose")
    pose_cols = pose_column_names(pose_value, pose_format)
    pose_what = pose_value if isinstance(pose_value, str) else ", ".join(pose_cols)
    wanted = [time_col] + [f"{q_col}_{j}" for j in range(dof)] + pose_cols
    header, split, data, line_no = read_table(path, wanted, time_unit, delim_name, max_line)
    t_s = data[:, 0] if time_unit == "s" else data[:, 0] / TIME_UNITS[time_unit]
    period, gaps = _timing(path, t_s, data[:, 0], time_col, time_unit, gap_factor)
    pv = data[:, 1 + dof:]
    pos = pv[:, :3] * POSITION_UNITS[pos_unit] if pos_unit != "m" else pv[:, :3]
    R = _rotations(path, pv, pose_format, pose_cols, line_no)
    T = torch.zeros(data.shape[0], 4, 4, dtype=torch.float64)
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, pos, 1.0
    B = pose_vector_to_matrix(_pose_vector("base_offset", _get(fmt, "base_offset", [0.0] * 6)))
    tool = pose_vector_to_matrix(_pose_vector("tcp_offset", _get(fmt, "tcp_offset", [0.0] * 6)))
    T = B @ T @ invert_pose(tool)
    _check_positions(path, T, pv[:, :3], pose_cols, pos_unit, reach_m, line_no)
    check_motion(path, data[:, 1:1 + dof], T, robot, lambda k, j: f"line {line_no[k]}, column {q_col}_{j}",
                 lambda k: f"line {line_no[k]}", f"columns {q_col}_0..{dof - 1} and {pose_what}",
                 "recording.q_columns, recording.base_offset, recording.tcp_offset")
    return RobotLog(str(path), t_s, data[:, 1:1 + dof], T, header, "comma" if split.delim == "," else "space",
                    gaps, period, time_unit)


def max_line_bytes(fmt) -> int:
    """The checked ``recording.max_line_bytes``."""
    max_line = _get(fmt, "max_line_bytes", MAX_LINE_BYTES)
    if isinstance(max_line, bool) or not isinstance(max_line, int) or max_line < 1:
        raise ValueError(f"recording.max_line_bytes={max_line!r} is not allowed: must be an integer >= 1")
    return max_line


def read_table(path: Path, wanted: list[str], time_unit: str, delim_name: str = "auto",
               max_line: int = MAX_LINE_BYTES, keys: str = "", what: str = "log"):
    """(header, splitter, data (N, len(wanted)) float64, line numbers (N,)) of a delimited text file
    whose first wanted column is its time (strictly increasing), read one line at a time by the
    rules of :func:`read_log`. ``keys``: the keys to set, said after missing columns."""
    try:
        with open(path, "rb") as raw:
            bom = raw.read(3) == _BOM  # a spreadsheet's BOM is not part of the header
            if not bom:
                raw.seek(0)
            with io.TextIOWrapper(raw, encoding="utf-8", errors="surrogateescape", newline="") as fh:
                lines = _lines(path, fh, max_line, len(_BOM) if bom else 0)
                header, split = _header(path, lines, wanted, delim_name, keys)
                data, line_no = _rows(path, lines, header, split, wanted, time_unit)
    except OSError as e:
        raise ValueError(f"{path}: cannot read the {what}: {e.strerror or type(e).__name__}") from None
    return header, split, data, line_no


def columns_text(cols: Sequence[str]) -> str:
    """``columns p_3..p_5`` for consecutive columns of a prefix, else ``columns x, y, z``."""
    cols = list(cols)
    stem, _, first = cols[0].rpartition("_")
    if len(cols) > 1 and stem and first.isdigit() and cols == [f"{stem}_{int(first) + j}" for j in range(len(cols))]:
        return f"columns {stem}_{first}..{int(first) + len(cols) - 1}"
    return "columns " + ", ".join(_show(c) for c in cols)


def _reach(robot, reach_m: Optional[float]) -> Optional[float]:
    """The checked ``reach_m``, or without it the reach of ``robot`` (None without either)."""
    if reach_m is not None:
        return _number("reach_m", reach_m, 0.0, "a reach > 0 m")
    return _checks.reach_bound_m(robot) if robot is not None else None


def check_limits(path, q: torch.Tensor, robot, joint_at) -> None:
    """Every joint of ``q`` (N, dof) rad within the limits of ``robot`` (without one, one turn each
    way), or one ``ValueError`` line naming ``path`` and ``joint_at(k, j)`` (row k, joint j)."""
    lower, upper = _checks.joint_limits(robot, q.shape[1])
    hit = _checks.outside_limits(q, lower, upper)
    if hit is not None:
        k, j = hit
        raise ValueError(f"{path}: {joint_at(k, j)}: {_checks.limits_message(q, k, j, lower, upper, robot)}")


def check_motion(path, q: torch.Tensor, T: torch.Tensor, robot, joint_at, sample_at, what: str, keys: str) -> None:
    """A log's commanded joints ``q`` (N, dof) rad and poses ``T`` (N, 4, 4) by the rules of
    :mod:`ur10fd._checks` (those of ``Diagnoser.check_inputs``): every joint within the limits of
    ``robot`` (:func:`~ur10fd._checks.joint_limits`; without a robot one turn each way), then with a
    robot the FK of the joints near the measured positions (:func:`~ur10fd._checks.inconsistency`).
    One ``ValueError`` line naming ``path`` and the place: ``joint_at(k, j)`` (row k, joint j),
    ``sample_at(k)`` (row k); ``what``: the columns / topics, ``keys``: the keys to check."""
    check_limits(path, q, robot, joint_at)
    if robot is None:
        return
    bad = _checks.inconsistency(q, T, robot)
    if bad is not None:
        med, limit, k = bad
        raise ValueError(f"{path}: {what}: {_checks.consistency_message(med, limit, robot)} (worst: {sample_at(k)}; "
                         f"check {keys})")


def _pose_vector(key: str, v) -> torch.Tensor:
    v = list(v)
    if len(v) != 6 or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v):
        raise ValueError(f"recording.{key}={v!r} is not allowed: must be a pose vector of 6 numbers "
                         f"[x, y, z m, rx, ry, rz rad]")
    return torch.tensor([float(x) for x in v], dtype=torch.float64)


def _lines(path: Path, fh, max_bytes: int, offset: int) -> Iterator[tuple[int, str]]:
    """(line number, text without its line ending) of each line of ``fh`` (a text stream with
    ``errors="surrogateescape"`` and ``newline=""``: ``\\n``, ``\\r\\n`` and ``\\r`` end a line), one at
    a time. A line longer than ``max_bytes`` is refused after reading ``max_bytes + 2`` characters
    of it; a byte that is not UTF-8 is refused with its line and offset (``offset``: the file's
    offset of the stream's first byte)."""
    lineno = 0
    while True:
        s = fh.readline(max_bytes + 2)
        if not s:
            return
        lineno += 1
        text = s[:-1] if s[-1] == "\n" else s
        if text and text[-1] == "\r":
            text = text[:-1]
        ascii_ = s.isascii()
        nbytes = len(text) if ascii_ else len(text.encode("utf-8", "surrogateescape"))
        if nbytes > max_bytes:
            raise ValueError(f"{path}: line {lineno}: longer than {max_bytes} bytes (a UR log line of 100 columns "
                             f"is ~2 KB): not a robot log, or raise recording.max_line_bytes")
        if not ascii_:
            bad = _NOT_UTF8.search(text)
            if bad:
                col = len(text[:bad.start()].encode("utf-8", "surrogateescape"))
                raise ValueError(f"{path}: line {lineno}, byte {col + 1} (offset {offset + col} in the file): "
                                 f"0x{ord(bad.group()) - 0xDC00:02x} is not UTF-8 text; a robot log is ASCII")
        offset += len(s) if ascii_ else len(s.encode("utf-8", "surrogateescape"))
        yield lineno, text


class _Splitter:
    def __init__(self, delim: str):
        self.delim = delim

    def __call__(self, ln: str) -> list[str]:
        return [c.strip() for c in ln.split(",")] if self.delim == "," else ln.split()

    def cells(self, ln: str) -> list[str]:
        """The cells, unstripped (``float`` ignores the blanks around a number, as ``strip`` does)."""
        return ln.split(",") if self.delim == "," else ln.split()


def _header(path: Path, lines: Iterator[tuple[int, str]], wanted: list[str],
            delim_name: str, keys: str = "") -> tuple[list[str], _Splitter]:
    """(the header's columns, the line splitter) from the first non-blank line; refuses missing
    columns."""
    lineno, text = next(((n, ln) for n, ln in lines if ln.strip()), (None, None))
    if text is None:
        raise ValueError(f"{path}: empty log; expected a header line with {wanted[0]!r}")
    delim = ("," if "," in text else " ") if delim_name == "auto" else DELIMITERS[delim_name]
    split = _Splitter(delim)
    header = split(text)
    missing = [c for c in wanted if c not in header]
    if missing:
        sep = "comma" if delim == "," else "space"
        raise ValueError(f"{path}: line {lineno} (header, {sep}-separated): missing column(s) "
                         f"{', '.join(missing)}; found {len(header)} column(s): {', '.join(_show(h) for h in header[:8])}"
                         f"{' ...' if len(header) > 8 else ''}{'; ' + keys if keys else ''}")
    return header, split


def _rows(path: Path, lines: Iterator[tuple[int, str]], header: list[str], split: _Splitter,
          wanted: list[str], time_unit: str) -> tuple[torch.Tensor, array]:
    """(N, len(wanted)) float64 of the data lines and their line numbers (N,); every cell finite,
    time increasing. Holds the parsed numbers and one line."""
    idx = [header.index(c) for c in wanted]
    ncol, max_rows = len(header), MAX_ROWS
    values, line_no = array("d"), array("q")
    prev_t = -math.inf
    cells_of, isfinite = split.cells, math.isfinite
    for lineno, ln in lines:
        if not ln or ln.isspace():
            continue
        cells = cells_of(ln)
        if len(cells) != ncol:
            raise ValueError(f"{path}: line {lineno}: {len(cells)} value(s) but the header has {ncol} columns")
        try:
            vals = [float(cells[i]) for i in idx]
            ok = isfinite(sum(vals))  # a NaN or an inf makes the sum non-finite
        except ValueError:
            ok = False
        if not ok:
            vals = _numbers(path, lineno, cells, wanted, idx)
        if vals[0] <= prev_t:
            raise ValueError(f"{path}: line {lineno}, column {wanted[0]!r}: time {vals[0]!r} {time_unit} does not "
                             f"increase (previous line: {prev_t!r} {time_unit})")
        if len(line_no) >= max_rows:
            raise ValueError(f"{path}: line {lineno}: more than {max_rows} data lines "
                             f"(ur10fd.io.robot_log.MAX_ROWS): split the log")
        prev_t = vals[0]
        values.extend(vals)
        line_no.append(lineno)
    if len(line_no) < 2:
        raise ValueError(f"{path}: {len(line_no)} data line(s); a log needs at least 2")
    data = torch.from_numpy(np.frombuffer(values, dtype=np.float64)).reshape(len(line_no), len(wanted))
    return data, line_no


def _numbers(path: Path, lineno: int, cells: list[str], wanted: list[str], idx: list[int]) -> list[float]:
    """The wanted cells of a line one by one: refuses the first that is not a finite number."""
    vals = []
    for c, i in zip(wanted, idx):
        cell = cells[i].strip()
        try:
            v = float(cell)
        except ValueError:
            raise ValueError(f"{path}: line {lineno}, column {c!r}: {_cell(cell)} is not a number") from None
        if not math.isfinite(v):
            raise ValueError(f"{path}: line {lineno}, column {c!r}: {_cell(cell)} is not finite (NaN or inf)")
        vals.append(v)
    return vals  # all finite: their sum overflowed


def _timing(path: Path, t_s: torch.Tensor, t_raw: torch.Tensor, time_col: str, unit: str,
            gap_factor: float, what: str = "a robot log", key: str = "time_unit",
            rates: str = "UR: 125 or 500 Hz") -> tuple[float, List[Gap]]:
    """The median period (s) and the gaps; refuses a median period no robot log has, suggesting
    the time unit that would give a plausible one."""
    dt = torch.diff(t_s)
    period = float(dt.median())
    lo, hi = PERIOD_RANGE_S
    if not lo <= period < hi:
        step = float(torch.diff(t_raw).median())
        fits = [u for u, k in TIME_UNITS.items() if lo <= step / k < hi]
        best = min(fits, key=lambda u: abs(math.log(step / TIME_UNITS[u] / 4e-3)), default=None)  # nearest 250 Hz
        hint = f"looks like {best}: set recording.{key}={best}" if best else "not a time in s, ms, us or ns"
        in_s = f" = {period:.4g} s" if unit != "s" else ""
        raise ValueError(f"{path}: column {time_col!r}: median time step {step:.4g} {unit}{in_s} ({1 / period:.4g} Hz) "
                         f"with recording.{key}={unit}, but {what} is sampled at 1 Hz .. 10 kHz "
                         f"({rates}): {hint}")
    big = torch.nonzero(dt > gap_factor * period).flatten().tolist()
    gaps = [Gap(i + 1, float(t_s[i]), float(t_s[i + 1]), float(t_s[i + 1] - t_s[i])) for i in big]
    return period, gaps


def _check_positions(path: Path, T: torch.Tensor, p_raw: torch.Tensor, pose_cols: Sequence[str], unit: str,
                     reach_m: Optional[float], line_no) -> None:
    """Refuses positions beyond the arm's reach (mm read as m: the hint says so) and, with
    ``position_unit=mm``, positions that all lie within a few mm of the origin (m read as mm)."""
    cols = columns_text(pose_cols[:3])
    r, far, limit, what = _checks.far_positions(T, reach_m)  # NaN too
    if far.numel():
        k = int(far[0])
        med = float(r.median())
        if med > limit:
            hint = ("looks like mm: set recording.position_unit=mm" if unit == "m" else
                    "check recording.position_unit and recording.base_offset")
            raise ValueError(f"{path}: {cols}: the median position is {med:.4g} m from the robot base (line "
                             f"{line_no[k]}: {float(r[k]):.4g} m), beyond {what}: {hint}")
        raise ValueError(f"{path}: line {line_no[k]}, {cols}: position {float(r[k]):.4g} m from the robot base is "
                         f"beyond {what}")
    if unit == "mm":
        far_raw = float(torch.linalg.vector_norm(p_raw, dim=-1).max())
        if far_raw < MIN_POSITION_MM:
            raise ValueError(f"{path}: {cols}: every position is within {far_raw:.3g} mm of the origin with "
                             f"recording.position_unit=mm: looks like m: set recording.position_unit=m")
    if not bool(torch.isfinite(T).all()):
        k = int(torch.nonzero(~torch.isfinite(T).flatten(1).all(-1)).flatten()[0])
        raise ValueError(f"{path}: line {line_no[k]}: the pose is not finite")


def _rotations(path: Path, pv: torch.Tensor, pose_format: str, pose_cols: Sequence[str], line_no) -> torch.Tensor:
    """(N, 3, 3) rotations of the pose columns (a rotation vector or a unit quaternion)."""
    if pose_format == "rotvec":
        r = pv[:, 3:6]
        norm = torch.linalg.vector_norm(r, dim=-1)
        bad = torch.nonzero(~(norm <= MAX_ROTVEC_RAD)).flatten()
        if bad.numel():
            k = int(bad[0])
            degrees = float(norm.median()) > MAX_ROTVEC_RAD
            hint = ": looks like degrees; the rotation vector must be in rad" if degrees else ""
            raise ValueError(f"{path}: line {line_no[k]}, {columns_text(pose_cols[3:6])}: rotation vector of norm "
                             f"{float(norm[k]):.4g} rad > 2 pi is not a rotation vector{hint}")
        return rotvec_to_matrix(r)
    from pytorch_kinematics.transforms import quaternion_to_matrix

    quat = pv[:, 3:7] if pose_format == "quat_wxyz" else pv[:, [6, 3, 4, 5]]
    norm = torch.linalg.vector_norm(quat, dim=-1)
    bad = torch.nonzero(~((norm - 1).abs() <= 1e-3)).flatten()
    if bad.numel():
        k = int(bad[0])
        raise ValueError(f"{path}: line {line_no[k]}, {columns_text(pose_cols[3:7])}: quaternion norm "
                         f"{float(norm[k]):.4g} is not 1")
    return quaternion_to_matrix(quat / norm[:, None])


# --------------------------------------------------------------------------------------------
# Simulating
# --------------------------------------------------------------------------------------------
def simulate_log(path: str | Path, plant: Plant, trajectory: Trajectory, sample_hz: float, joints, delimiter: str = "comma", t0_s: float = 0.0,
                 tcp_offset: Sequence[float] = (0.0,) * 6, base_offset: Sequence[float] = (0.0,) * 6,
                 extra_columns: bool = True) -> Path:
    """Write the log a UR arm would record for a scenario: ``timestamp`` (``t0_s`` + the study's
    sample times), ``target_q`` (commanded), ``actual_q`` (faulted), ``actual_TCP_pose`` (the
    plant's measured pose, as a pose vector, through the given TCP and base offsets, so that
    :func:`read_log` with the same offsets gives back the plant's pose).

    ``delimiter``: ``comma`` (ur_rtde) or ``space`` (UR's RTDE client). Numbers are written with
    17 significant digits, so a round trip is exact to the last bit of the text.
    """
    if delimiter not in DELIMITERS:
        raise ValueError(f"delimiter={delimiter!r} is not allowed: must be one of {', '.join(DELIMITERS)}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    s = plant.along(trajectory, sample_hz, joint_mask(joints, plant.dof)[None], torch.Generator().manual_seed(0))
    t, q_cmd, q_act, T = s.t_s, s.q_cmd_rad, s.q_true_rad, s.pose.to(torch.float64)
    B = pose_vector_to_matrix(torch.tensor(list(base_offset), dtype=torch.float64))
    tool = pose_vector_to_matrix(torch.tensor(list(tcp_offset), dtype=torch.float64))
    T_log = invert_pose(B) @ T @ tool
    pose = torch.cat((T_log[:, :3, 3], matrix_to_rotvec(T_log[:, :3, :3])), -1)
    dof = plant.dof
    cols = (["timestamp"] + [f"target_q_{j}" for j in range(dof)] + [f"actual_q_{j}" for j in range(dof)]
            + [f"actual_TCP_pose_{j}" for j in range(6)])
    if extra_columns:  # what a typical recording also holds; the reader ignores them
        cols += [f"target_qd_{j}" for j in range(dof)] + ["robot_mode"]
    sep = DELIMITERS[delimiter]
    fmtf = lambda v: format(float(v), ".17g")  # noqa: E731
    with open(path, "w", newline="") as fh:
        fh.write(sep.join(cols) + "\n")
        qd = (q_cmd[-1] - q_cmd[0]) / trajectory.duration_s
        for k in range(t.shape[0]):
            vals = [t0_s + float(t[k])] + q_cmd[k].tolist() + q_act[k].tolist() + pose[k].tolist()
            if extra_columns:
                vals += qd.tolist() + [7]
            fh.write(sep.join(fmtf(v) if not isinstance(v, int) else str(v) for v in vals) + "\n")
    return path
