"""Open an event file and iterate over its events chunk by chunk, in bounded memory."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .errors import EventFileError
from .evt2 import Evt2Decoder
from .evt3 import Evt3Decoder
from .raw_header import RawHeader, read_raw_header

DEFAULT_CHUNK_BYTES = 1 << 20
DECODERS = {"EVT3": Evt3Decoder, "EVT2": Evt2Decoder}


class EventFileReader:
    """An iterator over a RAW file's CD events: one EVENT_DTYPE array per chunk read.

    ``format``, ``width`` and ``height`` come from the header; ``triggers`` holds the external
    trigger edges of the chunk last yielded. Chunks may give empty arrays.
    """

    def __init__(self, path, chunk_bytes: int = DEFAULT_CHUNK_BYTES) -> None:
        self.path = Path(path)
        if chunk_bytes < 1:
            raise ValueError("chunk_bytes must be at least 1")
        self.chunk_bytes = int(chunk_bytes)
        try:
            self._f = open(self.path, "rb")  # noqa: SIM115 - closed when iteration ends
        except OSError as exc:
            raise EventFileError(self.path, None, f"cannot open: {exc.strerror}") from exc
        try:
            self.header: RawHeader = self._read_header()
            self.format = self.header.format
            self.width, self.height = self.header.width, self.header.height
            self._decoder = DECODERS[self.format](
                self.path, self.header.size, self.width, self.height
            )
        except BaseException:
            self._f.close()
            raise
        self._done = False

    def _read_header(self) -> RawHeader:
        suffix = self.path.suffix.lower()
        if suffix in (".dat", ".aedat4", ".aedat", ".hdf5", ".h5"):
            raise EventFileError(self.path, None, f"unsupported event file format '{suffix}'")
        first = self._f.read(1)
        self._f.seek(0)
        if first != b"%":
            raise EventFileError(
                self.path, 0, "unknown format: no Prophesee RAW '%' header at the start"
            )
        head = read_raw_header(self._f, self.path)
        if head.format not in DECODERS:
            what = f"'{head.format}'" if head.format else "none given in the header"
            raise EventFileError(
                self.path, None, f"unsupported RAW event format {what} (EVT3 and EVT2 are)"
            )
        return head

    @property
    def triggers(self) -> np.ndarray:
        return self._decoder.triggers

    def __iter__(self) -> Iterator[np.ndarray]:
        return self

    def __next__(self) -> np.ndarray:
        if self._done:
            raise StopIteration
        chunk = self._f.read(self.chunk_bytes)
        if not chunk:
            self.close()
            self._decoder.finish()
            raise StopIteration
        try:
            return self._decoder.decode(chunk)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        self._done = True
        self._f.close()

    def __enter__(self) -> EventFileReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_events(path, chunk_bytes: int = DEFAULT_CHUNK_BYTES) -> EventFileReader:
    """An iterator of event arrays (EVENT_DTYPE) from ``path``, chosen by its header."""
    return EventFileReader(path, chunk_bytes)


def read_all(path, chunk_bytes: int = DEFAULT_CHUNK_BYTES) -> np.ndarray:
    """All of a file's events in one array (for small files and tests)."""
    from ..messages.events import EVENT_DTYPE

    parts = list(open_events(path, chunk_bytes))
    return np.concatenate(parts) if parts else np.zeros(0, dtype=EVENT_DTYPE)
