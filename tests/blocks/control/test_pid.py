"""The pointing controller: gains, limits, anti-windup, holding on silence."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.control.pid import PointingPid
from ultrafine.blocks.messages.perception import FilterState
from ultrafine.blocks.messages.stage import StageState
from ultrafine.runtime.execution.harness import BlockHarness


def est(t_us, x, y, valid=True, vx=0.0, vy=0.0):
    return FilterState(t_us=t_us, valid=valid, x_px=x, y_px=y, vx_px_s=vx, vy_px_s=vy)


def test_a_proportional_step_moves_the_stage_against_the_image():
    h = BlockHarness(PointingPid, {"kp": 1.0})
    h.feed("estimate", est(100_000, 2.0, -1.0))
    cmd = h.outputs["command"][-1]
    # the image is 2 px right: the sensor must follow it, +2 px x 4.86 um
    assert cmd.x_um == pytest.approx(9.72) and cmd.y_um == pytest.approx(-4.86)
    assert cmd.seq == 1


def test_targets_are_absolute_and_built_on_the_stage_position():
    h = BlockHarness(PointingPid, {"kp": 1.0})
    h.feed("stage", StageState(t_us=90_000, x_um=3.0, y_um=0.0))
    h.feed("estimate", est(100_000, 1.0, 0.0))
    assert h.outputs["command"][-1].x_um == pytest.approx(3.0 + 4.86)
    h.feed("estimate", est(200_000, 1.0, 0.0))  # the stage has not moved: ask the same
    assert h.outputs["command"][-1].x_um == pytest.approx(3.0 + 4.86)


def test_a_partial_gain_goes_its_share_of_the_way_from_where_the_stage_is_now():
    h = BlockHarness(PointingPid, {"kp": 0.5})
    h.feed("stage", StageState(t_us=0, x_um=0.0, y_um=0.0))
    h.feed("stage", StageState(t_us=40_000, x_um=10.0, y_um=0.0))
    # the image was where it should be when the stage was at 0 (the estimate's time): the
    # stage, at 10 um now, goes half way back (not to half of nothing from 0)
    h.feed("estimate", est(0, 0.0, 0.0), at_us=50_000)
    assert h.outputs["command"][-1].x_um == pytest.approx(5.0)


def _drift_lag_px(kp: float, delay_ms: float) -> float:
    """The image's error in a toy loop: the field drifts at 10 px/s, each estimate arrives
    ``delay_ms`` late (500 Hz), the stage is where it was told one loop later."""
    h = BlockHarness(PointingPid, {"kp": kp, "velocity_feedforward": 0.0})
    pitch, v_px_s, dt_us, late_us = 4.86, 10.0, 2000, int(delay_ms * 1000)
    stage: dict[int, float] = {}
    at = 0.0
    for n in range(1, 1500):
        now = n * dt_us
        stage[now] = at
        h.feed("stage", StageState(t_us=now, x_um=at, y_um=0.0))
        t_est = now - late_us
        image = v_px_s * t_est / 1e6 - stage.get(t_est, 0.0) / pitch  # +d um: -d / pitch px
        h.feed("estimate", est(t_est, image, 0.0, vx=v_px_s), at_us=now)
        at = h.outputs["command"][-1].x_um
    return abs(v_px_s * now / 1e6 - at / pitch)


def test_a_partial_gain_follows_a_drift_without_the_delays_lag():
    # from where the stage was at the estimate's time, kp 0.5 lagged by (1 - kp) / kp of
    # the 20 ms delay: 0.2 px at 10 px/s; now only by the stage's own loop of lag
    assert _drift_lag_px(0.5, 20.0) < 0.06
    assert _drift_lag_px(1.0, 20.0) < 0.03


def test_slew_and_travel_limits_with_anti_windup():
    h = BlockHarness(PointingPid, {"kp": 1.0, "ki_hz": 5.0, "slew_um_s": 10.0, "travel_um": 3.0})
    for k in range(1, 20):
        h.feed("estimate", est(k * 100_000, 5.0, 0.0))
    xs = [c.x_um for c in h.outputs["command"]]
    assert xs[1] - xs[0] <= 1.0 + 1e-9  # 10 um/s over 0.1 s
    assert max(xs) == 3.0
    assert np.allclose(h.block.integral, 0.0)  # nothing wound up while limited
    h.stop()
    assert h.metrics["block_saturated_fraction"] > 0.9


def test_a_dither_at_the_end_of_travel_is_clamped_and_counted():
    h = BlockHarness(PointingPid, {"kp": 1.0, "travel_um": 3.0, "dither_um": 1.0,
                                   "dither_hz": 5.0})  # fmt: skip
    for k in range(1, 11):  # the target sits at the travel limit; the dither circles it
        h.feed("estimate", est(k * 100_000, 5.0, 0.0), at_us=k * 100_000 + 12_500 * (k % 4))
    xs = [c.x_um for c in h.outputs["command"]]
    assert max(xs) <= 3.0 and min(xs) < 3.0  # never beyond the travel, still dithering
    h.stop()
    assert 0 < h.metrics["block_clamped_commands"] <= len(xs)


def test_velocity_feed_forward_and_holding_on_invalid_estimates():
    h = BlockHarness(PointingPid, {"kp": 1.0, "lead_ms": 100.0})
    h.feed("estimate", est(100_000, 0.0, 0.0, vx=10.0))
    assert h.outputs["command"][-1].x_um == pytest.approx(1.0 * 4.86)  # 10 px/s x 0.1 s
    h.feed("estimate", est(200_000, 0.0, 0.0, valid=False))
    assert len(h.outputs["command"]) == 1  # silence: no new command, the target holds


def test_the_target_moves_with_the_image_between_updates():
    h = BlockHarness(PointingPid, {"kp": 1.0})
    h.feed("estimate", est(100_000, 0.0, 0.0, vx=2.0, vy=-1.0))
    cmd = h.outputs["command"][-1]
    assert cmd.vx_um_s == pytest.approx(2.0 * 4.86) and cmd.vy_um_s == pytest.approx(-4.86)


def test_a_dither_circles_the_target_and_goes_on_while_the_field_is_lost():
    plain = BlockHarness(PointingPid, {"kp": 1.0})
    dithered = BlockHarness(PointingPid, {"kp": 1.0, "dither_um": 1.0, "dither_hz": 5.0})
    for k, at_us in enumerate((150_000, 200_000, 250_000)):
        for h in (plain, dithered):
            h.feed("estimate", est(100_000 + k * 50_000, 1.0, 0.5, vx=2.0), at_us=at_us)
        phase = 2 * np.pi * 5.0 * at_us / 1e6
        a, b = plain.outputs["command"][-1], dithered.outputs["command"][-1]
        assert dithered.outputs["command"][-1].t_us == at_us
        assert b.x_um - a.x_um == pytest.approx(np.cos(phase))
        assert b.y_um - a.y_um == pytest.approx(np.sin(phase))
        assert (b.vx_um_s, b.vy_um_s) == (a.vx_um_s, a.vy_um_s)
    # lost: the target holds (its ramp goes on) but the dither keeps the stars moving
    last = plain.outputs["command"][-1]
    dithered.feed("estimate", est(300_000, 0.0, 0.0, valid=False), at_us=300_000)
    held = dithered.outputs["command"][-1]
    phase = 2 * np.pi * 5.0 * 0.3
    ramp_um = last.vx_um_s * 0.05
    assert held.x_um == pytest.approx(last.x_um + ramp_um + np.cos(phase))
    assert held.y_um == pytest.approx(last.y_um + np.sin(phase))
    assert held.seq == dithered.outputs["command"][-2].seq + 1


def test_the_stage_an_estimate_saw_is_its_mean_over_the_event_window():
    h = BlockHarness(PointingPid, {"kp": 1.0, "stage_window_ms": 100.0})
    # the stage was at 0 for the first half of the window and at 2 um for the second
    h.feed("stage", StageState(t_us=0, x_um=0.0, y_um=0.0))
    h.feed("stage", StageState(t_us=100_000, x_um=2.0, y_um=0.0))
    h.feed("estimate", est(100_000, 0.0, 0.0), at_us=150_000)
    assert h.outputs["command"][-1].x_um == pytest.approx(1.0)
    point = BlockHarness(PointingPid, {"kp": 1.0})
    point.feed("stage", StageState(t_us=0, x_um=0.0, y_um=0.0))
    point.feed("stage", StageState(t_us=100_000, x_um=2.0, y_um=0.0))
    point.feed("estimate", est(100_000, 0.0, 0.0), at_us=150_000)
    assert point.outputs["command"][-1].x_um == pytest.approx(2.0)


def test_without_estimates_the_ramp_coasts_a_while_then_stops_where_it_got_to():
    h = BlockHarness(PointingPid, {"kp": 1.0, "coast_ms": 500.0})
    h.feed("estimate", est(100_000, 0.0, 0.0, vx=2.0), at_us=100_000)
    first = h.outputs["command"][-1]
    assert first.vx_um_s == pytest.approx(9.72)
    h.feed("estimate", est(300_000, 0.0, 0.0, valid=False), at_us=400_000)
    assert len(h.outputs["command"]) == 1  # a short loss: the ramp goes on
    h.feed("estimate", est(500_000, 0.0, 0.0, valid=False), at_us=700_000)
    stop = h.outputs["command"][-1]
    assert (stop.vx_um_s, stop.vy_um_s) == (0.0, 0.0)
    assert stop.x_um == pytest.approx(first.x_um + 9.72 * 0.6)
    h.feed("estimate", est(700_000, 0.0, 0.0, valid=False), at_us=900_000)
    assert len(h.outputs["command"]) == 2  # stopped: nothing more to say
