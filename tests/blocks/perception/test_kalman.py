"""The Kalman filter: velocity, control input through B, outlier gating, manoeuvres."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.perception import TranslationEstimate
from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.blocks.perception.kalman import TranslationKalmanFilter
from ultrafine.runtime.execution.harness import BlockHarness

COV = np.eye(2) * 0.01


def meas(t_us, x, y, valid=True):
    return TranslationEstimate(
        t_us=t_us,
        valid=valid,
        x_px=x,
        y_px=y,
        cov_px2=COV,
        state="tracking",
        origin_t_us=0,
        inliers=10,
    )


def test_constant_velocity_is_estimated():
    h = BlockHarness(TranslationKalmanFilter)
    rng = np.random.default_rng(0)
    for k in range(60):
        t = k * 0.1
        h.feed("measurement", meas(int(t * 1e6), 5.0 * t + rng.normal(0, 0.1), -2.0 * t))
    s = h.outputs["state"][-1]
    assert s.vx_px_s == pytest.approx(5.0, abs=0.5) and s.vy_px_s == pytest.approx(-2.0, abs=0.5)
    assert s.x_px == pytest.approx(5.0 * 5.9, abs=0.2) and s.state_cov.shape == (4, 4)


def test_stage_commands_enter_as_control_input():
    h = BlockHarness(TranslationKalmanFilter, {"q_px_s2": 1e-6, "adapt_rate": 0.0})
    for k in range(20):
        h.feed("measurement", meas(k * 100_000, 0.0, 0.0))
    before = h.outputs["state"][-1].x_px
    # the stage moves the sensor +9.72 um: the image shifts -2 px. Without B set, filterpy
    # would ignore u and the prediction would stay at 0.
    h.feed("command", StageCommand(t_us=2_000_000, x_um=9.72, y_um=0.0, seq=1))
    h.feed("measurement", meas(2_050_000, -2.0, 0.0))
    s = h.outputs["state"][-1]
    assert not s.gated and abs(before) < 1e-3
    assert s.x_px == pytest.approx(-2.0, abs=0.01)
    assert np.allclose(h.block.kf.B, [[1, 0], [0, 1], [0, 0], [0, 0]])


def test_an_outlier_is_gated_and_counted_a_manoeuvre_is_followed():
    h = BlockHarness(TranslationKalmanFilter, {"adapt_rate": 0.0})
    for k in range(30):
        h.feed("measurement", meas(k * 100_000, 0.0, 0.0))
    h.feed("measurement", meas(3_000_000, 40.0, 0.0))  # a glitch
    assert h.outputs["state"][-1].gated and abs(h.outputs["state"][-1].x_px) < 0.5
    for k in range(31, 45):  # a real change of course: 10 px/s from now on
        h.feed("measurement", meas(k * 100_000, 1.0 * (k - 30), 0.0))
    s = h.outputs["state"][-1]
    assert s.x_px == pytest.approx(14.0, abs=0.5) and s.vx_px_s == pytest.approx(10.0, abs=2.0)
    h.stop()
    assert h.metrics["block_gated"] == 1


def test_invalid_measurements_pass_through_as_invalid():
    h = BlockHarness(TranslationKalmanFilter)
    h.feed("measurement", meas(0, 0.0, 0.0, valid=False))
    assert not h.outputs["state"][-1].valid


def test_the_stage_motion_an_estimate_saw_is_averaged_over_its_event_window():
    """A stage that moved halfway through a 100 ms event window shifted what that window
    saw by half its move: the filter's control input says the same."""
    from ultrafine.blocks.messages.stage import StageState

    h = BlockHarness(
        TranslationKalmanFilter, {"q_px_s2": 1e-6, "adapt_rate": 0.0, "stage_window_ms": 100.0}
    )
    h.feed("stage", StageState(t_us=0, x_um=0.0, y_um=0.0))
    for k in range(20):
        h.feed("measurement", meas(k * 100_000, 0.0, 0.0))
    h.feed("stage", StageState(t_us=2_000_000, x_um=9.72, y_um=0.0))  # +2 px of image
    h.feed("measurement", meas(2_000_000, -1.0, 0.0))  # window 1.95 .. 2.05 s: half of it
    assert h.outputs["state"][-1].x_px == pytest.approx(-1.0, abs=0.01)
    h.feed("measurement", meas(2_100_000, -2.0, 0.0))
    assert h.outputs["state"][-1].x_px == pytest.approx(-2.0, abs=0.01)
