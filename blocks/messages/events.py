"""Event packets: the events of a time window as a structured numpy array."""

from __future__ import annotations

from typing import Any

import numpy as np

from ultrafine.blocks.sensor import SENSOR
from ultrafine.drivers.event_records import EVENT_DTYPE, empty_events
from ultrafine.runtime.messages import Message, array, message, scalar

# the record itself is the drivers' (drivers/event_records.py), re-exported for the blocks
__all__ = ["EVENT_DTYPE", "EventPacket", "TimeBase", "empty_events"]


@message
class EventPacket(Message):
    """The events with ``t_start_us <= t < t_end_us``, sorted by time.

    ``t_us`` is the time the packet became available (its window's end). An empty packet
    still says that nothing happened in its window: a quiet sensor is not a lost one.
    """

    t_start_us: int = scalar(0, "start of the window (inclusive), sensor time")
    t_end_us: int = scalar(0, "end of the window (exclusive), sensor time")
    width: int = scalar(SENSOR.width_px, "sensor width", unit="px")
    height: int = scalar(SENSOR.height_px, "sensor height", unit="px")
    events: Any = array(
        EVENT_DTYPE, "(n,)", "the events, by time: x column and y row (px), p polarity "
        "(1 ON, 0 OFF), t time (us)"
    )

    def __len__(self) -> int:
        return 0 if self.events is None else len(self.events)


@message
class TimeBase(Message):
    """How a played file's clock maps onto graph time: the file time of graph time ``g``
    (us) is ``offset_us + speed * g``. A camera's clock runs from power-on, so a replayed
    file's times are re-stamped to start near graph time 0; results written for the user
    go back to the file's own times with this."""

    offset_us: int = scalar(0, "the file time at graph time 0")
    speed: float = scalar(1.0, "file seconds per graph second")

    def file_time_us(self, graph_us):
        """The file time (us, int64) of graph time(s) ``graph_us``."""
        return self.offset_us + np.round(np.asarray(graph_us, dtype=float) * self.speed).astype(
            np.int64
        )
