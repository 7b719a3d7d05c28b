"""Background activity of an event sensor: leak events, shot-noise events and hot pixels.

All are Poisson processes independent of the scene: leak events are ON events at
``leak_rate_hz`` per pixel, shot noise fires ON or OFF with equal odds at
``shot_rate_hz`` per pixel, and a fixed set of hot pixels (drawn once from the seeded
generator) fire at ``hot_rate_hz`` each.
"""

from __future__ import annotations

import numpy as np


class BackgroundActivity:
    """Noise events over time windows, drawn from the block's generator."""

    def __init__(
        self,
        width: int,
        height: int,
        leak_rate_hz: float,
        shot_rate_hz: float,
        hot_pixels: int,
        hot_rate_hz: float,
        rng: np.random.Generator,
    ) -> None:
        self.n_px = width * height
        self.leak_rate_hz, self.shot_rate_hz = leak_rate_hz, shot_rate_hz
        self.hot_rate_hz = hot_rate_hz
        self.rng = rng
        self.hot_idx = rng.choice(self.n_px, size=min(hot_pixels, self.n_px), replace=False)
        # the rates are fixed: the source shares are worked out once, not per window
        rates = np.array(
            [
                self.n_px * leak_rate_hz,
                self.n_px * shot_rate_hz,
                self.hot_idx.size * hot_rate_hz,
            ]
        )
        self._total_hz = float(rates.sum())
        if self._total_hz > 0:
            self._p_leak, self._p_shot = rates[0] / self._total_hz, rates[1] / self._total_hz

    @property
    def rate_hz(self) -> float:
        """Expected noise events per second over the whole sensor."""
        hot = self.hot_idx.size * self.hot_rate_hz
        return self.n_px * (self.leak_rate_hz + self.shot_rate_hz) + hot

    def events(self, t0_us: int, t1_us: int):
        """(flat pixel index, polarity, time in us as float) of the noise in [t0, t1), sorted
        by time.

        The union of the three Poisson processes is one Poisson process at the summed rate
        whose events belong to each source in proportion to its rate: times come sorted
        from normalised cumulative exponential gaps, so no sort is needed.
        """
        rng, span_us = self.rng, t1_us - t0_us
        total = self._total_hz
        n = int(rng.poisson(total * span_us / 1e6)) if total > 0 else 0
        if n == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.uint8), np.zeros(0)
        gaps = np.cumsum(rng.exponential(size=n + 1))
        t = t0_us + gaps[:-1] * (span_us / gaps[-1])
        # one uniform per event picks its source and, rescaled within the source's share,
        # its polarity (shot) or which hot pixel (hot)
        p_leak, p_shot = self._p_leak, self._p_shot
        u = rng.random(n)
        idx = rng.integers(0, self.n_px, n)
        # leak events (u < p_leak) are ON, and so pass the shot test below: one pass
        # gives the polarity of both, hot pixels are overwritten after
        pol = ((u - p_leak) < 0.5 * p_shot).view(np.uint8)
        hot = u >= p_leak + p_shot
        if self.hot_idx.size and hot.any():  # without hot pixels, rounding must not invent any
            frac = (u[hot] - p_leak - p_shot) / (1.0 - p_leak - p_shot)
            pick = np.minimum((frac * self.hot_idx.size).astype(np.int64), self.hot_idx.size - 1)
            idx[hot] = self.hot_idx[pick]
            pol[hot] = (frac * self.hot_idx.size - pick) < 0.5
        return idx, pol, t
