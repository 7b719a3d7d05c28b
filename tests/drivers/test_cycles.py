"""The driver's cycle keeps its rate: the next cycle is due on a fixed grid, so the work of a
cycle is not added to its period, and a stall skips the cycles it missed (no burst)."""

from __future__ import annotations

import pytest

from ultrafine.drivers.cycles import next_due


def test_on_time_the_next_cycle_is_one_period_on_whatever_the_work_took():
    assert next_due(10.0, 0.005, now_s=10.0012) == pytest.approx(10.005)


def test_after_a_stall_the_missed_cycles_are_skipped_on_the_same_grid():
    due = next_due(10.0, 0.005, now_s=10.0127)  # 2.5 periods late
    assert due == pytest.approx(10.015)
    assert due > 10.0127


def test_a_grid_time_equal_to_now_is_not_due_again():
    assert next_due(10.0, 0.005, now_s=10.005) == pytest.approx(10.010)


def test_a_thousand_cycles_keep_the_rate_when_each_takes_a_fifth_of_its_period():
    due, now = 0.0, 0.0
    for _ in range(1000):
        now = due + 0.001  # the cycle ran at its due time and took 1 ms
        due = next_due(due, 0.005, now)
    assert due == pytest.approx(5.0)  # 1000 cycles in 5 s: 200 Hz, not 1 / 6 ms
