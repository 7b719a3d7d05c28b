"""Prophesee DAT files: ``%`` header lines, an event type byte and an event size byte, then
8-byte TD events (little-endian u32 time in us, u32 with x in bits 13..0, y in 27..14 and the
polarity in bit 28)."""

from __future__ import annotations

import numpy as np

from ..event_records import EVENT_DTYPE
from ._common import WordSplitter, check_geometry
from .errors import EventFileError
from .file_reader import EventFileReader
from .raw_header import read_raw_header

#: Event type bytes of 2D change-detection events (TD and CD).
TD_TYPES = (0x00, 0x0C)
_TD_WORD = np.dtype([("t", "<u4"), ("d", "<u4")])
DEFAULT_CHUNK_BYTES = 1 << 20


class DatReader(EventFileReader):
    """A DAT file's TD events, chunk by chunk (``header`` holds the ``%`` lines' fields)."""

    format = "DAT"

    def __init__(self, path, chunk_bytes: int = DEFAULT_CHUNK_BYTES) -> None:
        if chunk_bytes < 1:
            raise ValueError("chunk_bytes must be at least 1")
        super().__init__(path)
        self.chunk_bytes = int(chunk_bytes)
        try:
            self.header = read_raw_header(self._f, self.path)
            self.width, self.height = self.header.width, self.header.height
            kind = self._f.read(2)
            if len(kind) < 2:
                raise EventFileError(
                    self.path, self.header.size, "file ends before the event type and size bytes"
                )
            ev_type, ev_size = kind[0], kind[1]
            if ev_type not in TD_TYPES or ev_size != 8:
                raise EventFileError(
                    self.path,
                    self.header.size,
                    f"unsupported DAT events: type 0x{ev_type:02X}, size {ev_size} "
                    "(TD events, type 0x00 or 0x0C of 8 bytes, are read)",
                )
        except BaseException:
            self._f.close()
            raise
        self._words = WordSplitter(self.path, self.header.size + 2, _TD_WORD, "DAT event")
        self._last_t = 0

    def _read_chunk(self) -> np.ndarray | None:
        chunk = self._f.read(self.chunk_bytes)
        if not chunk:
            return None
        w, start = self._words.split(chunk)
        d = w["d"]
        out = np.empty(len(w), dtype=EVENT_DTYPE)
        x, y = d & 0x3FFF, (d >> 14) & 0x3FFF
        check_geometry(self.path, x, y, self.width, self.height, lambda i: start + 8 * i)
        out["x"], out["y"] = x, y
        out["p"] = (d >> 28) & 1
        out["t"] = w["t"]
        return out

    def _finish(self) -> None:
        self._words.finish()
