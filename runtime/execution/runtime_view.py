"""A read-only summary of one process's runtime, for blocks that show it (the monitor).

``Block.runtime_stats()`` returns it; the engine builds it on demand, on the scheduler's
thread (the thread that runs handlers and timers), so nothing in it changes while it is
built. It is cumulative since the start of the run: a reader that wants rates takes the
difference of two. Nothing in it feeds back into the graph.
"""

from __future__ import annotations

from typing import Any

from ultrafine.runtime.hosts.link_stats import link_summary


def runtime_view(engine: Any) -> dict[str, Any]:
    """``process``, ``clock`` ("virtual" | "realtime"), ``graph_time_s``; ``blocks``: per
    block of this process ``calls``, ``busy_s`` (handler time so far), ``p99_ms``,
    ``max_ms``, ``cycle_slips`` (real-time timer ticks skipped), ``blocked`` (handlers that
    overran the deadline); ``links``: per remote output received here, ``received``,
    ``lost`` and latency ``p50_ms``/``p99_ms``/``max_ms`` (empty in one process)."""
    blocks = {}
    for name, hist in engine.stats.items():
        p99_ns = hist.quantile_ns(0.99)  # brings the counts up to date, too
        blocks[name] = {
            "calls": int(hist.calls),
            "busy_s": hist.total_ns / 1e9,
            "p99_ms": p99_ns / 1e6,
            "max_ms": hist.max_ns / 1e6,
            "cycle_slips": int(engine.slips.get(name, 0)),
            "blocked": int(engine.blocked.get(name, 0)),
        }
    links = {k: link_summary(v.to_json()) for k, v in engine.links.items() if v.received}
    return {
        "process": engine.process,
        "clock": "realtime" if engine.clock.realtime else "virtual",
        "graph_time_s": engine.clock.now_s(),
        "blocks": blocks,
        "links": links,
    }
