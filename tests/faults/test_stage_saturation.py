"""Fault row 5: a rate-saturated stage. The PID limits its targets' slew; a stage slower
than its commands lags them, and the Kalman filter's control input is the motion the
stage achieved (its reported position), not the one commanded, so the next measurement
is predicted where the image really is and is not refused as an outlier."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.control.pid import PointingPid
from ultrafine.blocks.messages.perception import FilterState, TranslationEstimate
from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.blocks.perception.kalman import TranslationKalmanFilter
from ultrafine.blocks.stage.simulated_stage import SimulatedStage
from ultrafine.runtime.execution.harness import BlockHarness

PITCH = 4.86
KF = {"q_px_s2": 1e-6, "adapt_rate": 0.0}
# a stepper at 50 nm x 400 steps/s: 20 um/s, far slower than the command below
SLOW = {"model": "stepper", "max_step_hz": 400.0, "missed_step_prob": 0.0, "latency_ms": 0.0}


def meas(t_us, x):
    return TranslationEstimate(
        t_us=t_us, valid=True, x_px=x, y_px=0.0, cov_px2=np.eye(2) * 0.01, origin_t_us=0
    )


def settled_filter() -> BlockHarness:
    """A filter that has seen a still field for 2 s."""
    h = BlockHarness(TranslationKalmanFilter, KF)
    for k in range(20):
        h.feed("measurement", meas(k * 100_000, 0.0))
    return h


def test_the_filter_takes_the_achieved_not_the_commanded_motion():
    stage = BlockHarness(SimulatedStage, SLOW)
    wired, blind = settled_filter(), settled_filter()
    command = StageCommand(t_us=2_000_000, x_um=48.6, y_um=0.0, seq=1)  # 10 px asked for
    stage.feed("command", command, at_us=2_000_000)
    wired.feed("command", command, at_us=2_000_000)
    blind.feed("command", command, at_us=2_000_000)
    stage.run_timers(until_us=2_100_001)
    for s in stage.outputs["state"]:
        wired.feed("stage", s, at_us=max(s.t_us, wired.now_us))
    achieved_um = stage.outputs["state"][-1].x_um
    assert achieved_um == pytest.approx(2.0, abs=0.25)  # 20 um/s for 0.1 s: saturated
    seen_px = -achieved_um / PITCH  # what the camera sees: the stage's real motion
    wired.feed("measurement", meas(2_100_000, seen_px))
    blind.feed("measurement", meas(2_100_000, seen_px))
    w, b = wired.outputs["state"][-1], blind.outputs["state"][-1]
    assert not w.gated and w.x_px == pytest.approx(seen_px, abs=0.02)
    # without the stage's position the filter expected -10 px and refuses the truth
    assert b.gated and b.x_px == pytest.approx(-10.0, abs=0.05)


def test_the_pid_limits_its_slew_and_does_not_wind_up_while_saturated():
    h = BlockHarness(PointingPid, {"kp": 1.0, "ki_hz": 5.0, "slew_um_s": 20.0})
    for k in range(1, 11):  # a 10 px error that a 20 um/s target needs 2.4 s to cancel
        h.feed("estimate", FilterState(t_us=k * 100_000, valid=True, x_px=10.0))
    xs = np.array([c.x_um for c in h.outputs["command"]])
    assert np.all(np.diff(xs) <= 2.0 + 1e-9)  # 20 um/s x 0.1 s per estimate
    assert np.allclose(h.block.integral, 0.0)
    # recovery: once the error is within what the slew allows, it is cancelled in one step
    h.feed("estimate", FilterState(t_us=1_100_000, valid=True, x_px=0.2))
    assert h.outputs["command"][-1].x_um == pytest.approx(xs[-1] + 0.2 * PITCH)
