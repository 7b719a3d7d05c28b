"""Prophesee HDF5 event files: ``/CD/events``, a 1-D compound dataset (x u2, y u2, p i2,
t i8, 16 bytes), read slice by slice with h5py (the ``hdf5`` extra).

Metavision writes that dataset through its ECF codec, an HDF5 filter plugin (id 0x8ECF =
36559) that is not part of HDF5: where the plugin cannot be loaded, the reader says so and
what to install, instead of failing on the first read. Geometry comes from the root
attribute ``geometry`` (``"1280x720"``), or ``width``/``height``.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..event_records import EVENT_DTYPE
from ._common import TRIGGER_DTYPE
from .errors import EventFileError

DEFAULT_CHUNK_EVENTS = 1 << 20
ECF_FILTER_ID = 0x8ECF
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
CD_FIELDS = ("x", "y", "p", "t")
INSTALL_H5PY = "pip install 'ultrafine[hdf5]'"
INSTALL_ECF = (
    "install Prophesee's ECF HDF5 plugin (the hdf5_ecf project, or the Metavision SDK's "
    "hdf5-plugin-ecf package) and point HDF5_PLUGIN_PATH to the folder holding it"
)


def import_h5py(path):
    try:
        import h5py
    except ImportError:
        raise EventFileError(
            path, None, f"reading HDF5 event files needs h5py: {INSTALL_H5PY}"
        ) from None
    return h5py


def dataset_filters(dataset) -> list[int]:
    """The ids of the HDF5 filters in ``dataset``'s pipeline (gzip is 1, ECF 36559)."""
    plist = dataset.id.get_create_plist()
    return [plist.get_filter(i)[0] for i in range(plist.get_nfilters())]


def missing_filter_problem(filters: list[int], available) -> str | None:
    """What is wrong when the pipeline ``filters`` names one that ``available(id)`` denies."""
    for fid in filters:
        if available(fid):
            continue
        if fid == ECF_FILTER_ID:
            return f"the events are compressed with Prophesee's ECF codec ({fid}): {INSTALL_ECF}"
        return f"the events need HDF5 filter {fid}, which this HDF5 cannot load"
    return None


def _geometry(attrs, path) -> tuple[int, int]:
    geometry = attrs.get("geometry")
    if isinstance(geometry, bytes):
        geometry = geometry.decode(errors="replace")
    if geometry is not None:
        m = re.fullmatch(r"\s*(\d+)\s*x\s*(\d+)\s*", str(geometry))
        if not m:
            raise EventFileError(path, None, f"geometry attribute {geometry!r} is not WxH")
        return int(m.group(1)), int(m.group(2))
    if "width" in attrs and "height" in attrs:
        return int(attrs["width"]), int(attrs["height"])
    raise EventFileError(path, None, "no 'geometry' (or width/height) attribute at the root")


class Hdf5EventReader:
    """Iterates over ``/CD/events``: EVENT_DTYPE arrays of at most ``chunk_events``.

    ``format`` is ``"HDF5"``; ``width``/``height`` from the attributes; ``triggers`` stays
    empty. Only one slice is in memory at a time.
    """

    format = "HDF5"

    def __init__(self, path, chunk_events: int = DEFAULT_CHUNK_EVENTS) -> None:
        self.path = Path(path)
        if chunk_events < 1:
            raise ValueError("chunk_events must be at least 1")
        self.chunk_events = int(chunk_events)
        self.triggers = np.zeros(0, TRIGGER_DTYPE)
        h5py = import_h5py(self.path)
        if not self.path.is_file():
            raise EventFileError(self.path, None, "cannot open: no such file")
        try:
            self._file = h5py.File(self.path, "r")
        except OSError as exc:
            with open(self.path, "rb") as f:
                signed = f.read(8) == HDF5_SIGNATURE
            why = f"HDF5 cannot open it ({exc})" if signed else "not an HDF5 file (no signature)"
            raise EventFileError(self.path, 0, why) from None
        try:
            self._ds = self._events_dataset(h5py)
            self.width, self.height = _geometry(self._file.attrs, self.path)
        except BaseException:
            self._file.close()
            raise
        self.count = self._ds.shape[0]
        self._next = 0
        self._done = False

    def _events_dataset(self, h5py):
        ds = self._file.get("CD/events")
        if not isinstance(ds, h5py.Dataset):
            raise EventFileError(self.path, None, "no /CD/events dataset (not a Prophesee file)")
        names = ds.dtype.names or ()
        if ds.ndim != 1 or any(f not in names for f in CD_FIELDS):
            raise EventFileError(
                self.path, None, f"/CD/events is {ds.dtype} of shape {ds.shape}, expected a "
                "1-D table with fields x, y, p, t",
            )  # fmt: skip
        problem = missing_filter_problem(dataset_filters(ds), h5py.h5z.filter_avail)
        if problem:
            raise EventFileError(self.path, None, problem)
        return ds

    def _offset_of(self, index: int) -> int | None:
        """The file offset of the stored chunk holding event ``index`` (None if unknown)."""
        try:
            if self._ds.chunks is None:
                return self._ds.id.get_offset() + 16 * index
            chunk = index - index % self._ds.chunks[0]
            return self._ds.id.get_chunk_info_by_coord((chunk,)).byte_offset
        except Exception:  # an unallocated chunk, an older HDF5 library
            return None

    def __iter__(self) -> Iterator[np.ndarray]:
        return self

    def __next__(self) -> np.ndarray:
        if self._done or self._next >= self.count:
            self.close()
            raise StopIteration
        i, j = self._next, min(self._next + self.chunk_events, self.count)
        try:
            raw = self._ds[i:j]
        except OSError as exc:
            offset = self._offset_of(i)
            self.close()
            raise EventFileError(self.path, offset, f"cannot read events {i}..{j}: {exc}") from None
        self._next = j
        out = np.empty(len(raw), EVENT_DTYPE)
        out["x"], out["y"], out["t"] = raw["x"], raw["y"], raw["t"]
        out["p"] = raw["p"] > 0
        bad = (raw["x"] >= self.width) | (raw["y"] >= self.height)
        if bad.any():
            k = i + int(np.argmax(bad))
            offset = self._offset_of(k)
            self.close()
            raise EventFileError(
                self.path, offset, f"event {k} at ({raw['x'][k - i]}, "
                f"{raw['y'][k - i]}) lies outside the {self.width}x{self.height} geometry",
            )  # fmt: skip
        return out

    def close(self) -> None:
        self._done = True
        self._file.close()

    def __enter__(self) -> Hdf5EventReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_hdf5(path, chunk_events: int = DEFAULT_CHUNK_EVENTS) -> Hdf5EventReader:
    """A reader of the CD events of the Prophesee HDF5 file ``path``."""
    return Hdf5EventReader(path, chunk_events)
