"""Playing an event file into a graph as event packets, with its optional ground truth.

Graph time starts at 0 while a file's timestamps start anywhere (a camera's clock runs from
power-on), so the source plays file time ``offset + speed * g`` at graph time ``g``: events
and truth samples are re-stamped ``(t_file - offset) / speed`` (floored to whole us), so
downstream windows, rates and latencies are all in graph time. ``offset`` is ``start_s``
when given, otherwise the first event's time rounded down to a whole packet period of file
time (a file that starts at 0 keeps its times exactly). It is reported as the metric
``<name>_t_offset_us``.

The graph's clock decides the pace: ``clock: virtual`` plays as fast as the CPU allows,
``clock: realtime`` paces the packets on the wall clock, ``speed`` file seconds per graph
second (2: twice as fast). At the end of the file (or ``end_s``) the source stops the graph,
so a virtual-time graph needs no duration.
"""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE, EventPacket, TimeBase
from ultrafine.blocks.messages.pointing import PointingTruth
from ultrafine.blocks.sensor import SENSOR
from ultrafine.drivers.eventfiles.errors import EventFileError
from ultrafine.drivers.eventfiles.reader import DEFAULT_CHUNK_BYTES, open_events
from ultrafine.drivers.eventfiles.truth_csv import TruthCsvReader
from ultrafine.runtime.block import Block, Output, every
from ultrafine.runtime.params import REQUIRED, Param, ParamError, given


class EventFileSource(Block):
    """An event file (any format ``open_events`` reads) as ``EventPacket``s, read chunk by
    chunk in bounded memory; with ``truth_csv`` (``t_us,x_px,y_px`` in the file's time
    base) the star field's true translation as ``PointingTruth`` on ``truth``.

    Metrics: ``events`` and ``event_rate_hz`` (played), ``<name>_t_offset_us``,
    ``<name>_late_events`` (out of time order by more than a packet: dropped).
    """

    ENDS_RUN = True

    events = Output(EventPacket, doc="the events of each packet period, sorted by time")
    truth = Output(PointingTruth, doc="ground-truth samples from truth_csv (none without)")
    time_base = Output(TimeBase, doc="file time of graph time, once at the start")
    path = Param(REQUIRED, type=str, doc="event file to play (what open_events reads: RAW, ...)")
    truth_csv = Param(None, type=str, doc="ground truth t_us,x_px,y_px; empty or null: none")
    packet_hz = Param(100.0, doc="packets per graph second", unit="Hz", gt=0, max=100_000)
    speed = Param(
        1.0,
        doc="file seconds played per graph second (2: twice as fast; times are divided by it)",
        gt=0,
        max=1e6,
    )
    start_s = Param(None, type=float, doc="play from this file time (the file's time base)")
    end_s = Param(None, type=float, doc="stop at this file time (null: the end of the file)")
    chunk_bytes = Param(DEFAULT_CHUNK_BYTES, doc="bytes read at a time", unit="B", min=64)

    @classmethod
    def check_params(cls, v: dict) -> None:
        if v["start_s"] is not None and v["end_s"] is not None and v["end_s"] <= v["start_s"]:
            raise ParamError(f"end_s {v['end_s']} must be after start_s {v['start_s']}")
        try:  # a missing or unreadable file is a graph error, before anything runs
            open_events(v["path"]).close()
            if given(v["truth_csv"]):
                TruthCsvReader(v["truth_csv"]).close()
        except EventFileError as exc:
            raise ParamError(str(exc)) from None

    def start(self) -> None:
        self._reader = self._truth = None
        self._reader = open_events(self.path, self.chunk_bytes)
        r = self._reader
        self._size = (r.width or SENSOR.width_px, r.height or SENSOR.height_px)
        self._start_us = None if self.start_s is None else int(round(self.start_s * 1e6))
        self._end_us = None if self.end_s is None else int(round(self.end_s * 1e6))
        self._eof = False
        self._pending = np.zeros(0, EVENT_DTYPE)  # read, re-stamped, not yet played
        first = self._find_first()
        self._offset_us = self._offset_from(first)
        self._prev_us = 0
        self.n_events = self.late = 0
        self._take(first)
        if given(self.truth_csv):
            self._truth = TruthCsvReader(self.truth_csv)
            self._truth.skip_before(self._offset_us)
        self._finished = False
        self._told_time_base = False

    def _find_first(self) -> np.ndarray:
        """The first chunk with events in it (empty at the end of the file)."""
        while not self._eof:
            raw = self._read_raw()
            if raw.size:
                return raw
        return np.zeros(0, EVENT_DTYPE)

    def _offset_from(self, first: np.ndarray) -> int:
        """The file time played at graph time 0."""
        if self._start_us is not None:
            return self._start_us
        if not first.size:
            return 0
        period_us = self.speed * 1e6 / self.packet_hz
        return int(np.floor(int(first["t"].min()) / period_us) * period_us)

    def _read_raw(self) -> np.ndarray:
        """The next chunk of events inside [start_s, end_s), in file time."""
        chunk = next(self._reader, None)
        if chunk is None:
            self._eof = True
            return np.zeros(0, EVENT_DTYPE)
        t = chunk["t"]
        keep = None
        if self._start_us is not None:
            keep = t >= self._start_us
        if self._end_us is not None:
            keep = (t < self._end_us) if keep is None else keep & (t < self._end_us)
        return chunk if keep is None else chunk[keep]

    def _graph_time(self, t_file) -> np.ndarray:
        rel = np.asarray(t_file, dtype=np.int64) - self._offset_us
        if self.speed == 1.0:
            return rel
        return np.floor(rel / self.speed).astype(np.int64)

    @every("packet_hz")
    def tick(self, t_us: int) -> None:
        if not self._told_time_base:
            self._told_time_base = True
            self.time_base.publish(TimeBase(t_us=t_us, offset_us=self._offset_us, speed=self.speed))
        if self._finished:
            # the last packet went out on the previous tick and has flowed downstream
            self.stop_graph()
            return
        while not self._eof and self._pending["t"][-1:].max(initial=-1) < t_us:
            self._take(self._read_raw())
        t0, self._prev_us = self._prev_us, t_us
        if t_us == 0:
            return  # the first tick has no window behind it
        n = int(np.searchsorted(self._pending["t"], t_us, side="left"))
        ev, self._pending = self._pending[:n], self._pending[n:]
        self.n_events += ev.size
        w, h = self._size
        self.events.publish(
            EventPacket(t_us=t_us, t_start_us=t0, t_end_us=t_us, width=w, height=h, events=ev)
        )
        self._publish_truth(t_us)
        past_end = self._end_us is not None and self._offset_us + t_us * self.speed >= self._end_us
        if (self._eof and not self._pending.size) or past_end:
            self._finished = True

    def _take(self, raw: np.ndarray) -> None:
        """Add a chunk to the pending events, kept sorted by time; events of windows already
        played (a file out of time order by more than a chunk) are dropped and counted."""
        if not raw.size:
            return
        ev = self._restamp(raw)
        late = ev["t"] < self._prev_us
        if late.any():
            self.late += int(late.sum())
            ev = ev[~late]
        t = ev["t"]
        if t.size > 1 and np.any(t[1:] < t[:-1]):
            ev = ev[np.argsort(t, kind="stable")]
        if self._pending.size and ev.size and ev["t"][0] < self._pending["t"][-1]:
            ev = np.concatenate([self._pending, ev])
            self._pending = ev[np.argsort(ev["t"], kind="stable")]
        else:
            self._pending = np.concatenate([self._pending, ev])

    def _restamp(self, raw: np.ndarray) -> np.ndarray:
        out = raw.copy()
        out["t"] = self._graph_time(raw["t"])
        return out

    def _publish_truth(self, t_us: int) -> None:
        if self._truth is None:
            return
        # file time of this packet's end, rounded up so no sample inside it is missed
        end_file_us = self._offset_us + int(np.ceil(t_us * self.speed))
        times, x, y = self._truth.take_through(end_file_us)
        if not times.size:
            return
        g = self._graph_time(times)
        self.truth.publish(
            PointingTruth(
                t_us=t_us,
                times_us=g,
                x_px=x,
                y_px=y,
                nominal_x_px=x,
                nominal_y_px=y,
                stage_x_um=np.zeros_like(x),
                stage_y_um=np.zeros_like(y),
            )
        )

    def stop(self) -> None:
        for f in (getattr(self, "_reader", None), getattr(self, "_truth", None)):
            if f is not None:
                f.close()
        if not hasattr(self, "n_events"):
            return  # start() failed: it said why
        span_s = self._prev_us / 1e6
        self.metric("events", self.n_events)
        self.metric("event_rate_hz", self.n_events / span_s if span_s > 0 else 0.0)
        self.metric(f"{self.name}_t_offset_us", self._offset_us)
        self.metric(f"{self.name}_late_events", self.late)
        if self.late:
            self.warn(f"{self.late} events came out of time order and were dropped")
