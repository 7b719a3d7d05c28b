"""Making event arrays and frames by hand for the perception tests."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE, EventPacket
from ultrafine.blocks.perception.frames import frame_of


def events(xs, ys, ts, ps=None) -> np.ndarray:
    ev = np.zeros(len(xs), EVENT_DTYPE)
    ev["x"], ev["y"], ev["t"] = xs, ys, ts
    ev["p"] = 1 if ps is None else ps
    return ev


def star_events(rng, cx, cy, n=400, sigma=1.2, t0=0, t1=10_000) -> np.ndarray:
    """Events around a star at (cx, cy): Gaussian positions rounded to pixels."""
    x = np.clip(np.round(rng.normal(cx, sigma, n)), 0, 1279).astype(int)
    y = np.clip(np.round(rng.normal(cy, sigma, n)), 0, 719).astype(int)
    return events(x, y, np.sort(rng.integers(t0, t1, n)), rng.integers(0, 2, n))


def noise_events(rng, n, t0=0, t1=10_000, width=1280, height=720) -> np.ndarray:
    return events(
        rng.integers(0, width, n),
        rng.integers(0, height, n),
        np.sort(rng.integers(t0, t1, n)),
        rng.integers(0, 2, n),
    )


def merged(*parts) -> np.ndarray:
    ev = np.concatenate(parts)
    return ev[np.argsort(ev["t"], kind="stable")]


def frame(ev, t0=0, t1=10_000, width=1280, height=720):
    return frame_of(ev, t0, t1, width, height, t1)


def packet(ev, t0, t1) -> EventPacket:
    return EventPacket(t_us=t1, t_start_us=t0, t_end_us=t1, events=ev)
