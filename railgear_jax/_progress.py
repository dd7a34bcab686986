"""Progress lines of long runs (sweeps, many records): how a duration is written."""

from __future__ import annotations

import math


def format_duration(t: float) -> str:
    """A duration in seconds as `12m05s` or `1h02m05s`; `?` when unknown (not finite)."""
    if not math.isfinite(t):
        return "?"
    t = int(round(t))
    return f"{t // 3600}h{t % 3600 // 60:02d}m{t % 60:02d}s" if t >= 3600 else f"{t // 60}m{t % 60:02d}s"
