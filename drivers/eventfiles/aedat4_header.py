"""The head of an AEDAT 4 file: version line, IOHeader table, XML description of the streams.

Layout (iniVation's AEDAT 4.0): ``#!AER-DAT4.0\\r\\n``, a little-endian u32 size, then that
many bytes of an ``IOHE`` FlatBuffer: field 0 the compression of every packet (0 none,
1 LZ4, 2 LZ4 high, 3 ZSTD, 4 ZSTD high), field 1 the file offset of the packet index
table (-1 when the recording was interrupted), field 2 the XML text that describes the
streams: under ``outInfo`` one node per stream id, with its ``typeIdentifier`` (``EVTS``
events, ``FRME`` frames, ``IMUS``, ``TRIG``...) and, under ``info``, ``sizeX``/``sizeY``.
"""

from __future__ import annotations

import dataclasses
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

from .aedat4_flatbuffer import FlatBufferError, root
from .errors import EventFileError

MAGIC = b"#!AER-DAT4.0\r\n"
COMPRESSIONS = {0: "none", 1: "LZ4", 2: "LZ4", 3: "ZSTD", 4: "ZSTD"}
MAX_HEADER_BYTES = 16 << 20  # a real header is a few kB; more is garbage, not a header


@dataclasses.dataclass(frozen=True)
class Aedat4Stream:
    """One stream of the file: its id in packet headers, type identifier and geometry."""

    stream_id: int
    type_id: str
    name: str = ""
    width: int = 0
    height: int = 0


@dataclasses.dataclass(frozen=True)
class Aedat4Header:
    compression: str  # "none", "LZ4" or "ZSTD"
    data_offset: int  # the first packet
    table_offset: int  # the packet index table (the end of the packets); -1: none
    streams: dict[int, Aedat4Stream]
    xml: str


def read_aedat4_header(f, path: Path, file_size: int) -> Aedat4Header:
    """Parse the head of the open file ``f`` (at offset 0); EventFileError on bad input."""
    magic = f.read(len(MAGIC))
    if magic != MAGIC:
        raise EventFileError(path, 0, f"not an AEDAT 4.0 file: expected {MAGIC!r}, got {magic!r}")
    raw = f.read(4)
    if len(raw) < 4:
        raise EventFileError(path, len(MAGIC), "file ends before the header size")
    (size,) = struct.unpack("<I", raw)
    start = len(MAGIC) + 4
    if size > min(MAX_HEADER_BYTES, file_size - start):
        raise EventFileError(
            path, len(MAGIC), f"header size {size} bytes, but {file_size - start} bytes follow"
        )
    buf = f.read(size)
    try:
        table = root(buf, b"IOHE")
        code = table.scalar(0, "<i", 0)
        table_offset = table.scalar(1, "<q", -1)
        xml = table.string(2)
    except FlatBufferError as exc:
        raise EventFileError(path, start + exc.at, f"bad IOHeader: {exc}") from None
    if code not in COMPRESSIONS:
        raise EventFileError(path, start, f"unknown compression type {code} in the IOHeader")
    data_offset = start + size
    if table_offset >= 0 and not data_offset <= table_offset <= file_size:
        table_offset = -1  # a stale index (a copied, cut file): read the packets to the end
    return Aedat4Header(COMPRESSIONS[code], data_offset, table_offset, _streams(xml, path), xml)


def _attrs(node: ET.Element) -> dict[str, str]:
    return {a.get("key", ""): (a.text or "").strip() for a in node.findall("attr")}


def _streams(xml: str, path: Path) -> dict[int, Aedat4Stream]:
    try:
        doc = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise EventFileError(path, None, f"bad XML stream description: {exc}") from None
    out_info = next((n for n in doc.iter("node") if n.get("name") == "outInfo"), None)
    if out_info is None:
        raise EventFileError(path, None, "the stream description has no 'outInfo' node")
    streams: dict[int, Aedat4Stream] = {}
    for node in out_info.findall("node"):
        try:
            sid = int(node.get("name", ""))
        except ValueError:
            continue  # not a stream node
        attrs = _attrs(node)
        info = node.find("node[@name='info']")
        extra = _attrs(info) if info is not None else {}
        try:
            width, height = int(extra.get("sizeX", 0)), int(extra.get("sizeY", 0))
        except ValueError:
            raise EventFileError(
                path, None, f"stream {sid}: sizeX/sizeY are not integers in the description"
            ) from None
        streams[sid] = Aedat4Stream(
            sid, attrs.get("typeIdentifier", ""), attrs.get("originalOutputName", ""), width, height
        )
    return streams
