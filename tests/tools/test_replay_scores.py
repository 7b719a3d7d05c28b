"""The scores of bench replay on truths and estimates whose answers are known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ultrafine.tools.replay_scores import floor_rmse, score, step_ends_us

T_US = np.arange(0, 3_000_001, 1000, dtype=np.int64)


def step_truth(at_us=1_500_000, size_px=10.0):
    x = np.clip((T_US - at_us) / 10_000, 0, 1) * size_px  # 10 px within 10 ms, then held
    return T_US, x, np.zeros(len(T_US))


def estimates(truth, lag_us=0, offset=3.0, every_us=10_000, valid=True):
    times = np.arange(0, T_US[-1], every_us)
    x = np.interp(times - lag_us, truth[0], truth[1]) + offset
    return [(int(t), float(v), -1.0, valid) for t, v in zip(times, x, strict=True)]


def test_a_perfect_tracker_scores_zero_whatever_its_origin():
    truth = step_truth()
    s = score(estimates(truth), truth, 0)
    assert s["rmse_px"] == pytest.approx(0, abs=1e-9) and s["tracked_fraction"] == 1.0
    assert s["steps"] == 1 and s["step_error_50ms_px"] == pytest.approx(0, abs=1e-9)


def test_a_lagging_tracker_is_off_by_the_step_50_ms_after_it():
    truth = step_truth()
    s = score(estimates(truth, lag_us=200_000), truth, 0)
    # the newest estimate 50 and 100 ms after the step still shows the field before it
    # (less the constant offset the lag leaves over the whole run)
    assert s["step_error_50ms_px"] > 8 and s["step_error_100ms_px"] > 8
    assert score(estimates(truth, valid=False), truth, 0)["tracked_fraction"] == 0.0


def test_steps_are_found_where_the_truth_jumps_and_holds_not_in_fast_oscillations():
    assert list(step_ends_us(step_truth(), 0)) == [1_510_000]
    sine = (T_US, np.sin(2 * math.pi * 100 * T_US / 1e6) * 3.0, np.zeros(len(T_US)))
    assert len(step_ends_us(sine, 0)) == 0


def test_the_one_point_per_window_floor_of_a_sine():
    # a window's mean of sin(w t) is sin(w c) sinc(w T / 2) at its middle c: the error's RMS
    # over many phases is (1 - sinc) / sqrt(2) (70 Hz in 10 ms windows: 0.447 px)
    w, u = 2 * math.pi * 70, math.pi * 70 * 0.010
    sine = (T_US, np.sin(w * T_US / 1e6), np.zeros(len(T_US)))
    want = (1 - math.sin(u) / u) / math.sqrt(2)
    assert floor_rmse(sine, 0, 10_000, 300) == pytest.approx(want, rel=0.03)
    still = (T_US, np.zeros(len(T_US)), np.zeros(len(T_US)))
    assert floor_rmse(still, 0, 10_000, 300) == pytest.approx(0, abs=1e-12)
