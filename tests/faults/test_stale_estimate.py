"""Fault row 1: a stale estimate (few events in a static scene). Silence is not failure:
the PID freezes its integrator, holds its last absolute target, stops the target's ramp
after ``coast_ms`` and picks up again on the first valid estimate."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.control.pid import PointingPid
from ultrafine.blocks.messages.perception import FilterState
from ultrafine.runtime.execution.harness import BlockHarness

PITCH = 4.86
PARAMS = {"kp": 0.5, "ki_hz": 2.0, "coast_ms": 500.0, "command_hz": 100.0}


def est(t_us, x, valid=True, vx=0.0):
    return FilterState(t_us=t_us, valid=valid, x_px=x, y_px=0.0, vx_px_s=vx, vy_px_s=0.0)


def converging(h, until_us=500_000):
    """Valid estimates every 100 ms with a 1 px error and a 2 px/s drift."""
    for t_us in range(100_000, until_us + 1, 100_000):
        h.run_timers(until_us=t_us)
        h.feed("estimate", est(t_us, 1.0, vx=2.0))


def test_silence_freezes_the_integrator_and_holds_then_stops_the_ramp():
    h = BlockHarness(PointingPid, PARAMS)
    converging(h)
    integral = h.block.integral.copy()
    last = h.outputs["command"][-1]
    assert integral[0] < 0 and last.vx_um_s == pytest.approx(2.0 * PITCH)
    n = len(h.outputs["command"])
    # 1.5 s of invalid estimates (a quiet scene) with resends at 100 Hz in between
    for t_us in range(600_000, 2_000_001, 100_000):
        h.run_timers(until_us=t_us)
        h.feed("estimate", est(t_us, 0.0, valid=False))
    assert np.array_equal(h.block.integral, integral)  # nothing integrated on no information
    silent = h.outputs["command"][n:]
    moving = [c for c in silent if c.vx_um_s != 0.0]
    held = [c for c in silent if c.vx_um_s == 0.0]
    # the ramp goes on for coast_ms after the last target, then stops where it got to
    assert max(c.t_us for c in moving) < last.t_us + 500_000
    stop_t_us = min(c.t_us for c in held)
    assert stop_t_us == last.t_us + 500_000  # the first invalid estimate past the deadline
    stopped_x = last.x_um + 2.0 * PITCH * 0.5
    assert all(c.x_um == pytest.approx(stopped_x) for c in held)  # an absolute hold
    assert all(c.y_um == pytest.approx(last.y_um) for c in held)
    assert all(b.seq == a.seq + 1 for a, b in zip(silent, silent[1:], strict=False))


def test_the_first_valid_estimate_after_silence_resumes_control_at_once():
    h = BlockHarness(PointingPid, PARAMS)
    converging(h)
    integral = h.block.integral.copy()
    for t_us in range(600_000, 1_500_001, 100_000):
        h.feed("estimate", est(t_us, 0.0, valid=False))
    held = h.outputs["command"][-1]
    h.feed("estimate", est(1_600_000, 3.0), at_us=1_600_000)  # the field is seen again
    back = h.outputs["command"][-1]
    assert back.t_us == 1_600_000 and back.seq == held.seq + 1  # recovery: 0 ms
    # from the held target: u = kp e + ki int(e) as it froze (e = -3 px; the slew limit,
    # 1000 um/s over the 1.1 s since the last valid estimate, allows it all)
    u = 0.5 * -3.0 + 2.0 * integral[0]
    assert back.x_um == pytest.approx(held.x_um - u * PITCH)
    assert back.vx_um_s == 0.0
    # the silence (1.1 s, over coast_ms) is not integrated: no kick from no information
    assert np.array_equal(h.block.integral, integral)
    h.feed("estimate", est(1_700_000, 3.0), at_us=1_700_000)  # then integrating again
    assert h.block.integral[0] == pytest.approx(integral[0] - 3.0 * 0.1)
