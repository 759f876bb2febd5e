"""Robot logs: read the recordings of ``ur_rtde`` and of UR's RTDE client, and simulate them.

Both write one header line of column names then one line per sample, vectors spread over
``<name>_0 .. <name>_k`` columns: ``ur_rtde``'s ``RTDEReceiveInterface.startFileRecording`` with
commas, UR's own RTDE client (``record.py``, ``csv_writer``) with spaces. The monitor takes

- the time from ``timestamp`` (seconds, strictly increasing),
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

:func:`simulate_log` writes such a log from a scenario, through the package's own stages
(trajectory -> fault injection -> ``robot.fk`` of the faulted joints), so tests need no robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import torch

from ur10fd.sim.faults import joint_mask
from ur10fd.sim.rotations import invert_pose, matrix_to_rotvec, pose_vector_to_matrix, rotvec_to_matrix
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import Trajectory

DELIMITERS = {"comma": ",", "space": " "}


# --------------------------------------------------------------------------------------------
# Rotation vectors (UR's pose convention), batched
# --------------------------------------------------------------------------------------------
@dataclass
class RobotLog:
    """A recorded log. t_s (N,) seconds as recorded; q_cmd_rad (N, dof); pose (N, 4, 4) metres in
    ur10fd's base -> tool0 frame (offsets applied); float64."""

    path: str
    t_s: torch.Tensor
    q_cmd_rad: torch.Tensor
    pose: torch.Tensor
    columns: list
    delimiter: str

    @property
    def sample_hz(self) -> float:
        """Mean rate of the time stamps."""
        n = self.t_s.shape[0]
        return float((n - 1) / (self.t_s[-1] - self.t_s[0])) if n > 1 else float("nan")

    def __len__(self) -> int:
        return self.t_s.shape[0]


def _get(fmt, key, default):
    if fmt is None:
        return default
    if isinstance(fmt, dict):
        return fmt.get(key, default)
    return getattr(fmt, key, default)


def read_log(path: str | Path, fmt=None, dof: int = 6) -> RobotLog:
    """Read a ``ur_rtde`` (comma) or RTDE client (space) recording.

    ``fmt``: a :class:`ur10fd.config.monitor.RecordingConfig` (or a dict / None for the defaults).
    A bad log raises a one-line ``ValueError`` naming the file, the line and the column.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"log {str(path)!r} does not exist")
    pose_format = _get(fmt, "pose_format", "rotvec")
    time_col, pose_prefix = _get(fmt, "time_column", "timestamp"), _get(fmt, "pose_columns", "actual_TCP_pose")
    wanted = ([time_col] + [f"{_get(fmt, 'q_columns', 'target_q')}_{j}" for j in range(dof)]
              + [f"{pose_prefix}_{j}" for j in range(6 if pose_format == "rotvec" else 7)])
    with open(path, newline="", encoding="utf-8-sig") as fh:  # utf-8-sig: a spreadsheet's BOM is not part of the header
        lines = fh.read().splitlines()
    first, header, split = _header(path, lines, wanted, _get(fmt, "delimiter", "auto"))
    data = _rows(path, lines, first, header, split, wanted)
    pv = data[:, 1 + dof:]
    pos = pv[:, :3] * (1e-3 if _get(fmt, "position_unit", "m") == "mm" else 1.0)
    R = _rotations(path, pv, pose_format, pose_prefix, first)
    T = torch.zeros(data.shape[0], 4, 4, dtype=torch.float64)
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, pos, 1.0
    B = pose_vector_to_matrix(torch.tensor(list(_get(fmt, "base_offset", [0.0] * 6)), dtype=torch.float64))
    tool = pose_vector_to_matrix(torch.tensor(list(_get(fmt, "tcp_offset", [0.0] * 6)), dtype=torch.float64))
    T = B @ T @ invert_pose(tool)
    return RobotLog(str(path), data[:, 0], data[:, 1:1 + dof], T, header, "comma" if split.delim == "," else "space")


class _Splitter:
    def __init__(self, delim: str):
        self.delim = delim

    def __call__(self, ln: str) -> list[str]:
        return [c.strip() for c in ln.split(",")] if self.delim == "," else ln.split()


def _header(path: Path, lines: list[str], wanted: list[str], delim_name: str) -> tuple[int, list[str], _Splitter]:
    """(index of the header line, its columns, the line splitter); refuses missing columns."""
    first = next((i for i, ln in enumerate(lines) if ln.strip()), None)
    if first is None:
        raise ValueError(f"{path}: empty log; expected a header line with {wanted[0]!r}")
    delim = ("," if "," in lines[first] else " ") if delim_name == "auto" else DELIMITERS[delim_name]
    split = _Splitter(delim)
    header = split(lines[first])
    missing = [c for c in wanted if c not in header]
    if missing:
        sep = "comma" if delim == "," else "space"
        raise ValueError(f"{path}: line {first + 1} (header, {sep}-separated): missing column(s) "
                         f"{', '.join(missing)}; found {len(header)} column(s): {', '.join(header[:8])}"
                         f"{' ...' if len(header) > 8 else ''}")
    return first, header, split


def _rows(path: Path, lines: list[str], first: int, header: list[str], split: _Splitter,
          wanted: list[str]) -> torch.Tensor:
    """(N, len(wanted)) float64 of the data lines; every cell finite, time increasing."""
    idx = [header.index(c) for c in wanted]
    rows: list[list[float]] = []
    prev_t = -math.inf
    for lineno, ln in enumerate(lines[first + 1:], start=first + 2):
        if not ln.strip():
            continue
        cells = split(ln)
        if len(cells) != len(header):
            raise ValueError(f"{path}: line {lineno}: {len(cells)} value(s) but the header has {len(header)} columns")
        vals = []
        for c, i in zip(wanted, idx):
            try:
                v = float(cells[i])
            except ValueError:
                raise ValueError(f"{path}: line {lineno}, column {c!r}: {cells[i]!r} is not a number") from None
            if not math.isfinite(v):
                raise ValueError(f"{path}: line {lineno}, column {c!r}: {cells[i]!r} is not finite (NaN or inf)")
            vals.append(v)
        if vals[0] <= prev_t:
            raise ValueError(f"{path}: line {lineno}, column {wanted[0]!r}: time {vals[0]!r} s does not increase "
                             f"(previous line: {prev_t!r} s)")
        prev_t = vals[0]
        rows.append(vals)
    if len(rows) < 2:
        raise ValueError(f"{path}: {len(rows)} data line(s); a log needs at least 2")
    return torch.tensor(rows, dtype=torch.float64)


def _rotations(path: Path, pv: torch.Tensor, pose_format: str, pose_prefix: str, first: int) -> torch.Tensor:
    """(N, 3, 3) rotations of the pose columns (a rotation vector or a unit quaternion)."""
    if pose_format == "rotvec":
        return rotvec_to_matrix(pv[:, 3:6])
    from pytorch_kinematics.transforms import quaternion_to_matrix

    quat = pv[:, 3:7] if pose_format == "quat_wxyz" else pv[:, [6, 3, 4, 5]]
    norm = torch.linalg.vector_norm(quat, dim=-1)
    bad = torch.nonzero((norm - 1).abs() > 1e-3).flatten()
    if bad.numel():
        k = int(bad[0])
        raise ValueError(f"{path}: line {first + 2 + k}, columns {pose_prefix}_3..6: quaternion norm "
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
