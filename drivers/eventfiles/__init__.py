"""Event files as a plain library, usable without the framework: ``open_events(path)`` reads
any of the formats in ``reader.FORMATS`` (Prophesee RAW EVT 3.0 / 2.1 / 2.0 and DAT, AEDAT 4,
HDF5, NPY / NPZ, CSV) as streaming, bounded-memory chunks of ``EVENT_DTYPE`` records;
``writers.open_writer`` writes EVT 3.0 or NPZ; ``truth_csv`` reads and writes the truth
that goes with a recording.

    from ultrafine.drivers.eventfiles import open_events
    for chunk in open_events("recording.raw"):
        ...  # a numpy array with fields x, y, p, t
"""

from __future__ import annotations

from .errors import EventFileError
from .raw_header import RawHeader, read_raw_header
from .reader import EventFileReader, open_events

__all__ = ["EventFileError", "EventFileReader", "RawHeader", "open_events", "read_raw_header"]
