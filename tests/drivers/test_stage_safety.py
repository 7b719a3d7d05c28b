"""SetpointGuard alone: clamps, rate limit, NaN/inf counting, deadline hold."""

from __future__ import annotations

import math

import numpy as np

from ultrafine.drivers.stage_safety import SetpointGuard


def test_rate_and_travel_limits_and_hold():
    g = SetpointGuard(travel_um=10.0, max_speed_um_s=100.0, deadline_ms=50.0, max_step_s=0.02)
    g.reset(np.zeros(2), now_s=0.0)
    assert g.holding and list(g.step(0.01)) == [0.0, 0.0]  # no command yet: hold
    assert g.accept(50.0, -5.0, now_s=0.01) and g.clamped == 1
    assert np.allclose(g.step(0.02), [1.0, -1.0])  # 100 um/s for 10 ms
    assert np.allclose(g.step(1.0)[0], 1.0)  # deadline passed: frozen
    assert g.holds == 1
    g.accept(50.0, -5.0, now_s=1.0)
    assert np.allclose(g.step(1.04), [3.0, -3.0])  # a late cycle moves at most 20 ms worth


def test_non_finite_rejected_and_counted():
    g = SetpointGuard(travel_um=10.0, max_speed_um_s=100.0, deadline_ms=50.0)
    g.reset(np.zeros(2), now_s=0.0)
    for bad in ((math.nan, 0.0), (0.0, math.inf), (-math.inf, 1.0)):
        assert not g.accept(*bad, now_s=0.0)
    assert g.rejected_nonfinite == 3 and g.goal_um is None


def test_from_a_hold_the_motion_counts_from_the_command_not_the_last_cycle():
    g = SetpointGuard(travel_um=10.0, max_speed_um_s=100.0, deadline_ms=50.0, max_step_s=0.02)
    g.reset(np.zeros(2), 0.0)
    assert g.holding and list(g.step(0.005)) == [0.0, 0.0]
    g.accept(5.0, -5.0, 0.012)  # 7 ms after the last cycle
    assert np.allclose(g.step(0.015), [0.3, -0.3])  # 3 ms at 100 um/s, not the cycle's 10
    g.accept(5.0, -5.0, 0.018)  # moving now: a fresh command keeps the cycle's time
    assert np.allclose(g.step(0.020), [0.8, -0.8])
