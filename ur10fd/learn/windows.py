"""Posterior stage over time: combine a per-sample diagnoser's posteriors over a causal window.

A per-sample classifier's log-posteriors, summed over the last ``w`` samples of one motion (the
fault constant over the window) and renormalised, are the naive-Bayes combination of ``w``
independent looks at the arm: the sample at k sees samples ``k - w + 1 .. k`` and nothing after.
Diagnosers that model the window themselves (the ``bayes`` and ``ls`` baselines) take ``window``
directly instead.
"""

from __future__ import annotations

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


def causal_window(logp: torch.Tensor, window: int) -> torch.Tensor:
    """(T, C) log-posteriors of one motion, in time order -> (T, C) normalised log-posteriors of
    the causal windows: row k combines rows ``max(0, k - window + 1) .. k``."""
    window = check_window(window)
    logp = logp.to(torch.float64)
    if window == 1:
        return logp - torch.logsumexp(logp, -1, keepdim=True)
    cs = torch.cumsum(torch.cat((torch.zeros_like(logp[:1]), logp)), 0)  # (T + 1, C)
    k = torch.arange(logp.shape[0])
    lo = (k + 1 - window).clamp_min(0)
    s = cs[k + 1] - cs[lo]
    return s - torch.logsumexp(s, -1, keepdim=True)


def full_windows(n: int, window: int) -> torch.Tensor:
    """(n,) bool: the rows of one motion whose window is complete (k >= window - 1)."""
    return torch.arange(n) >= check_window(window) - 1
