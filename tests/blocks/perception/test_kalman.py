"""The Kalman filter: velocity, control input through B, outlier gating, manoeuvres."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ultrafine.blocks.messages.perception import TranslationEstimate
from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.blocks.perception.kalman import TranslationKalmanFilter
from ultrafine.runtime.execution.harness import BlockHarness

COV = np.eye(2) * 0.01


def meas(t_us, x, y, valid=True, state="tracking"):
    return TranslationEstimate(
        t_us=t_us,
        valid=valid,
        x_px=x,
        y_px=y,
        cov_px2=COV,
        state=state,
        origin_t_us=0,
        inliers=10,
    )


def test_constant_velocity_is_estimated():
    h = BlockHarness(TranslationKalmanFilter)
    rng = np.random.default_rng(0)
    for k in range(60):
        t = k * 0.1
        h.feed("measurement", meas(int(t * 1e6), 5.0 * t + rng.normal(0, 0.1), -2.0 * t))
    s = h.outputs["state"][-1]
    assert s.vx_px_s == pytest.approx(5.0, abs=0.5) and s.vy_px_s == pytest.approx(-2.0, abs=0.5)
    assert s.x_px == pytest.approx(5.0 * 5.9, abs=0.2) and s.state_cov.shape == (4, 4)


def test_stage_commands_enter_as_control_input():
    h = BlockHarness(TranslationKalmanFilter, {"q_px_s2": 1e-6, "adapt_rate": 0.0})
    for k in range(20):
        h.feed("measurement", meas(k * 100_000, 0.0, 0.0))
    before = h.outputs["state"][-1].x_px
    # the stage moves the sensor +9.72 um: the image shifts -2 px. Without B set, filterpy
    # would ignore u and the prediction would stay at 0.
    h.feed("command", StageCommand(t_us=2_000_000, x_um=9.72, y_um=0.0, seq=1))
    h.feed("measurement", meas(2_050_000, -2.0, 0.0))
    s = h.outputs["state"][-1]
    assert not s.gated and abs(before) < 1e-3
    assert s.x_px == pytest.approx(-2.0, abs=0.01)
    assert np.allclose(h.block.kf.B, [[1, 0], [0, 1], [0, 0], [0, 0]])


def test_an_outlier_is_gated_and_counted_a_manoeuvre_is_followed():
    h = BlockHarness(TranslationKalmanFilter, {"adapt_rate": 0.0})
    for k in range(30):
        h.feed("measurement", meas(k * 100_000, 0.0, 0.0))
    h.feed("measurement", meas(3_000_000, 40.0, 0.0))  # a glitch
    assert h.outputs["state"][-1].gated and abs(h.outputs["state"][-1].x_px) < 0.5
    for k in range(31, 45):  # a real change of course: 10 px/s from now on
        h.feed("measurement", meas(k * 100_000, 1.0 * (k - 30), 0.0))
    s = h.outputs["state"][-1]
    assert s.x_px == pytest.approx(14.0, abs=0.5) and s.vx_px_s == pytest.approx(10.0, abs=2.0)
    h.stop()
    assert h.metrics["block_gated"] == 1


def test_invalid_measurements_pass_through_as_invalid():
    h = BlockHarness(TranslationKalmanFilter)
    h.feed("measurement", meas(0, 0.0, 0.0, valid=False))
    assert not h.outputs["state"][-1].valid


def test_the_stage_motion_an_estimate_saw_is_averaged_over_its_event_window():
    """A stage that moved halfway through a 100 ms event window shifted what that window
    saw by half its move: the filter's control input says the same."""
    from ultrafine.blocks.messages.stage import StageState

    h = BlockHarness(
        TranslationKalmanFilter, {"q_px_s2": 1e-6, "adapt_rate": 0.0, "stage_window_ms": 100.0}
    )
    h.feed("stage", StageState(t_us=0, x_um=0.0, y_um=0.0))
    for k in range(20):
        h.feed("measurement", meas(k * 100_000, 0.0, 0.0))
    h.feed("stage", StageState(t_us=2_000_000, x_um=9.72, y_um=0.0))  # +2 px of image
    h.feed("measurement", meas(2_000_000, -1.0, 0.0))  # window 1.95 .. 2.05 s: half of it
    assert h.outputs["state"][-1].x_px == pytest.approx(-1.0, abs=0.01)
    h.feed("measurement", meas(2_100_000, -2.0, 0.0))
    assert h.outputs["state"][-1].x_px == pytest.approx(-2.0, abs=0.01)


def _lost_and_back(params: dict) -> tuple[list, BlockHarness]:
    """A field at rest, 10 ms estimates from 400 ms windows; lost for 0.8 s; back 3 px away,
    the first windows back wandering (few of their events are new) before they settle."""
    h = BlockHarness(TranslationKalmanFilter, {"stage_window_ms": 400.0, **params})
    for k in range(100):
        h.feed("measurement", meas(k * 10_000, 0.0, 0.0))
    for k in range(100, 180):  # the tracker says lost after 5 windows
        state = "tracking" if k < 105 else "lost"
        h.feed("measurement", meas(k * 10_000, 0.0, 0.0, valid=False, state=state))
    back = [3.0, 3.5, 3.3, 2.5, 2.0, 1.7] + [1.5] * 60
    states = []
    for k, x in enumerate(back, start=180):
        h.feed("measurement", meas(k * 10_000, x, 0.0))
        states.append(h.outputs["state"][-1])
    h.stop()
    return states, h


def test_a_field_found_again_restarts_the_position_and_keeps_the_velocity():
    states, h = _lost_and_back({})
    assert h.metrics["block_restarts"] == 1
    assert max(abs(s.vx_px_s) for s in states) < 1.0  # no velocity from the wandering
    assert max(abs(s.x_px - 1.5) for s in states[10:]) < 0.05
    # the same filter without the restart takes the wandering as a manoeuvre, and
    # overshoots by more than 1 px on the velocity it set
    states, h = _lost_and_back({"restart_when_lost": False})
    assert h.metrics["block_restarts"] == 0
    assert max(abs(s.vx_px_s) for s in states) > 4.0
    assert max(abs(s.x_px - 1.5) for s in states[10:]) > 1.0


def test_a_moving_field_found_again_goes_on_at_its_velocity():
    """A field drifting at 4 px/s, lost for 0.5 s: the position restarts where the first
    window back puts it, and the velocity it coasted on is the one kept."""
    h = BlockHarness(TranslationKalmanFilter, {"stage_window_ms": 100.0})
    for k in range(50):
        h.feed("measurement", meas(k * 100_000, 0.4 * k, 0.0))
    for k in range(50, 55):
        h.feed("measurement", meas(k * 100_000, 0.0, 0.0, valid=False, state="lost"))
    for k in range(55, 60):
        h.feed("measurement", meas(k * 100_000, 0.4 * k + 0.3, 0.0))  # back 0.3 px off
    h.stop()
    s = h.outputs["state"][-1]
    assert h.metrics["block_restarts"] == 1
    assert s.vx_px_s == pytest.approx(4.0, abs=0.3)
    assert s.x_px == pytest.approx(0.4 * 59 + 0.3, abs=0.1)


def test_windows_missed_while_tracking_keep_the_velocity():
    """A corner of the square: two windows without an estimate, the tracker still tracking
    (not lost). The filter coasts through them on the velocity it learnt; no restart."""
    h = BlockHarness(TranslationKalmanFilter)
    for k in range(30):
        valid = k not in (20, 21)
        h.feed("measurement", meas(k * 100_000, 2.0 * k * 0.1, 0.0, valid=valid))
    h.stop()
    assert h.metrics["block_restarts"] == 0
    assert h.outputs["state"][-1].vx_px_s == pytest.approx(2.0, abs=0.3)


def _sliding(params: dict, jump_px: float, jump_ms: float) -> BlockHarness:
    """500 Hz estimates of a still field from 200 ms sliding windows, off by ``jump_px`` in
    x for ``jump_ms`` (a sparse window's one-sided centroids agree on a wrong place), then
    back, unless the jump lasts."""
    h = BlockHarness(TranslationKalmanFilter, {"adapt_rate": 0.0, **params})
    rng = np.random.default_rng(3)
    for k in range(1500):
        t_us = k * 2000
        off = jump_px if 1_000_000 <= t_us < 1_000_000 + jump_ms * 1000 else 0.0
        m = meas(t_us, off + rng.normal(0, 0.05), rng.normal(0, 0.05))
        h.feed("measurement", dataclasses.replace(m, t_end_us=t_us))
    return h


def test_refusals_within_one_event_window_are_one_not_a_manoeuvre():
    states = [s for s in _sliding({"stage_window_ms": 200.0}, 1.7, 6.0).outputs["state"]
              if s.t_us >= 500_000]  # fmt: skip
    worst = max(abs(s.x_px) for s in states)
    fastest = max(abs(s.vx_px_s) for s in states)
    assert worst < 0.1 and fastest < 1.0
    # counted per estimate, the second refusal 2 ms after the first is a manoeuvre: the
    # filter takes the wrong place and a velocity from it
    old = _sliding({"stage_window_ms": 0.0}, 1.7, 6.0).outputs["state"]
    assert max(abs(s.x_px) for s in old) > 0.3 and max(abs(s.vx_px_s) for s in old) > 30.0


def test_a_jump_that_lasts_beyond_the_event_window_is_followed():
    states = _sliding({"stage_window_ms": 200.0}, 3.0, 10_000.0).outputs["state"]
    after = [s for s in states if s.t_us >= 1_500_000]
    assert all(abs(s.x_px - 3.0) < 0.2 for s in after)
    held = [s for s in states if 1_000_000 <= s.t_us < 1_190_000]
    assert all(abs(s.x_px) < 0.1 for s in held)  # refused for one window, then taken


def _quiet_field(params: dict, weak: list[tuple[float, int]]) -> list:
    """10 Hz estimates of a still field from all 15 of the map's stars, then ``weak``
    ones (x px, inliers), then all 15 again."""
    h = BlockHarness(TranslationKalmanFilter, {"adapt_rate": 0.0, **params})
    rng = np.random.default_rng(5)
    seq = [(0.0, 15)] * 30 + weak + [(0.0, 15)] * 20
    for k, (x, inliers) in enumerate(seq):
        m = meas(k * 100_000, x + rng.normal(0, 0.05), rng.normal(0, 0.05))
        h.feed("measurement", dataclasses.replace(m, inliers=inliers, map_stars=15))
    return h.outputs["state"][30:]


def test_estimates_from_few_of_the_map_stars_are_outliers_not_a_manoeuvre():
    # a quiet field's sparse windows: a few one-sided centroids, agreeing on a wrong place
    weak = [(1.5, 3), (-2.7, 3)]
    states = _quiet_field({}, weak)
    assert max(abs(s.x_px) for s in states) < 0.4 and max(abs(s.vx_px_s) for s in states) < 2
    assert [s.gated for s in states[:3]] == [True, True, False]
    old = _quiet_field({"maneuver_min_fraction": 0.0}, weak)  # the second taken: 23 px/s
    assert max(abs(s.vx_px_s) for s in old) > 10


def test_a_field_seen_by_few_stars_at_a_new_place_restarts_it_after_reset_after():
    # a filter this sure of itself refuses them all: the 6th refusal restarts it there
    states = _quiet_field({"q_px_s2": 1e-3}, [(4.0, 4)] * 8)
    assert all(s.gated for s in states[:6]) and abs(states[4].x_px) < 0.1
    assert all(abs(s.x_px - 4.0) < 0.2 for s in states[5:8])


def _lost_then(back: list[tuple[float, int]]) -> tuple[list, BlockHarness]:
    """A field of 15 map stars at rest, 100 ms estimates, lost for 0.5 s; then estimates
    ``(x_px, inliers)`` come back, one per window."""
    h = BlockHarness(TranslationKalmanFilter, {"stage_window_ms": 100.0})
    for k in range(30):
        h.feed("measurement", dataclasses.replace(meas(k * 100_000, 0.0, 0.0), map_stars=15))
    for k in range(30, 35):
        h.feed("measurement", meas(k * 100_000, 0.0, 0.0, valid=False, state="lost"))
    states = []
    for k, (x, inliers) in enumerate(back, start=35):
        m = dataclasses.replace(meas(k * 100_000, x, 0.0), inliers=inliers, map_stars=15)
        h.feed("measurement", m)
        states.append(h.outputs["state"][-1])
    h.stop()
    return states, h


def test_a_weak_first_estimate_after_a_loss_does_not_restart_the_filter():
    """The realistic exposure's loss: the first estimate back matched 3 of 15 stars 2 px off.
    It is refused; the next, from most of the stars, restarts the filter there."""
    states, h = _lost_then([(2.0, 3), (0.1, 14), (0.1, 14)])
    assert states[0].gated and abs(states[0].x_px) < 0.1
    assert h.metrics["block_restarts"] == 1
    assert abs(states[1].x_px - 0.1) < 0.05 and not states[1].gated


def test_a_field_that_comes_back_only_weak_restarts_after_reset_after_windows():
    states, h = _lost_then([(2.0, 3)] * 8)
    assert all(s.gated for s in states[:5]) and abs(states[4].x_px) < 0.1
    assert h.metrics["block_restarts"] == 1 and abs(states[5].x_px - 2.0) < 0.1
