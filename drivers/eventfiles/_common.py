"""Shared pieces of the vectorised decoders."""

from __future__ import annotations

import numpy as np

from .errors import EventFileError

#: An external trigger edge: value (1 = rising), channel id, time in us.
TRIGGER_DTYPE = np.dtype([("p", "u1"), ("id", "u1"), ("t", "<i8")])


def ffill_at(mask: np.ndarray, values: np.ndarray, init, at: np.ndarray | None) -> np.ndarray:
    """At each index in ``at`` (None: at every index): the latest of ``values`` (one per True
    in ``mask``) at or before it, or ``init`` where there is none yet."""
    ext = np.empty(len(values) + 1, dtype=np.result_type(values.dtype, np.asarray(init).dtype))
    ext[0] = init
    ext[1:] = values
    ordinal = np.cumsum(mask, dtype=np.int32 if len(mask) < 2**31 - 1 else np.int64)
    return ext.take(ordinal if at is None else ordinal.take(at))


def check_geometry(path, x, y, width, height, offset_of) -> None:
    """Raises if an event lies outside the header's ``width`` x ``height`` (when given).

    ``offset_of(i)`` is the file offset of the word that made event ``i``.
    """
    if width is None or height is None or not len(x):
        return
    if int(x.max()) < width and int(y.max()) < height:
        return
    i = int(np.argmax((x >= width) | (y >= height)))
    raise geometry_error(path, int(offset_of(i)), int(x[i]), int(y[i]), width, height)


def geometry_error(path, offset: int, x: int, y: int, width: int, height: int) -> EventFileError:
    """The error for an event at (``x``, ``y``) outside ``width`` x ``height``."""
    return EventFileError(
        path, offset, f"event at x={x}, y={y} outside the header's geometry {width}x{height}"
    )


def unknown_word_error(path, offset: int, what: str, typ: int) -> EventFileError:
    """The error for a word of an unknown type ``typ`` in ``what`` (a format name) data."""
    return EventFileError(path, offset, f"not {what} data: unknown word type 0x{typ:X}")


def last_or(values: np.ndarray, init):
    return values[-1] if len(values) else init


class WordSplitter:
    """Cuts a byte stream into whole little-endian words, keeping a partial word for the
    next chunk and the file offset of the next word (for errors)."""

    def __init__(self, path, data_offset: int, dtype: str, what: str) -> None:
        self.path, self.offset, self.dtype, self.what = path, data_offset, np.dtype(dtype), what
        self._rest = b""

    def split(self, chunk: bytes) -> tuple[np.ndarray, int]:
        """(the whole words of the pending bytes plus ``chunk``, the offset of the first)."""
        data = self._rest + bytes(chunk) if self._rest else chunk
        size = self.dtype.itemsize
        n = len(data) // size
        self._rest = bytes(data[size * n :])
        start = self.offset
        self.offset += size * n
        return np.frombuffer(data, dtype=self.dtype, count=n), start

    def finish(self) -> None:
        """The end of the data: raises if it ends inside a word."""
        if self._rest:
            size = self.dtype.itemsize
            raise EventFileError(
                self.path,
                self.offset,
                f"file ends inside a {8 * size}-bit {self.what} word "
                f"({len(self._rest)} of {size} bytes)",
            )
