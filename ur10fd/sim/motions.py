"""Trajectory kinds for diagnosis on any motion: ``random``, ``waypoints`` and ``file``.

- ``random``: random joint waypoints inside the arm's position limits joined by minimum-jerk
  segments (zero velocity and acceleration at every waypoint) of random durations, each long
  enough that its peak speed stays within ``speed_fraction`` of the joint's speed limit.
  :meth:`Random.resample` draws the next motion of the same family cheaply (an on-the-fly
  generator's fresh motions).
- ``waypoints``: the user's joint waypoints (degrees) at their ``times_s`` or timed by a speed
  fraction, joined by minimum-jerk segments, checked against the arm's limits.
- ``file`` (in :mod:`ur10fd.sim.recorded`): a recorded joint trajectory (CSV or NPZ).

Each takes the arm as a run-time keyword ``robot=`` (its dof, position and speed limits, joint
names; the config builder passes the scenario's robot, and the schema leaves it out); without it
the explicit fields stand in. A bad parameter is a one-line ``ValueError`` that starts with the
field's name. Registered on import of :mod:`ur10fd.sim.trajectory`.
"""

from __future__ import annotations

import copy
import math
from typing import List, Optional

import torch

from ur10fd import _checks
from ur10fd.sim.robot import Robot, joint_label
from ur10fd.sim.trajectory import SEED_END_DEG, SEED_START_DEG, TRAJECTORIES, Trajectory

#: Peak speed of a minimum-jerk segment over its mean speed (distance / duration).
MIN_JERK_PEAK = 1.875
#: Most segments a random motion may have (a bound on the work before any is done).
MAX_SEGMENTS = 1_000_000
_F64 = torch.float64


# --------------------------------------------------------------------------------------------
# Shared pieces
# --------------------------------------------------------------------------------------------
_int = _checks.integer  # the one integer check (ur10fd._checks)


def _number(name: str, value, positive: bool = False) -> float:
    """A finite number (``True`` is not one), > 0 if ``positive``."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return _checks.positive(name, value) if positive else _checks.finite(name, value)


def _fraction(name: str, value) -> float:
    v = _checks.finite(name, value)
    if not 0 < v <= 1:
        raise ValueError(f"{name} must be in (0, 1], got {value!r}")
    return v


def _numbers(name: str, values, n: Optional[int] = None, positive: bool = False) -> List[float]:
    """A list of finite numbers (``n`` of them if given), one line naming ``name`` otherwise."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ValueError(f"{name} must be a list of numbers, got {values!r}")
    out = []
    for i, v in enumerate(values):
        try:
            out.append(_number(name, v, positive))
        except ValueError as exc:
            raise ValueError(f"{exc} (at [{i}])") from None
    if n is not None and len(out) != n:
        raise ValueError(f"{name} must have one value per joint ({n}), got {len(out)}")
    return out




def _dof(dof, robot: Optional[Robot], lists: dict, kind: str) -> int:
    """The motion's dof: the robot's, or ``dof``, or the length of an explicit per-joint list."""
    if robot is not None:
        if dof is not None and _int("dof", dof, 1, 1000) != robot.dof:
            raise ValueError(f"dof must match robot {robot.name!r} ({robot.dof} joints), got {dof!r}")
        return robot.dof
    if dof is not None:
        return _int("dof", dof, 1, 1000)
    for values in lists.values():
        if values is not None and not isinstance(values, (str, bytes)) and hasattr(values, "__len__") and len(values):
            return len(values)
    raise ValueError(f"dof must be given for a {kind} motion without a robot (robot=, or dof= with "
                     f"{', '.join(f'{k}=' for k in lists)})")


def _speed_limits(speed_limit_deg_s, robot: Optional[Robot], dof: int) -> Optional[torch.Tensor]:
    """(dof,) rad/s: ``speed_limit_deg_s`` if given, else the robot's (inf where its URDF has
    none), else None."""
    if speed_limit_deg_s is not None:
        return torch.deg2rad(torch.tensor(_numbers("speed_limit_deg_s", speed_limit_deg_s, dof, positive=True), dtype=_F64))
    return robot.velocity_rad_s.to(_F64).clone() if robot is not None else None


def _need_finite_speeds(v: Optional[torch.Tensor], robot: Optional[Robot], why: str) -> torch.Tensor:
    if v is None:
        raise ValueError(f"speed_limit_deg_s must be given (one value per joint, deg/s) {why} without a robot")
    bad = [j for j in range(len(v)) if not math.isfinite(float(v[j]))]
    if bad:
        raise ValueError(f"speed_limit_deg_s must be given (one value per joint, deg/s) {why}: robot "
                         f"{robot.name!r} has no velocity limit for {joint_label(robot, bad[0])}")
    return v


def min_jerk(knots_s: torch.Tensor, points: torch.Tensor, t_s: torch.Tensor) -> torch.Tensor:
    """Piecewise minimum-jerk path through ``points`` (K+1, dof) at ``knots_s`` (K+1,), increasing:
    ``lerp(a, b, s)`` with ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` on each segment (``torch.lerp`` is
    exact at both ends: each point is reached exactly at its knot); held at the ends outside them.
    (...,) s -> (..., dof)."""
    t = t_s.to(_F64)
    flat = t.reshape(-1).clamp(float(knots_s[0]), float(knots_s[-1]))
    k = (torch.searchsorted(knots_s, flat, right=True) - 1).clamp(0, len(knots_s) - 2)
    t0 = knots_s[k]
    tau = ((flat - t0) / (knots_s[k + 1] - t0))[:, None]
    s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
    q = torch.lerp(points.index_select(0, k), points.index_select(0, k + 1), s)
    return q.reshape(*t.shape, points.shape[1])


def _min_jerk_durations(points: torch.Tensor, speed_rad_s: torch.Tensor, fraction: float) -> torch.Tensor:
    """(K,) shortest durations of the K segments between ``points`` (K+1, dof) whose min-jerk peak
    speed stays within ``fraction`` of ``speed_rad_s`` on every joint."""
    dist = (points[1:] - points[:-1]).abs()
    return (MIN_JERK_PEAK * dist / (fraction * speed_rad_s)).amax(dim=1)


# --------------------------------------------------------------------------------------------
# random
# --------------------------------------------------------------------------------------------
@TRAJECTORIES.register("random")
class Random(Trajectory):
    """A smooth random joint motion: uniform random waypoints within each joint's position limits
    (and within +-``range_deg``; a continuous joint has no limits) joined by minimum-jerk segments.
    Each segment lasts a uniform random time in [``min_segment_s``, ``max_segment_s``], or longer
    where needed so that its peak speed, 1.875 x distance / duration, stays within
    ``speed_fraction`` of every joint's speed limit. The motion has ``n_waypoints`` waypoints
    (default 5) or, with ``duration_s``, as many as it takes and ends at ``duration_s`` (mid-segment);
    give one of the two. ``seed`` picks the motion; :meth:`resample` draws another of the family.

    ``robot``: the arm (dof, limits), given at run time; without it give ``dof`` (or the per-joint
    lists) and ``speed_limit_deg_s``. ``lower_deg``, ``upper_deg``, ``speed_limit_deg_s``
    override the robot's limits where given."""

    def __init__(self, seed: int = 0, n_waypoints: Optional[int] = None, duration_s: Optional[float] = None,
                 speed_fraction: float = 0.5, min_segment_s: float = 0.5, max_segment_s: float = 2.0,
                 range_deg: float = 180.0, dof: Optional[int] = None, lower_deg: Optional[List[float]] = None,
                 upper_deg: Optional[List[float]] = None, speed_limit_deg_s: Optional[List[float]] = None,
                 robot: Optional[Robot] = None):
        if n_waypoints is not None and duration_s is not None:
            raise ValueError(f"n_waypoints and duration_s are both given ({n_waypoints!r} and {duration_s!r}): give one "
                             "(n_waypoints: that many waypoints; duration_s: a motion of that length)")
        self.n_waypoints = None if n_waypoints is None else _int("n_waypoints", n_waypoints, 2, MAX_SEGMENTS + 1)
        self._duration = None if duration_s is None else _checks.positive("duration_s", duration_s)
        if self.n_waypoints is None and self._duration is None:
            self.n_waypoints = 5
        self.speed_fraction = _fraction("speed_fraction", speed_fraction)
        self.min_segment_s = _checks.positive("min_segment_s", min_segment_s)
        self.max_segment_s = _checks.positive("max_segment_s", max_segment_s)
        if self.max_segment_s < self.min_segment_s:
            raise ValueError(f"max_segment_s must be >= min_segment_s = {min_segment_s!r}, got {max_segment_s!r}")
        if self._duration is not None and self._duration / self.min_segment_s > MAX_SEGMENTS:
            raise ValueError(f"duration_s must be at most {MAX_SEGMENTS} x min_segment_s = "
                             f"{MAX_SEGMENTS * self.min_segment_s:g} s (the most segments a motion may have), got {duration_s!r}")
        self.range_deg = _checks.positive("range_deg", range_deg)
        self.dof = _dof(dof, robot, {"lower_deg": lower_deg, "upper_deg": upper_deg,
                                     "speed_limit_deg_s": speed_limit_deg_s}, "random")
        lo, hi = self._bounds(robot, lower_deg, upper_deg)
        self._low, self._span = lo, hi - lo
        v = _need_finite_speeds(_speed_limits(speed_limit_deg_s, robot, self.dof), robot, "for a random motion")
        self.speed_limit_rad_s = v
        self._draw(seed)

    def _bounds(self, robot, lower_deg, upper_deg) -> tuple[torch.Tensor, torch.Tensor]:
        """(dof,) rad: where waypoints may lie, the limits intersected with +-range_deg."""
        inf = torch.full((self.dof,), math.inf, dtype=_F64)
        lower = robot.lower_rad.to(_F64) if robot is not None else -inf
        upper = robot.upper_rad.to(_F64) if robot is not None else inf
        if lower_deg is not None:
            lower = torch.deg2rad(torch.tensor(_numbers("lower_deg", lower_deg, self.dof), dtype=_F64))
        if upper_deg is not None:
            upper = torch.deg2rad(torch.tensor(_numbers("upper_deg", upper_deg, self.dof), dtype=_F64))
        r = math.radians(self.range_deg)
        lo, hi = lower.clamp(min=-r), upper.clamp(max=r)
        for j in range(self.dof):
            if not lower[j] <= upper[j]:
                raise ValueError(f"lower_deg must not exceed upper_deg: {joint_label(robot, j)} has "
                                 f"[{math.degrees(lower[j]):g}, {math.degrees(upper[j]):g}] deg")
            if not lo[j] <= hi[j]:
                raise ValueError(f"range_deg {self.range_deg:g} leaves {joint_label(robot, j)} no room: its limits are "
                                 f"[{math.degrees(lower[j]):g}, {math.degrees(upper[j]):g}] deg")
        return lo, hi

    def _draw(self, seed) -> None:
        self.seed = _int("seed", seed, 0, 2 ** 63 - 1)
        g = torch.Generator().manual_seed(self.seed)
        points = [self._low + self._span * torch.rand(1, self.dof, generator=g, dtype=_F64)]
        durations: list[torch.Tensor] = []
        total, n_seg = 0.0, 0
        while (n_seg < self.n_waypoints - 1) if self.n_waypoints else (total < self._duration):
            m = min(64, self.n_waypoints - 1 - n_seg) if self.n_waypoints else 64
            chunk = self._low + self._span * torch.rand(m, self.dof, generator=g, dtype=_F64)
            u = torch.rand(m, generator=g, dtype=_F64)
            pts = torch.cat([points[-1][-1:], chunk])
            fastest = _min_jerk_durations(pts, self.speed_limit_rad_s, self.speed_fraction)
            dur = torch.maximum(self.min_segment_s + (self.max_segment_s - self.min_segment_s) * u, fastest)
            points.append(chunk)
            durations.append(dur)
            total, n_seg = total + float(dur.sum()), n_seg + m
        dur = torch.cat(durations)
        knots = torch.cat([torch.zeros(1, dtype=_F64), torch.cumsum(dur, 0)])
        if self._duration is not None:  # drop the segments wholly after duration_s
            keep = int(torch.searchsorted(knots, torch.tensor([self._duration], dtype=_F64))) + 1
            knots, points = knots[:keep], torch.cat(points)[:keep]
        else:
            points = torch.cat(points)
        if not math.isfinite(float(knots[-1])):
            raise ValueError(f"speed_limit_deg_s is too small: a segment would last {float(knots[-1])} s")
        self.knots_s, self.waypoints_rad = knots, points
        self.duration_s = self._duration if self._duration is not None else float(knots[-1])

    def resample(self, seed: int) -> "Random":
        """The motion of the same family (limits, counts, durations) drawn with ``seed``; cheap:
        no robot and no checks again, just the draw."""
        other = copy.copy(self)
        other._draw(seed)
        return other

    def q_rad(self, t_s: torch.Tensor) -> torch.Tensor:
        return min_jerk(self.knots_s, self.waypoints_rad, t_s)

    def __repr__(self) -> str:
        return (f"Random(seed={self.seed}, dof={self.dof}, waypoints={len(self.knots_s)}, "
                f"duration_s={self.duration_s:g})")


# --------------------------------------------------------------------------------------------
# waypoints
# --------------------------------------------------------------------------------------------
#: The default: the study's path there and back (Table II).
_THERE_AND_BACK = (SEED_START_DEG, SEED_END_DEG, SEED_START_DEG)


@TRAJECTORIES.register("waypoints")
class Waypoints(Trajectory):
    """The joint waypoints ``waypoints_deg`` (one list of joint angles, degrees, per waypoint)
    joined by minimum-jerk segments (each waypoint reached at rest). ``times_s``: when each is
    reached (from 0, increasing); null: each segment as short as ``speed_fraction`` of the speed
    limits allows (the robot's, or ``speed_limit_deg_s``). With a robot the waypoints must lie
    within its position limits and given times must keep every joint within its speed limit."""

    def __init__(self, waypoints_deg: List[List[float]] = _THERE_AND_BACK, times_s: Optional[List[float]] = None,
                 speed_fraction: float = 0.5, speed_limit_deg_s: Optional[List[float]] = None,
                 robot: Optional[Robot] = None):
        points = self._points(waypoints_deg, robot)
        self.dof = points.shape[1]
        self.speed_fraction = _fraction("speed_fraction", speed_fraction)
        v = _speed_limits(speed_limit_deg_s, robot, self.dof)
        if times_s is None:
            v = _need_finite_speeds(v, robot, "or times_s, to time the waypoints")
            dur = _min_jerk_durations(points, v, self.speed_fraction)
            for k in range(len(dur)):
                if not dur[k] > 0:
                    raise ValueError(f"waypoints_deg repeats waypoint {k} as waypoint {k + 1}: give times_s to hold a pose")
            knots = torch.cat([torch.zeros(1, dtype=_F64), torch.cumsum(dur, 0)])
        else:
            knots = self._times(times_s, len(points))
            if v is not None:
                self._check_speeds(points, knots, v, robot)
        self.knots_s, self.waypoints_rad = knots, points
        self.duration_s = float(knots[-1])

    @staticmethod
    def _points(waypoints_deg, robot: Optional[Robot]) -> torch.Tensor:
        if isinstance(waypoints_deg, (str, bytes)) or not hasattr(waypoints_deg, "__len__"):
            raise ValueError(f"waypoints_deg must be a list of waypoints, each a list of joint angles (deg), got {waypoints_deg!r}")
        if len(waypoints_deg) < 2:
            raise ValueError(f"waypoints_deg must hold at least 2 waypoints, got {len(waypoints_deg)}")
        rows = []
        for k, w in enumerate(waypoints_deg):
            if isinstance(w, (str, bytes)) or not hasattr(w, "__len__"):
                raise ValueError(f"waypoints_deg must be a list of waypoints, each a list of joint angles (deg); "
                                 f"waypoint {k} is {w!r}")
            try:
                rows.append([_number("waypoints_deg", x) for x in w])
            except ValueError as exc:
                raise ValueError(f"{exc} (in waypoint {k})") from None
            if len(rows[-1]) != len(rows[0]) or not rows[-1]:
                raise ValueError(f"waypoints_deg must give every waypoint the same non-zero number of joint angles: "
                                 f"waypoint 0 has {len(rows[0])}, waypoint {k} has {len(rows[-1])}")
        dof = len(rows[0])
        if robot is not None and dof != robot.dof:
            raise ValueError(f"waypoints_deg has {dof} joint angles per waypoint but robot {robot.name!r} has "
                             f"{robot.dof} joints")
        points = torch.deg2rad(torch.tensor(rows, dtype=_F64))
        if robot is not None:
            lo, hi = robot.lower_rad.to(_F64), robot.upper_rad.to(_F64)
            for k, j in ((points < lo) | (points > hi)).nonzero().tolist()[:1]:
                raise ValueError(f"waypoints_deg puts {joint_label(robot, j)} at {rows[k][j]:g} deg in waypoint {k}, outside "
                                 f"its limits [{math.degrees(lo[j]):g}, {math.degrees(hi[j]):g}] deg")
        return points

    @staticmethod
    def _times(times_s, n: int) -> torch.Tensor:
        times = _numbers("times_s", times_s)
        if len(times) != n:
            raise ValueError(f"times_s must give one time per waypoint ({n}), got {len(times)}")
        if times[0] != 0:
            raise ValueError(f"times_s must start at 0 (the motion starts at the first waypoint), got {times[0]:g}")
        for k in range(1, n):
            if not times[k] > times[k - 1]:
                raise ValueError(f"times_s must increase strictly: waypoint {k} at {times[k]:g} s after waypoint "
                                 f"{k - 1} at {times[k - 1]:g} s")
        return torch.tensor(times, dtype=_F64)

    @staticmethod
    def _check_speeds(points, knots, v, robot) -> None:
        peak = MIN_JERK_PEAK * (points[1:] - points[:-1]).abs() / (knots[1:] - knots[:-1])[:, None]
        for k, j in (peak > v * (1 + 1e-9)).nonzero().tolist()[:1]:
            raise ValueError(f"times_s gives {joint_label(robot, j)} a peak speed of {math.degrees(peak[k, j]):.4g} deg/s "
                             f"between waypoints {k} and {k + 1}, over its limit {math.degrees(v[j]):.4g} deg/s (a "
                             "min-jerk segment peaks at 1.875 x distance / duration): give that segment more time")

    def q_rad(self, t_s: torch.Tensor) -> torch.Tensor:
        return min_jerk(self.knots_s, self.waypoints_rad, t_s)

    def __repr__(self) -> str:
        return f"Waypoints(dof={self.dof}, waypoints={len(self.knots_s)}, duration_s={self.duration_s:g})"
