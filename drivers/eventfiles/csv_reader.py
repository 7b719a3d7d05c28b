"""CSV event files: a header line naming the columns x, y, p, t (in any order; ``x_px``,
``y_px``, ``t_us`` also accepted), then one event per line. Lines starting with ``#`` and blank
lines are skipped. Errors give the line number."""

from __future__ import annotations

import numpy as np

from ..event_records import EVENT_DTYPE
from .errors import EventFileError
from .file_reader import EventFileReader

DEFAULT_CHUNK_LINES = 1 << 16
_ALIASES = {"x": "x", "x_px": "x", "y": "y", "y_px": "y", "p": "p", "t": "t", "t_us": "t"}
_LIMITS = {"x": 0xFFFF, "y": 0xFFFF, "p": 1}


class CsvReader(EventFileReader):
    """A CSV file's events, ``chunk_lines`` lines at a time."""

    format = "CSV"

    def __init__(self, path, chunk_lines: int = DEFAULT_CHUNK_LINES) -> None:
        super().__init__(path)
        self.chunk_lines = max(1, int(chunk_lines))
        self._line = 0
        try:
            self._columns = self._header()
        except BaseException:
            self._f.close()
            raise

    def _next_line(self) -> bytes | None:
        while True:
            raw = self._f.readline()
            if not raw:
                return None
            self._line += 1
            text = raw.strip()
            if text and not text.startswith(b"#"):
                return text

    def _header(self) -> list[str]:
        first = self._next_line()
        if first is None:
            raise EventFileError(self.path, None, "empty CSV file: no header line x,y,p,t")
        try:
            names = [n.strip().lower() for n in first.decode("utf-8").split(",")]
        except UnicodeDecodeError as exc:
            raise EventFileError(self.path, None, f"line {self._line}: not text") from exc
        cols = [_ALIASES.get(n) for n in names]
        if sorted(c for c in cols if c) != ["p", "t", "x", "y"] or None in cols:
            raise EventFileError(
                self.path,
                None,
                f"line {self._line}: expected a header naming columns x, y, p, t; got {names}",
            )
        return cols

    def _read_chunk(self) -> np.ndarray | None:
        rows, lines = [], []
        while len(rows) < self.chunk_lines:
            text = self._next_line()
            if text is None:
                break
            rows.append(text)
            lines.append(self._line)
        if not rows:
            return None
        values = np.empty((len(rows), 4), dtype=np.int64)
        for i, text in enumerate(rows):
            parts = text.split(b",")
            try:
                if len(parts) != 4:
                    raise ValueError(f"{len(parts)} fields")
                values[i] = [int(v) for v in parts]
            except (ValueError, OverflowError) as exc:
                raise EventFileError(
                    self.path,
                    None,
                    f"line {lines[i]}: expected 4 integers {','.join(self._columns)} "
                    f"({exc}): {text[:80].decode('utf-8', 'replace')!r}",
                ) from None
        out = np.empty(len(rows), dtype=EVENT_DTYPE)
        for j, name in enumerate(self._columns):
            col = values[:, j]
            limit = _LIMITS.get(name)
            bad = (col < 0) | (col > limit) if limit is not None else col < -(1 << 62)
            if bad.any():
                i = int(np.argmax(bad))
                raise EventFileError(
                    self.path, None, f"line {lines[i]}: {name}={int(col[i])} out of range"
                )
            out[name] = col
        return out
