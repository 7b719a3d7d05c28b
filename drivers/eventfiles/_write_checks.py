"""Checks every event file writer makes on what it is given (clear errors, not bad files)."""

from __future__ import annotations

import numpy as np

from ..event_records import EVENT_DTYPE


def check_geometry(width: int, height: int, max_px: int | None = None) -> tuple[int, int]:
    """``(width, height)`` as ints; ValueError when not positive or above ``max_px``."""
    w, h = int(width), int(height)
    if w < 1 or h < 1:
        raise ValueError(f"geometry must be positive, got {w}x{h}")
    if max_px is not None and (w > max_px or h > max_px):
        raise ValueError(f"geometry {w}x{h} exceeds the format's {max_px}x{max_px}")
    return w, h


def check_events(events, width: int, height: int, last_t_us: int | None) -> np.ndarray:
    """``events`` as an EVENT_DTYPE array, checked: in the geometry, t >= 0, sorted by t and
    not before ``last_t_us`` (the last time written, None if nothing yet)."""
    ev = np.asarray(events)
    if ev.dtype.names is None or not {"x", "y", "p", "t"} <= set(ev.dtype.names):
        raise ValueError(f"events need fields x, y, p, t; got dtype {ev.dtype}")
    if ev.dtype != EVENT_DTYPE:
        ev = ev[["x", "y", "p", "t"]].astype(EVENT_DTYPE)
    if ev.ndim != 1:
        raise ValueError(f"events must be a 1-d array, got shape {ev.shape}")
    if not len(ev):
        return ev
    t = ev["t"]
    if t[0] < 0:
        raise ValueError(f"negative event time {int(t[0])} us")
    back = np.flatnonzero(np.diff(t) < 0)
    if len(back):
        i = int(back[0]) + 1
        raise ValueError(f"events not sorted by time: event {i} at {int(t[i])} us")
    if last_t_us is not None and t[0] < last_t_us:
        raise ValueError(f"event at {int(t[0])} us before the last written ({last_t_us} us)")
    if int(ev["x"].max()) >= width or int(ev["y"].max()) >= height:
        i = int(np.argmax((ev["x"] >= width) | (ev["y"] >= height)))
        raise ValueError(
            f"event {i} at x={int(ev['x'][i])}, y={int(ev['y'][i])} outside {width}x{height}"
        )
    if int(ev["p"].max()) > 1:
        raise ValueError("polarity must be 0 or 1")
    return ev
