"""A live event camera as a source of event packets (Prophesee or iniVation, by param).

The driver (``ultrafine.drivers``) talks to the vendor SDK; this block only turns its
batches into packets. Event times are the sensor's, shifted once (at the first batch) so
that they run on graph time: the packet of the tick at ``t`` covers ``[previous end,
t - latency_ms)``, and events that reach the block after their window went out are
dropped and counted (``<name>_late_events``). With ``recording`` set, the driver opens a
recorded file through the SDK's own reader instead of a camera, played in graph time (a
stand-in for the camera without hardware); the graph stops at its end.
"""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE, EventPacket
from ultrafine.runtime.block import Block, Output, every
from ultrafine.runtime.params import Param, ParamError

DRIVERS = ("inivation", "prophesee")


def open_driver(driver: str, serial: str, recording, settings_path):
    """The driver object for ``driver`` (the SDK is imported here, not before)."""
    from ultrafine.drivers.camera_settings import CameraSettings, load_camera_settings

    settings = load_camera_settings(settings_path) if settings_path else CameraSettings()
    if settings.driver not in (None, driver):
        raise ParamError(f"settings file {settings_path} is for driver {settings.driver!r}")
    if driver == "prophesee":
        from ultrafine.drivers.prophesee_camera import PropheseeCamera

        return PropheseeCamera(serial, recording, settings)
    from ultrafine.drivers.inivation_camera import InivationCamera

    return InivationCamera(serial, recording, settings)


class CameraSource(Block):
    """An event camera's CD events as EventPackets, one per tick (real time)."""

    events = Output(EventPacket, doc="the events of each window, sorted by time")
    driver = Param(
        "inivation", doc="inivation (dv-processing) or prophesee (OpenEB)", choices=DRIVERS
    )
    serial = Param("", doc="camera serial number ('' = the first camera found)")
    settings = Param("", doc="YAML camera settings file (biases, thresholds; '' = defaults)")
    recording = Param("", doc="a recorded file to read through the SDK instead of a camera")
    packet_hz = Param(100.0, doc="event packets per second", unit="Hz", gt=0, max=10_000)
    latency_ms = Param(
        5.0, doc="how long events may take to arrive from the sensor", unit="ms", min=0, max=1000
    )

    @classmethod
    def check_params(cls, v: dict) -> None:
        if v["recording"] and v["serial"]:
            raise ParamError("give serial or recording, not both")

    def start(self) -> None:
        self.camera = open_driver(self.driver, self.serial, self.recording or None, self.settings)
        self.width, self.height = self.camera.width, self.camera.height
        self._pending: list[np.ndarray] = []
        self._pending_last = None  # the latest (shifted) time held back
        self._offset_us: int | None = None
        self._end_us = 0  # the end of the last window sent
        self._ended = False
        self.n_events = self.n_late = 0

    def _pull(self, end_us: int) -> None:
        """Read batches until one reaches past ``end_us`` or the driver has none now."""
        while self._pending_last is None or self._pending_last < end_us:
            batch = self.camera.read()
            if batch is None:
                self._ended = not self.camera.running
                return
            if not len(batch):
                continue
            if self._offset_us is None:  # the first event lands in the current window
                self._offset_us = end_us - 1 - int(batch["t"][0])
            batch["t"] += self._offset_us
            self._pending.append(batch)
            self._pending_last = int(batch["t"][-1])

    @every("packet_hz")
    def tick(self, t_us: int) -> None:
        end = t_us - int(round(self.latency_ms * 1000))
        if end <= self._end_us:
            return
        self._pull(end)
        held = np.concatenate(self._pending) if self._pending else np.zeros(0, EVENT_DTYPE)
        late = held["t"] < self._end_us
        due = held["t"] < end
        out = held[due & ~late]
        rest = held[~due]
        self.n_late += int(late.sum())
        self._pending = [rest] if len(rest) else []
        self._pending_last = int(rest["t"][-1]) if len(rest) else None
        self.n_events += len(out)
        self.events.publish(
            EventPacket(
                t_us=t_us, t_start_us=self._end_us, t_end_us=end,
                width=self.width, height=self.height, events=out,
            )
        )  # fmt: skip
        self._end_us = end
        if self._ended and not self._pending:
            if self.camera.live:
                self.warn(f"the {self.camera.describe} stopped sending events")
            self.stop_graph()

    def stop(self) -> None:
        self.camera.close()
        self.metric(f"{self.name}_events", self.n_events)
        self.metric(f"{self.name}_late_events", self.n_late)
