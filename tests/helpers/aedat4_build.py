"""Builds small AEDAT 4.0 files for the reader's tests (any compression, extra streams,
damaged packets), laid out byte for byte as iniVation's recorder lays them out."""

from __future__ import annotations

import struct

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles.aedat4 import AEDAT4_EVENT_DTYPE
from ultrafine.drivers.eventfiles.aedat4_header import MAGIC

CODES = {"none": 0, "LZ4": 1, "ZSTD": 3}
NAMES = {"EVTS": "events", "FRME": "frames", "IMUS": "imu", "TRIG": "triggers"}


def stream_xml(streams: dict[int, tuple[str, int, int]]) -> str:
    """The stream description: {id: (type identifier, width, height)}."""
    nodes = []
    for sid, (type_id, w, h) in streams.items():
        path = f"/mainloop/Recorder/outInfo/{sid}/"
        size = (
            f'<attr key="sizeX" type="int">{w}</attr><attr key="sizeY" type="int">{h}</attr>'
            if w
            else ""
        )
        nodes.append(
            f'<node name="{sid}" path="{path}">'
            '<attr key="compression" type="string">LZ4</attr>'
            '<attr key="originalModuleName" type="string">capture</attr>'
            f'<attr key="originalOutputName" type="string">{NAMES[type_id]}</attr>'
            '<attr key="typeDescription" type="string">test stream</attr>'
            f'<attr key="typeIdentifier" type="string">{type_id}</attr>'
            f'<node name="info" path="{path}info/">{size}'
            '<attr key="source" type="string">ultrafine_test</attr>'
            '<attr key="tsOffset" type="long">0</attr></node></node>'
        )
    body = "".join(nodes)
    return (
        '<dv version="2.0"><node name="outInfo" path="/mainloop/Recorder/outInfo/">'
        f"{body}</node></dv>"
    )


def ioheader(compression: str, xml: str, table_pos: int = -1) -> bytes:
    """The IOHE table, size-prefixed (int64 8-aligned counting the prefix)."""
    text = xml.encode()
    buf = struct.pack("<I4s6x", 24, b"IOHE")
    buf += struct.pack("<5H", 10, 20, 4, 12, 8)  # vtable at 14: compression, table, xml
    buf += struct.pack("<iiIq", 10, CODES[compression], 12, table_pos)  # table at 24
    buf += struct.pack("<I", len(text)) + text + b"\0"
    buf += b"\0" * (-len(buf) % 4)
    return struct.pack("<I", len(buf)) + buf


def event_body(events: np.ndarray) -> bytes:
    """An EVTS packet (size-prefixed) of EVENT_DTYPE ``events``; elements 8-aligned."""
    raw = np.zeros(len(events), AEDAT4_EVENT_DTYPE)
    raw["t"], raw["x"], raw["y"], raw["on"] = events["t"], events["x"], events["y"], events["p"]
    buf = struct.pack("<I4s2x", 16, b"EVTS") + struct.pack("<3H", 6, 8, 4)
    buf += struct.pack("<iII", 6, 4, len(events)) + raw.tobytes()
    return struct.pack("<I", len(buf)) + buf


def compress(body: bytes, compression: str) -> bytes:
    if compression == "LZ4":
        import lz4.frame

        return lz4.frame.compress(body)
    if compression == "ZSTD":
        import zstandard

        return zstandard.ZstdCompressor().compress(body)
    return body


def packet(stream_id: int, payload: bytes) -> bytes:
    return struct.pack("<ii", stream_id, len(payload)) + payload


def build(
    events: np.ndarray,
    *,
    width: int = 320,
    height: int = 240,
    compression: str = "LZ4",
    per_packet: int = 1000,
    other_streams: bool = False,
) -> bytes:
    """A whole file: the events in packets of ``per_packet``, with a frame stream (id 1,
    arbitrary bytes) between them when ``other_streams``."""
    streams = {0: ("EVTS", width, height)}
    if other_streams:
        streams[1] = ("FRME", width, height)
    out = bytearray(MAGIC + ioheader(compression, stream_xml(streams)))
    for i in range(0, max(len(events), 1), per_packet):
        part = events[i : i + per_packet]
        if len(part):
            out += packet(0, compress(event_body(part), compression))
        if other_streams:
            out += packet(1, bytes(range(256)) * 3)
    return bytes(out)


def random_events(n: int, width: int = 320, height: int = 240, seed: int = 0) -> np.ndarray:
    """``n`` time-sorted EVENT_DTYPE events on a ``width`` x ``height`` sensor."""
    rng = np.random.default_rng(seed)
    ev = np.zeros(n, EVENT_DTYPE)
    ev["x"], ev["y"] = rng.integers(0, width, n), rng.integers(0, height, n)
    ev["p"] = rng.integers(0, 2, n)
    ev["t"] = 1_700_000_000_000_000 + np.sort(rng.integers(0, 20_000_000, n))
    return ev
