"""Scores of a tracker's estimates against a recording's truth (``ultrafine bench replay``).

Every score compares in the file's own time base shifted to start at 0 (``t_origin_us``),
after the first ``skip_s`` (the replay graph's start-up, not scored), and removes the mean
offset of the errors first: the map origin of each tracker is its own.
"""

from __future__ import annotations

import numpy as np

SKIP_S = 0.5  # the replay graph's skip_s
STEP_PX = 2.0  # a step: the truth moves more than this within STEP_WINDOW_US
STEP_WINDOW_US = 10_000
HOLD_US = 100_000  # ... and then stays within 1 px for this long


def _truth_at(truth: tuple, t_origin_us: int, t_us: np.ndarray) -> np.ndarray:
    t = (truth[0] - t_origin_us).astype(float)
    return np.column_stack([np.interp(t_us, t, truth[1]), np.interp(t_us, t, truth[2])])


def score(estimates: list, truth: tuple, t_origin_us: int) -> dict:
    """RMSE (px) after removing the mean offset; the fraction of the scored windows with an
    estimate; and after each step of the truth the error 50 and 100 ms later (the worst
    step), from the newest estimate then, as a user of the tracker would have it."""
    rows = np.array([(t, x, y) for t, x, y, ok in estimates if ok and t >= SKIP_S * 1e6])
    scored = sum(1 for t, *_ in estimates if t >= SKIP_S * 1e6)
    out = {"rmse_px": float("nan"), "tracked_fraction": 0.0}
    if not len(rows):
        return out
    err = rows[:, 1:] - _truth_at(truth, t_origin_us, rows[:, 0])
    offset = err.mean(axis=0)
    err -= offset
    out["rmse_px"] = float(np.sqrt((err**2).sum(axis=1).mean()))
    out["tracked_fraction"] = len(rows) / max(scored, 1)
    ends = step_ends_us(truth, t_origin_us)
    for after_ms in (50, 100):
        at = np.asarray(ends) + after_ms * 1000
        newest = np.searchsorted(rows[:, 0], at, side="right") - 1
        seen = newest >= 0  # steps with an estimate by then
        e = rows[newest[seen], 1:] - offset - _truth_at(truth, t_origin_us, at[seen])
        worst = float(np.hypot(e[:, 0], e[:, 1]).max(initial=0.0))
        out[f"step_error_{after_ms}ms_px"] = worst if len(ends) else float("nan")
    out["steps"] = len(ends)
    return out


def step_ends_us(truth: tuple, t_origin_us: int) -> np.ndarray:
    """When each step of the truth is over (scored times only): where a run of samples from
    which the truth moves more than STEP_PX within STEP_WINDOW_US has settled, if the truth
    then holds within 1 px for HOLD_US."""
    t = truth[0] - t_origin_us
    later = np.searchsorted(t, t + STEP_WINDOW_US)
    ok = later < len(t)
    i = np.flatnonzero(ok)
    moved = np.hypot(truth[1][later[i]] - truth[1][i], truth[2][later[i]] - truth[2][i])
    starts = t[i[moved > STEP_PX]]
    if not len(starts):
        return np.zeros(0, np.int64)
    runs = np.split(starts, np.flatnonzero(np.diff(starts) > STEP_WINDOW_US) + 1)
    ends = np.array([_settled(t, truth, r[0], r[-1] + STEP_WINDOW_US) for r in runs])

    def holds(end: int) -> bool:  # a step then holds; a fast oscillation does not
        after = (t >= end) & (t < end + HOLD_US)
        if end + HOLD_US > t[-1]:
            return False  # the recording ends first: no telling
        return max(np.ptp(truth[1][after]), np.ptp(truth[2][after])) < 1.0

    ends = np.array([e for e in ends if holds(e)], dtype=np.int64)
    return ends[ends >= SKIP_S * 1e6]


def _settled(t: np.ndarray, truth: tuple, t0: int, t1: int) -> int:
    """The first time in [t0, t1] from which the truth is within 10 % of the move of its
    value at t1 (where a step is over: jitter is well under a tenth of a 5 px step)."""
    span = (t >= t0) & (t <= t1)
    p = np.column_stack([truth[1][span], truth[2][span]])
    left = np.hypot(*(p - p[-1]).T)
    far = np.flatnonzero(left >= 0.1 * np.hypot(*(p[-1] - p[0])))
    return int(t[span][far[-1] + 1]) if len(far) else int(t0)


def floor_rmse(truth: tuple, t_origin_us: int, window_us: int, n_windows: int) -> float:
    """The RMSE a perfect one-point-per-window tracker reaches: each window's estimate is the
    truth's mean over the window, stamped at its middle, against the truth there."""
    t = (truth[0] - t_origin_us).astype(float)
    k = np.floor(t / window_us).astype(np.int64)
    use = (k >= 0) & (k < n_windows) & (t >= SKIP_S * 1e6)
    if not use.any():
        return float("nan")
    ks, idx = np.unique(k[use], return_inverse=True)
    n = np.bincount(idx)
    mean = np.column_stack([np.bincount(idx, truth[i][use]) / n for i in (1, 2)])
    err = mean - _truth_at(truth, t_origin_us, (ks + 0.5) * window_us)
    err -= err.mean(axis=0)
    return float(np.sqrt((err**2).sum(axis=1).mean()))
