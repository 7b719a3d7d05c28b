"""What arrives over one transport subscription: latency, count and losses (docs/deployment.md).

Every sample carries the sender's wall time and a per-publisher sequence number (the
zenoh attachment, :mod:`ultrafine.runtime.transport`). The latency is the receiver's wall
time minus the sender's, corrected by the estimated offset between the two hosts' wall
clocks; a gap in the sequence numbers counts lost samples (a link that dropped them, or
congestion control that did), a sequence number that goes back means the sender restarted.
"""

from __future__ import annotations

from typing import Any

from ultrafine.runtime.execution.stats import DurationHistogram


class LinkStats:
    """Counters and latency histogram of one remote output as seen by this process.
    ``add`` runs on the scheduler's thread (posted from the transport's)."""

    __slots__ = ("latency", "received", "lost", "restarts", "_last_seq")

    def __init__(self) -> None:
        self.latency = DurationHistogram()
        self.received = self.lost = self.restarts = 0
        self._last_seq: int | None = None

    def add(self, sample: tuple[int, int]) -> None:
        """One sample: (latency ns, sequence number)."""
        latency_ns, seq = sample
        self.latency.add(max(latency_ns, 1))
        self.received += 1
        last = self._last_seq
        if last is not None:
            if seq > last + 1:
                self.lost += seq - last - 1
            elif seq <= last:
                self.restarts += 1
        self._last_seq = seq

    def to_json(self) -> dict[str, Any]:
        return {
            "received": self.received,
            "lost": self.lost,
            "restarts": self.restarts,
            "latency": self.latency.to_json(),
        }


def link_summary(data: dict[str, Any]) -> dict[str, float]:
    """received, lost, p50_ms, p99_ms and max_ms of a LinkStats' JSON form."""
    hist = DurationHistogram.from_json(data["latency"])
    return {
        "received": data["received"],
        "lost": data["lost"],
        "p50_ms": hist.quantile_ns(0.5) / 1e6,
        "p99_ms": hist.quantile_ns(0.99) / 1e6,
        "max_ms": hist.max_ns / 1e6,
    }


def merge_links(reports: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per remote output (``block.port @ process``): the summary of what each process got."""
    out = {}
    for rep in reports:
        for label, data in rep.get("links", {}).items():
            out[f"{label} @ {rep['process']}"] = link_summary(data)
    return out


def format_links(run: dict[str, Any]) -> str:
    """The summary lines of the latency over zenoh per remote output (empty without any)."""
    links = run.get("links") or {}
    if not links:
        return ""
    width = max([len(k) for k in links] + [len("output @ receiving process")])
    lines = [
        "",
        "  latency over zenoh (sender's wall time to receipt, offset-corrected):",
        f"    {'output @ receiving process':<{width}}  {'received':>9} {'lost':>6} "
        f"{'p50 ms':>8} {'p99 ms':>8} {'max ms':>8}",
    ]
    for label, s in links.items():
        lines.append(
            f"    {label:<{width}}  {s['received']:>9} {s['lost']:>6} {s['p50_ms']:>8.3f} "
            f"{s['p99_ms']:>8.3f} {s['max_ms']:>8.3f}"
        )
    events = run.get("link_events") or []
    for event in events:
        if event["what"].startswith("host "):
            lines.append(f"    {event['what']} {'up' if event['alive'] else 'gone'}")
    if events:
        lines.append(f"    ({len(events)} liveliness events in run.json link_events)")
    return "\n".join(lines)
