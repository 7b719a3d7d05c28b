"""Reading the stage's reports at the camera's times: from each report on at its velocity."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.stage import StageState
from ultrafine.blocks.sim.samples import motion_steps, stage_at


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


def test_a_straight_move_is_merged_into_steps_of_at_most_max_step():
    t = np.arange(0, 100_001, 250)
    x = 3e-6 * t  # 3 px/s: 0.3 px in the window
    kept = motion_steps(t, x, np.zeros_like(x), 0.05, 0.005)
    assert kept[0] == 0 and kept[-1] == len(t) - 1
    assert 7 <= len(kept) <= 9  # 0.3 px in steps of at most 0.05 px, not 401
    assert np.abs(np.diff(x[kept])).max() <= 0.05 + 1e-12


def test_a_small_fast_oscillation_keeps_a_step_at_every_bend():
    """A wheel's residual, 0.03 px at 118 Hz: it moves less than max_step from one 250 us
    step to the next, but a line from one kept step to the next must follow it."""
    t = np.arange(0, 20_001, 250)
    x = 0.03 * np.sin(2 * np.pi * 118 * t / 1e6)
    y = np.zeros_like(x)
    kept = motion_steps(t, x, y, 0.05, 0.005)
    f = np.interp(t, t[kept], x[kept])  # what the pixels are given
    assert np.abs(f - x).max() <= 0.005
    # merging on the distance moved alone lets the line cut the oscillation's turns
    loose = motion_steps(t, x, y, 0.05, 1.0)
    assert np.abs(np.interp(t, t[loose], x[loose]) - x).max() > 0.02


def test_a_jump_keeps_both_its_sides():
    t = np.array([0, 1000, 1999, 2000, 3000, 4000])
    x = np.array([0.0, 0.0, 0.0, 5.0, 5.0, 5.0])
    kept = motion_steps(t, x, np.zeros_like(x), 0.05, 0.005)
    assert {2, 3} <= set(kept.tolist())
