"""Reading sampled inputs at arbitrary times: drift (interpolated) and stage (moved on at
its reported velocity)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numba import njit


def drift_at(history: Iterable, times_us: np.ndarray):
    """Drift (x, y, nominal x, nominal y) in arcsec at ``times_us`` from recent DriftSamples,
    linearly interpolated; held at the ends; zero when nothing has arrived."""
    t_lo, t_hi = times_us[0], times_us[-1]
    msgs = [m for m in history if len(m.times_us)]
    # the samples around the window are enough: the one before it, those inside, one after
    first = max([i for i, m in enumerate(msgs) if m.times_us[0] <= t_lo], default=0)
    last = min([i for i, m in enumerate(msgs) if m.times_us[-1] >= t_hi], default=len(msgs) - 1)
    msgs = msgs[first : last + 1]
    if not msgs:
        z = np.zeros(len(times_us))
        return z, z, z, z
    t = np.concatenate([m.times_us for m in msgs]).astype(float)
    cols = [
        np.concatenate([getattr(m, k) for m in msgs])
        for k in ("x_arcsec", "y_arcsec", "nominal_x_arcsec", "nominal_y_arcsec")
    ]
    tq = np.asarray(times_us, dtype=float)
    return tuple(np.interp(tq, t, c) for c in cols)


def stage_at(history: Iterable, times_us: np.ndarray):
    """Stage position (x, y) in um at ``times_us``: from the last state reported at or
    before each time, moved on at its reported velocity (a move shows from when the stage
    reports it, not before; a flexure stage goes on moving between its reports, a stepper,
    reporting no velocity, holds). After the last report it moves on for at most the gap
    between the last two, then holds (a stage that stopped reporting is not extrapolated
    for ever); 0 before any report."""
    msgs = list(history)
    if not msgs:
        z = np.zeros(len(times_us))
        return z, z
    t = np.array([m.t_us for m in msgs], dtype=np.int64)
    x = np.array([0.0] + [m.x_um for m in msgs])
    y = np.array([0.0] + [m.y_um for m in msgs])
    vx = np.array([0.0] + [m.vx_um_s for m in msgs])
    vy = np.array([0.0] + [m.vy_um_s for m in msgs])
    tq = np.asarray(times_us, dtype=np.int64)
    i = np.searchsorted(t, tq, side="right")
    since_us = np.where(i > 0, tq - t[np.maximum(i - 1, 0)], 0)
    last_gap_us = t[-1] - t[-2] if len(t) > 1 else 0
    since_us = np.where(i == len(t), np.minimum(since_us, last_gap_us), since_us)
    dt_s = since_us * 1e-6
    return x[i] + vx[i] * dt_s, y[i] + vy[i] * dt_s


def drift_jump_times(history: Iterable, t0_us: int, t1_us: int) -> np.ndarray:
    """Both sides (t - 1 and t) of the drift's jumps in (t0, t1]: the simulation steps
    there, so a jump stays a jump."""
    jumps = [m.jumps_us for m in history if m.jumps_us is not None and len(m.jumps_us)]
    if not jumps:
        return np.zeros(0, np.int64)
    j = np.concatenate(jumps)
    j = j[(j > t0_us) & (j <= t1_us)]
    return np.unique(np.concatenate([j - 1, j]))


def stage_change_times(history: Iterable, t0_us: int, t1_us: int) -> np.ndarray:
    """Times in (t0, t1] at which the reported stage position changes."""
    msgs = list(history)
    out, prev = [], (0.0, 0.0)
    for m in msgs:
        pos = (m.x_um, m.y_um)
        if pos != prev and t0_us < m.t_us <= t1_us:
            out.append(m.t_us)
        prev = pos
    return np.asarray(out, dtype=np.int64)


def motion_steps(
    times_us: np.ndarray, tx: np.ndarray, ty: np.ndarray, max_step_px: float, max_bend_px: float
) -> np.ndarray:
    """Indices of the times to simulate: the first, the last, and enough in between that the
    image moves at most ``max_step_px`` from one to the next (a jump keeps both its sides)
    and that the straight line between two of them, which the pixels are given, passes
    within ``max_bend_px`` of every merged time (a small fast oscillation, a reaction
    wheel's residual, moves little from step to step but bends at every one)."""
    n = len(tx)
    if n <= 2:
        return np.arange(n)
    keep = np.empty(n, np.int64)
    t = np.asarray(times_us, dtype=np.float64)
    x = np.asarray(tx, dtype=np.float64)
    y = np.asarray(ty, dtype=np.float64)
    return keep[: _motion_steps(t, x, y, max_step_px, max_bend_px, keep)].copy()


@njit(cache=True, nogil=True)
def _motion_steps(t, x, y, max_step, max_bend, keep):
    n = x.shape[0]
    keep[0] = 0
    m, k = 1, 0
    for j in range(1, n - 1):
        b = j + 1
        split = max(abs(x[b] - x[k]), abs(y[b] - y[k])) > max_step
        span = t[b] - t[k]
        i = k + 1
        while not split and i < b:  # the image off the line from k to b at a merged time
            f = (t[i] - t[k]) / span
            split = (
                max(abs(x[i] - x[k] - f * (x[b] - x[k])), abs(y[i] - y[k] - f * (y[b] - y[k])))
                > max_bend
            )
            i += 1
        if split:
            keep[m] = j
            m += 1
            k = j
    keep[m] = n - 1
    return m + 1
