"""Cutting the event stream into fixed windows (the paper's batches) or event-count windows."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE, EventPacket
from ultrafine.blocks.messages.perception import EventBatch, EventFrame
from ultrafine.blocks.perception.frames import frame_of
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.params import Param, ParamError


class Batcher(Block):
    """Windows [k dT, (k+1) dT) of events, emitted as soon as a packet shows the window is
    complete; empty windows are emitted too (a quiet sky is not a lost one).

    Events older than the window being filled (late) and exact duplicates are dropped and
    counted (metrics ``<name>_late_events``, ``<name>_duplicate_events``).
    """

    packets = Input(EventPacket, doc="event packets, in time order")
    events = Output(EventBatch, doc="the raw events of each window")
    frame = Output(EventFrame, doc="the event frame of each window (built only if wired)")
    window_ms = Param(
        10.0,
        doc="window length (the paper: 100 ms at 10 Hz, 10 ms at 100 Hz); 0: 1 / window_hz",
        unit="ms",
        min=0,
        max=10_000,
    )
    window_hz = Param(
        0.0,
        doc="if > 0: a window ends this many times a second; windows longer than the "
        "period overlap (a sliding window: estimates at a high rate from enough events)",
        unit="Hz",
        min=0,
        max=10_000,
    )
    window_events = Param(0, doc="if > 0: windows of this many events instead of fixed time", min=0)

    @classmethod
    def check_params(cls, v: dict) -> None:
        if v["window_ms"] == 0 and v["window_hz"] == 0 and v["window_events"] == 0:
            raise ParamError("give window_ms, window_hz or window_events")

    def start(self) -> None:
        self._pending: list[np.ndarray] = []
        self._size = (1280, 720)
        hop_ms = 1000.0 / self.window_hz if self.window_hz > 0 else self.window_ms
        self.hop_us = int(round(hop_ms * 1000))
        self.window_us = int(round((self.window_ms or hop_ms) * 1000))
        self._next_end = self.hop_us  # end of the next window to emit
        self._win_start = 0  # events before this are late (their windows are out)
        self.late = self.duplicates = self.windows = 0

    @on(packets)
    def take(self, pkt: EventPacket) -> None:
        self._size = (pkt.width, pkt.height)
        ev = pkt.events if pkt.events is not None else np.zeros(0, EVENT_DTYPE)
        if ev.size:
            late = ev["t"] < self._win_start
            if late.any():
                self.late += int(late.sum())
                ev = ev[~late]
            self._pending.append(ev)
        if self.window_events > 0:
            self._emit_counted(pkt)
        else:
            while pkt.t_end_us >= self._next_end:
                self._emit_window(pkt.t_us)

    def _emit_window(self, t_us: int) -> None:
        t1 = self._next_end
        t0 = max(t1 - self.window_us, 0)
        ev = np.concatenate(self._pending) if self._pending else np.zeros(0, EVENT_DTYPE)
        self._publish(ev[(ev["t"] >= t0) & (ev["t"] < t1)], t0, t1, max(t_us, t1), self._win_start)
        self._win_start, self._next_end = t1, t1 + self.hop_us
        keep = ev[ev["t"] >= self._next_end - self.window_us]  # what later windows still need
        self._pending = [keep] if keep.size else []

    def _emit_counted(self, pkt: EventPacket) -> None:
        ev = np.concatenate(self._pending) if self._pending else np.zeros(0, EVENT_DTYPE)
        n = self.window_events
        while ev.size >= n:
            chunk, ev = ev[:n], ev[n:]
            t1 = int(chunk["t"][-1]) + 1
            self._publish(chunk, max(self._win_start, int(chunk["t"][0])), t1, pkt.t_us)
            self._win_start = t1
        self._pending = [ev] if ev.size else []

    def _publish(self, ev: np.ndarray, t0: int, t1: int, t_us: int, new_from: int = 0) -> None:
        if ev.size > 1:
            order = np.argsort(ev["t"], kind="stable")
            ev = ev[order]
            # duplicates share a time: look for them only when some times repeat
            dup = _duplicates(ev) if np.any(ev["t"][1:] == ev["t"][:-1]) else None
            if dup is not None and dup.any():
                # overlapping windows see an event more than once: count it where it is new
                self.duplicates += int((dup & (ev["t"] >= new_from)).sum())
                ev = ev[~dup]
        self.windows += 1
        w, h = self._size
        if self.events.connected:
            self.events.publish(
                EventBatch(t_us=t_us, t_start_us=t0, t_end_us=t1, width=w, height=h, events=ev)
            )
        if self.frame.connected:
            self.frame.publish(frame_of(ev, t0, t1, w, h, t_us))

    def stop(self) -> None:
        self.metric(f"{self.name}_late_events", self.late)
        self.metric(f"{self.name}_duplicate_events", self.duplicates)


def _duplicates(ev: np.ndarray) -> np.ndarray:
    """Mask of events equal in x, y, p and t to an earlier one (ev sorted by t)."""
    order = np.lexsort((ev["p"], ev["x"], ev["y"], ev["t"]))
    s = ev[order]
    same = np.zeros(ev.size, dtype=bool)
    same[1:] = (
        (s["t"][1:] == s["t"][:-1])
        & (s["x"][1:] == s["x"][:-1])
        & (s["y"][1:] == s["y"][:-1])
        & (s["p"][1:] == s["p"][:-1])
    )
    dup = np.zeros(ev.size, dtype=bool)
    dup[order] = same
    return dup
