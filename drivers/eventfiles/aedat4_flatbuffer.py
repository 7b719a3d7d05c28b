"""A bounds-checked reader for the few FlatBuffers tables that AEDAT 4 files hold.

FlatBuffers (a table is an offset to a vtable of field offsets) are simple enough that four
small schemas do not justify generated code; every read here checks its bounds so that a
corrupt buffer raises :class:`FlatBufferError` instead of reading garbage.
"""

from __future__ import annotations

import struct


class FlatBufferError(ValueError):
    """A buffer that is not the table it should be; ``at`` is the offset in the buffer."""

    def __init__(self, at: int, message: str) -> None:
        self.at = at
        super().__init__(message)


def _unpack(buf, fmt: str, at: int) -> int:
    size = struct.calcsize(fmt)
    if at < 0 or at + size > len(buf):
        raise FlatBufferError(at, f"offset {at} (+{size}) outside a {len(buf)}-byte buffer")
    return struct.unpack_from(fmt, buf, at)[0]


class Table:
    """One table of ``buf`` at offset ``pos``: fields by their index in the schema."""

    def __init__(self, buf, pos: int) -> None:
        self.buf, self.pos = buf, pos
        vtable = pos - _unpack(buf, "<i", pos)
        self._vt = vtable
        self._vt_size = _unpack(buf, "<H", vtable)
        if self._vt_size < 4 or self._vt_size % 2:
            raise FlatBufferError(vtable, f"bad vtable size {self._vt_size}")

    def _field(self, index: int) -> int | None:
        """The field's absolute offset, or None when the field is absent (its default)."""
        slot = 4 + 2 * index
        if slot + 2 > self._vt_size:
            return None
        rel = _unpack(self.buf, "<H", self._vt + slot)
        return self.pos + rel if rel else None

    def scalar(self, index: int, fmt: str, default):
        at = self._field(index)
        return default if at is None else _unpack(self.buf, fmt, at)

    def _target(self, index: int) -> int | None:
        at = self._field(index)
        return None if at is None else at + _unpack(self.buf, "<I", at)

    def string(self, index: int) -> str:
        at = self._target(index)
        if at is None:
            return ""
        n = _unpack(self.buf, "<I", at)
        if at + 4 + n > len(self.buf):
            raise FlatBufferError(at, f"string of {n} bytes runs past the buffer")
        return bytes(self.buf[at + 4 : at + 4 + n]).decode("utf-8", errors="replace")

    def vector(self, index: int, item_size: int) -> tuple[int, int]:
        """(offset of the first element, element count) of a vector of inline structs."""
        at = self._target(index)
        if at is None:
            return 0, 0
        n = _unpack(self.buf, "<I", at)
        if at + 4 + n * item_size > len(self.buf):
            raise FlatBufferError(at, f"vector of {n} x {item_size} bytes runs past the buffer")
        return at + 4, n


def root(buf, identifier: bytes | None = None, size_prefixed: bool = False) -> Table:
    """The root table of ``buf``; checks the 4-byte file identifier when one is given."""
    base = 4 if size_prefixed else 0
    if size_prefixed:
        size = _unpack(buf, "<I", 0)
        if size + 4 > len(buf):
            raise FlatBufferError(
                0, f"size prefix says {size} bytes, the buffer has {len(buf) - 4}"
            )
        buf = memoryview(buf)[4 : 4 + size]
    if identifier is not None:
        found = bytes(buf[4:8])
        if found != identifier:
            raise FlatBufferError(base + 4, f"identifier {found!r}, expected {identifier!r}")
    return Table(buf, _unpack(buf, "<I", 0))
