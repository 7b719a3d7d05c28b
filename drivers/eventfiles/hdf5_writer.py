"""Writing events in Prophesee's HDF5 layout (``/CD/events``, x u2, y u2, p i2, t i8),
uncompressed or gzip: an open container that h5py, HDFView and this project's reader read
without Prophesee's ECF plugin. Events are appended chunk by chunk (bounded memory)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .hdf5 import import_h5py

#: Prophesee's EventCD layout on disk.
CD_DTYPE = np.dtype(
    {"names": ["x", "y", "p", "t"], "formats": ["<u2", "<u2", "<i2", "<i8"],
     "offsets": [0, 2, 4, 8], "itemsize": 16}
)  # fmt: skip
CHUNK_EVENTS = 16384  # Metavision's chunk size for /CD/events


class Hdf5EventWriter:
    """Appends EVENT_DTYPE arrays to ``/CD/events`` of a new file ``path``.

    ``compression`` is None or ``"gzip"``; the root gets ``geometry`` = ``"WxH"``.
    """

    def __init__(self, path, width: int, height: int, compression: str | None = None) -> None:
        if compression not in (None, "gzip"):
            raise ValueError(f"compression must be None or 'gzip', not {compression!r}")
        h5py = import_h5py(path)
        self.path = Path(path)
        self._file = h5py.File(self.path, "w")
        self._file.attrs["geometry"] = f"{int(width)}x{int(height)}"
        self._ds = self._file.create_group("CD").create_dataset(
            "events",
            shape=(0,),
            maxshape=(None,),
            chunks=(CHUNK_EVENTS,),
            dtype=CD_DTYPE,
            compression=compression,
        )
        self.count = 0

    def write(self, events: np.ndarray) -> None:
        n = len(events)
        if n == 0:
            return
        rows = np.empty(n, CD_DTYPE)
        for name in ("x", "y", "p", "t"):
            rows[name] = events[name]
        self._ds.resize((self.count + n,))
        self._ds[self.count :] = rows
        self.count += n

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> Hdf5EventWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_hdf5(path, chunks, width: int, height: int, compression: str | None = None) -> int:
    """Write an iterable of EVENT_DTYPE arrays to ``path``; returns the number of events."""
    with Hdf5EventWriter(path, width, height, compression) as w:
        for chunk in chunks:
            w.write(chunk)
        return w.count
