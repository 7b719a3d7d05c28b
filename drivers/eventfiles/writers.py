"""Pick an event file writer by the file's suffix: ``.raw`` (EVT 3.0) or ``.npz``."""

from __future__ import annotations

from pathlib import Path

from .evt3_writer import Evt3Writer
from .npz_writer import NpzWriter

#: suffix -> writer class (each takes ``(path, width, height)``).
WRITERS = {".raw": Evt3Writer, ".npz": NpzWriter}


def open_writer(path, width: int, height: int):
    """A streaming writer for ``path`` (``.write(events)``, ``.close()``, context manager)."""
    suffix = Path(path).suffix.lower()
    cls = WRITERS.get(suffix)
    if cls is None:
        known = ", ".join(sorted(WRITERS))
        raise ValueError(f"{path}: cannot write '{suffix or '(no suffix)'}' files ({known} can)")
    return cls(path, width, height)


def write_events(path, events, width: int, height: int) -> None:
    """Write a whole EVENT_DTYPE array (sorted by time) to ``path``, format by suffix."""
    with open_writer(path, width, height) as w:
        w.write(events)
