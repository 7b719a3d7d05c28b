"""The pointing controller: gains, limits, anti-windup, holding on silence."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.control.pid import PointingPid
from ultrafine.blocks.messages.perception import FilterState
from ultrafine.blocks.messages.stage import StageState
from ultrafine.runtime.harness import BlockHarness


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
