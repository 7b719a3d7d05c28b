"""Shared pieces of the vectorised decoders."""

from __future__ import annotations

import numpy as np

#: An external trigger edge: value (1 = rising), channel id, time in us.
TRIGGER_DTYPE = np.dtype([("p", "u1"), ("id", "u1"), ("t", "<i8")])


def ffill_at(mask: np.ndarray, values: np.ndarray, init, at: np.ndarray) -> np.ndarray:
    """At each index in ``at``: the latest of ``values`` (one per True in ``mask``) at or
    before it, or ``init`` where there is none yet."""
    ext = np.empty(len(values) + 1, dtype=np.result_type(values.dtype, np.asarray(init).dtype))
    ext[0] = init
    ext[1:] = values
    return ext[np.cumsum(mask)[at]]


def last_or(values: np.ndarray, init):
    return values[-1] if len(values) else init
