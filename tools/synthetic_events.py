"""Synthetic event streams for tests and scaling benchmarks: stars whose events fall around
their true positions (a Gaussian spread), uniform background noise and hot pixels. Not a
sensor model (``blocks/sim`` is one): a stream whose truth is exact and whose size is set."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE


def random_sky(rng: np.random.Generator, n_stars: int, width: int = 1280, height: int = 720,
               margin_px: float = 40.0) -> np.ndarray:  # fmt: skip
    """(n, 2) star positions, uniform on the sensor at least ``margin_px`` from its edges."""
    return np.column_stack([rng.uniform(margin_px, width - margin_px, n_stars),
                            rng.uniform(margin_px, height - margin_px, n_stars)])  # fmt: skip


def still(t) -> np.ndarray:
    """No motion: the shift (n, 2) of a field that holds still."""
    return np.zeros((np.size(t), 2))


def star_events(rng: np.random.Generator, stars: np.ndarray,
                shift: Callable[[np.ndarray], np.ndarray], t0_us: int, t1_us: int, *,
                rate_hz: float = 3000.0, noise_hz: float = 20000.0, sigma_px: float = 1.0,
                width: int = 1280, height: int = 720, hot=()) -> np.ndarray:  # fmt: skip
    """Events in [t0_us, t1_us), in time order: each star's (``rate_hz``, Poisson) around
    ``stars + shift(t)`` with spread ``sigma_px``; ``noise_hz`` uniform noise events over the
    sensor; each (x, y) of ``hot`` firing at 500 Hz; polarities at random."""
    span = (t1_us - t0_us) / 1e6
    parts = []
    for s in stars:
        n = rng.poisson(rate_hz * span)
        t = rng.uniform(t0_us, t1_us, n)
        d = shift(t)
        parts.append((s[0] + d[:, 0] + rng.normal(0, sigma_px, n),
                      s[1] + d[:, 1] + rng.normal(0, sigma_px, n), t))  # fmt: skip
    n = rng.poisson(noise_hz * span)
    parts.append((rng.uniform(0, width, n), rng.uniform(0, height, n),
                  rng.uniform(t0_us, t1_us, n)))  # fmt: skip
    for x, y in hot:
        n = rng.poisson(500 * span)
        parts.append((np.full(n, x + 0.5), np.full(n, y + 0.5), rng.uniform(t0_us, t1_us, n)))
    x, y, t = (np.concatenate(v) for v in zip(*parts, strict=True))
    keep = (x >= 0) & (x < width) & (y >= 0) & (y < height)
    ev = np.zeros(int(keep.sum()), EVENT_DTYPE)
    ev["x"], ev["y"] = x[keep].astype(np.uint16), y[keep].astype(np.uint16)
    ev["t"] = t[keep].astype(np.int64)
    ev["p"] = rng.integers(0, 2, ev.size)
    return ev[np.argsort(ev["t"], kind="stable")]
