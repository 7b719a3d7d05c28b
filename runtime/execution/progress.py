"""The live progress line on a terminal and the summary table at the end of a run."""

from __future__ import annotations

import math
import time
from typing import Any, TextIO


class ProgressLine:
    """One self-overwriting line: graph time, realtime factor, messages per second."""

    def __init__(self, stream: TextIO, enabled: bool) -> None:
        self.stream, self.enabled = stream, enabled
        self.wall0 = time.perf_counter()
        self._last: tuple[float, int, float] | None = None
        self._shown = False

    def update(self, graph_time_s: float, messages: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        rate = 0.0
        if self._last is not None and now > self._last[2]:
            rate = (messages - self._last[1]) / (now - self._last[2])
        self._last = (graph_time_s, messages, now)
        wall = now - self.wall0
        factor = graph_time_s / wall if wall > 0 else 0.0
        self.stream.write(
            f"\r  graph time {graph_time_s:10.3f} s   x{factor:8.2f} realtime   "
            f"{rate:12,.0f} msg/s "
        )
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown:
            self.stream.write("\n")
            self.stream.flush()


def format_metric(value: Any) -> str:
    """A metric for the table: a count (an integral value) as an integer, 1931270 and not
    1.93127e+06; other numbers to 6 significant digits; anything else as it is."""
    if not isinstance(value, float):
        return str(value)
    if math.isfinite(value) and value.is_integer() and abs(value) <= 2**53:  # exact in a float
        return str(int(value))
    return f"{value:.6g}"


def summary_table(run: dict[str, Any], metrics: dict[str, float]) -> str:
    """A plain-text summary of a finished run (blocks, edges with losses, metrics)."""
    lines = [
        f"run {run['status']}: graph time {run['graph_time_s']:.3f} s in "
        f"{run['wall_s']:.2f} s wall (x{run['realtime_factor'] or 0:.2f} realtime), "
        f"{run['messages']:,} messages"
    ]
    header = (
        f"  {'block':<20} {'type':<22} {'calls':>10} {'median ms':>10} {'p99 ms':>10} "
        f"{'share':>6} {'slips':>6}"
    )
    lines += ["", header, "  " + "-" * (len(header) - 2)]
    for name, row in run["blocks"].items():
        lines.append(
            f"  {name:<20} {row['type']:<22} {row['calls']:>10,} {row['median_ms']:>10.4f} "
            f"{row['p99_ms']:>10.4f} {row['share']:>6.1%} {row['cycle_slips']:>6}"
        )
    lossy = {k: v for k, v in run["edges"].items() if v["dropped"] or v["stale"] or v["superseded"]}
    if lossy:
        lines += ["", "  edges that lost messages:"]
        for label, c in lossy.items():
            lines.append(
                f"    {label}: dropped {c['dropped']}, stale {c['stale']}, "
                f"superseded {c['superseded']}"
            )
    if metrics:
        lines += ["", "  metrics:"]
        width = max(len(k) for k in metrics)
        lines += [f"    {k:<{width}}  {format_metric(v)}" for k, v in metrics.items()]
    for problem in run["problems"]:
        lines.append(f"  problem: {problem}")
    return "\n".join(lines)
