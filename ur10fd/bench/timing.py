"""Timing helpers of the benchmark: paired repeats, medians, ratios."""


from __future__ import annotations

import statistics
import sys
import time
from typing import Callable, Sequence

import numpy as np


# --------------------------------------------------------------------------------------------
# Timing helpers
# --------------------------------------------------------------------------------------------
def _median(xs: Sequence[float]) -> float:
    return float(statistics.median(xs))


def _percentile(xs: Sequence[float], p: float) -> float:
    return float(np.percentile(np.asarray(xs, dtype=np.float64), p))


def paired(fns: dict[str, Callable[[], object]], repeats: int, warmup: int = 2, inner: int = 1) -> dict[str, list[float]]:
    """Seconds per call of every function, timed back to back inside each repeat (so a noisy
    neighbour hits all of them alike); ``inner`` calls per timing for very short functions."""
    for _ in range(warmup):
        for f in fns.values():
            f()
    out: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for k, f in fns.items():
            t0 = time.perf_counter()
            for _ in range(inner):
                f()
            out[k].append((time.perf_counter() - t0) / inner)
    return out


def ratio_median(num: list[float], den: list[float]) -> float:
    """Median over repeats of num[i] / den[i]."""
    return _median([a / b for a, b in zip(num, den)])


def _say(msg: str) -> None:
    print(f"ur10fd.bench: {msg}", file=sys.stderr, flush=True)
