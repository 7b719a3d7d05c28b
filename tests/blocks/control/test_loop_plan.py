"""The closed loop's defaults by rate and stage (blocks/control/loop_plan.py)."""

import pytest

from ultrafine.blocks.control.loop_plan import (
    DITHER_FROM_HZ,
    DITHER_UM,
    MIN_WINDOW_MS,
    WINDOW_MS,
    closed_loop_vars,
    v2_loop_vars,
)
from ultrafine.runtime.loading.derive import AUTO

AUTOS = {"window_ms": AUTO, "dither_um": AUTO, "dither_hz": AUTO}


@pytest.mark.parametrize(
    ("loop_hz", "window"), [(5, 400.0), (10, WINDOW_MS), (50, WINDOW_MS), (1000, WINDOW_MS)]
)
def test_the_window_is_the_least_window_and_at_least_two_periods(loop_hz, window):
    d = closed_loop_vars({"loop_hz": loop_hz, "stage": "stepper", **AUTOS})
    assert d.values["window_ms"] == window
    assert d.values["dither_hz"] == pytest.approx(1000.0 / window)  # one turn a window
    assert d.warnings == []


def test_the_dither_is_on_only_for_fast_loops():
    slow = closed_loop_vars({"loop_hz": DITHER_FROM_HZ / 2, "stage": "flexure", **AUTOS})
    fast = closed_loop_vars({"loop_hz": DITHER_FROM_HZ, "stage": "flexure", **AUTOS})
    assert slow.values["dither_um"] == 0.0 and fast.values["dither_um"] == DITHER_UM


def test_given_values_are_kept_and_what_follows_from_them_follows():
    d = closed_loop_vars({"loop_hz": 500, "stage": "flexure", **AUTOS, "window_ms": 100})
    assert d.values["window_ms"] == 100.0 and d.values["dither_hz"] == 10.0
    d = closed_loop_vars({"loop_hz": 10, "stage": "stepper", **AUTOS, "window_ms": 0})
    assert d.values["dither_hz"] == 10.0  # 0: one period, 100 ms
    d = closed_loop_vars({"loop_hz": 500, "stage": "flexure", "window_ms": 200,
                          "dither_um": 0, "dither_hz": 7})  # fmt: skip
    assert d.values == {"window_ms": 200.0, "dither_um": 0.0, "dither_hz": 7.0,
                        "adcs_jitter_arcsec": 0.0}  # fmt: skip


def test_a_window_too_short_for_the_detector_is_a_warning_naming_the_limit():
    d = closed_loop_vars({"loop_hz": 500, "stage": "flexure", **AUTOS, "window_ms": 2})
    (warning,) = d.warnings
    assert "2 ms" in warning and f"{MIN_WINDOW_MS:g} ms" in warning
    d = closed_loop_vars({"loop_hz": 500, "stage": "flexure", **AUTOS, "window_ms": 0})
    assert len(d.warnings) == 1  # one period of a 500 Hz loop: 2 ms


@pytest.mark.parametrize(("stage", "loop_hz", "limit"), [("flexure", 801, "400 Hz"),
                                                         ("stepper", 2001, "2000 steps")])
def test_a_loop_faster_than_the_stage_follows_is_a_warning_naming_the_limit(stage, loop_hz,
                                                                            limit):  # fmt: skip
    assert closed_loop_vars({"loop_hz": loop_hz - 1, "stage": stage, **AUTOS}).warnings == []
    (warning,) = closed_loop_vars({"loop_hz": loop_hz, "stage": stage, **AUTOS}).warnings
    assert limit in warning


def test_a_value_that_is_no_number_is_refused_by_name():
    with pytest.raises(ValueError, match="dither_um must be a number or auto, got 'big'"):
        closed_loop_vars({"loop_hz": 10, "stage": "stepper", **AUTOS, "dither_um": "big"})


def test_the_platforms_jitter_for_the_self_assessment_follows_the_noise_level():
    # NOTES.md: level L is 84.4 * L / 1e-6 arcsec of jitter per axis, redrawn every 10 ms
    assert closed_loop_vars({"loop_hz": 10, "stage": "stepper", **AUTOS, "noise": 1e-8,
                             "adcs_jitter_arcsec": "auto"}).values["adcs_jitter_arcsec"] == 0.844
    given = closed_loop_vars({"loop_hz": 10, "stage": "stepper", **AUTOS, "noise": 1e-8,
                              "adcs_jitter_arcsec": 0.0})  # fmt: skip
    assert given.values["adcs_jitter_arcsec"] == 0.0  # the sensor's own view only


def test_v2_feeds_all_the_velocity_forward_on_the_stepper_and_half_on_the_flexure():
    base = {"loop_hz": 10.0, "velocity_feedforward": AUTO}
    assert v2_loop_vars({**base, "stage": "stepper"}).values["velocity_feedforward"] == 1.0
    assert v2_loop_vars({**base, "stage": "flexure"}).values["velocity_feedforward"] == 0.5
    given = v2_loop_vars({**base, "stage": "flexure", "velocity_feedforward": 0.8})
    assert given.values["velocity_feedforward"] == 0.8
    fast = v2_loop_vars({**base, "stage": "flexure", "loop_hz": 1000.0})
    assert any("resonance" in w for w in fast.warnings)
