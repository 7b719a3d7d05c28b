"""Blocks and a message with a structured-array field, for the wire-format doc test.

The doc test runs a graph in a subprocess that imports this module by its
``wire_blocks:ClassName`` type path (the test puts this folder on PYTHONPATH).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ultrafine.runtime.block import Block, Output, every
from ultrafine.runtime.messages import Blob, Message, Vector, message
from ultrafine.runtime.params import Param

STAR_DTYPE = np.dtype(
    [("x", "<f4"), ("y", "<f4"), ("flux", "<f8"), ("id", "<u4"), ("rgb", "u1", (3,))]
)


@message
class StarTable(Message):
    """A table of stars: one record per star in a structured array."""

    TYPE_NAME = "wiretest/StarTable"
    VERSION = 3

    stars: Any = None  # numpy.ndarray of STAR_DTYPE
    frame: int = 0
    label: str = ""
    quality: float = 0.0


class WireSource(Block):
    """Publishes a StarTable, a Vector and a Blob at tick k (t = k / rate_hz): k % 4 + 1 stars."""

    table = Output(StarTable, doc="k % 4 + 1 stars, star i at x = i, y = 2 i, id = 100 + i")
    vec = Output(Vector, doc="[k, 0.5, -1.0]")
    blob = Output(Blob, doc="bytes 0..15")
    rate_hz = Param(20.0, doc="tick rate", unit="Hz", gt=0)

    @every("rate_hz")
    def tick(self, t_us: int) -> None:
        k = round(t_us * self.rate_hz / 1e6)  # from the tick's time: skipped ticks keep it exact
        n = k % 4 + 1
        stars = np.zeros(n, STAR_DTYPE)
        stars["x"] = np.arange(n)
        stars["y"] = 2 * np.arange(n)
        stars["flux"] = 1000.0
        stars["id"] = 100 + np.arange(n)
        stars["rgb"] = [1, 2, 3]
        quality = float("nan") if k % 2 else 0.75
        self.table.publish(
            StarTable(t_us=t_us, stars=stars, frame=k, label=f"frame {k}", quality=quality)
        )
        self.vec.publish(Vector(t_us=t_us, values=np.array([k, 0.5, -1.0])))
        self.blob.publish(Blob(t_us=t_us, data=np.arange(16, dtype=np.uint8), sent_ns=k))
