"""Reading a stage's reported positions back in time.

A history is a sequence of StageStates, oldest first (an input's ``history`` deque: at
least ``reports_for`` its reader's window). Both readers find where ``t_us`` falls by
bisection and touch only the states from there on, with the arithmetic of a scan from the
oldest state, in the same order: the results are the bit-identical ones of the
straightforward scans kept in tests/blocks/perception/test_stage_history.py.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Iterable, Sequence
from itertools import islice

import numpy as np

from ultrafine.blocks.messages.stage import StageState


def _t_us(st: StageState) -> int:
    return st.t_us


def _seq(history: Iterable[StageState]) -> Sequence[StageState]:
    return history if isinstance(history, Sequence) else list(history)


def _last_at_or_before(history: Sequence[StageState], t_us: int) -> int:
    """Index of the last state reported at or before ``t_us`` (-1 if none); times sorted."""
    return bisect_right(history, t_us, key=_t_us) - 1


REPORTS_PER_MS = 2  # stages report at up to 2 kHz
LOOK_BACK_MS = 1000.0  # an estimate may be this old on arrival (the PID's max_age_ms)


def reports_for(window_ms: float) -> int:
    """How many states a reader of windows of ``window_ms`` must keep: the window and an
    estimate's age before it, at up to 2 kHz (at least 512). Fewer, and a long window's
    mean would silently start at the oldest state kept."""
    return max(512, int(REPORTS_PER_MS * (window_ms + LOOK_BACK_MS)))


def position_at(history: Iterable[StageState], t_us: int, default: np.ndarray) -> np.ndarray:
    """The last reported position (um) at or before ``t_us``; ``default`` if none."""
    history = _seq(history)
    i = _last_at_or_before(history, t_us)
    if i < 0:
        return default
    best = history[i]
    return np.array([best.x_um, best.y_um])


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
    history = _seq(history)
    # states before the last one at or before t0 are superseded by it before the window
    # starts: a scan from the oldest adds nothing for them
    first = max(_last_at_or_before(history, t0_us), 0)
    tx = ty = 0.0
    held = None
    held_from = t0_us
    covered = 0
    for st in islice(history, first, None):
        if st.t_us >= t1_us:
            break
        x, y = st.x_um, st.y_um
        if not (isinstance(x, float) and isinstance(y, float)):
            return _mean_position_arrays(history, t0_us, t1_us, default)
        start = max(st.t_us, t0_us)
        if held is not None and start > held_from:
            # float64 by float64, as numpy does it on [x, y] arrays, element by element
            tx += held[0] * (start - held_from)
            ty += held[1] * (start - held_from)
            covered += start - held_from
        held, held_from = (x, y), start
    if held is None:
        return default
    tx += held[0] * (t1_us - held_from)
    ty += held[1] * (t1_us - held_from)
    covered += t1_us - held_from
    return np.array([tx, ty]) / covered


def position_seen(
    history: Iterable[StageState], t_us: int, window_ms: float, default: np.ndarray
) -> np.ndarray:
    """The stage position an estimate at ``t_us`` saw: the mean over its event window of
    ``window_ms`` centred on ``t_us`` (the position at ``t_us`` for a window of 0)."""
    half_us = int(window_ms * 500)
    return mean_position(history, t_us - half_us, t_us + half_us, default)


def _mean_position_arrays(
    history: Sequence[StageState], t0_us: int, t1_us: int, default: np.ndarray
) -> np.ndarray:
    """The scan on numpy arrays, for positions that are not floats (ints, float32): their
    arithmetic (dtype promotion) is numpy's."""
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
