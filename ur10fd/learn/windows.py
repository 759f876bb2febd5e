"""Posterior stage over time: combine a per-sample diagnoser's posteriors over a causal window.

A per-sample classifier's log-posteriors, summed over the last ``w`` samples of one motion (the
fault constant over the window) and renormalised, are the naive-Bayes combination of ``w``
independent looks at the arm: the sample at k sees samples ``k - w + 1 .. k`` and nothing after.
Diagnosers that model the window themselves (the ``bayes`` and ``ls`` baselines) take ``window``
directly instead.
"""

from __future__ import annotations

from typing import Optional

import torch

#: log of the smallest posterior kept (a posterior of exactly 0 would make every window -inf).
LOG_FLOOR = -690.0


def check_window(window) -> int:
    if isinstance(window, bool) or not isinstance(window, int) or not 1 <= window <= 100_000:
        raise ValueError(f"window must be an integer in 1..100000 (samples), got {window!r}")
    return window


def log_posteriors(posteriors: torch.Tensor) -> torch.Tensor:
    """(N, C) probabilities -> (N, C) float64 log-probabilities, floored at :data:`LOG_FLOOR`."""
    return torch.log(posteriors.to(torch.float64)).clamp_min(LOG_FLOOR)


def causal_window_sum(x: torch.Tensor, window: int, starts: torch.Tensor) -> torch.Tensor:
    """``out[k] = sum of x[i] for i in max(k - window + 1, starts[k]) .. k`` along dim 0 (x (N, ...),
    starts (N,) int64: the first row of row k's record). Exact per-lag sums, no running total."""
    out = x.clone()
    n = x.shape[0]
    idx = torch.arange(n)
    for d in range(1, min(window, n)):
        ok = (idx[d:] - d) >= starts[d:]
        out[d:] += torch.where(ok.view(-1, *([1] * (x.ndim - 1))), x[:-d], torch.zeros((), dtype=x.dtype))
    return out


def record_starts(t_s: Optional[torch.Tensor], n: int) -> torch.Tensor:
    """(N,) int64: the first row of each row's record (a record ends where time goes backwards)."""
    idx = torch.arange(n)
    if t_s is None or n == 0:
        return torch.zeros(n, dtype=torch.int64)
    new = torch.zeros(n, dtype=torch.bool)
    new[1:] = t_s[1:] < t_s[:-1]
    return torch.cummax(torch.where(new, idx, torch.zeros_like(idx)), dim=0).values


def causal_window(logp: torch.Tensor, window: int) -> torch.Tensor:
    """(T, C) log-posteriors of one motion, in time order -> (T, C) normalised log-posteriors of
    the causal windows: row k combines rows ``max(0, k - window + 1) .. k``."""
    window = check_window(window)
    s = causal_window_sum(logp.to(torch.float64), window, torch.zeros(logp.shape[0], dtype=torch.int64))
    return s - torch.logsumexp(s, -1, keepdim=True)


def full_windows(n: int, window: int) -> torch.Tensor:
    """(n,) bool: the rows of one motion whose window is complete (k >= window - 1)."""
    return torch.arange(n) >= check_window(window) - 1
