"""Event file readers: streaming, bounded-memory decoders for Prophesee RAW (EVT 3.0, EVT 2.0)."""

from __future__ import annotations

from .errors import EventFileError
from .raw_header import RawHeader, read_raw_header
from .reader import EventFileReader, open_events

__all__ = ["EventFileError", "EventFileReader", "RawHeader", "open_events", "read_raw_header"]
