"""Write Prophesee RAW EVT 3.0 files that OpenEB (and ``open_events``) read back exactly."""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np

from ._write_checks import check_events, check_geometry
from .evt3_encode import TIME_HIGH, EncoderState, encode

#: EVT3 addresses are 11 bits.
MAX_EVT3_PX = 2048


def evt3_header(width: int, height: int) -> bytes:
    """A Prophesee-style ``%`` header for an EVT 3.0 file of the given geometry."""
    date = _dt.datetime.now().strftime("%Y-%m-%d %H:%M:%S")
    lines = [
        f"date {date}",
        "evt 3.0",
        f"format EVT3;height={height};width={width}",
        f"geometry {width}x{height}",
        "integrator_name ultrafine",
        "end",
    ]
    return "".join(f"% {line}\n" for line in lines).encode("ascii")


class Evt3Writer:
    """Stream time-sorted EVENT_DTYPE arrays into an EVT 3.0 RAW file.

    ``write`` may be called any number of times; the time base (TIME_HIGH and its 2**24 us
    loops), row and time carry over, so the file decodes to the concatenation of all batches.
    Events of one batch are written in their order (times must not decrease, also across
    batches). A context manager; ``close`` flushes and closes the file.
    """

    format = "EVT3"

    def __init__(self, path, width: int, height: int) -> None:
        self.path = Path(path)
        self.width, self.height = check_geometry(width, height, MAX_EVT3_PX)
        self._state = EncoderState()
        self._last_t: int | None = None
        self.events_written = 0
        self._f = open(self.path, "wb")  # noqa: SIM115 - closed by close()
        self._f.write(evt3_header(self.width, self.height))
        # A first TIME_HIGH of 0: loops are then counted from t = 0, so times past 2**24 us
        # decode to themselves.
        self._f.write(np.array([TIME_HIGH], dtype="<u2").tobytes())

    def write(self, events) -> None:
        """Append a batch of events (sorted by time, in the geometry, t >= 0)."""
        if self._f.closed:
            raise ValueError(f"{self.path}: writer is closed")
        ev = check_events(events, self.width, self.height, self._last_t)
        if not len(ev):
            return
        self._f.write(encode(ev, self._state).tobytes())
        self._last_t = int(ev["t"][-1])
        self.events_written += len(ev)

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> Evt3Writer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
