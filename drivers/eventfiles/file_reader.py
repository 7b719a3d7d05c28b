"""The interface every event file reader has, and a base class for the file-backed ones."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ._common import TRIGGER_DTYPE
from .errors import EventFileError


class EventFileReader:
    """An iterator over a file's events: one EVENT_DTYPE array per chunk read.

    ``format`` names the format; ``width`` and ``height`` are the geometry the file states
    (None where it states none); ``triggers`` holds the external trigger edges of the chunk
    last yielded. Chunks may be empty arrays. A context manager; ``close`` releases the file.
    Subclasses implement ``_read_chunk`` (None at the end) and may override ``_finish``.
    """

    format: str | None = None
    width: int | None = None
    height: int | None = None

    def __init__(self, path) -> None:
        self.path = Path(path)
        self._done = False
        try:
            self._f = open(self.path, "rb")  # noqa: SIM115 - closed when iteration ends
        except OSError as exc:
            raise EventFileError(self.path, None, f"cannot open: {exc.strerror}") from exc

    @property
    def triggers(self) -> np.ndarray:
        return np.zeros(0, dtype=TRIGGER_DTYPE)

    def _read_chunk(self) -> np.ndarray | None:
        raise NotImplementedError

    def _finish(self) -> None:
        """Called once at the end of the data (may raise for a truncated file)."""

    def __iter__(self) -> Iterator[np.ndarray]:
        return self

    def __next__(self) -> np.ndarray:
        if self._done:
            raise StopIteration
        try:
            chunk = self._read_chunk()
            if chunk is None:
                self.close()
                self._finish()
                raise StopIteration
            return chunk
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        self._done = True
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
