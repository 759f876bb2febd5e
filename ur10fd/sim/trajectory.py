"""Trajectory stage: commanded joint angles over time.

A trajectory kind is a registered class with ``duration_s`` and ``q_rad(t_s)``, the commanded joint
angles at any times (so an on-the-fly generator can draw fresh sample times), and ``sample(hz)``
for the study's uniformly sampled path. Further kinds (``random``, ``waypoints``, ``file``) live in
:mod:`ur10fd.sim.motions`, imported at the end of this module so that they register with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import torch

from ur10fd import _checks
from ur10fd.registry import Registry

#: The study's path (Table II), degrees.
SEED_START_DEG = (0.0, -90.0, 90.0, 0.0, 0.0, 0.0)
SEED_END_DEG = (30.0, -120.0, 130.0, -30.0, 40.0, 30.0)
SEED_DURATION_S = 5.0

TRAJECTORIES: Registry = Registry("trajectory kind")


def matlab_round(x: float) -> int:
    """Round half away from zero, as MATLAB's ``round`` (Python's rounds half to even)."""
    return int(math.floor(abs(x) + 0.5)) * (1 if x >= 0 else -1)


def sample_times(duration_s: float, sample_hz: float) -> torch.Tensor:
    """The study's sample times: N = round(T * fs) points at ``linspace(0, T, N)`` (step T/(N-1),
    not 1/fs). Returns (N,) float64 seconds."""
    duration_s = _checks.positive("duration_s", duration_s)
    sample_hz = _checks.positive("sample_hz", sample_hz)
    n = matlab_round(duration_s * sample_hz)
    if n < 2:
        raise ValueError(
            f"sample_hz={sample_hz!r} gives {n} sample(s) over duration_s={duration_s!r}; need sample_hz*duration_s >= 1.5"
        )
    return torch.linspace(0.0, duration_s, n, dtype=torch.float64)


class Trajectory:
    """Base class: subclasses set ``duration_s``, ``dof`` and implement ``q_rad``."""

    duration_s: float
    dof: int

    def q_rad(self, t_s: torch.Tensor) -> torch.Tensor:
        """(...,) seconds -> (..., dof) commanded joint angles, radians, float64."""
        raise NotImplementedError

    def sample(self, sample_hz: float) -> tuple[torch.Tensor, torch.Tensor]:
        """(t_s (N,), q_rad (N, dof)) at the study's sample times."""
        t = sample_times(self.duration_s, sample_hz)
        return t, self.q_rad(t)


@TRAJECTORIES.register("linear")
@dataclass
class Linear(Trajectory):
    """Linear joint-space interpolation from ``start_deg`` to ``end_deg`` over ``duration_s``."""

    start_deg: Sequence[float] = SEED_START_DEG
    end_deg: Sequence[float] = SEED_END_DEG
    duration_s: float = SEED_DURATION_S

    def __post_init__(self):
        self.duration_s = _checks.positive("duration_s", self.duration_s)
        start = [_checks.finite("start_deg", v) for v in self.start_deg]
        end = [_checks.finite("end_deg", v) for v in self.end_deg]
        if len(start) != len(end) or not start:
            raise ValueError(f"start_deg and end_deg must have the same non-zero length, got {len(start)} and {len(end)}")
        self.dof = len(start)
        self._start = torch.deg2rad(torch.tensor(start, dtype=torch.float64))
        self._end = torch.deg2rad(torch.tensor(end, dtype=torch.float64))

    def q_rad(self, t_s: torch.Tensor) -> torch.Tensor:
        s = (t_s.to(torch.float64) / self.duration_s)[..., None]
        return self._start + (self._end - self._start) * s


def make_trajectory(kind: str = "linear", **params) -> Trajectory:
    """A registered trajectory kind by name with its parameters (one-line ``ValueError`` otherwise)."""
    return TRAJECTORIES.build(kind, **params)


# The further kinds register themselves in TRAJECTORIES (an import for its effect, after every
# name above exists: ur10fd.sim.motions imports them).
import ur10fd.sim.motions  # noqa: E402,F401
import ur10fd.sim.recorded  # noqa: E402,F401
