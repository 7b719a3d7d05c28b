"""Reading MCAP recordings, complete or cut short (a killed recorder leaves no footer).

:func:`scan` walks the top-level records (opcode, length) to find the end of the last
complete one without decoding anything; :func:`read_messages` reads those records one by
one with the ``mcap`` package's stream reader (chunk CRCs checked), so a file without
summary or footer is read up to its last complete chunk.
"""

from __future__ import annotations

import dataclasses
import io
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Schema
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader

MAGIC = b"\x89MCAP0\r\n"
_RECORD = struct.Struct("<BQ")
_FOOTER_OPCODE = 0x02


class RecordingError(ValueError):
    """A file that is not a readable MCAP recording; says which file and at which byte."""


@dataclasses.dataclass
class Scan:
    """Where the readable part of a recording ends."""

    size: int  # bytes in the file
    end: int  # end of the last complete record
    complete: bool  # the footer and closing magic are there (a clean close)


@dataclasses.dataclass
class Recorded:
    """One recorded message: its topic, type, graph time of publication, UFW1 payload."""

    topic: str
    type_name: str
    version: int
    log_time_us: int
    data: bytes
    encoding: str


def _open(path: Path) -> Any:
    try:
        f = open(path, "rb")  # noqa: SIM115 - the callers close it
    except OSError as exc:
        raise RecordingError(f"{path}: cannot read: {exc.strerror}") from None
    magic = f.read(len(MAGIC))
    if magic != MAGIC:
        f.close()
        raise RecordingError(
            f"{path}: byte 0: not an MCAP file (expected magic {MAGIC!r}, found {magic!r})"
        )
    return f


def _spans(f: Any, size: int) -> Iterator[tuple[int, int, int]]:
    """(offset, opcode, end) of each complete top-level record, up to the footer."""
    pos = len(MAGIC)
    while pos + _RECORD.size <= size:
        f.seek(pos)
        opcode, length = _RECORD.unpack(f.read(_RECORD.size))
        end = pos + _RECORD.size + length
        if end > size:
            return  # the record being written when the recorder died
        yield pos, opcode, end
        if opcode == _FOOTER_OPCODE:
            return
        pos = end


def scan(path: str | Path) -> Scan:
    """Find the complete records of ``path`` (RecordingError if it is not MCAP at all)."""
    path = Path(path)
    with _open(path) as f:
        size = f.seek(0, io.SEEK_END)
        end, complete = len(MAGIC), False
        for _, opcode, end in _spans(f, size):
            if opcode == _FOOTER_OPCODE:
                f.seek(end)
                complete = f.read(len(MAGIC)) == MAGIC
        return Scan(size, end, complete)


def _records(path: Path) -> Iterator[Any]:
    """The records of the complete part of ``path``, chunks opened and their CRCs checked:
    each top-level record is read whole, then parsed by the ``mcap`` stream reader."""
    with _open(path) as f:
        size = f.seek(0, io.SEEK_END)
        for offset, _, end in list(_spans(f, size)):
            f.seek(offset)
            one = StreamReader(
                io.BytesIO(f.read(end - offset)), skip_magic=True, validate_crcs=True
            )
            records = one.records
            while True:
                try:
                    record = next(records)
                except (StopIteration, EndOfFile):
                    break
                except (McapError, ValueError, struct.error, KeyError) as exc:
                    raise RecordingError(
                        f"{path}: byte {offset}: damaged record ({type(exc).__name__}: {exc})"
                    ) from None
                yield record


def read_messages(path: str | Path, topics: set[str] | None = None) -> Iterator[Recorded]:
    """Every message of ``path`` (or of ``topics``), in file order: complete files and files
    whose recorder was killed alike (up to the last complete chunk)."""
    path = Path(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in _records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, McapMessage):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise RecordingError(
                    f"{path}: message on channel {record.channel_id} before its channel record"
                )
            if topics is not None and channel.topic not in topics:
                continue
            schema = schemas.get(channel.schema_id)
            yield Recorded(
                channel.topic,
                schema.name if schema else "",
                _version(channel),
                record.log_time // 1000,
                bytes(record.data),
                channel.message_encoding,
            )


def topic_type(path: str | Path, topic: str) -> tuple[str, int] | None:
    """(message type name, version) of the first channel of ``topic``; None if it has none."""
    schemas: dict[int, Schema] = {}
    for record in _records(Path(path)):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel) and record.topic == topic:
            schema = schemas.get(record.schema_id)
            return (schema.name if schema else "", _version(record))
    return None


def _version(channel: Channel) -> int:
    try:
        return int(channel.metadata.get("version", 0))
    except ValueError:
        return 0
