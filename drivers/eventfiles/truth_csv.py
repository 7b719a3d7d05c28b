"""The ground-truth CSV of a recording: ``t_us,x_px,y_px``, the star field's translation.

One row per sample: the time in us (the event file's own time base, an integer), and where
the star field is on the sensor in px (+x right, +y down, NOTES.md convention), relative to
any fixed origin (the open-loop evaluation scores translations from the map origin, so the
origin cancels). Columns may come in any order and extra columns are ignored; times must
not decrease. Lines starting with ``#`` and blank lines are skipped.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .errors import EventFileError

COLUMNS = ("t_us", "x_px", "y_px")


class TruthCsvReader:
    """Streams a truth CSV in time order, a few rows at a time (bounded memory).

    ``take_through(t_us)`` returns the rows up to and including the first row at or after
    ``t_us`` (so samples around every time up to ``t_us`` are known for interpolation).
    Bad rows raise :class:`EventFileError` with the line's byte offset and number.
    """

    def __init__(self, path) -> None:
        self.path = Path(path)
        try:
            self._f = open(self.path, "rb")  # noqa: SIM115 - closed by close()
        except OSError as exc:
            raise EventFileError(self.path, None, f"cannot open truth CSV: {exc.strerror}") from exc
        self._line_no = 0
        self._offset = 0
        self._last_t: int | None = None
        self._back: list[tuple[int, float, float]] = []  # rows given back, last first
        self._done = False
        try:
            self._index = self._read_header()
        except BaseException:
            self._f.close()
            raise

    def _lines(self) -> Iterator[tuple[int, int, str]]:
        """(line number, byte offset, text) of each line that is not blank or a comment."""
        for raw in self._f:
            self._line_no += 1
            at, self._offset = self._offset, self._offset + len(raw)
            try:
                text = raw.decode("utf-8").strip()
            except UnicodeDecodeError:
                self._fail(at, "is not UTF-8 text")
            if text and not text.startswith("#"):
                yield self._line_no, at, text

    def _fail(self, at: int, what: str):
        raise EventFileError(self.path, at, f"line {self._line_no}: {what}")

    def _read_header(self) -> tuple[int, int, int]:
        self._rows = self._lines()
        first = next(self._rows, None)
        if first is None:
            raise EventFileError(
                self.path, 0, f"empty truth CSV: expected a header {','.join(COLUMNS)}"
            )
        _, at, text = first
        names = [c.strip().lstrip("\ufeff") for c in text.split(",")]
        missing = [c for c in COLUMNS if c not in names]
        if missing:
            self._fail(
                at,
                f"header {text!r} lacks column(s) {', '.join(missing)} "
                f"(expected {','.join(COLUMNS)})",
            )
        self._width = len(names)
        return tuple(names.index(c) for c in COLUMNS)

    def _parse(self, at: int, text: str) -> tuple[int, float, float]:
        cells = text.split(",")
        if len(cells) != self._width:
            self._fail(at, f"expected {self._width} comma-separated values, got {len(cells)}")
        try:
            t = float(cells[self._index[0]])
            x = float(cells[self._index[1]])
            y = float(cells[self._index[2]])
        except ValueError:
            self._fail(at, f"expected numbers for {','.join(COLUMNS)}, got {text!r}")
        if not all(math.isfinite(v) for v in (t, x, y)):
            self._fail(at, f"values must be finite, got {text!r}")
        if t != int(t):
            self._fail(
                at, f"t_us must be a whole number of microseconds, got {cells[self._index[0]]}"
            )
        t_us = int(t)
        if self._last_t is not None and t_us < self._last_t:
            self._fail(at, f"time goes back: t_us {t_us} after {self._last_t}")
        self._last_t = t_us
        return t_us, x, y

    def _next(self) -> tuple[int, float, float] | None:
        if self._back:
            return self._back.pop()
        if self._done:
            return None
        item = next(self._rows, None)
        if item is None:
            self.close()
            return None
        _, at, text = item
        return self._parse(at, text)

    def skip_before(self, t_us: int) -> None:
        """Drop rows before ``t_us``, keeping the last of them (for interpolation)."""
        prev = None
        while (row := self._next()) is not None and row[0] < t_us:
            prev = row
        if row is not None:
            self._back.append(row)
        if prev is not None:
            self._back.append(prev)  # popped first: it comes before row

    def take_through(self, t_us: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times_us, x_px, y_px) of the rows up to and including the first at/after ``t_us``."""
        rows = []
        while (row := self._next()) is not None:
            rows.append(row)
            if row[0] >= t_us:
                break
        if not rows:
            return np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
        xy = np.asarray([r[1:] for r in rows], dtype=np.float64)
        return np.asarray([r[0] for r in rows], np.int64), xy[:, 0], xy[:, 1]

    def close(self) -> None:
        self._done = True
        self._f.close()


def read_truth_csv(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All rows of a truth CSV: (times_us int64, x_px, y_px) (for small files and tests)."""
    reader = TruthCsvReader(path)
    return reader.take_through(np.iinfo(np.int64).max)


def format_truth_rows(times_us, x_px, y_px) -> str:
    """CSV lines (no header) for samples: exact integer times, px to 1e-6 (well below any
    centroid's precision)."""
    return "".join(
        f"{int(t)},{x:.6f},{y:.6f}\n" for t, x, y in zip(times_us, x_px, y_px, strict=True)
    )


def write_truth_csv(path, times_us, x_px, y_px) -> None:
    """Write a whole truth CSV (header and rows)."""
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(",".join(COLUMNS) + "\n")
        f.write(format_truth_rows(times_us, x_px, y_px))
