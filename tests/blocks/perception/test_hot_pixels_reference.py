"""HotPixelFilter against the straightforward form of its rule (every fast pixel judged
against all 8 neighbours each frame, the frame cut by a boolean mask): the same frames out,
bit for bit, over frames that make pixels hot, keep them hot and let them calm down, on
the sensor's edges too."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import EventFrame
from ultrafine.blocks.perception.hot_pixels import HotPixelFilter
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.messages import take_rows

DX = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
DY = np.array([-1, -1, -1, 0, 0, 1, 1, 1])


class ReferenceHotPixels(HotPixelFilter):
    """The rule as first written: no shortcut for pixels already masked."""

    def filter(self, f: EventFrame) -> None:
        if self._rate is None or self._shape != (f.width, f.height):
            self._setup(f)
        if len(f) == 0:
            self.out.publish(f)
            return
        t = f.t_end_us
        idx = f.y.astype(np.int64) * f.width + f.x
        span_us = max(f.t_end_us - f.t_start_us, 1)
        new_us = span_us if self._last_end_us is None else t - self._last_end_us
        self._last_end_us = t
        share = min(max(new_us / span_us, 0.0), 1.0)
        rate = self._rates_now(idx, t) + f.count * (share / self.memory_s)
        self._rate[idx], self._seen_us[idx] = rate, t
        fast = rate > self.min_rate_hz
        if fast.any():
            w, i = f.width, idx[fast]
            x, y = i % w, i // w
            nx, ny = x + DX[:, None], y + DY[:, None]
            ok = (nx >= 0) & (nx < w) & (ny >= 0) & (ny < f.height)
            r = self._rates_now(np.where(ok, ny * w + nx, 0), t)
            busiest = np.maximum(np.where(ok, r, 0.0).max(axis=0), 0.0)
            self._hot[i[rate[fast] > self.ratio * busiest]] = True
        was_hot = self._hot[idx]
        if was_hot.any():
            calm = was_hot & (rate < 0.5 * self.min_rate_hz)
            self._hot[idx[calm]] = False
        self.out.publish(take_rows(f, ~self._hot[idx]))


def frames(rng, n, w=40, h=24):
    """Sliding-window-like frames: steady hot pixels (corners and edges among them), a star
    whose pixels fire together, noise that comes and goes, and a quiet spell of 5 s (the
    hot pixels calm down)."""
    hot = [(0, 0), (w - 1, h - 1), (0, 7), (13, 0), (20, 11)]
    for k in range(n):
        px = {}
        if not 60 <= k < 80:
            for p in hot:
                px[p] = int(rng.integers(1, 4))
            for dx in range(-1, 2):
                for dy in range(-1, 2):
                    px[(30 + dx, 5 + dy)] = int(rng.integers(1, 3))
        for _ in range(int(rng.integers(0, 40))):
            px[(int(rng.integers(0, w)), int(rng.integers(0, h)))] = 1
        flat = sorted(y * w + x for x, y in px)
        x = np.array([f % w for f in flat], dtype=np.uint16)
        y = np.array([f // w for f in flat], dtype=np.uint16)
        count = np.array([px[(a, b)] for a, b in zip(x, y, strict=True)], dtype=np.uint32)
        t_end = 2000 * (k + 1) + (5_000_000 if k >= 80 else 0)
        yield EventFrame(
            t_us=t_end,
            t_start_us=max(t_end - 40_000, 0),
            t_end_us=t_end,
            width=w,
            height=h,
            x=x,
            y=y,
            count=count,
            on_count=count // 2,
            t_mean_us=np.full(len(flat), t_end - 1000.0),
        )


def test_filter_gives_the_reference_frames_bit_for_bit():
    params = {"min_rate_hz": 0.5, "ratio": 3.0, "memory_s": 1.0}
    fast = BlockHarness(HotPixelFilter, params, name="hot")
    ref = BlockHarness(ReferenceHotPixels, params, name="hot")
    masked = freed = 0
    for f in frames(np.random.default_rng(5), 200):
        before = ref.block._hot.copy() if ref.block._hot is not None else None
        fast.feed("frame", f)
        ref.feed("frame", f)
        a, b = fast.outputs["out"][-1], ref.outputs["out"][-1]
        for name in ("x", "y", "count", "on_count", "t_mean_us"):
            ga, gb = getattr(a, name), getattr(b, name)
            assert ga.dtype == gb.dtype and ga.tobytes() == gb.tobytes(), name
        assert np.array_equal(fast.block._hot, ref.block._hot)
        if before is not None:
            masked += int((ref.block._hot & ~before).sum())
            freed += int((before & ~ref.block._hot).sum())
    assert masked >= 5 and freed >= 1  # the frames did make pixels hot and free them


def _pixel_frames(window_us, hop_us, n, fire_hz=50.0, w=8, h=8):
    """A pixel (3, 3) firing at ``fire_hz`` and one (6, 6) that fires once, seen through
    windows of ``window_us`` every ``hop_us`` (overlapping when the hop is shorter)."""
    fires = np.arange(0, n * hop_us + window_us, 1e6 / fire_hz)
    for k in range(1, n + 1):
        t_end = k * hop_us
        t0 = max(t_end - window_us, 0)
        c = int(((fires >= t0) & (fires < t_end)).sum())
        px = [(3, 3, c)] if c else []
        if t0 <= 100_000 < t_end:
            px.append((6, 6, 1))
        yield EventFrame(
            t_us=t_end,
            t_start_us=t0,
            t_end_us=t_end,
            width=w,
            height=h,
            x=np.array([p[0] for p in px], dtype=np.uint16),
            y=np.array([p[1] for p in px], dtype=np.uint16),
            count=np.array([p[2] for p in px], dtype=np.uint32),
            on_count=np.array([p[2] for p in px], dtype=np.uint32),
            t_mean_us=np.full(len(px), t_end - 1000.0),
        )


def test_a_pixel_rate_is_the_same_through_sliding_and_tiling_windows():
    """A sliding window shows each event in many frames: counted once per frame, one noise
    event would look like a fast pixel (100 frames of 200 ms every 2 ms)."""
    rates = {}
    for name, window_us, hop_us, n in (
        ("tiling", 100_000, 100_000, 20),
        ("sliding", 200_000, 2_000, 1000),
    ):
        h = BlockHarness(HotPixelFilter, {"min_rate_hz": 20.0, "memory_s": 1.0}, name="hot")
        for f in _pixel_frames(window_us, hop_us, n):
            h.feed("frame", f)
        b = h.block
        rates[name] = float(b._rates_now(np.array([3 * 8 + 3]), 2_000_000)[0])
        assert b._hot[3 * 8 + 3]  # 50 Hz alone: hot, either way
        assert not b._hot[6 * 8 + 6]  # one event is no hot pixel
        assert b._rates_now(np.array([6 * 8 + 6]), 2_000_000)[0] < 1.0
    assert rates["sliding"] == np.float32(rates["sliding"])
    assert abs(rates["sliding"] - rates["tiling"]) < 0.1 * rates["tiling"]
