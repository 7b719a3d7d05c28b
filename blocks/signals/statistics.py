"""Running statistics of a signal, published as run metrics at the end."""

from __future__ import annotations

import math

from ultrafine.runtime.block import Block, Input, on
from ultrafine.runtime.messages import Scalar
from ultrafine.runtime.params import Param


class SignalStats(Block):
    """Count, mean, RMS, min, max and last value of a signal, as metrics ``<prefix>_<stat>``."""

    inp = Input(Scalar, doc="signal to summarise")
    prefix = Param("signal", doc="metric name prefix")
    after_s = Param(0.0, doc="ignore samples before this graph time (settling)", unit="s", min=0)

    def start(self) -> None:
        self._n, self._sum, self._sq = 0, 0.0, 0.0
        self._min, self._max, self._last = math.inf, -math.inf, math.nan

    @on(inp)
    def accumulate(self, msg: Scalar) -> None:
        if msg.t_us < self.after_s * 1e6:
            return
        v = msg.value
        self._n += 1
        self._sum += v
        self._sq += v * v
        self._min, self._max, self._last = min(self._min, v), max(self._max, v), v

    def stop(self) -> None:
        p, n = self.prefix, self._n
        self.metric(f"{p}_count", n)
        if n:
            self.metric(f"{p}_mean", self._sum / n)
            self.metric(f"{p}_rms", math.sqrt(self._sq / n))
            self.metric(f"{p}_min", self._min)
            self.metric(f"{p}_max", self._max)
            self.metric(f"{p}_last", self._last)
