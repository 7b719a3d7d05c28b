"""Expected bandwidth of the edges that cross hosts, for ``ultrafine graph`` (an estimate).

How it is made:

* **rate** of an output: the fastest timer of its block (``@every``, from the block's
  parameters); a block without timers publishes at its ``window_hz`` parameter if it has
  one (a batcher), else as fast as its fastest non-hold input (a per-message handler).
* **size** of a message: the exact wire size of the message type with its default field
  values (the JSON header, docs/wire-format.md), plus its arrays: an ``events`` array
  holds ``event_rate_hz / rate`` events of 13 bytes (``event_rate_hz`` is the graph var
  of that name, else 100 000 events/s, the simulated sky's rate); any other array is
  taken as 32 rows of 8 bytes (star lists).

Bytes/s = rate x size, per edge. Zenoh's own framing (a few bytes a sample, batched) and
TCP/IP headers are not counted; nor are bursts.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ultrafine.runtime.graph import EdgeSpec, Graph
from ultrafine.runtime.wire import encode

DEFAULT_EVENT_RATE_HZ = 1e5
EVENT_BYTES = 13  # x, y (uint16), polarity (uint8), t (int64)
OTHER_ARRAY_BYTES = 32 * 8


def block_rates(graph: Graph) -> dict[str, float]:
    """Messages per second each block publishes on each of its outputs (an estimate)."""
    rates: dict[str, float] = {}
    for block in graph.blocks.values():
        timers = [_timer_hz(block.params, r) for r in block.cls.TIMERS.values()]
        if any(timers):
            rates[block.name] = max(timers)
        elif isinstance(block.params.get("window_hz"), (int, float)):
            rates[block.name] = float(block.params["window_hz"])
    fixed = set(rates)
    for _ in range(len(graph.blocks)):  # propagate along the graph (hold edges do not)
        for edge in graph.edges:
            if edge.hold or edge.src not in rates or edge.dst in fixed:
                continue
            rates[edge.dst] = max(rates.get(edge.dst, 0.0), rates[edge.src])
    return rates


def _timer_hz(params: dict[str, Any], rate: float | str) -> float:
    value = params.get(rate, 0.0) if isinstance(rate, str) else rate
    return float(value) if isinstance(value, (int, float)) else 0.0


def message_bytes(graph: Graph, edge: EdgeSpec, rate_hz: float) -> float:
    """Estimated encoded size of one message on ``edge``."""
    cls = graph.blocks[edge.src].cls.OUTPUTS[edge.src_port].type
    try:
        size = float(len(encode(cls(t_us=0))))
    except Exception:  # a type without defaults: count its fields
        size = 64.0 + 24.0 * len(dataclasses.fields(cls))
    event_rate = graph.vars.get("event_rate_hz", DEFAULT_EVENT_RATE_HZ)
    for f in dataclasses.fields(cls):
        if f.default is None:
            if f.name == "events":
                size += EVENT_BYTES * float(event_rate) / max(rate_hz, 1e-9)
            else:
                size += OTHER_ARRAY_BYTES
    return size


def cross_host_budget(graph: Graph) -> dict[str, tuple[float, float, float]]:
    """Per cross-host edge label: (messages/s, bytes/message, bytes/s)."""
    rates = block_rates(graph)
    out = {}
    for edge in graph.cross_host_edges():
        rate = rates.get(edge.src, 0.0)
        size = message_bytes(graph, edge, rate)
        out[edge.label] = (rate, size, rate * size)
    return out


def human_rate(bytes_s: float) -> str:
    """``12.3 kB/s``-style text (SI units)."""
    for unit, scale in (("MB/s", 1e6), ("kB/s", 1e3)):
        if bytes_s >= scale:
            return f"{bytes_s / scale:.3g} {unit}"
    return f"{bytes_s:.0f} B/s"
