"""Reading a stage's reported positions back in time: at an instant, and over a window."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.stage import StageState
from ultrafine.blocks.messages.stage_history import mean_position, position_at, position_seen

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


@pytest.mark.parametrize("block", ["kalman", "pid", "self_assessment"])
def test_a_long_event_window_keeps_every_stage_report_it_averages(block):
    """An 800 ms window at 1 kHz of reports, 435 ms old: 1,235 reports back. The 512 an
    input kept before would have started the mean at the oldest kept, silently."""
    from ultrafine.blocks.control.pid import PointingPid
    from ultrafine.blocks.control.self_assessment import PointingSelfAssessment
    from ultrafine.blocks.perception.kalman import TranslationKalmanFilter
    from ultrafine.runtime.execution.harness import BlockHarness

    cls = {
        "kalman": TranslationKalmanFilter,
        "pid": PointingPid,
        "self_assessment": PointingSelfAssessment,
    }[block]
    h = BlockHarness(cls, {"stage_window_ms": 800.0})
    for t in range(0, 1_835_001, 1000):
        h.feed("stage", StageState(t_us=t, x_um=9.72 if t >= 1_000_000 else 0.0, y_um=0.0))
    seen = position_seen(h.block.stage.history, 1_000_000, 800.0, None)
    assert seen[0] == pytest.approx(4.86, abs=0.02)  # half the window before the move
