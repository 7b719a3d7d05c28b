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


def mean_position(
    history: Iterable[StageState], t0_us: int, t1_us: int, default: np.ndarray
) -> np.ndarray:
    """The time-weighted mean (um) of the reported positions over ``[t0_us, t1_us)``, each
    held until the next report: what an estimate averaged over that window saw of the
    stage. A window of zero length is the position at ``t0_us``; a window that starts
    before the first report is averaged from that report on; ``default`` if nothing was
    reported before ``t1_us``."""
    if t1_us <= t0_us:
        return position_at(history, t0_us, default)
    total = np.zeros(2)
    held: np.ndarray | None = None
    held_from = t0_us
    covered = 0
    for st in history:  # oldest first
        if st.t_us >= t1_us:
            break
        start = max(st.t_us, t0_us)
        if held is not None and start > held_from:
            total += held * (start - held_from)
            covered += start - held_from
        held, held_from = np.array([st.x_um, st.y_um]), start
    if held is None:
        return default
    total += held * (t1_us - held_from)
    covered += t1_us - held_from
    return total / covered
