"""The benchmark peer (the paper's method written plainly) tracks a translating field."""

from __future__ import annotations

import numpy as np

from ultrafine.tools.reference_pipeline import ReferenceSettings, ReferenceTracker

STARS = np.array([[100.0, 100.0], [400.0, 150.0], [700.0, 600.0], [1000.0, 300.0], [250.0, 500.0]])


def window(shift, stars=STARS, seed=0):
    """Event pixels of one window: a 3 x 3 disc of pixels around each star, plus noise."""
    rng = np.random.default_rng(seed)
    xs, ys = [], []
    for sx, sy in stars + shift:
        cx, cy = int(round(sx)), int(round(sy))
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                xs += [cx + dx] * 3
                ys += [cy + dy] * 3
    xs += list(rng.integers(0, 1280, 200))  # isolated noise: the median removes it
    ys += list(rng.integers(0, 720, 200))
    return np.array(xs), np.array(ys)


def test_it_follows_whole_pixel_shifts_exactly_without_the_filter():
    ref = ReferenceTracker(1280, 720, ReferenceSettings(use_filter=False))
    for k, shift in enumerate([(0, 0), (1, 0), (2, 1), (5, -3), (9, -4)]):
        xy, ok = ref.window(*window(np.array(shift, float), seed=k), 10_000 * (k + 1))
        assert ok and np.allclose(xy, shift), (k, xy)


def test_the_filter_smooths_a_steady_drift_and_too_few_stars_is_no_estimate():
    ref = ReferenceTracker(1280, 720)
    for k in range(40):
        xy, ok = ref.window(*window(np.array([0.5 * k, 0.0])), 10_000 * (k + 1))
        assert ok
    assert abs(xy[0] - 0.5 * 39) < 0.6 and abs(xy[1]) < 0.3
    blank = ReferenceTracker(1280, 720)
    xy, ok = blank.window(*window(np.zeros(2), stars=STARS[:2]), 10_000)
    assert not ok  # two stars do not make a map


def test_stars_that_enter_join_the_map_when_few_match():
    ref = ReferenceTracker(1280, 720, ReferenceSettings(use_filter=False))
    ref.window(*window(np.zeros(2), stars=STARS[:3]), 10_000)
    assert len(ref.map_px) == 3
    xy, ok = ref.window(*window(np.array([2.0, 0.0])), 20_000)
    assert ok and np.allclose(xy, [2, 0]) and len(ref.map_px) == 5


def test_stars_no_longer_seen_leave_the_map():
    ref = ReferenceTracker(1280, 720, ReferenceSettings(use_filter=False, drop_after=3))
    ref.window(*window(np.zeros(2)), 10_000)
    for k in range(5):  # the fifth star is gone
        xy, ok = ref.window(*window(np.zeros(2), stars=STARS[:4]), 20_000 + 10_000 * k)
        assert ok
    assert len(ref.map_px) == 4
