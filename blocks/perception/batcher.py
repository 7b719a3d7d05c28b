"""Cutting the event stream into fixed windows (the paper's batches) or event-count windows."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE, EventPacket
from ultrafine.blocks.messages.perception import EventBatch, EventFrame
from ultrafine.blocks.perception.frames import frame_of
from ultrafine.blocks.sensor import SENSOR
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.params import Param, ParamError

try:  # numba is a core dependency; the numpy path below keeps a broken install batching
    from ultrafine.blocks.perception.batch_kernels import first_at_or_after, packet_drops
except ImportError:  # pragma: no cover - exercised by test_registry_optional's subprocess
    packet_drops = None

    def first_at_or_after(ts: np.ndarray, value: int) -> int:
        return int(np.searchsorted(ts, value))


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
        # the events not yet fully used (sorted, deduplicated): _store[_lo:_hi], appended to
        # in place, so a sliding window's tick copies its new events, not the window
        self._store = np.zeros(0, EVENT_DTYPE)
        self._lo = self._hi = 0
        self._size = (SENSOR.width_px, SENSOR.height_px)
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
        if ev.size and not self._add_in_order(ev):
            late = ev["t"] < self._win_start
            if late.any():
                self.late += int(late.sum())
                ev = ev[~late]
            self._add(ev)
        if self.window_events > 0:
            self._emit_counted(pkt)
        else:
            while pkt.t_end_us >= self._next_end:
                self._emit_window(pkt.t_us)

    def _add_in_order(self, ev: np.ndarray) -> bool:
        """The common case in one compiled pass: a packet in time order, after the buffered
        events. False (nothing done) when it is not, or without numba: then ``_add``."""
        if packet_drops is None:
            return False
        drop = np.empty(ev.size, dtype=np.bool_)
        late, dup, in_order = packet_drops(ev["t"], ev["x"], ev["y"], ev["p"],
                                           self._win_start, drop)  # fmt: skip
        if not in_order:
            return False
        if late or dup:
            ev = ev[~drop]
        if ev.size and self._hi > self._lo and ev["t"][0] < self._store["t"][self._hi - 1]:
            return False  # starts before the buffered events: merged and sorted by _add
        self.late += late
        self.duplicates += dup
        self._append(ev)
        return True

    def _add(self, ev: np.ndarray) -> None:
        """Keep the buffer sorted by time and free of duplicates, once per event (windows
        then only slice it, however much they overlap)."""
        buf = self._buf
        merged = bool(buf.size and ev.size and ev["t"][0] < buf["t"][-1])
        if merged:
            ev = np.concatenate([buf, ev])  # out of order across packets: merge
        if ev.size > 1 and np.any(ev["t"][1:] < ev["t"][:-1]):
            ev = ev[np.argsort(ev["t"], kind="stable")]
        dup = _duplicates(ev)
        if dup is not None:
            self.duplicates += int(dup.sum())
            ev = ev[~dup]
        if merged:
            self._store, self._lo, self._hi = ev, 0, ev.size
        else:
            self._append(ev)

    @property
    def _buf(self) -> np.ndarray:
        return self._store[self._lo : self._hi]

    def _append(self, ev: np.ndarray) -> None:
        """Add events after the buffered ones; when the store is full, the live events move
        to a new one twice their size (windows already published keep the old one)."""
        n = ev.size
        if self._hi + n > self._store.size:
            live = self._buf
            store = np.empty(max(2 * (live.size + n), 4096), EVENT_DTYPE)
            _copy_records(store[: live.size], live)
            self._store, self._lo, self._hi = store, 0, live.size
        _copy_records(self._store[self._hi : self._hi + n], ev)
        self._hi += n

    def _emit_window(self, t_us: int) -> None:
        t1 = self._next_end
        t0 = max(t1 - self.window_us, 0)
        buf = self._buf
        t = buf["t"]
        lo, hi = first_at_or_after(t, t0), first_at_or_after(t, t1)
        self._publish(buf[lo:hi], t0, t1, max(t_us, t1))
        self._win_start, self._next_end = t1, t1 + self.hop_us
        # drop what no later window needs
        self._lo += first_at_or_after(t, self._next_end - self.window_us)

    def _emit_counted(self, pkt: EventPacket) -> None:
        n = self.window_events
        while self._hi - self._lo >= n:
            chunk = self._buf[:n]
            self._lo += n
            t1 = int(chunk["t"][-1]) + 1
            self._publish(chunk, max(self._win_start, int(chunk["t"][0])), t1, pkt.t_us)
            self._win_start = t1

    def _publish(self, ev: np.ndarray, t0: int, t1: int, t_us: int) -> None:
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


def _copy_records(dst: np.ndarray, src: np.ndarray) -> None:
    """``dst[:] = src`` for event records: as bytes where both are contiguous (numpy copies
    packed, unaligned records field by field: 7x slower for a 10 ms window's 800)."""
    if src.dtype == dst.dtype and src.flags.c_contiguous and dst.flags.c_contiguous:
        dst.view(np.uint8)[:] = src.view(np.uint8)
    else:
        dst[:] = src


def _duplicates(ev: np.ndarray) -> np.ndarray | None:
    """Mask of events equal in x, y, p and t to an earlier one (``ev`` sorted by time), or
    None when there are none. Only events sharing a time with a neighbour are compared."""
    if ev.size < 2:
        return None
    t = ev["t"]
    same = np.flatnonzero(t[1:] == t[:-1])
    if same.size == 0:
        return None
    near = np.zeros(ev.size, dtype=bool)  # both events of each equal-time pair (no sort)
    near[same] = near[same + 1] = True
    cand = np.flatnonzero(near)
    c = ev[cand]
    key = (
        ((c["t"] - t[0]).astype(np.int64) << 34)
        | (c["y"].astype(np.int64) << 17)
        | (c["x"].astype(np.int64) << 1)
        | c["p"].astype(np.int64)
    )
    _, first = np.unique(key, return_index=True)
    if first.size == cand.size:
        return None
    dup = np.zeros(ev.size, dtype=bool)
    dup[cand] = True
    dup[cand[first]] = False
    return dup
