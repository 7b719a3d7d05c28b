"""Prophesee EVT 3.0 decoder: 16-bit little-endian words, type in bits 15..12.

Word types: 0x0 ADDR_Y (y in 10..0), 0x2 ADDR_X (x in 10..0, polarity bit 11: one event),
0x3 VECT_BASE_X (base x and polarity for vectors), 0x4 VECT_12 / 0x5 VECT_8 (a bit mask of
events at base x + bit, then base x advances by 12 / 8), 0x6 TIME_LOW and 0x8 TIME_HIGH (low and
high 12 bits of a 24-bit time in us), 0xA EXT_TRIGGER (value bit 0, id 11..8), 0xE OTHERS and
0x7 / 0xF CONTINUED (skipped). The 24-bit time wraps every 16.7 s: as in OpenEB, a TIME_HIGH
that falls back by nearly the whole range counts one more loop of 2**24 us. A TIME_LOW only ever
sets the low bits under the current TIME_HIGH, so its own wraps add nothing.

Events before the first TIME_HIGH have no time and are dropped (as OpenEB does).

Two backends give the same events and carry the same state: ``numba`` (``evt3_numba.py``, one
compiled pass over the words, several times faster) when numba is installed, else ``numpy``
(``evt3_numpy.py``, vectorised). ``ULTRAFINE_NO_NUMBA=1`` forces numpy.
"""

from __future__ import annotations

import os
from types import ModuleType

import numpy as np

from . import evt3_numpy
from ._common import TRIGGER_DTYPE, WordSplitter

BACKENDS = ("numba", "numpy")
_numba_module: ModuleType | None = None
_numba_error: str | None = None


def numba_backend() -> ModuleType | None:
    """The compiled backend's module, or None where numba cannot be imported."""
    global _numba_module, _numba_error
    if _numba_module is None and _numba_error is None:
        try:
            from . import evt3_numba

            _numba_module = evt3_numba
        except Exception as exc:  # numba missing, or broken against this numpy
            _numba_error = f"{type(exc).__name__}: {exc}"
    return _numba_module


def default_backend() -> str:
    """``numba`` where it imports and ``ULTRAFINE_NO_NUMBA`` is unset (or 0), else ``numpy``."""
    if os.environ.get("ULTRAFINE_NO_NUMBA", "0") not in ("", "0"):
        return "numpy"
    return "numba" if numba_backend() is not None else "numpy"


class Evt3Decoder:
    """Decode EVT 3.0 data chunk by chunk; the state carries over between chunks.

    ``backend`` is ``"numba"``, ``"numpy"`` or None (``default_backend()``); the attribute
    ``backend`` tells which one decodes.
    """

    word_size = 2

    def __init__(
        self, path="<stream>", data_offset: int = 0, width=None, height=None, backend=None
    ) -> None:
        self.path = path
        self._words = WordSplitter(path, data_offset, "<u2", "EVT3")
        self.width, self.height = width, height
        self.backend = default_backend() if backend is None else backend
        if self.backend not in BACKENDS:
            raise ValueError(f"unknown EVT3 backend {self.backend!r} (one of {BACKENDS})")
        if self.backend == "numba":
            module = numba_backend()
            if module is None:
                raise ImportError(f"the numba EVT3 backend needs numba ({_numba_error})")
            self._decode_words = module.decode_words
        else:
            self._decode_words = evt3_numpy.decode_words
        self.have_time = False
        self.time_high = 0  # last TIME_HIGH value (12 bits)
        self.loops = 0  # 2**24 us loops so far
        self.base = 0  # time of the last TIME_HIGH, loops included
        self.time = 0  # current event time
        self.y = 0
        self.base_x = 0
        self.vect_pol = 0
        self.triggers = np.zeros(0, dtype=TRIGGER_DTYPE)  # the last chunk's trigger edges

    def decode(self, chunk: bytes) -> np.ndarray:
        """The CD events of the whole words in the pending bytes plus ``chunk``."""
        w, start = self._words.split(chunk)
        return self._decode_words(self, w, start)

    def finish(self) -> None:
        """The end of the data: raises if it ends inside a word."""
        self._words.finish()
