"""How perception v2's cost per window grows with events and with stars (issue 16).

``python -m ultrafine.tools.perception_scaling [--windows N]`` feeds EventStarTracker
synthetic 10 ms windows (``tools/synthetic_events.py``: stars with a Gaussian spread,
uniform noise) and prints the median and p99 time per window, and the time per event:

* against events per window, 10^2 to 10^5 (15 stars, the rest noise);
* against stars in view, 3 to 60 (about 3,000 events per window);
* at 500 Hz through the Batcher: 200 ms sliding windows against 2 ms tiling ones (the
  tracker skips what an earlier window already gave it, so the two should cost alike).

The first windows (the map being born, numba compiling) are not timed.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ultrafine.blocks.messages.events import EventPacket
from ultrafine.blocks.messages.perception import EventBatch
from ultrafine.blocks.perception.event_star_tracker import EventStarTracker
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.execution.results import host_info
from ultrafine.tools.perception_chain import ReplayChain
from ultrafine.tools.synthetic_events import random_sky, star_events, still

TICK_US = 10_000
WARM_UP = 50


def per_window_ms(n_events: int, n_stars: int, windows: int, seed: int = 1) -> np.ndarray:
    """Time (ms) per window of ``n_events`` events, ``n_stars`` of them stars."""
    rng = np.random.default_rng(seed)
    stars = random_sky(rng, n_stars)
    star_rate = min(3000.0, 0.5 * n_events / n_stars / (TICK_US / 1e6))
    noise_rate = max(n_events / (TICK_US / 1e6) - star_rate * n_stars, 0.0)
    h = BlockHarness(EventStarTracker, outputs=("state",))
    out = []
    for i in range(WARM_UP + windows):
        t0, t1 = i * TICK_US, (i + 1) * TICK_US
        ev = star_events(rng, stars, still, t0, t1, rate_hz=star_rate, noise_hz=noise_rate)
        batch = EventBatch(t_us=t1, t_start_us=t0, t_end_us=t1, events=ev)
        a = time.perf_counter_ns()
        h.feed("events", batch)
        b = time.perf_counter_ns()
        h.outputs["state"].clear()
        if i >= WARM_UP:
            out.append((b - a) / 1e6)
    return np.array(out)


def per_tick_500hz_ms(window_ms: float, ticks: int, seed: int = 1) -> np.ndarray:
    """Time (ms) per 2 ms tick through Batcher (500 Hz, windows of ``window_ms``) and
    EventStarTracker, on 15 stars and noise (about 600 events per tick)."""
    rng = np.random.default_rng(seed)
    stars = random_sky(rng, 15)
    chain = ReplayChain(window_ms, {}, window_hz=500.0)  # the flexure loop's rate
    hop = 2_000
    out = []
    for i in range(WARM_UP * 5 + ticks):
        t0, t1 = i * hop, (i + 1) * hop
        ev = star_events(rng, stars, still, t0, t1)
        pkt = EventPacket(t_us=t1, t_start_us=t0, t_end_us=t1, events=ev)
        a = time.perf_counter_ns()
        chain.window(pkt)
        if i >= WARM_UP * 5:
            out.append((time.perf_counter_ns() - a) / 1e6)
    return np.array(out)


def table(rows: list[tuple[str, int, np.ndarray]]) -> list[str]:
    lines = ["| case | events per window | median ms | p99 ms | ns per event |",
             "|---|---|---|---|---|"]  # fmt: skip
    for label, n, ms in rows:
        med = float(np.median(ms))
        lines.append(f"| {label} | {n:,} | {med:.3f} | {np.percentile(ms, 99):.3f} | "
                     f"{1e6 * med / n:.0f} |")  # fmt: skip
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ultrafine.tools.perception_scaling",
                                     description=__doc__)  # fmt: skip
    parser.add_argument("--windows", type=int, default=200, help="timed windows per case")
    args = parser.parse_args(argv)
    host = host_info()
    print(f"machine: {host['cpu']}, {host['cpus']} cores; 10 ms windows, EventStarTracker\n")
    by_events = [(f"15 stars, {n:,} events", n, per_window_ms(n, 15, args.windows))
                 for n in (100, 1_000, 10_000, 100_000)]  # fmt: skip
    print("\n".join(table(by_events)) + "\n")
    by_stars = [(f"{s} stars", 3000, per_window_ms(3000, s, args.windows)) for s in (3, 15, 60)]
    print("\n".join(table(by_stars)) + "\n")
    rate = [(f"500 Hz, {w:g} ms windows", 600, per_tick_500hz_ms(w, 5 * args.windows))
            for w in (2.0, 200.0)]  # fmt: skip
    print("\n".join(table(rate)).replace("events per window", "events per tick (about)"))
    ratio = float(np.median(rate[1][2]) / np.median(rate[0][2]))
    print(f"\nsliding 200 ms / tiling 2 ms, median per tick: {ratio:.2f}x (target <= 1.5x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
