"""Reading a stage's reported positions back in time: at an instant, and over a window."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.stage import StageState
from ultrafine.blocks.messages.stage_history import mean_position, position_at

HISTORY = [StageState(t_us=t, x_um=float(t), y_um=-2.0 * t) for t in range(0, 100, 10)]
NONE = np.array([7.0, 7.0])


def test_the_position_at_an_instant_is_the_last_report_before_it():
    assert position_at(HISTORY, 25, NONE).tolist() == [20.0, -40.0]
    assert position_at(HISTORY, -1, NONE) is NONE


@pytest.mark.parametrize(
    ("t0", "t1", "x"),
    [
        (0, 100, 45.0),  # every report held 10 us
        (5, 25, 10.0),  # 0 for 5 us, 10 for 10 us, 20 for 5 us
        (95, 200, 90.0),  # the last report holds on
        (-50, 10, 0.0),  # before the first report: averaged from it on
        (30, 30, 30.0),  # no length: the position at that instant
    ],
)
def test_the_mean_over_a_window_weights_each_report_by_how_long_it_held(t0, t1, x):
    m = mean_position(HISTORY, t0, t1, NONE)
    assert m[0] == pytest.approx(x) and m[1] == pytest.approx(-2.0 * x)


def test_nothing_reported_before_the_window_ends_gives_the_default():
    assert mean_position(HISTORY, -50, -10, NONE) is NONE
    assert mean_position([], 0, 10, NONE) is NONE
