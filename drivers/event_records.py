"""The event record that every source of events produces: cameras, event files, the simulator.

It lives with the drivers, the outermost layer, so that a camera driver or a file reader
used without the framework gives the same records that the blocks' ``EventPacket`` carries.
"""

from __future__ import annotations

import numpy as np

#: One event: pixel column and row, polarity (1 = ON, brighter; 0 = OFF), time in us.
EVENT_DTYPE = np.dtype([("x", "<u2"), ("y", "<u2"), ("p", "u1"), ("t", "<i8")])


def empty_events(n: int = 0) -> np.ndarray:
    """``n`` zeroed events (an empty array by default)."""
    return np.zeros(n, dtype=EVENT_DTYPE)
