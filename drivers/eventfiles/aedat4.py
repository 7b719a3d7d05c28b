"""iniVation AEDAT 4.0 files: a streaming reader of their polarity events.

After the head (see :mod:`.aedat4_header`) come packets: an 8-byte header (i32 stream id,
i32 body size) and a body compressed as the IOHeader says (LZ4 or ZSTD frames, or none).
A body is a size-prefixed FlatBuffer; an event packet (``EVTS``) holds one vector of 16-byte
events (i64 t in us, i16 x, i16 y, u8 polarity, 3 padding bytes). Frames, IMU samples and
triggers are skipped without being decompressed. The packets end at the index table (or at
the end of the file when a recording was cut short). Only one packet is held at a time.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..event_records import EVENT_DTYPE
from ._common import TRIGGER_DTYPE
from .aedat4_codec import decompressor
from .aedat4_flatbuffer import FlatBufferError, root
from .aedat4_header import Aedat4Header, read_aedat4_header
from .errors import EventFileError

DEFAULT_CHUNK_EVENTS = 1 << 20
#: One event as it is laid out in an EVTS packet.
AEDAT4_EVENT_DTYPE = np.dtype(
    {"names": ["t", "x", "y", "on"], "formats": ["<i8", "<i2", "<i2", "u1"],
     "offsets": [0, 8, 10, 12], "itemsize": 16}
)  # fmt: skip


class Aedat4Reader:
    """Iterates over an AEDAT 4 file's events: EVENT_DTYPE arrays of at most ``chunk_events``.

    ``stream_id`` picks the event stream (default: the first ``EVTS`` stream); ``width`` and
    ``height`` come from its description, ``format`` is ``"AEDAT4"``; ``triggers`` stays
    empty (trigger packets are skipped). Times are the file's own (us since the Unix epoch).
    """

    format = "AEDAT4"

    def __init__(self, path, chunk_events: int = DEFAULT_CHUNK_EVENTS, stream_id=None) -> None:
        self.path = Path(path)
        if chunk_events < 1:
            raise ValueError("chunk_events must be at least 1")
        self.chunk_events = int(chunk_events)
        self.triggers = np.zeros(0, TRIGGER_DTYPE)
        try:
            self._f = open(self.path, "rb")  # noqa: SIM115 - closed by close()
        except OSError as exc:
            raise EventFileError(self.path, None, f"cannot open: {exc.strerror}") from exc
        try:
            size = os.fstat(self._f.fileno()).st_size
            self.header: Aedat4Header = read_aedat4_header(self._f, self.path, size)
            self._end = self.header.table_offset if self.header.table_offset >= 0 else size
            stream = self._event_stream(stream_id)
            self.stream_id, self.width, self.height = stream.stream_id, stream.width, stream.height
            self._decompress = decompressor(self.header.compression, self.path)
        except BaseException:
            self._f.close()
            raise
        self._packets = self._event_packets()
        self._pending: list[np.ndarray] = []
        self._n_pending = 0
        self._done = False

    def _event_stream(self, stream_id):
        streams = self.header.streams
        events = [s for s in streams.values() if s.type_id == "EVTS"]
        if stream_id is not None:
            if stream_id not in streams or streams[stream_id].type_id != "EVTS":
                known = ", ".join(f"{s.stream_id}:{s.type_id}" for s in streams.values())
                raise EventFileError(self.path, None, f"no event stream {stream_id} ({known})")
            stream = streams[stream_id]
        elif events:
            stream = min(events, key=lambda s: s.stream_id)
        else:
            kinds = sorted({s.type_id for s in streams.values()}) or ["none"]
            raise EventFileError(self.path, None, f"no event (EVTS) stream; streams: {kinds}")
        if stream.width <= 0 or stream.height <= 0:
            raise EventFileError(
                self.path, None, f"event stream {stream.stream_id} has no sizeX/sizeY geometry"
            )
        return stream

    def _event_packets(self) -> Iterator[np.ndarray]:
        f, end, offset = self._f, self._end, self.header.data_offset
        while offset < end:
            head = f.read(8)
            if len(head) < 8 or offset + 8 > end:
                raise EventFileError(self.path, offset, "file ends inside a packet header")
            sid, size = struct.unpack("<ii", head)
            if size <= 0 or offset + 8 + size > end:
                raise EventFileError(
                    self.path, offset,
                    f"packet of stream {sid} claims {size} bytes; {end - offset - 8} remain",
                )  # fmt: skip
            if sid != self.stream_id:
                f.seek(size, os.SEEK_CUR)
            else:
                yield self._decode(f.read(size), offset)
            offset += 8 + size

    def _decode(self, body: bytes, offset: int) -> np.ndarray:
        try:
            buf = self._decompress(body)
        except Exception as exc:  # each codec has its own error types
            raise EventFileError(
                self.path, offset, f"cannot decompress a {self.header.compression} packet: {exc}"
            ) from None
        try:
            start, n = root(buf, b"EVTS", size_prefixed=True).vector(0, 16)
        except FlatBufferError as exc:
            raise EventFileError(self.path, offset, f"bad event packet: {exc}") from None
        raw = np.frombuffer(buf, AEDAT4_EVENT_DTYPE, count=n, offset=4 + start)
        out = np.empty(n, EVENT_DTYPE)
        out["t"], out["x"], out["y"] = raw["t"], raw["x"], raw["y"]
        out["p"] = raw["on"] != 0
        bad = (raw["x"] < 0) | (raw["x"] >= self.width) | (raw["y"] < 0) | (raw["y"] >= self.height)
        if bad.any():
            i = int(np.argmax(bad))
            raise EventFileError(
                self.path, offset, f"event ({raw['x'][i]}, {raw['y'][i]}) lies outside the "
                f"{self.width}x{self.height} sensor the stream description gives",
            )  # fmt: skip
        return out

    def __iter__(self) -> Iterator[np.ndarray]:
        return self

    def __next__(self) -> np.ndarray:
        while not self._done and self._n_pending < self.chunk_events:
            try:
                packet = next(self._packets)
            except StopIteration:
                self.close()
                break
            except BaseException:
                self.close()
                raise
            if len(packet):
                self._pending.append(packet)
                self._n_pending += len(packet)
        if not self._n_pending:
            raise StopIteration
        merged = np.concatenate(self._pending) if len(self._pending) > 1 else self._pending[0]
        out, rest = merged[: self.chunk_events], merged[self.chunk_events :]
        self._pending, self._n_pending = ([rest] if len(rest) else []), len(rest)
        return out

    def close(self) -> None:
        self._done = True
        self._f.close()

    def __enter__(self) -> Aedat4Reader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_aedat4(path, chunk_events: int = DEFAULT_CHUNK_EVENTS) -> Aedat4Reader:
    """A reader of the first event stream of the AEDAT 4 file ``path``."""
    return Aedat4Reader(path, chunk_events)
