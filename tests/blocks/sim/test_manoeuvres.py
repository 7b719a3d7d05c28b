"""Attitude steps and slews: drawn from the seed, within their bounds, the same however
they are sampled."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.sim.disturbance import build_component, make_disturbance
from ultrafine.blocks.sim.manoeuvres import AttitudeSteps, Slews

T = np.arange(0.0, 30.0, 0.0005)


def test_steps_are_within_their_bounds_taken_within_the_rise_then_held():
    steps = AttitudeSteps(np.random.default_rng(3), every_s=2.0, min_arcsec=20, max_arcsec=60)
    x, y = steps.sample(T)
    sizes = np.hypot(*steps.d.T)
    assert len(sizes) >= 10 and sizes.min() >= 20 and sizes.max() <= 60
    gaps = np.diff(steps.start)
    assert gaps.min() >= 1.0 and gaps.max() <= 3.0  # 0.5 .. 1.5 x every_s
    for t0, d in zip(steps.start[:-1], steps.d[:-1], strict=True):
        before = np.searchsorted(T, t0) - 1
        done = np.searchsorted(T, t0 + 0.010)
        jump = np.array([x[done] - x[before], y[done] - y[before]])
        assert jump == pytest.approx(d, abs=1e-9)  # all of it within 10 ms
        held = slice(done, np.searchsorted(T, t0 + 0.5))
        assert np.ptp(x[held]) == 0 and np.ptp(y[held]) == 0  # and then held


def test_slews_keep_their_speed_bounds_with_continuous_velocity():
    slews = Slews(np.random.default_rng(5), speed_min_arcsec_s=200, speed_max_arcsec_s=600)
    x, y = slews.sample(T)
    v = np.hypot(np.diff(x), np.diff(y)) / np.diff(T)
    assert v.max() <= 600 + 1e-6 and v.max() > 200
    assert np.abs(np.diff(v)).max() * 2000 < 600 / 0.1 + 1  # at most the ramp's acceleration
    moving = v > 1e-9
    assert 0.2 < moving.mean() < 0.8  # slews of 0.5-2 s between holds of 1-3 s


@pytest.mark.parametrize("kind", ["attitude_steps", "slews"])
def test_the_same_seed_gives_the_same_motion_however_it_is_sampled(kind):
    whole = build_component({"kind": kind}, np.random.default_rng(9)).sample(T)
    parts = build_component({"kind": kind}, np.random.default_rng(9))
    pieces = [parts.sample(T[i : i + 20]) for i in range(0, len(T), 20)]
    assert np.array_equal(np.concatenate([p[0] for p in pieces]), whole[0])
    other = build_component({"kind": kind}, np.random.default_rng(10)).sample(T)
    assert not np.array_equal(other[0], whole[0])


def test_they_are_nominal_motion_and_bad_bounds_are_clear_errors():
    d = make_disturbance("none", 0.0, 0.0, 100.0, [{"kind": "slews"}], np.random.default_rng(1))
    assert len(d.nominal) == 1 and not d.jitter
    with pytest.raises(ValueError, match="min_arcsec <= max_arcsec"):
        build_component({"kind": "attitude_steps", "min_arcsec": 5, "max_arcsec": 1}, None)
    with pytest.raises(ValueError, match="2 ramp_s <= slew_min_s"):
        build_component({"kind": "slews", "ramp_s": 1.0}, np.random.default_rng(1))
