"""The ``file`` trajectory kind: a recorded joint trajectory (CSV or NPZ) interpolated between its
samples (``linear``, or a C1 ``cubic`` with three-point slopes), re-based to t = 0, its columns
ordered by the robot's joint names. Registered on import of :mod:`ur10fd.sim.trajectory`; a bad
file is a one-line ``ValueError`` naming the file, line and column.
"""

from __future__ import annotations

import csv
import math
import zipfile
from pathlib import Path
from typing import Optional

import numpy as np
import torch

from ur10fd import _checks
from ur10fd.sim.interpolation import three_point_tangents
from ur10fd.sim.robot import Robot, joint_label
from ur10fd.sim.trajectory import TRAJECTORIES, Trajectory

_F64 = torch.float64




# --------------------------------------------------------------------------------------------
# file
# --------------------------------------------------------------------------------------------
_UNITS = ("rad", "deg")
_INTERPS = ("linear", "cubic")


@TRAJECTORIES.register("file")
class File(Trajectory):
    """A recorded joint trajectory: a CSV file with header ``t_s,<joint names or q_0..q_{dof-1}>``
    (one row per sample, joint angles in ``unit``: rad or deg), or an NPZ file with arrays ``t_s``
    (N,) and ``q_rad`` (N, dof) (and optionally ``joint_names`` (dof,)). Time must increase
    strictly; it is re-based to start at 0. Columns named by the robot's joint names are put in
    the robot's order; ``q_i`` is joint i. ``interp``: ``linear`` between samples, or ``cubic``
    (a C1 piecewise cubic Hermite, three-point slopes); held at the ends outside the recording.
    With a robot the angles must lie within its position limits."""

    def __init__(self, path: Optional[str] = None, unit: str = "rad", interp: str = "linear",
                 robot: Optional[Robot] = None):
        if path is None or not str(path).strip():
            raise ValueError("path must be given: a CSV (header t_s,<joint names or q_0..q_n>) or NPZ (t_s, q_rad) "
                             "recording of the commanded joints")
        self.path = Path(path).expanduser()
        self.unit = _checks.one_of("unit", unit, _UNITS)
        self.interp = _checks.one_of("interp", interp, _INTERPS)
        if not self.path.is_file():
            raise ValueError(f"path {str(path)!r} is not a file")
        try:
            data = self.path.read_bytes()
        except OSError as exc:
            raise ValueError(f"path {str(path)!r} cannot be read ({exc.strerror or exc})") from None
        if data[:4] == b"PK\x03\x04":
            t, q, where = self._npz(robot)
        else:
            t, q, where = self._csv(data, robot)
        self._check(t, q, where, robot)
        self.dof = q.shape[1]
        self.t0_s = float(t[0])
        self.t_s = torch.as_tensor(t - t[0], dtype=_F64)
        self.samples_rad = torch.as_tensor(q, dtype=_F64)
        self.duration_s = float(self.t_s[-1])
        self._slopes = (torch.from_numpy(three_point_tangents(self.t_s.numpy(), self.samples_rad.numpy()))
                        if self.interp == "cubic" else None)

    # ---- reading ----
    def _where(self) -> str:
        return f"path {str(self.path)!r}"

    def _csv(self, data: bytes, robot):
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise ValueError(f"{self._where()}: not a UTF-8 text CSV or an NPZ file (byte {exc.start})") from None
        rows = [(n, line) for n, line in enumerate(text.splitlines(), 1) if line.strip() and not line.lstrip().startswith("#")]
        if len(rows) < 3:
            raise ValueError(f"{self._where()}: needs a header line and at least 2 samples, has {max(len(rows) - 1, 0)} sample(s)")
        head_line, head = rows[0][0], [c.strip() for c in next(csv.reader([rows[0][1]]))]
        order = self._columns(head, robot, f"{self._where()}, line {head_line}")
        width = len(head)
        values = np.empty((len(rows) - 1, width), dtype=np.float64)
        for r, (n, line) in enumerate(rows[1:]):
            fields = next(csv.reader([line]))
            if len(fields) != width:
                raise ValueError(f"{self._where()}, line {n}: {len(fields)} fields, the header has {width}")
            for c, f in enumerate(fields):
                try:
                    values[r, c] = float(f)
                except ValueError:
                    raise ValueError(f"{self._where()}, line {n}, column {c + 1} ({head[c]}): {f.strip()!r} is not a "
                                     "number") from None
                if not math.isfinite(values[r, c]):
                    raise ValueError(f"{self._where()}, line {n}, column {c + 1} ({head[c]}): {f.strip()} is not finite")
        t = values[:, head.index("t_s")]
        q = values[:, order]
        if self.unit == "deg":
            q = np.deg2rad(q)
        lines = [n for n, _ in rows[1:]]
        cols = [c + 1 for c in order]
        return t, q, lambda r, c=None: (f"{self._where()}, line {lines[r]}" +
                                        ("" if c is None else f", column {cols[c]} ({head[cols[c] - 1]})"))

    def _columns(self, head: list[str], robot, where: str) -> list[int]:
        """The file columns of joints 0..dof-1 (the robot's order) from the header."""
        if "t_s" not in head:
            raise ValueError(f"{where}: the header has no t_s column (expected t_s,<joint names or q_0..q_n>), got {','.join(head)}")
        dups = sorted({h for h in head if head.count(h) > 1})
        if dups:
            raise ValueError(f"{where}: the header names column {dups[0]!r} twice")
        joints = [h for h in head if h != "t_s"]
        dof = robot.dof if robot is not None else len(joints)
        generic = [f"q_{j}" for j in range(dof)]
        names = robot.joint_names if robot is not None else None
        if sorted(joints) == sorted(generic):
            wanted = generic
        elif names is not None and sorted(joints) == sorted(names):
            wanted = names
        elif names is None and joints:
            wanted = joints  # no robot: the file's own names, in its order
        else:
            extra = [h for h in joints if h not in generic and (names is None or h not in names)]
            what = f"unknown column {extra[0]!r}" if extra else f"{len(joints)} joint columns"
            whose = f" of robot {robot.name!r}: {', '.join(names)} or" if robot is not None else ":"
            raise ValueError(f"{where}: {what}; expected t_s and one column per joint{whose} q_0..q_{dof - 1}")
        return [head.index(w) for w in wanted]

    def _npz(self, robot):
        if self.unit != "rad":
            raise ValueError(f"unit must be rad for an NPZ file (it holds q_rad, radians), got {self.unit!r} ({self._where()})")
        try:
            with np.load(self.path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise ValueError(f"{self._where()}: not a readable NPZ file ({' '.join(str(exc).split())})") from None
        for key in ("t_s", "q_rad"):
            if key not in arrays:
                raise ValueError(f"{self._where()}: holds no {key!r} array (it holds: {', '.join(sorted(arrays)) or 'nothing'})")
        t, q = arrays["t_s"], arrays["q_rad"]
        if not (np.issubdtype(t.dtype, np.number) and np.issubdtype(q.dtype, np.number)):
            raise ValueError(f"{self._where()}: t_s and q_rad must be numeric arrays, got {t.dtype} and {q.dtype}")
        if t.ndim != 1 or q.ndim != 2 or q.shape[0] != t.shape[0] or q.shape[1] < 1:
            raise ValueError(f"{self._where()}: t_s must have shape (N,) and q_rad (N, dof), got {t.shape} and {q.shape}")
        order = list(range(q.shape[1]))
        if "joint_names" in arrays:
            names = [str(x) for x in np.atleast_1d(arrays["joint_names"]).tolist()]
            if len(names) != q.shape[1]:
                raise ValueError(f"{self._where()}: joint_names has {len(names)} names, q_rad has {q.shape[1]} columns")
            order = self._columns(["t_s", *names], robot, self._where())
            order = [c - 1 for c in order]
        elif robot is not None and q.shape[1] != robot.dof:
            raise ValueError(f"{self._where()}: q_rad has {q.shape[1]} columns but robot {robot.name!r} has {robot.dof} joints")
        t, q = t.astype(np.float64), q.astype(np.float64)[:, order]
        if len(t) < 2:
            raise ValueError(f"{self._where()}: needs at least 2 samples, has {len(t)}")
        for name, a in (("t_s", t), ("q_rad", q)):
            bad = np.argwhere(~np.isfinite(a))
            if len(bad):
                idx = ", ".join(map(str, bad[0]))
                raise ValueError(f"{self._where()}: {name}[{idx}] is {a[tuple(bad[0])]}; every value must be finite")
        return t, q, lambda r, c=None: f"{self._where()}, row {r}" + ("" if c is None else f", column {order[c]}")

    def _check(self, t, q, where, robot) -> None:
        step = np.diff(t)
        bad = np.flatnonzero(~(step > 0))
        if len(bad):
            r = int(bad[0]) + 1
            raise ValueError(f"{where(r)}: t_s={float(t[r])!r} does not increase after {float(t[r - 1])!r}; "
                             "time must increase strictly")
        if robot is not None:
            if q.shape[1] != robot.dof:
                raise ValueError(f"{self._where()}: {q.shape[1]} joint columns but robot {robot.name!r} has {robot.dof} joints")
            lo, hi = robot.lower_rad.numpy(), robot.upper_rad.numpy()
            out = np.argwhere((q < lo) | (q > hi))
            if len(out):
                r, c = map(int, out[0])
                raise ValueError(f"{where(r, c)}: {math.degrees(q[r, c]):g} deg is outside the limits of "
                                 f"{joint_label(robot, c)}, [{math.degrees(lo[c]):g}, {math.degrees(hi[c]):g}] deg")

    # ---- evaluation ----
    def q_rad(self, t_s: torch.Tensor) -> torch.Tensor:
        t = t_s.to(_F64)
        knots, y = self.t_s, self.samples_rad
        flat = t.reshape(-1).clamp(0.0, self.duration_s)
        k = (torch.searchsorted(knots, flat, right=True) - 1).clamp(0, len(knots) - 2)
        h = (knots[k + 1] - knots[k])[:, None]
        tau = (flat[:, None] - knots[k][:, None]) / h
        a, b = y.index_select(0, k), y.index_select(0, k + 1)
        if self._slopes is None:
            q = torch.lerp(a, b, tau)  # exact at both samples
        else:
            t2, t3 = tau * tau, tau * tau * tau
            q = ((2 * t3 - 3 * t2 + 1) * a + (t3 - 2 * t2 + tau) * h * self._slopes[k]
                 + (3 * t2 - 2 * t3) * b + (t3 - t2) * h * self._slopes[k + 1])
        return q.reshape(*t.shape, self.dof)

    def __repr__(self) -> str:
        return f"File({str(self.path)!r}, dof={self.dof}, samples={len(self.t_s)}, duration_s={self.duration_s:g})"
