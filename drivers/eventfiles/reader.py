"""Open an event file of any known format and iterate over its events chunk by chunk.

``FORMATS`` is the dispatch table: each entry names a format, the suffixes it owns, the magic
bytes its files start with, and its opener (``"module:function"`` of this package, imported
only when used, so a format whose optional dependency is missing still gives a clear error).
A file's suffix picks the entry; magic bytes that contradict the suffix are a clear error, and
a file with an unknown suffix is recognised by its magic bytes alone.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import EventFileError
from .file_reader import EventFileReader
from .raw_header import read_raw_header
from .raw_reader import DEFAULT_CHUNK_BYTES, RawReader

#: Decoded events per chunk for formats read in events rather than bytes: about as much
#: memory as a RAW chunk of ``chunk_bytes`` decodes to.
EVENTS_PER_CHUNK_BYTE = 0.5


@dataclass(frozen=True)
class Format:
    """One readable format. ``chunk`` is what the opener's second argument counts: 'bytes',
    'events' or 'lines'."""

    name: str
    suffixes: tuple[str, ...]
    magic: bytes | None
    opener: str
    chunk: str = "bytes"


FORMATS = [
    Format("RAW", (".raw",), b"%", "raw_reader:RawReader"),
    Format("DAT", (".dat",), b"%", "dat:DatReader"),
    Format("NPY", (".npy",), b"\x93NUMPY", "npy_reader:NpyReader", "events"),
    Format("NPZ", (".npz",), b"PK", "npy_reader:NpzReader", "events"),
    Format("CSV", (".csv",), None, "csv_reader:CsvReader", "lines"),
    Format("HDF5", (".hdf5", ".h5"), b"\x89HDF\r\n\x1a\n", "hdf5:open_hdf5", "events"),
    Format("AEDAT4", (".aedat4",), b"#!AER-DAT4", "aedat4:open_aedat4", "events"),
]


def _by_magic(head: bytes) -> Format | None:
    """The binary format whose magic ``head`` starts with (``%``-headed files excluded)."""
    for fmt in FORMATS:
        if fmt.magic and fmt.magic != b"%" and head.startswith(fmt.magic):
            return fmt
    return None


def _percent_format(path: Path) -> Format:
    """RAW or DAT for a ``%``-headed file of unknown suffix, by what its header says."""
    with open(path, "rb") as f:
        head = read_raw_header(f, path)
    name = "RAW" if head.format else "DAT"
    return next(f for f in FORMATS if f.name == name)


def detect_format(path) -> Format:
    """The format entry for ``path``: by suffix, checked against the magic bytes."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(16)
    except OSError as exc:
        raise EventFileError(path, None, f"cannot open: {exc.strerror}") from exc
    suffix = path.suffix.lower()
    by_suffix = next((f for f in FORMATS if suffix in f.suffixes), None)
    by_magic = _by_magic(head)
    if by_suffix is not None:
        if by_magic is not None and by_magic is not by_suffix:
            raise EventFileError(
                path, 0, f"wrong extension: the content is {by_magic.name}, not {by_suffix.name}"
            )
        return by_suffix
    if by_magic is not None:
        return by_magic
    if head.startswith(b"%"):
        return _percent_format(path)
    known = ", ".join(s for f in FORMATS for s in f.suffixes)
    raise EventFileError(
        path, None, f"unknown event file format '{suffix or '(no suffix)'}' (known: {known})"
    )


def _opener(fmt: Format, path: Path):
    module, _, name = fmt.opener.partition(":")
    try:
        return getattr(importlib.import_module(f"{__package__}.{module}"), name)
    except ImportError as exc:
        raise EventFileError(
            path, None, f"cannot read {fmt.name} files here: {exc} (a missing optional package?)"
        ) from exc
    except AttributeError as exc:
        raise EventFileError(path, None, f"no {fmt.name} reader available ({exc})") from exc


def open_events(path, chunk_bytes: int = DEFAULT_CHUNK_BYTES) -> EventFileReader:
    """An iterator of event arrays (EVENT_DTYPE) from ``path``, format by suffix and content.

    It has ``format``, ``width``, ``height``, ``triggers``, ``close()`` and is a context
    manager. ``chunk_bytes`` bounds each read (formats read in events or lines use a count
    giving about the same memory).
    """
    if chunk_bytes < 1:
        raise ValueError("chunk_bytes must be at least 1")
    path = Path(path)
    fmt = detect_format(path)
    size = chunk_bytes if fmt.chunk == "bytes" else max(1, int(chunk_bytes * EVENTS_PER_CHUNK_BYTE))
    return _opener(fmt, path)(path, size)


def read_all(path, chunk_bytes: int = DEFAULT_CHUNK_BYTES) -> np.ndarray:
    """All of a file's events in one array (for small files and tests)."""
    from ..event_records import EVENT_DTYPE

    with open_events(path, chunk_bytes) as reader:
        parts = list(reader)
    return np.concatenate(parts) if parts else np.zeros(0, dtype=EVENT_DTYPE)


__all__ = ["FORMATS", "EventFileReader", "Format", "RawReader", "detect_format", "open_events"]
