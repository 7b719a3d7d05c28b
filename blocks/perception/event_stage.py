"""The image shift the stage made, at any event's time, for the event star tracker.

In a closed loop the stage moves the sensor under the star field: a stage move of +d um
shifts the image by -d / pitch px (NOTES.md). The tracker takes each event's position less
the stage's shift at the time its light fell (the event's time less the sensor's latency),
so that it tracks the field's own motion, smooth however the stage steps, dithers or
oscillates. The positions are the stage's reports, each held until the next (the
simulator's sample-and-hold), kept for ``KEEP_S``.
"""

from __future__ import annotations

import numpy as np

KEEP_S = 2.0  # reports kept: far more than any latency


class StageShift:
    """Reported stage positions, oldest first, and the image shift (px) they make."""

    def __init__(self, pitch_um: float) -> None:
        self.pitch_um = pitch_um
        self.t = np.zeros(0, np.int64)
        self.xy_um = np.zeros((0, 2))

    @property
    def known(self) -> bool:
        """Whether the stage has reported at all (open loop: never; the shift is zero)."""
        return self.t.size > 0

    def take(self, history) -> None:
        """The reports of an input's history (StageStates, oldest first) not taken yet."""
        last = int(self.t[-1]) if self.t.size else None
        new = []
        for st in reversed(history):
            if last is not None and st.t_us <= last:
                break
            new.append((st.t_us, st.x_um, st.y_um))
        if not new:
            return
        new = np.array(new[::-1])
        t = np.concatenate([self.t, new[:, 0].astype(np.int64)])
        xy = np.concatenate([self.xy_um, new[:, 1:]])
        keep = t >= t[-1] - int(KEEP_S * 1e6)
        self.t, self.xy_um = t[keep], xy[keep]

    def shift_px(self, t_us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The image shift (px, x and y) at each time of ``t_us``: the last report at or
        before it (the first report before any)."""
        if self.t.size == 0:
            z = np.zeros(t_us.size)
            return z, z
        i = np.maximum(np.searchsorted(self.t, t_us, side="right") - 1, 0)
        xy = self.xy_um[i]
        return -xy[:, 0] / self.pitch_um, -xy[:, 1] / self.pitch_um

    def at(self, t_us: int) -> np.ndarray:
        """The image shift (px, [x, y]) at one time."""
        sx, sy = self.shift_px(np.array([t_us], np.int64))
        return np.array([sx[0], sy[0]])
