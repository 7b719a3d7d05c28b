"""Messages and hand-made payloads shared by the wire-format tests."""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np

from ultrafine.runtime.messages import Message, message
from ultrafine.runtime.wire import decode, encode


@message
class Kinds(Message):
    """One field per kind of value (all defaults encodable)."""

    TYPE_NAME = "wireunit/Kinds"
    VERSION = 4

    i: int = 0
    f: float = 0.0
    b: bool = False
    s: str = ""
    items: Any = None
    table: Any = None
    nothing: Any = None


@message
class Arrays(Message):
    """Up to three array fields and a plain field after them."""

    TYPE_NAME = "wireunit/Arrays"

    a: Any = None
    b: Any = None
    c: Any = None
    after: int = 0


def roundtrip(msg: Message) -> Message:
    return decode(bytes(encode(msg)))


def header_of(buf: bytes | bytearray) -> tuple[int, dict[str, Any]]:
    """(H, header) read the way docs/wire-format.md says, without the module under test."""
    magic, h = struct.unpack_from("<4sI", buf, 0)
    assert magic == b"UFW1"
    return h, json.loads(bytes(buf[8 : 8 + h]))


def payload(header: Any, tail: bytes = b"", length: int | None = None) -> bytes:
    """A hand-made message: prefix, a JSON header, then ``tail``."""
    text = json.dumps(header).encode()
    return struct.pack("<4sI", b"UFW1", len(text) if length is None else length) + text + tail


def vector_header(spec: Any) -> dict[str, Any]:
    return {
        "type": "ultrafine/Vector",
        "version": 1,
        "fields": {"t_us": 0},
        "arrays": {"values": spec},
    }


#: a structured star table with a sub-array field
STARS = np.dtype([("x", "<f4"), ("y", "<f4"), ("flux", "<f8"), ("id", "<u4"), ("rgb", "u1", (3,))])
