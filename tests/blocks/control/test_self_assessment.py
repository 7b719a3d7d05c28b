"""The loop's self-assessment (blocks/control/self_assessment.py), alone, on a world whose
true residual is known exactly: a sky drifting linearly, a stage that dithers and feeds a
harmonic forward, 10 Hz window estimates of what the sensor saw."""

import math

import numpy as np
import pytest

from ultrafine.blocks.control.self_assessment import PointingSelfAssessment
from ultrafine.blocks.messages.harmonics import HarmonicModel
from ultrafine.blocks.messages.perception import TranslationEstimate
from ultrafine.blocks.messages.stage import StageState
from ultrafine.runtime.execution.harness import BlockHarness

PITCH_UM, IFOV = 4.86, 4.219
DITHER_UM, DITHER_HZ = 0.7, 5.0
WHEEL_HZ, WHEEL_PX = 47.0, 0.4


def sky_px(t_s):
    """The sky's image position with the stage at 0: a drift, and a wheel harmonic."""
    t_s = np.asarray(t_s, dtype=float)
    drift = np.column_stack([3.0 * t_s, -2.0 * t_s])
    wheel = WHEEL_PX * np.column_stack([np.sin(2 * np.pi * WHEEL_HZ * t_s)] * 2)
    return drift + wheel


def stage_um(t_s, feed_forward=True):
    """What a loop would do: cancel the drift 20 ms late, dither, cancel the harmonic."""
    t_s = np.asarray(t_s, dtype=float)
    late = np.clip(t_s - 0.02, 0, None)
    s = np.column_stack([3.0 * late, -2.0 * late]) * PITCH_UM
    w = 2 * np.pi * DITHER_HZ * t_s
    s += DITHER_UM * np.column_stack([np.cos(w), np.sin(w)])
    if feed_forward:
        s += WHEEL_PX * PITCH_UM * np.column_stack([np.sin(2 * np.pi * WHEEL_HZ * t_s)] * 2)
    return s


def true_residual_arcsec(t_s, feed_forward=True):
    return (sky_px(t_s) - stage_um(t_s, feed_forward) / PITCH_UM) * IFOV


def estimate(t_us, valid=True, origin_t_us=0, offset_px=(0.0, 0.0)):
    """The image position at t_us as a window estimate gives it: the sky's smooth motion
    (a window averages the harmonic out) less the stage position it saw."""
    t_s = t_us / 1e6
    drift = np.array([3.0 * t_s, -2.0 * t_s])
    img = drift - stage_um([t_s])[0] / PITCH_UM + np.asarray(offset_px)
    return TranslationEstimate(t_us=t_us, valid=valid, x_px=float(img[0]), y_px=float(img[1]),
                               origin_t_us=origin_t_us)  # fmt: skip


def run(duration_s=10.0, harmonics=True, unseen=0.0, lost=None, new_map_at_s=None,
        feed_forward=True):  # fmt: skip
    """Stage reports at 1 kHz, estimates at 10 Hz (each arriving as the stage reports
    reach its time), the harmonic model once a second; returns the harness, stopped."""
    h = BlockHarness(PointingSelfAssessment, {"unseen_arcsec": unseen, "settle_s": 2.0},
                     name="self_assessment")  # fmt: skip
    model = HarmonicModel(freqs_hz=np.array([WHEEL_HZ]), cos_x_px=np.zeros(1),
                          sin_x_px=np.full(1, WHEEL_PX), cos_y_px=np.zeros(1),
                          sin_y_px=np.full(1, WHEEL_PX))  # fmt: skip
    for ms in range(int(duration_s * 1000) + 1):
        t_us = ms * 1000
        s = stage_um([ms / 1000], feed_forward)[0]
        h.feed("stage", StageState(t_us=t_us, x_um=float(s[0]), y_um=float(s[1])))
        if harmonics and ms % 1000 == 0:
            h.feed("harmonics", model, at_us=t_us)
        if ms % 100 == 0:
            is_lost = lost is not None and lost[0] <= ms / 1000 < lost[1]
            moved = new_map_at_s is not None and ms / 1000 >= new_map_at_s
            e = estimate(t_us, valid=not is_lost, origin_t_us=1 if moved else 0,
                         offset_px=(50.0, -20.0) if moved else (0.0, 0.0))  # fmt: skip
            h.feed("estimate", e)
        if ms % 1000 == 0 and ms:
            h.tick("publish", at_us=t_us)
    h.stop()
    return h


def _true_sigma(duration_s=10.0, feed_forward=True):
    t = np.arange(2000, int(duration_s * 1000)) / 1000
    return true_residual_arcsec(t, feed_forward).std(axis=0)


def test_it_reconstructs_the_true_residual_from_the_stage_and_the_estimates():
    h = run()
    want = _true_sigma()
    # the dither's circle (0.7 um: 0.43 arcsec per axis) and the drift's 20 ms lag: what
    # the estimates' own spread, sampled at 10 Hz in step with the dither, does not show
    assert h.metrics["self_seen_x_arcsec"] == pytest.approx(want[0], rel=0.02)
    assert h.metrics["self_seen_y_arcsec"] == pytest.approx(want[1], rel=0.02)
    assert h.metrics["sigma_x_self_arcsec"] == h.metrics["self_seen_x_arcsec"]
    assert h.metrics["self_assessed_fraction"] > 0.98


def test_the_harmonics_fed_forward_are_part_of_the_sky():
    # without the model the feed-forward's own motion looks like pointing error
    with_model, without = run(harmonics=True), run(harmonics=False)
    assert with_model.metrics["self_seen_x_arcsec"] == pytest.approx(_true_sigma()[0], rel=0.02)
    wheel_arcsec = WHEEL_PX * IFOV / math.sqrt(2)
    assert without.metrics["self_seen_x_arcsec"] == pytest.approx(
        math.hypot(_true_sigma()[0], wheel_arcsec), rel=0.03
    )


def test_motion_the_sensor_cannot_see_is_added_in_quadrature():
    h = run(unseen=2.0)
    assert h.metrics["sigma_x_self_arcsec"] == pytest.approx(
        math.hypot(h.metrics["self_seen_x_arcsec"], 2.0)
    )


def test_a_lost_field_leaves_its_time_unassessed_and_nothing_is_interpolated_across():
    h = run(lost=(4.0, 6.0))
    assert h.metrics["self_seen_x_arcsec"] == pytest.approx(_true_sigma()[0], rel=0.03)
    assert h.metrics["self_assessed_fraction"] == pytest.approx(6 / 8, abs=0.03)


def test_a_new_map_origin_is_not_interpolated_across():
    # the estimates jump by the new origin's offset: a ramp across it would be 50 px
    h = run(new_map_at_s=5.0)
    assert h.metrics["self_seen_x_arcsec"] == pytest.approx(_true_sigma()[0], rel=0.03)
    assert h.metrics["self_assessed_fraction"] == pytest.approx(7.9 / 8, abs=0.02)


def test_it_publishes_the_last_span_once_a_second():
    h = run(duration_s=12.0)
    out = h.outputs["assessment"]
    assert len(out) >= 10 and [a.t_us for a in out] == sorted(a.t_us for a in out)
    last = out[-1]
    assert last.span_s == 10.0 and 0.98 < last.assessed_fraction <= 1.0
    t = np.arange(2000, 12000) / 1000
    assert last.sigma_x_self_arcsec == pytest.approx(
        true_residual_arcsec(t).std(axis=0)[0], rel=0.05
    )


def test_no_estimate_gives_no_metric_and_no_error():
    h = BlockHarness(PointingSelfAssessment, {}, name="self_assessment")
    for ms in range(0, 3000, 10):
        h.feed("stage", StageState(t_us=ms * 1000, x_um=0.0, y_um=0.0))
    h.feed("estimate", TranslationEstimate(t_us=2_900_000, valid=False), at_us=3_000_000)
    h.tick("publish", at_us=3_000_000)
    h.stop()
    assert "sigma_x_self_arcsec" not in h.metrics and not h.outputs["assessment"]
