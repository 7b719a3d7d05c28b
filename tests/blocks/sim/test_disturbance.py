"""Pointing disturbances: the paper's trajectories and noise levels, and the extra kinds."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.sim.disturbance import (
    Jitter,
    RandomWalk,
    make_disturbance,
    paper_jitter_sigma_arcsec,
)
from ultrafine.blocks.sim.pointing_disturbance import PointingDisturbance
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.params import ParamError


def sample(trajectory="none", noise=0.0, components=(), t=None, seed=0):
    d = make_disturbance(
        trajectory, noise, 0.0, 100.0, list(components), np.random.default_rng(seed)
    )
    t = np.arange(0, 45.0, 0.001) if t is None else t
    return t, d.sample(t)


def test_linear_is_18_arcsec_per_second():
    t, (x, y, nx, ny) = sample("linear")
    speed = np.hypot(np.diff(x), np.diff(y)) / np.diff(t)
    assert np.allclose(speed, 18.0) and x[0] == 0 and np.array_equal(x, nx)


def test_square_has_360_arcsec_sides_and_a_20_s_lap():
    t, (x, y, _, _) = sample("square", t=np.arange(0, 20.0, 0.01))
    assert x.max() == pytest.approx(360.0, abs=0.5) and y.max() == pytest.approx(360.0, abs=0.5)
    assert x[500] == pytest.approx(360.0) and y[500] == pytest.approx(0.0)  # a corner at 5 s
    t2, (x2, y2, _, _) = sample("square", t=np.array([0.0, 20.0]))
    assert x2[1] == pytest.approx(0.0) and y2[1] == pytest.approx(0.0)


def test_circle_has_180_arcsec_radius_and_a_45_s_lap():
    t, (x, y, _, _) = sample("circle")
    r = np.hypot(x + 180.0, y)
    assert np.allclose(r, 180.0) and x[0] == 0 and y[0] == 0
    assert x[22_500] == pytest.approx(-360.0, abs=1e-6)  # the far side at half a lap


@pytest.mark.parametrize("level,sigma", [(1e-9, 0.0844), (1e-8, 0.844), (1e-7, 8.44), (1e-6, 84.4)])
def test_paper_noise_levels_are_white_jitter_redrawn_at_100_hz(level, sigma):
    assert paper_jitter_sigma_arcsec(level) == pytest.approx(sigma)
    t, (x, y, nx, ny) = sample("none", level)
    jx, jy = x - nx, y - ny
    assert np.std(jx) == pytest.approx(sigma, rel=0.05) and np.std(jy) == pytest.approx(
        sigma, rel=0.05
    )
    bins = np.floor(t * 100).astype(int)
    assert np.all(np.diff(jx)[np.diff(bins) == 0] == 0)  # constant within each 10 ms
    assert abs(np.corrcoef(jx[::10][:-1], jx[::10][1:])[0, 1]) < 0.05  # not accumulating


def test_extra_components_add_up():
    comps = [
        {"kind": "sine", "freq_hz": 80.0, "amplitude_x_arcsec": 2.0},
        {"kind": "step", "t_s": 1.0, "y_arcsec": 30.0},
        {"kind": "random_walk", "sigma_arcsec_per_sqrt_s": 10.0, "rate_hz": 100.0},
    ]
    t, (x, y, nx, ny) = sample(components=comps, t=np.arange(0, 100.0, 0.0005))
    assert np.array_equal(x, nx)  # no jitter: all nominal
    walk_x = x - 2.0 * np.sin(2 * np.pi * 80.0 * t)
    assert np.std(np.diff(walk_x[::20])) == pytest.approx(10.0 * np.sqrt(0.01), rel=0.1)
    assert np.mean(y[t >= 1.0][:100]) - np.mean(y[t < 1.0][-100:]) == pytest.approx(30.0, abs=3)


def test_block_publishes_windows_ahead_with_every_sample_once():
    h = BlockHarness(PointingDisturbance, {"trajectory": "circle", "noise": 1e-8})
    h.run_timers(until_us=1_000_000)
    msgs = h.outputs["drift"]
    times = np.concatenate([m.times_us for m in msgs])
    jumps = np.concatenate([m.jumps_us for m in msgs])
    assert np.array_equal(np.unique(jumps), np.arange(10_000, 1_000_001, 10_000))  # 100 Hz
    # the 1 kHz grid, plus one sample 1 us before each jitter redraw holding the old value
    assert np.array_equal(times, np.union1d(np.arange(0, 1_000_000, 1000), jumps - 1))
    jitter = np.concatenate([m.x_arcsec - m.nominal_x_arcsec for m in msgs])
    before, after = np.searchsorted(times, 19_999), np.searchsorted(times, 20_000)
    assert jitter[before] == jitter[np.searchsorted(times, 19_000)] != jitter[after]
    assert all(m.t_us == m.t_start_us and m.times_us[0] >= m.t_start_us for m in msgs)


def test_bad_components_are_validation_errors():
    with pytest.raises(ParamError, match="disturbance kind must be one of"):
        PointingDisturbance.resolve_params({"components": [{"kind": "wobble"}]})
    with pytest.raises(ParamError, match="disturbance sine: .*unexpected keyword"):
        PointingDisturbance.resolve_params(
            {"components": [{"kind": "sine", "freq_hz": 1, "amp": 2}]}
        )


def test_random_components_keep_a_bounded_history_with_the_same_values():
    """The 2-hour soak (docs/faults.md) found the jitter's whole history kept; now only
    the last KEEP_S seconds are, and the values drawn are the same."""
    for cls, arg in ((Jitter, 1.0), (RandomWalk, 0.5)):
        bounded = cls(arg, 100.0, np.random.default_rng(4))
        everything = cls(arg, 100.0, np.random.default_rng(4))
        everything.KEEP_S = 1e12
        for k in range(4000):  # 2000 s in 0.5 s windows
            t = np.linspace(k * 0.5, (k + 1) * 0.5, 11)
            for a, b in zip(bounded.sample(t), everything.sample(t), strict=True):
                assert np.array_equal(a, b)
        assert len(bounded.values) <= 4 * bounded.KEEP_S * 100 < len(everything.values)
        with pytest.raises(ValueError, match="older than the 60 s it keeps"):
            bounded.sample(np.array([10.0]))


def test_a_wheel_whose_speed_drifts_keeps_its_phase_and_is_reported():
    from ultrafine.blocks.sim.disturbance import Sine

    steady, drifting = Sine(47.0, 2.0), Sine(47.0, 2.0, drift_hz_s=0.5)
    t = np.linspace(0, 4, 40_001)
    assert np.array_equal(steady.sample(t)[0], 2.0 * np.sin(2 * np.pi * 47.0 * t))
    x = drifting.sample(t)[0]
    # the phase is the integral of 47 + 0.5 t Hz: zero crossings 1 / (2 f(t)) apart
    crossings = t[1:][np.diff(np.signbit(x)) != 0]
    near_3s = np.diff(crossings[(crossings > 2.9) & (crossings < 3.1)]).mean()
    assert near_3s == pytest.approx(1 / (2 * drifting.freq_hz(3.0)), rel=1e-3)
    h = BlockHarness(PointingDisturbance, {"components": [
        {"kind": "sine", "freq_hz": 0.01, "amplitude_x_arcsec": 15.0},  # not a wheel
        {"kind": "sine", "freq_hz": 47.0, "amplitude_x_arcsec": 2.0, "wheel": True,
         "drift_hz_s": 0.5},
        {"kind": "sine", "freq_hz": 83.0, "amplitude_x_arcsec": 1.5, "wheel": True},
    ]})  # fmt: skip
    h.run_timers(until_us=2_000_000)
    speeds = h.outputs["wheels"]
    assert len(speeds) == 200  # one per drift message, 100 Hz
    assert np.allclose(speeds[-1].freqs_hz, [47.0 + 0.5 * 1.99, 83.0])
    plain = BlockHarness(PointingDisturbance, {"trajectory": "circle"})
    plain.run_timers(until_us=100_000)
    assert plain.outputs["wheels"] == []  # no wheels, no reports
