"""Hypothesis example counts by profile: ``HYPOTHESIS_PROFILE=full`` (``make test-all``, CI) runs
each property's full count; the default ``fast`` profile (``make test``) a quarter, at least 5."""

import os

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "fast")
if PROFILE not in ("fast", "full"):
    raise ValueError(f"HYPOTHESIS_PROFILE={PROFILE!r} is not allowed: fast (make test) or full (make test-all)")


def examples(n: int) -> int:
    """``n`` under the full profile, ``max(5, n // 4)`` under the fast one."""
    return n if PROFILE == "full" else max(5, n // 4)
