"""What a soak run samples after each segment, and the drift tests on the samples.

Per segment: the process's resident memory (``VmRSS`` in /proc/self/status, MB), the
Python objects the garbage collector tracks, the open file descriptors (/proc/self/fd),
the mean wall time of every handler call in the segment (us, from the engine's
histograms), the deepest queue now and the deepest ever (the edges' ``max_pending``),
and the true residual pointing error (the camera's truth: its standard deviation over
the segment, arcsec). ``drift`` fits a line to a series against graph hours (after a
warm-up) and says whether it stays within a bound.
"""

from __future__ import annotations

import gc
import os
import time
from typing import Any

import numpy as np


def rss_mb() -> float:
    """Resident memory of this process (MB, from /proc/self/status)."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


class Probe:
    """Samples an engine between segments; watches the camera's truth for the residual."""

    def __init__(self, engine: Any, ifov_arcsec: float = 4.219) -> None:
        self.engine, self.ifov = engine, ifov_arcsec
        self.samples: list[dict[str, float]] = []
        self._last: dict[str, tuple[int, int]] = {}
        self._sums, self._n = np.zeros(4), 0
        self._wall0 = time.perf_counter()
        truth = engine.blocks["camera"]._outputs["truth"]
        truth.connect(self._truth)

    def _truth(self, msg: Any) -> None:
        x, y = np.asarray(msg.x_px), np.asarray(msg.y_px)
        self._sums += (x.sum(), y.sum(), (x * x).sum(), (y * y).sum())
        self._n += x.size

    def sample(self) -> dict[str, float]:
        e = self.engine
        calls = total_ns = 0
        for name, h in e.stats.items():
            h._flush()
            c0, t0 = self._last.get(name, (0, 0))
            calls += h.calls - c0
            total_ns += h.total_ns - t0
            self._last[name] = (h.calls, h.total_ns)
        s = {
            "graph_s": e.clock.now_s(),
            "wall_s": time.perf_counter() - self._wall0,
            "rss_mb": rss_mb(),
            "fds": open_fds(),
            "py_objects": len(gc.get_objects()),  # flat while RSS steps: not an object leak
            "handler_mean_us": total_ns / calls / 1e3 if calls else 0.0,
            "queue_now": max((len(i.pending) for i in e.inboxes), default=0),
            "queue_max": max((i.counters.max_pending for i in e.inboxes), default=0),
            "residual_arcsec": self._residual_arcsec(),
            "slips": sum(e.slips.values()),
        }
        self._sums, self._n = np.zeros(4), 0
        self.samples.append(s)
        return s

    def _residual_arcsec(self) -> float:
        """The true image motion's standard deviation over the segment (both axes, in
        quadrature): the jitter the loop left, faults included."""
        if not self._n:
            return 0.0
        mx, my, sxx, syy = self._sums / self._n
        return float(max(sxx - mx * mx, 0.0) + max(syy - my * my, 0.0)) ** 0.5 * self.ifov


def drift(
    samples: list[dict[str, float]],
    key: str,
    bound_per_h: float,
    warmup: float = 0.2,
    min_span_h: float = 0.25,
) -> dict[str, Any]:
    """Least-squares slope of ``key`` per graph hour over the samples after the first
    ``warmup`` fraction; ``ok`` when its size is within ``bound_per_h``. A span shorter
    than ``min_span_h`` is too short to judge a slope per hour by (``ok`` None), except
    for a series that never changed."""
    rest = samples[int(len(samples) * warmup) :]
    if len(rest) < 3:
        return {"key": key, "slope_per_h": 0.0, "ok": None, "n": len(rest), "note": "too short"}
    t_h = np.array([s["graph_s"] for s in rest]) / 3600.0
    v = np.array([s[key] for s in rest], dtype=float)
    slope = float(np.polyfit(t_h, v, 1)[0]) if np.ptp(t_h) > 0 else 0.0
    judged = np.ptp(t_h) >= min_span_h or np.ptp(v) == 0
    return {
        "key": key,
        "slope_per_h": slope,
        "bound_per_h": bound_per_h,
        "first": float(v[0]),
        "last": float(v[-1]),
        "min": float(v.min()),
        "max": float(v.max()),
        "n": len(rest),
        "ok": bool(abs(slope) <= bound_per_h) if judged else None,
    }
