"""Building the sparse event frame of a set of events."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import EventFrame


def frame_of(
    events: np.ndarray, t_start_us: int, t_end_us: int, width: int, height: int, t_us: int
) -> EventFrame:
    """The event frame (pixels with counts, ON counts and mean times) of ``events``."""
    if events.size == 0:
        e = np.zeros(0)
        return EventFrame(
            t_us=t_us,
            t_start_us=t_start_us,
            t_end_us=t_end_us,
            width=width,
            height=height,
            x=e.astype(np.uint16),
            y=e.astype(np.uint16),
            count=e.astype(np.uint32),
            on_count=e.astype(np.uint32),
            t_mean_us=e,
        )
    flat = events["y"].astype(np.int64) * width + events["x"]
    pixels, inverse, count = np.unique(flat, return_inverse=True, return_counts=True)
    on = np.bincount(inverse, weights=events["p"], minlength=pixels.size)
    t_sum = np.bincount(inverse, weights=events["t"].astype(np.float64), minlength=pixels.size)
    return EventFrame(
        t_us=t_us,
        t_start_us=t_start_us,
        t_end_us=t_end_us,
        width=width,
        height=height,
        x=(pixels % width).astype(np.uint16),
        y=(pixels // width).astype(np.uint16),
        count=count.astype(np.uint32),
        on_count=on.astype(np.uint32),
        t_mean_us=t_sum / count,
    )
