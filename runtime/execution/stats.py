"""Handler timing statistics in constant memory: a log-spaced histogram of durations.

Quantiles are exact to within one bin (2 % of the value), which is what a
median and a p99 of handler time need, whatever the number of calls.
"""

from __future__ import annotations

import math

import numpy as np

_RATIO = 1.02
_LOG_RATIO = math.log(_RATIO)
_BINS = 1200  # 1 ns .. 1.02**1200 ns (~ 2e10 ns = 20 s); longer goes in the last bin


class DurationHistogram:
    """Durations in nanoseconds; ``add`` is O(1), batched into numpy every 4096 samples."""

    __slots__ = ("counts", "_pending", "total_ns", "calls", "max_ns")

    def __init__(self) -> None:
        self.counts = np.zeros(_BINS, dtype=np.int64)
        self._pending: list[int] = []
        self.total_ns = 0
        self.calls = 0
        self.max_ns = 0

    def add(self, ns: int) -> None:
        self._pending.append(ns)
        if len(self._pending) >= 4096:
            self._flush()

    def _flush(self) -> None:
        if not self._pending:
            return
        arr = np.maximum(np.asarray(self._pending, dtype=np.float64), 1.0)
        self.total_ns += int(arr.sum())
        self.calls += arr.size
        self.max_ns = max(self.max_ns, int(arr.max()))
        bins = np.minimum((np.log(arr) / _LOG_RATIO).astype(np.int64), _BINS - 1)
        self.counts += np.bincount(bins, minlength=_BINS)
        self._pending.clear()

    def merge(self, other: DurationHistogram) -> None:
        self._flush()
        other._flush()
        self.counts += other.counts
        self.total_ns += other.total_ns
        self.calls += other.calls
        self.max_ns = max(self.max_ns, other.max_ns)

    def quantile_ns(self, q: float) -> float:
        """The q-quantile (0..1), at the geometric centre of its bin; 0 if empty."""
        self._flush()
        if self.calls == 0:
            return 0.0
        rank = q * (self.calls - 1)
        index = int(np.searchsorted(np.cumsum(self.counts), rank, side="right"))
        return min(_RATIO ** (index + 0.5), float(self.max_ns))

    def summary(self) -> dict[str, float]:
        self._flush()
        return {
            "calls": self.calls,
            "median_ms": self.quantile_ns(0.5) / 1e6,
            "p99_ms": self.quantile_ns(0.99) / 1e6,
            "max_ms": self.max_ns / 1e6,
            "busy_s": self.total_ns / 1e9,
        }

    def to_json(self) -> dict:
        """Sparse form for sending between processes."""
        self._flush()
        nz = np.nonzero(self.counts)[0]
        return {
            "bins": nz.tolist(),
            "counts": self.counts[nz].tolist(),
            "total_ns": self.total_ns,
            "calls": self.calls,
            "max_ns": self.max_ns,
        }

    @classmethod
    def from_json(cls, data: dict) -> DurationHistogram:
        h = cls()
        h.counts[np.asarray(data["bins"], dtype=np.int64)] = data["counts"]
        h.total_ns, h.calls, h.max_ns = data["total_ns"], data["calls"], data["max_ns"]
        return h
