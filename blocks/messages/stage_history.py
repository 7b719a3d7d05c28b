"""Reading a stage's reported positions back in time."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ultrafine.blocks.messages.stage import StageState


def position_at(history: Iterable[StageState], t_us: int, default: np.ndarray) -> np.ndarray:
    """The last reported position (um) at or before ``t_us``; ``default`` if none."""
    best = None
    for st in history:  # oldest first
        if st.t_us > t_us:
            break
        best = st
    return default if best is None else np.array([best.x_um, best.y_um])
