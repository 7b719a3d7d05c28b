"""Fault row 2: outliers (hot pixels, cosmic-ray hits, a flash) reach the Kalman filter
as measurements far from its prediction: each is refused and counted, the estimate does
not move; a field that really moved is refused only ``reset_after`` times in a row, then
the filter restarts on it (re-acquisition after N in a row)."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.perception import TranslationEstimate
from ultrafine.blocks.perception.kalman import TranslationKalmanFilter
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.params import ParamError

PARAMS = {"adapt_rate": 0.0, "maneuver_after": 4, "reset_after": 4}


def meas(t_us, x):
    return TranslationEstimate(
        t_us=t_us, valid=True, x_px=x, y_px=0.0, cov_px2=np.eye(2) * 0.01, origin_t_us=0
    )


def still(h, n=30):
    for k in range(n):
        h.feed("measurement", meas(k * 100_000, 0.0))


def test_isolated_outliers_are_refused_and_counted_and_the_estimate_stays():
    h = BlockHarness(TranslationKalmanFilter, PARAMS)
    still(h)
    for k in range(30, 60):  # a hit every third window, then the field as it is
        h.feed("measurement", meas(k * 100_000, 35.0 if k % 3 == 0 else 0.0))
        s = h.outputs["state"][-1]
        assert s.gated == (k % 3 == 0) and abs(s.x_px) < 0.05
    h.stop()
    assert h.metrics["block_gated"] == 10


def test_a_real_jump_is_taken_after_reset_after_refusals_in_a_row():
    h = BlockHarness(TranslationKalmanFilter, PARAMS)
    still(h)
    for k in range(30, 40):  # the field jumped 35 px (a slew the tracker followed)
        h.feed("measurement", meas(k * 100_000, 35.0))
    states = h.outputs["state"][30:]
    assert [s.gated for s in states[:4]] == [True] * 4
    assert all(abs(s.x_px) < 0.05 for s in states[:3])  # held against the first three
    # recovery: the 4th in a row (reset_after x 100 ms = 0.4 s) restarts the filter there
    assert states[3].x_px == 35.0 and states[3].vx_px_s == 0.0
    assert all(not s.gated and s.x_px == pytest.approx(35.0, abs=0.05) for s in states[4:])
    assert states[-1].gated_total == 4


def test_a_reset_that_could_never_happen_is_a_parameter_error():
    """Refusals below ``maneuver_after`` return before the reset is looked at."""
    with pytest.raises(ParamError, match="reset_after must be at least maneuver_after"):
        BlockHarness(TranslationKalmanFilter, {"maneuver_after": 10, "reset_after": 4})
