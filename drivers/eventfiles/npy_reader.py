"""Plain numpy event files, read in bounded memory: ``.npy`` (a structured array with fields
x, y, p, t) and ``.npz`` (arrays ``x``, ``y``, ``p``, ``t``, optionally ``width``, ``height``,
as ``NpzWriter`` writes). Nothing is unpickled."""

from __future__ import annotations

import zipfile
import zlib

import numpy as np
import numpy.lib.format as npformat

from ..event_records import EVENT_DTYPE
from .errors import EventFileError
from .file_reader import EventFileReader

DEFAULT_CHUNK_EVENTS = 1 << 19
FIELDS = ("x", "y", "p", "t")


def _npy_header(f, path, what: str) -> tuple[np.dtype, int]:
    """(dtype, length) of the .npy stream at ``f``, left at its first data byte."""
    try:
        version = npformat.read_magic(f)
        read = npformat.read_array_header_1_0 if version == (1, 0) else None
        read = read or npformat.read_array_header_2_0
        shape, fortran, dtype = read(f)
    except Exception as exc:  # numpy's header parser raises many kinds (tokenize, syntax, ...)
        raise EventFileError(path, 0, f"{what}: not a valid .npy array ({exc})") from exc
    if dtype.hasobject:
        raise EventFileError(path, 0, f"{what}: holds Python objects (not read: no unpickling)")
    if len(shape) != 1 or fortran:
        raise EventFileError(path, 0, f"{what}: expected a 1-d array, got shape {shape}")
    return dtype, shape[0]


def _check_values(path, ev: np.ndarray, index0: int) -> None:
    if len(ev) and int(ev["p"].max()) > 1:
        i = int(np.argmax(ev["p"] > 1))
        raise EventFileError(path, None, f"event {index0 + i}: polarity {ev['p'][i]} not 0 or 1")


class NpyReader(EventFileReader):
    """A ``.npy`` structured event array, chunk by chunk."""

    format = "NPY"

    def __init__(self, path, chunk_events: int = DEFAULT_CHUNK_EVENTS) -> None:
        super().__init__(path)
        self.chunk_events = max(1, int(chunk_events))
        try:
            self._dtype, self._n = _npy_header(self._f, self.path, self.path.name)
            names = set(self._dtype.names or ())
            if not set(FIELDS) <= names:
                raise EventFileError(
                    self.path, 0, f"expected fields x, y, p, t; the array has {self._dtype}"
                )
        except BaseException:
            self._f.close()
            raise
        self._start = self._f.tell()
        self._read = 0

    def _read_chunk(self) -> np.ndarray | None:
        if self._read >= self._n:
            return None
        n = min(self.chunk_events, self._n - self._read)
        size = self._dtype.itemsize
        data = self._f.read(n * size)
        if len(data) < n * size:
            raise EventFileError(
                self.path,
                self._start + self._read * size + len(data) // size * size,
                f"file ends inside the array ({self._read + len(data) // size} of {self._n} "
                "events)",
            )
        arr = np.frombuffer(data, dtype=self._dtype)
        out = np.empty(n, dtype=EVENT_DTYPE)
        for k in FIELDS:
            out[k] = arr[k]
        _check_values(self.path, out, self._read)
        self._read += n
        return out


class NpzReader(EventFileReader):
    """A ``.npz`` of event field arrays, chunk by chunk (each member streamed, not loaded)."""

    format = "NPZ"

    def __init__(self, path, chunk_events: int = DEFAULT_CHUNK_EVENTS) -> None:
        super().__init__(path)
        self.chunk_events = max(1, int(chunk_events))
        self._members: dict = {}
        try:
            self._zip = zipfile.ZipFile(self._f)
            names = set(self._zip.namelist())
            missing = [k for k in FIELDS if f"{k}.npy" not in names]
            if missing:
                raise EventFileError(self.path, None, f"no array {', '.join(missing)} in it")
            self.width, self.height = (self._scalar(k, names) for k in ("width", "height"))
            lengths = set()
            for k in FIELDS:
                m = self._zip.open(f"{k}.npy")
                dtype, n = _npy_header(m, self.path, f"{k}.npy")
                if dtype.kind not in "iu":
                    raise EventFileError(self.path, None, f"{k}.npy: integers expected, {dtype}")
                self._members[k] = (m, dtype)
                lengths.add(n)
            if len(lengths) != 1:
                raise EventFileError(self.path, None, f"x, y, p, t lengths differ: {lengths}")
            self._n = lengths.pop()
        except zipfile.BadZipFile as exc:
            self._f.close()
            raise EventFileError(self.path, None, f"not a valid .npz (zip) file: {exc}") from exc
        except BaseException:
            self._f.close()
            raise
        self._read = 0

    def _scalar(self, name: str, names: set) -> int | None:
        if f"{name}.npy" not in names:
            return None
        with self._zip.open(f"{name}.npy") as m:
            try:
                value = npformat.read_array(m, allow_pickle=False)
            except ValueError as exc:
                raise EventFileError(self.path, None, f"{name}.npy: {exc}") from exc
        if value.shape != () or value.dtype.kind not in "iu":
            raise EventFileError(self.path, None, f"{name}.npy: expected one integer")
        return int(value)

    def _read_chunk(self) -> np.ndarray | None:
        if self._read >= self._n:
            return None
        n = min(self.chunk_events, self._n - self._read)
        out = np.empty(n, dtype=EVENT_DTYPE)
        try:
            for k, (m, dtype) in self._members.items():
                data = m.read(n * dtype.itemsize)
                if len(data) < n * dtype.itemsize:
                    raise EventFileError(self.path, None, f"{k}.npy ends early")
                out[k] = np.frombuffer(data, dtype=dtype)
        except (zipfile.BadZipFile, OSError, EOFError, zlib.error) as exc:
            raise EventFileError(self.path, None, f"corrupt .npz member: {exc}") from exc
        _check_values(self.path, out, self._read)
        self._read += n
        return out

    def close(self) -> None:
        for m, _ in self._members.values():
            m.close()
        super().close()
