"""Hot pixels, learned online: pixels that fire far more often than their neighbours."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import EventFrame
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.messages import take_rows
from ultrafine.runtime.params import Param

_NB_DX = np.array([-1, 0, 1, -1, 1, -1, 0, 1])  # the 8 neighbours of a pixel
_NB_DY = np.array([-1, -1, -1, 0, 0, 1, 1, 1])


class HotPixelFilter(Block):
    """Masks pixels whose event rate (a moving average over ``memory_s``) exceeds
    ``min_rate_hz`` and ``ratio`` times that of every neighbour: a star lights several
    pixels together, a hot pixel fires alone. Masked pixels are freed when their rate
    falls below half the threshold. Metric ``<name>_hot_pixels``: pixels masked at the end.
    """

    frame = Input(EventFrame, doc="event frame")
    out = Output(EventFrame, doc="the frame without hot pixels")
    min_rate_hz = Param(20.0, doc="slowest rate that can be hot", unit="Hz", gt=0)
    ratio = Param(8.0, doc="how much faster than its busiest neighbour a hot pixel fires", gt=1)
    memory_s = Param(1.0, doc="time constant of the rate estimate", unit="s", gt=0)

    def start(self) -> None:
        self._rate: np.ndarray | None = None
        self._seen_us: np.ndarray | None = None
        self._hot: np.ndarray | None = None
        self._last_end_us: int | None = None

    def _setup(self, f: EventFrame) -> None:
        n = f.width * f.height
        self._shape = (f.width, f.height)
        self._rate = np.zeros(n, dtype=np.float32)  # events/s, decayed lazily per pixel
        self._seen_us = np.zeros(n, dtype=np.int64)
        self._hot = np.zeros(n, dtype=bool)

    def _rates_now(self, idx: np.ndarray, t_us: int) -> np.ndarray:
        age_s = (t_us - self._seen_us[idx]) / 1e6
        return self._rate[idx] * np.exp(-age_s / self.memory_s)

    @on(frame)
    def filter(self, f: EventFrame) -> None:
        if self._rate is None or self._shape != (f.width, f.height):
            self._setup(f)
        if len(f) == 0:
            self.out.publish(f)
            return
        t = f.t_end_us
        idx = f.y.astype(np.int64) * f.width + f.x
        # sliding windows overlap: of each frame only the part since the last frame's end
        # is new, so its counts are weighted by that share (1 for frames that tile time)
        span_us = max(f.t_end_us - f.t_start_us, 1)
        new_us = span_us if self._last_end_us is None else t - self._last_end_us
        self._last_end_us = t
        share = min(max(new_us / span_us, 0.0), 1.0)
        rate = self._rates_now(idx, t) + f.count * (share / self.memory_s)
        self._rate[idx], self._seen_us[idx] = rate, t
        hot = self._hot[idx]
        # a pixel already masked stays masked while it is fast (it is freed only below half
        # the threshold): only the others are judged, which is the same verdict, cheaper
        judge = (rate > self.min_rate_hz) & ~hot
        if judge.any():
            self._judge(idx[judge], rate[judge], f.x[judge], f.y[judge], f, t)
        if hot.any():  # hysteresis: free a pixel once it has calmed down
            calm = hot & (rate < 0.5 * self.min_rate_hz)
            self._hot[idx[calm]] = False
        # rows by index: a boolean mask this irregular is several times slower to apply
        self.out.publish(take_rows(f, np.flatnonzero(~self._hot[idx])))

    def _judge(self, idx, rate, x, y, f: EventFrame, t: int) -> None:
        """Mask the pixels ``idx`` (flat, with their rates and coordinates) that fire
        ``ratio`` times faster than their busiest neighbour."""
        w, h = f.width, f.height
        # the 8 neighbours of every pixel at once, (8, n); off the sensor counts as quiet
        nb = idx[None, :] + (_NB_DY * w + _NB_DX)[:, None]
        ok = None
        edge = np.flatnonzero((x == 0) | (x == w - 1) | (y == 0) | (y == h - 1))
        if edge.size:
            nx = x[edge].astype(np.int64) + _NB_DX[:, None]
            ny = y[edge].astype(np.int64) + _NB_DY[:, None]
            ok = np.ones(nb.shape, dtype=bool)
            ok[:, edge] = (nx >= 0) & (nx < w) & (ny >= 0) & (ny < h)
            nb[:, edge] = np.where(ok[:, edge], ny * w + nx, 0)
        r = self._rates_now(nb, t)
        if ok is not None:
            r = np.where(ok, r, 0.0)
        busiest = np.maximum(r.max(axis=0), 0.0)
        self._hot[idx[rate > self.ratio * busiest]] = True

    def stop(self) -> None:
        self.metric(f"{self.name}_hot_pixels", int(self._hot.sum()) if self._hot is not None else 0)
