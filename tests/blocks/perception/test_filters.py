"""The median filter (sparse, checked against OpenCV) and the hot-pixel filter."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from events_util import events, frame, merged, noise_events, star_events

from ultrafine.blocks.perception.hot_pixels import HotPixelFilter
from ultrafine.blocks.perception.median_filter import MedianFilter
from ultrafine.runtime.execution.harness import BlockHarness


def opencv_median(f, k):
    img = np.pad(f.to_dense(), k // 2)
    r = k // 2
    return cv2.medianBlur(img, k)[r:-r, r:-r]


@pytest.mark.parametrize("k", [3, 5])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sparse_median_equals_opencv_median_blur(k, seed):
    rng = np.random.default_rng(seed)
    ev = merged(
        noise_events(rng, 3000, width=200, height=100),
        *(star_events(rng, x, y, n=300, sigma=1.5) for x, y in ((50, 50), (120, 30))),
    )
    ev = ev[(ev["x"] < 200) & (ev["y"] < 100)]
    f = frame(ev, width=200, height=100)
    for backend in ("sparse", "opencv"):
        out = BlockHarness(MedianFilter, {"ksize": k, "backend": backend})
        out.feed("frame", f)
        assert np.array_equal(out.outputs["out"][0].to_dense(), opencv_median(f, k))


def test_median_removes_isolated_noise_and_keeps_blobs():
    rng = np.random.default_rng(3)
    ev = merged(noise_events(rng, 500), star_events(rng, 640, 360, n=500))
    h = BlockHarness(MedianFilter)
    h.feed("frame", frame(ev))
    out = h.outputs["out"][0]
    assert len(out) < 60  # 500 scattered noise pixels are gone
    assert np.all(np.abs(out.x.astype(int) - 640) <= 4) and np.all(
        np.abs(out.y.astype(int) - 360) <= 4
    )


def test_hot_pixels_are_learned_and_masked_stars_are_not():
    rng = np.random.default_rng(4)
    h = BlockHarness(HotPixelFilter, {"min_rate_hz": 20.0, "memory_s": 0.5})
    for k in range(100):  # 1 s of 10 ms windows: a hot pixel at 500 Hz, a star, noise
        t0, t1 = k * 10_000, (k + 1) * 10_000
        hot = events([100] * 5, [200] * 5, np.linspace(t0, t1 - 1, 5).astype(int))
        ev = merged(
            hot, star_events(rng, 640, 360, n=60, t0=t0, t1=t1), noise_events(rng, 50, t0, t1)
        )
        h.feed("frame", frame(ev, t0, t1))
    last = h.outputs["out"][-1]
    assert not np.any((last.x == 100) & (last.y == 200))
    assert (
        np.sum((np.abs(last.x.astype(int) - 640) <= 3) & (np.abs(last.y.astype(int) - 360) <= 3))
        > 10
    )
    h.stop()
    assert h.metrics["block_hot_pixels"] == 1
    # once it calms down (one event a second, for 4 s), the pixel is given back
    for k in range(1, 6):
        t0 = 1_000_000 * k
        h.feed("frame", frame(events([100], [200], [t0 + 500_000]), t0, t0 + 1_000_000))
    assert np.any(h.outputs["out"][-1].x == 100) and h.block._hot.sum() == 0
