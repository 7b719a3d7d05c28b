"""Putting signal and noise events into one time-sorted event array."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE


def merge_events(signal, noise, width: int) -> np.ndarray:
    """Merge (flat index, polarity, float time) triples; ``noise`` must be sorted by time.

    Signal events (few) are sorted, then slotted into the noise stream by binary search,
    so the big noise array is never sorted. Times are floored to whole microseconds; at
    equal times signal events come after noise events.
    """
    s_idx, s_pol, s_t = signal
    n_idx, n_pol, n_t = noise
    order = np.argsort(s_t, kind="quicksort")  # deterministic; 4x faster than stable on floats
    s_idx, s_pol, s_t = s_idx[order], s_pol[order], np.floor(s_t[order]).astype(np.int64)
    n_t = np.floor(n_t).astype(np.int64)
    n = s_t.size + n_t.size
    at = np.searchsorted(n_t, s_t, side="right") + np.arange(s_t.size)
    rest = np.ones(n, dtype=bool)  # where the noise events go
    rest[at] = False
    idx = np.empty(n, dtype=np.int64)
    idx[at], idx[rest] = s_idx, n_idx
    pol = np.empty(n, dtype=np.uint8)
    pol[at], pol[rest] = s_pol, n_pol
    t = np.empty(n, dtype=np.int64)
    t[at], t[rest] = s_t, n_t
    ev = np.empty(n, dtype=EVENT_DTYPE)
    ev["y"], ev["x"] = np.divmod(idx, width)  # one pass for both
    ev["p"] = pol
    ev["t"] = t
    return ev
