"""Writing a graph's event packets to a file, and its ground truth to a truth CSV."""

from __future__ import annotations

from pathlib import Path

from ultrafine.blocks.messages.events import EventPacket
from ultrafine.blocks.messages.pointing import PointingTruth
from ultrafine.blocks.sensor import SENSOR
from ultrafine.drivers.eventfiles.truth_csv import COLUMNS, format_truth_rows
from ultrafine.drivers.eventfiles.writers import WRITERS, open_writer
from ultrafine.runtime.block import Block, Input, on
from ultrafine.runtime.params import Param, ParamError


class EventFileWriter(Block):
    """Streams ``EventPacket``s into an event file (``.raw``: EVT 3.0, ``.npz``), geometry
    from the first packet; with ``truth_csv``, the ``PointingTruth`` samples as
    ``t_us,x_px,y_px`` (what ``EventFileSource`` plays back). Relative paths are in the run
    folder. Metrics ``<name>_events``, ``<name>_truth_rows``.
    """

    events = Input(EventPacket, doc="packets to write, in time order")
    truth = Input(PointingTruth, doc="ground truth to write (only with truth_csv)", required=False)
    path = Param("events.raw", doc="event file (.raw EVT 3.0, .npz); relative: in the run folder")
    truth_csv = Param(None, type=str, doc="truth CSV path; empty or null: none")
    truth_kind = Param(
        "total",
        doc="write the translation with jitter (total) or without (nominal)",
        choices=("total", "nominal"),
    )
    t_offset_us = Param(
        0,
        doc="added to every event and truth time (a clock that started before the recording)",
        unit="us",
        min=0,
    )
    width_px = Param(SENSOR.width_px, doc="geometry of a file no packet reached", unit="px", min=1)
    height_px = Param(SENSOR.height_px, doc="the same, its height", unit="px", min=1)

    @classmethod
    def check_params(cls, v: dict) -> None:
        suffix = Path(v["path"]).suffix.lower()
        if suffix not in WRITERS:
            known = ", ".join(sorted(WRITERS))
            raise ParamError(f"cannot write '{suffix or v['path']}' event files ({known} can)")

    def _where(self, path: str) -> Path:
        p = Path(path)
        return p if p.is_absolute() else self.run_dir / p

    def start(self) -> None:
        self._writer = None
        self._truth_f = None
        self.n_events = self.n_truth = 0
        self._last_t_us = None
        if self.truth_csv and self.truth_csv.strip():
            self._truth_f = open(self._where(self.truth_csv), "w", encoding="utf-8", newline="\n")  # noqa: SIM115
            self._truth_f.write(",".join(COLUMNS) + "\n")

    def _open(self, width: int, height: int) -> None:
        self._writer = open_writer(self._where(self.path), width, height)

    @on(events)
    def write(self, pkt: EventPacket) -> None:
        if self._writer is None:
            self._open(pkt.width, pkt.height)
        if pkt.events is not None and len(pkt.events):
            ev = pkt.events
            if self.t_offset_us:
                ev = ev.copy()
                ev["t"] += self.t_offset_us
            self._writer.write(ev)
            self.n_events += len(pkt.events)

    @on(truth)
    def write_truth(self, msg: PointingTruth) -> None:
        if self._truth_f is None or msg.times_us is None:
            return
        x, y = (
            (msg.x_px, msg.y_px)
            if self.truth_kind == "total"
            else (
                msg.nominal_x_px,
                msg.nominal_y_px,
            )
        )
        t = msg.times_us + self.t_offset_us
        if self._last_t_us is not None:  # samples already written (overlapping messages)
            keep = t > self._last_t_us
            t, x, y = t[keep], x[keep], y[keep]
        if len(t):
            self._truth_f.write(format_truth_rows(t, x, y))
            self._last_t_us = int(t[-1])
            self.n_truth += len(t)

    def stop(self) -> None:
        if getattr(self, "_truth_f", None) is not None:
            self._truth_f.close()
        if not hasattr(self, "_writer"):
            return
        if self._writer is None:  # no packet came: still a valid (empty) file
            self._open(self.width_px, self.height_px)
        self._writer.close()
        self.metric(f"{self.name}_events", self.n_events)
        self.metric(f"{self.name}_truth_rows", self.n_truth)
