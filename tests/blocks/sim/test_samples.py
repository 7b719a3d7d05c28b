"""Reading the stage's reports at the camera's times: from each report on at its velocity."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.stage import StageState
from ultrafine.blocks.sim.samples import stage_at


def test_between_reports_the_stage_moves_on_at_the_reported_velocity():
    reports = [
        StageState(t_us=1000, x_um=1.0, y_um=2.0, vx_um_s=500.0, vy_um_s=-1000.0),
        StageState(t_us=2000, x_um=1.6, y_um=1.0, vx_um_s=0.0, vy_um_s=0.0),
        StageState(t_us=3000, x_um=1.6, y_um=1.0),
    ]
    x, y = stage_at(reports, np.array([0, 999, 1000, 1500, 1999, 2000, 2500]))
    assert x == pytest.approx([0.0, 0.0, 1.0, 1.25, 1.4995, 1.6, 1.6])
    assert y == pytest.approx([0.0, 0.0, 2.0, 1.5, 1.001, 1.0, 1.0])


def test_after_the_last_report_it_moves_on_for_one_report_gap_then_holds():
    # a stage that stopped reporting is not extrapolated for ever
    reports = [
        StageState(t_us=1000, x_um=0.0, y_um=0.0, vx_um_s=100.0),
        StageState(t_us=2000, x_um=0.1, y_um=0.0, vx_um_s=100.0),
    ]
    x, _ = stage_at(reports, np.array([2500, 3000, 10_000]))
    assert x == pytest.approx([0.15, 0.2, 0.2])
    one = [StageState(t_us=1000, x_um=3.0, y_um=0.0, vx_um_s=100.0)]
    assert stage_at(one, np.array([5000]))[0] == pytest.approx([3.0])  # no gap: held


def test_a_stage_that_reports_no_velocity_holds_between_reports():
    reports = [StageState(t_us=1000, x_um=1.0, y_um=0.0), StageState(t_us=5000, x_um=2.0, y_um=0.0)]
    x, _ = stage_at(reports, np.array([1000, 4999, 5000, 9000]))
    assert x == pytest.approx([1.0, 1.0, 2.0, 2.0])
