"""Named test sets: fixed lists of motions no model trains on, so that an accuracy is a claim about
motions the model never saw.

- ``heldout_random``: ``n`` smooth random motions (:class:`ur10fd.sim.motions.Random`, the
  ``trajectory=random`` defaults, inside the arm's position and speed limits) with seeds
  ``HELDOUT_SEED_BASE + seed * 100_000 + i``: disjoint from the stream the on-the-fly generator
  draws training motions from (``[2**32, 2**62)``) and from the small seeds users configure;
- ``study_path``: the study's path (Table II) alone;
- ``shifted_study``: the study's path with its start and end both moved by one random per-joint
  shift, uniform in ``[-shift_deg, shift_deg]`` (the paths a model that memorised the study's path
  fails on), ``n`` of them.

Each is a function ``(robot, n, seed) -> list[Trajectory]`` registered in :data:`TEST_SETS`.
"""

from __future__ import annotations

from typing import Optional

import torch

from ur10fd import _checks
from ur10fd.registry import Registry
from ur10fd.sim.motions import Random
from ur10fd.sim.trajectory import SEED_DURATION_S, SEED_END_DEG, SEED_START_DEG, Linear, Trajectory

TEST_SETS: Registry = Registry("test set")

#: Seeds of held-out random motions start here (below the training stream's 2**32).
HELDOUT_SEED_BASE = 3_000_000_000
MAX_MOTIONS = 1000


def _n(n) -> int:
    return _checks.integer("test_motions", n, 1, MAX_MOTIONS)


@TEST_SETS.register("heldout_random")
def heldout_random(robot, n: int = 20, seed: int = 0) -> list[Trajectory]:
    """``n`` random motions of the ``trajectory=random`` family that no training run draws."""
    n, seed = _n(n), _checks.integer("test_seed", seed, 0, 9999)
    return [Random(seed=HELDOUT_SEED_BASE + seed * 100_000 + i, robot=robot) for i in range(n)]


@TEST_SETS.register("study_path")
def study_path(robot, n: int = 1, seed: int = 0) -> list[Trajectory]:
    """The study's path (one motion; ``n`` is ignored)."""
    _need_six(robot, "study_path")
    return [Linear()]


@TEST_SETS.register("shifted_study")
def shifted_study(robot, n: int = 10, seed: int = 0, shift_deg: float = 20.0) -> list[Trajectory]:
    """The study's path, start and end moved together by a random per-joint shift in
    ``[-shift_deg, shift_deg]`` (seeded), ``n`` paths."""
    n = _n(n)
    shift_deg = _checks.non_negative("shift_deg", shift_deg)
    _need_six(robot, "shifted_study")
    g = torch.Generator().manual_seed(_checks.integer("test_seed", seed, 0, 9999) + 7919)
    out = []
    for _ in range(n):
        shift = (torch.rand(6, generator=g, dtype=torch.float64) * 2 - 1) * float(shift_deg)
        start = [s + float(d) for s, d in zip(SEED_START_DEG, shift)]
        end = [e + float(d) for e, d in zip(SEED_END_DEG, shift)]
        out.append(Linear(start, end, SEED_DURATION_S))
    return out


def _need_six(robot: Optional[object], name: str) -> None:
    dof = getattr(robot, "dof", 6)
    if dof != 6:
        raise ValueError(f"test_set={name} is the study's 6-joint path; robot has {dof} joints "
                         "(use test_set=heldout_random)")


def make_test_set(name: str, robot, n: Optional[int] = None, seed: int = 0) -> list[Trajectory]:
    """The motions of test set ``name`` (``n``: how many; None: the set's default)."""
    if name not in TEST_SETS:
        raise ValueError(f"test_set={name!r} is not allowed: must be one of {', '.join(TEST_SETS.names())}")
    fn = TEST_SETS.get(name)
    return fn(robot, seed=seed) if n is None else fn(robot, n=n, seed=seed)
