"""The event-domain background-activity filter: an event is kept when a neighbour fired
shortly before it (noise is uncorrelated in space and time; star edges are not)."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import EventBatch
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.params import Param

_NEIGHBOURS = [(dx, dy) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dx or dy]


class BackgroundActivityFilter(Block):
    """Keeps an event if one of its 8 neighbours had an event within ``dt_us`` before it,
    in this batch or an earlier one (every event, kept or not, counts as support, as in
    the classic filter). Exact, and vectorised: the batch's events are looked up by
    (pixel, time) keys instead of replayed one by one. Metric ``<name>_removed``."""

    events = Input(EventBatch, doc="raw events of a window")
    out = Output(EventBatch, doc="the supported events")
    dt_us = Param(5_000, doc="how recent a neighbour's event must be", unit="us", min=1)

    def start(self) -> None:
        self._last: np.ndarray | None = None  # last event time per pixel, padded by 1
        self.removed = 0

    @on(events)
    def filter(self, b: EventBatch) -> None:
        ev = b.events
        stride = b.width + 2
        if self._last is None or self._last.size != (b.height + 2) * stride:
            self._last = np.full((b.height + 2) * stride, np.iinfo(np.int64).min // 2)
        if ev.size == 0:
            self.out.publish(b)
            return
        pix = (ev["y"].astype(np.int64) + 1) * stride + ev["x"].astype(np.int64) + 1
        t = ev["t"].astype(np.int64)
        t_rel = t - b.t_start_us + 1  # >= 1 inside the window: 0 is "no event"
        keys = np.sort(pix << 32 | t_rel)
        newest = np.full(ev.size, np.iinfo(np.int64).min // 2)
        for dx, dy in _NEIGHBOURS:
            q = pix + dy * stride + dx
            newest = np.maximum(newest, self._last[q])  # earlier batches
            i = np.searchsorted(keys, q << 32 | t_rel, side="left") - 1  # strictly before
            found = (i >= 0) & ((keys[np.maximum(i, 0)] >> 32) == q)
            within = (keys[np.maximum(i, 0)] & 0xFFFFFFFF) - 1 + b.t_start_us
            newest = np.where(found, np.maximum(newest, within), newest)
        keep = newest >= t - self.dt_us
        self.removed += int((~keep).sum())
        np.maximum.at(self._last, pix, t)
        self.out.publish(
            EventBatch(
                t_us=b.t_us,
                t_start_us=b.t_start_us,
                t_end_us=b.t_end_us,
                width=b.width,
                height=b.height,
                events=ev[keep],
            )
        )

    def stop(self) -> None:
        self.metric(f"{self.name}_removed", self.removed)
