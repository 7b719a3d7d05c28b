"""The star detector: sub-pixel centroids, rejections (hot pixel, streak, edge, flash)."""

from __future__ import annotations

import numpy as np
import pytest
from events_util import events, frame, merged, noise_events, star_events

from ultrafine.blocks.perception.star_detector import StarDetector
from ultrafine.runtime.execution.harness import BlockHarness


def detect(ev, **params):
    h = BlockHarness(StarDetector, params)
    h.feed("frame", frame(ev))
    return h.outputs["stars"][-1]


def test_sub_pixel_centroids_weighted_by_event_counts():
    rng = np.random.default_rng(0)
    truth = [(100.3, 200.7), (640.25, 360.5), (1000.8, 100.1), (300.5, 600.9)]
    ev = merged(noise_events(rng, 700), *(star_events(rng, x, y, n=2000) for x, y in truth))
    s = detect(ev)
    assert len(s) == 4
    order = np.argsort(s.x_px)
    for (tx, ty), x, y in zip(sorted(truth), s.x_px[order], s.y_px[order], strict=True):
        assert x == pytest.approx(tx, abs=0.06) and y == pytest.approx(ty, abs=0.06)
    assert np.all(s.weight > 1500) and np.all(s.n_pixels >= 9)
    assert np.all((s.sigma_major_px > 0.9) & (s.sigma_major_px < 1.6))


def test_hot_pixel_streak_and_edge_blobs_are_rejected():
    rng = np.random.default_rng(1)
    hot = events([500] * 50, [500] * 50, np.arange(50) * 100)
    streak = events(np.arange(200, 240), np.full(40, 300), np.arange(40) * 100)
    streak = np.concatenate([streak] * 5)
    edge = star_events(rng, 1.0, 400, n=400)
    star = star_events(rng, 800, 400, n=400)
    s = detect(merged(hot, streak, edge, star))
    assert len(s) == 1 and s.x_px[0] == pytest.approx(800, abs=0.2)
    assert s.rejected >= 2


def test_a_flash_is_not_a_star_field():
    rng = np.random.default_rng(2)
    flash = noise_events(rng, 300_000)  # a third of the pixels fire at once
    star = star_events(rng, 640, 360, n=300)
    s = detect(merged(flash, star))
    assert len(s) <= 1
    assert detect(merged(noise_events(rng, 700), star)).x_px.size == 1


def test_on_polarity_follows_where_the_star_is_now():
    rng = np.random.default_rng(3)
    now = star_events(rng, 400, 300, n=400)
    now["p"] = 1
    before = star_events(rng, 420, 300, n=400)
    before["p"] = 0
    s = detect(merged(now, before), polarity="on")
    assert len(s) == 1 and s.x_px[0] == pytest.approx(400, abs=0.2)


def test_empty_frame():
    assert len(detect(events([], [], []))) == 0
