"""Periodic work on a fixed time grid (the driver's RPDO cycle, the simulated drive's TPDOs)."""

from __future__ import annotations

import math


def next_due(due_s: float, period_s: float, now_s: float) -> float:
    """The next cycle's time on the grid ``due_s + k period``: one period on, or, after a
    stall longer than a period, the first grid time still ahead (missed cycles are skipped,
    never sent in a burst)."""
    due_s += period_s
    if due_s <= now_s:
        due_s += math.ceil((now_s - due_s) / period_s + 1e-9) * period_s
    return due_s
