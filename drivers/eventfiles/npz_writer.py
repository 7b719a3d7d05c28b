"""Write events to a ``.npz`` file (arrays ``x``, ``y``, ``p``, ``t`` plus ``width``, ``height``)
in bounded memory: each field streams to a temporary file next to the target, and ``close``
copies them into the zip archive one after the other."""

from __future__ import annotations

import os
import shutil
import zipfile
from pathlib import Path

import numpy as np
import numpy.lib.format as npformat

from ..event_records import EVENT_DTYPE
from ._write_checks import check_events, check_geometry

_FIELDS = ("x", "y", "p", "t")
_COPY_BYTES = 1 << 22


class NpzWriter:
    """Stream time-sorted EVENT_DTYPE arrays into a ``.npz`` file, readable by ``np.load``.

    ``compress=True`` deflates the members (smaller, slower). The file appears at ``close``;
    until then the data sits in ``<path>.<field>.part`` files. A context manager.
    """

    format = "NPZ"

    def __init__(self, path, width: int, height: int, compress: bool = False) -> None:
        self.path = Path(path)
        self.width, self.height = check_geometry(width, height)
        self.compress = compress
        self.events_written = 0
        self._last_t: int | None = None
        self._parts = {k: self.path.with_name(f"{self.path.name}.{k}.part") for k in _FIELDS}
        self._files = {k: open(v, "wb") for k, v in self._parts.items()}  # noqa: SIM115
        self._closed = False

    def write(self, events) -> None:
        """Append a batch of events (sorted by time, in the geometry, t >= 0)."""
        if self._closed:
            raise ValueError(f"{self.path}: writer is closed")
        ev = check_events(events, self.width, self.height, self._last_t)
        if not len(ev):
            return
        for k in _FIELDS:
            self._files[k].write(np.ascontiguousarray(ev[k]).tobytes())
        self._last_t = int(ev["t"][-1])
        self.events_written += len(ev)

    def close(self) -> None:
        """Assemble the archive and remove the temporary files."""
        if self._closed:
            return
        self._closed = True
        for f in self._files.values():
            f.close()
        method = zipfile.ZIP_DEFLATED if self.compress else zipfile.ZIP_STORED
        tmp = self.path.with_name(self.path.name + ".part")
        try:
            with zipfile.ZipFile(tmp, "w", compression=method, allowZip64=True) as zf:
                for k in _FIELDS:
                    self._add_member(zf, k, EVENT_DTYPE[k])
                for k, v in (("width", self.width), ("height", self.height)):
                    with zf.open(f"{k}.npy", "w") as out:
                        npformat.write_array(out, np.array(v, dtype=np.int64))
            os.replace(tmp, self.path)
        finally:
            for part in [*self._parts.values(), tmp]:
                part.unlink(missing_ok=True)

    def _add_member(self, zf: zipfile.ZipFile, name: str, dtype: np.dtype) -> None:
        header = {"descr": npformat.dtype_to_descr(dtype), "fortran_order": False}
        header["shape"] = (self.events_written,)
        with zf.open(f"{name}.npy", "w", force_zip64=True) as out:
            npformat.write_array_header_1_0(out, header)
            with open(self._parts[name], "rb") as src:
                shutil.copyfileobj(src, out, _COPY_BYTES)

    def __enter__(self) -> NpzWriter:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def abort(self) -> None:
        """Drop what was written: no file appears."""
        self._closed = True
        for k, f in self._files.items():
            f.close()
            self._parts[k].unlink(missing_ok=True)
