"""The background-activity filter, against a one-event-at-a-time reference."""

from __future__ import annotations

import numpy as np
from events_util import merged, noise_events, star_events

from ultrafine.blocks.messages.perception import EventBatch
from ultrafine.blocks.perception.activity_filter import BackgroundActivityFilter
from ultrafine.blocks.perception.framer import Framer
from ultrafine.runtime.execution.harness import BlockHarness


def reference(batches, dt, width, height):
    """The classic filter, event by event."""
    last = np.full((height, width), -(10**12), dtype=np.int64)
    kept = []
    for ev in batches:
        keep = []
        for e in ev:
            x, y, t = int(e["x"]), int(e["y"]), int(e["t"])
            nb = last[max(y - 1, 0) : y + 2, max(x - 1, 0) : x + 2].copy()
            nb[y - max(y - 1, 0), x - max(x - 1, 0)] = -(10**12)  # not the pixel itself
            keep.append(nb.max() >= t - dt)
            last[y, x] = max(last[y, x], t)
        kept.append(ev[np.array(keep, dtype=bool)] if len(ev) else ev)
    return kept


def test_matches_the_event_by_event_filter():
    rng = np.random.default_rng(0)
    w, h = 64, 48
    batches = []
    for k in range(6):
        t0, t1 = k * 10_000, (k + 1) * 10_000
        ev = merged(
            noise_events(rng, 150, t0, t1, w, h), star_events(rng, 30, 20, 120, 1.0, t0, t1)
        )
        ev = ev[(ev["x"] < w) & (ev["y"] < h)]
        batches.append((t0, t1, ev))
    f = BlockHarness(BackgroundActivityFilter, {"dt_us": 2_000})
    for t0, t1, ev in batches:
        f.feed(
            "events", EventBatch(t_us=t1, t_start_us=t0, t_end_us=t1, width=w, height=h, events=ev)
        )
    expected = reference([ev for _, _, ev in batches], 2_000, w, h)
    for got, want in zip(f.outputs["out"], expected, strict=True):
        assert got.events.tobytes() == want.tobytes()
    f.stop()
    assert f.metrics["block_removed"] == sum(len(e) for *_, e in batches) - sum(map(len, expected))


def test_noise_goes_star_stays_and_framer_builds_the_frame():
    rng = np.random.default_rng(1)
    ev = merged(noise_events(rng, 800), star_events(rng, 640, 360, n=800, t1=10_000))
    f = BlockHarness(BackgroundActivityFilter, {"dt_us": 2_000})
    f.feed("events", EventBatch(t_us=10_000, t_start_us=0, t_end_us=10_000, events=ev))
    out = f.outputs["out"][0].events
    near = (np.abs(out["x"].astype(int) - 640) < 6) & (np.abs(out["y"].astype(int) - 360) < 6)
    assert near.sum() > 600 and (~near).sum() < 40
    fr = BlockHarness(Framer)
    fr.feed("events", f.outputs["out"][0])
    assert fr.outputs["frame"][0].count.sum() == out.size
