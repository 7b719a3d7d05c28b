"""The ``%`` text header of Prophesee RAW files: event format and sensor geometry.

The header is a run of lines that start with ``%``. It ends after a ``% end`` line or, in files
without one, at the first line that does not start with ``%`` (that byte is the first data byte).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import BinaryIO

from .errors import EventFileError

#: A header longer than this is not a header.
MAX_HEADER_BYTES = 1 << 20

#: Sensor geometry by the plugin or sensor names older headers give instead of a geometry.
_GEOMETRY_BY_NAME = (
    ("gen41", (1280, 720)),
    ("imx636", (1280, 720)),
    ("imx646", (1280, 720)),
    ("gen31", (640, 480)),
    ("gen3", (640, 480)),
    ("imx8", (320, 320)),
    ("genx320", (320, 320)),
)

_FORMATS = {
    "evt3": "EVT3",
    "evt3.0": "EVT3",
    "evt2": "EVT2",
    "evt2.0": "EVT2",
    "evt21": "EVT21",
    "evt2.1": "EVT21",
}


@dataclass
class RawHeader:
    """What a RAW header says. ``format`` is 'EVT3', 'EVT2', another name, or None."""

    format: str | None = None
    width: int | None = None
    height: int | None = None
    size: int = 0  # header bytes; the data starts at this offset
    fields: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)  # the format line's other "key=value" parts


def _norm_format(text: str) -> str | None:
    key = text.strip().lower().replace(" ", "")
    return _FORMATS.get(key, key.upper() or None)


def parse_header_lines(lines: list[str]) -> RawHeader:
    """The header's meaning from its lines (without the leading ``%``)."""
    head = RawHeader()
    for line in lines:
        key, _, value = line.strip().partition(" ")
        value = value.strip()
        if not key:
            continue
        head.fields[key] = value
        low = key.lower()
        if low == "evt":
            head.format = _norm_format("evt" + value)
        elif low == "format":
            # e.g. "EVT3;height=720;width=1280"
            parts = value.split(";")
            head.format = _norm_format(parts[0])
            for part in parts[1:]:
                name, _, num = part.partition("=")
                if name.strip().lower() == "width" and num.strip().isdigit():
                    head.width = int(num)
                elif name.strip().lower() == "height" and num.strip().isdigit():
                    head.height = int(num)
                elif name.strip():
                    head.options[name.strip().lower()] = num.strip()
        elif low == "geometry":
            m = re.fullmatch(r"(\d+)\s*x\s*(\d+)", value)
            if m:
                head.width, head.height = int(m.group(1)), int(m.group(2))
        elif low == "width" and value.isdigit():
            head.width = int(value)
        elif low == "height" and value.isdigit():
            head.height = int(value)
    if head.width is None or head.height is None:
        names = " ".join(
            head.fields.get(k, "") for k in ("plugin_name", "sensor_name", "camera_integrator_name")
        ).lower()
        for name, (w, h) in _GEOMETRY_BY_NAME:
            if name in names:
                head.width, head.height = w, h
                break
    return head


def read_raw_header(f: BinaryIO, path="<stream>") -> RawHeader:
    """Read the header from the start of ``f``; leaves ``f`` at the first data byte."""
    start = f.tell()
    lines: list[str] = []
    size = 0
    while True:
        first = f.read(1)
        if first != b"%":
            break  # first data byte (or end of file): the header ended before it
        rest = f.readline(MAX_HEADER_BYTES)
        size += 1 + len(rest)
        if not rest.endswith(b"\n"):
            if len(rest) >= MAX_HEADER_BYTES or size >= MAX_HEADER_BYTES:
                raise EventFileError(path, start + size, "header line too long")
            raise EventFileError(path, start + size, "file ends inside the header")
        if size > MAX_HEADER_BYTES:
            raise EventFileError(path, start + size, "header too long")
        text = rest.decode("latin-1").rstrip("\r\n")
        if text.strip().lower() == "end":
            break
        lines.append(text)
    f.seek(start + size)
    head = parse_header_lines(lines)
    head.size = size
    return head
