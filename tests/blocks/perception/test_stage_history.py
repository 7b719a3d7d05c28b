"""The stage-history readers (bisection) give bit for bit what the straightforward scans
from the oldest state give: the PID's and the Kalman filter's targets depend on them."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from ultrafine.blocks.messages.stage import StageState
from ultrafine.blocks.messages.stage_history import mean_position, position_at


def scan_position_at(history, t_us, default):
    best = None
    for st in history:
        if st.t_us > t_us:
            break
        best = st
    return default if best is None else np.array([best.x_um, best.y_um])


def scan_mean_position(history, t0_us, t1_us, default):
    """The original linear scan, on numpy arrays, kept as the reference."""
    if t1_us <= t0_us:
        return scan_position_at(history, t0_us, default)
    total, held, held_from, covered = np.zeros(2), None, t0_us, 0
    for st in history:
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


def history(rng, n, kind=float):
    t = np.cumsum(rng.integers(0, 1500, n))  # repeated times too (steps of 0)
    xy = rng.normal(0, 30, (n, 2))
    return deque(
        (
            StageState(t_us=int(a), x_um=kind(x), y_um=kind(y))
            for a, (x, y) in zip(t, xy, strict=True)
        ),
        maxlen=512,
    )


@pytest.mark.parametrize("kind", [float, np.float64, lambda v: int(round(v)), np.float32])
def test_readers_equal_the_scans_bit_for_bit(kind):
    rng = np.random.default_rng(3)
    default = np.array([7.0, -7.0])
    for _ in range(60):
        h = history(rng, int(rng.integers(0, 400)), kind)
        last = h[-1].t_us if h else 1000
        for _ in range(25):
            t0 = int(rng.integers(-2000, last + 3000))
            t1 = t0 + int(rng.choice([0, -5, 1, 999, 40_000, 200_000]))
            got, want = mean_position(h, t0, t1, default), scan_mean_position(h, t0, t1, default)
            assert got.dtype == want.dtype and got.tobytes() == want.tobytes()
            got, want = position_at(h, t0, default), scan_position_at(h, t0, default)
            assert got.dtype == want.dtype and got.tobytes() == want.tobytes()


def test_mean_position_on_a_list_and_known_values():
    h = [StageState(t_us=0, x_um=1.0), StageState(t_us=10, x_um=3.0, y_um=2.0)]
    # [0, 20): 1.0 for 10 us, 3.0 for 10 us
    assert mean_position(h, 0, 20, np.zeros(2)).tolist() == [2.0, 1.0]
    assert mean_position(h, -10, 5, np.zeros(2)).tolist() == [1.0, 0.0]  # from the first on
    assert mean_position(h, -10, 0, np.full(2, 9.0)).tolist() == [9.0, 9.0]  # none before
    assert position_at(h, 9, np.zeros(2)).tolist() == [1.0, 0.0]
    assert position_at(h, 10, np.zeros(2)).tolist() == [3.0, 2.0]
