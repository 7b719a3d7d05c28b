"""The stage dither, fixed and adaptive (blocks/control/dither.py), alone and in the PID."""

import math

import numpy as np
import pytest

from ultrafine.blocks.control.dither import START_FRACTION, Dither
from ultrafine.blocks.control.pid import PointingPid
from ultrafine.blocks.messages.perception import FilterState
from ultrafine.runtime.execution.harness import BlockHarness


def test_a_fixed_dither_is_always_its_radius_on_a_circle():
    d = Dither(0.7, 5.0)
    d.observe(False, 0, 10, 0)
    assert d.on and d.now_um == 0.7
    assert np.allclose(d.offset_um(50_000), [0.0, 0.7], atol=1e-12)  # a quarter turn at 5 Hz
    assert math.hypot(*d.offset_um(123_456)) == pytest.approx(0.7)


def test_an_adaptive_dither_grows_while_starved_and_shrinks_while_fed():
    d = Dither(0.8, 5.0, adaptive=True, tau_s=1.0)
    assert not d.on
    d.observe(False, 0, 0, 0)  # no valid estimate: starts at a fraction of the most
    assert d.now_um == pytest.approx(START_FRACTION * 0.8)
    for i in range(1, 10):
        d.observe(True, 2, 10, i * 10_000)  # valid, but 2 of 10 stars found: starved
    assert d.now_um == 0.8  # doubled up to the most, no further
    d.observe(True, 9, 10, 90_000 + 1_000_000)  # fed, a second later
    assert d.now_um == pytest.approx(0.8 * math.exp(-1.0))
    for i in range(2, 20):
        d.observe(True, 9, 10, 100_000 + i * 1_000_000)
    assert not d.on  # below a thousandth of the most: off


def _state(t_us: int, valid: bool, found: int = 10) -> FilterState:
    return FilterState(t_us=t_us, valid=valid, inliers=found, map_stars=10)


def test_the_pid_dithers_only_while_its_estimates_are_starved():
    h = BlockHarness(PointingPid, {"kp": 1.0, "dither_um": 1.0, "dither_hz": 5.0,
                                   "dither_adaptive": True}, name="pid")  # fmt: skip
    cmds = h.outputs["command"]
    for i in range(20):  # a lost field: the dither grows to its most and circles
        h.feed("estimate", _state(i * 10_000, valid=False), at_us=i * 10_000)
    assert math.hypot(cmds[-1].x_um, cmds[-1].y_um) == pytest.approx(1.0)
    for i in range(20, 620):  # six seconds of well-fed estimates: it fades out
        h.feed("estimate", _state(i * 10_000, valid=True), at_us=i * 10_000)
    assert math.hypot(cmds[-1].x_um, cmds[-1].y_um) < 0.01
    h.stop()
    assert 0.05 < h.metrics["pid_dither_mean_um"] < 0.5
