"""Prophesee EVT 2.1 decoder: 64-bit words, type in the word's 4 top bits.

As a little-endian 64-bit word (OpenEB's ``EVT21`` layout; ``endianness=legacy`` in the
header's format line swaps the two 32-bit halves, as IMX636 sends them): 0x0 EVT_NEG /
0x1 EVT_POS (time low 6 bits in 59..54, x in 53..43, y in 42..32, and in 31..0 a mask of the
32 pixels x + 0 .. x + 31 of row y that fired), 0x8 EVT_TIME_HIGH (the upper 28 bits of a
34-bit time in 59..32), 0xA EXT_TRIGGER (time low in 59..54, id in 44..40, value bit 32),
0xE OTHERS and 0xF CONTINUED (skipped). As in OpenEB, a TIME_HIGH falling back from its
largest value to 0 counts one loop of 2**34 us.

Events before the first TIME_HIGH have no time and are dropped (as OpenEB does).
"""

from __future__ import annotations

import numpy as np

from ..event_records import EVENT_DTYPE
from ._common import TRIGGER_DTYPE, WordSplitter, check_geometry, ffill_at, unknown_word_error
from .evt2 import carry_time, time_bases, triggers

EVT_NEG, EVT_POS, TIME_HIGH, EXT_TRIGGER, OTHERS, CONTINUED = 0x0, 0x1, 0x8, 0xA, 0xE, 0xF
_KNOWN = np.zeros(16, dtype=bool)
_KNOWN[[EVT_NEG, EVT_POS, TIME_HIGH, EXT_TRIGGER, OTHERS, CONTINUED]] = True
_LOOP_THRESHOLD = (1 << 28) - 1  # OpenEB: a fall of the whole range is a loop
_BITS = np.arange(32, dtype=np.uint64)


class Evt21Decoder:
    """Decode EVT 2.1 data chunk by chunk; the state carries over between chunks."""

    word_size = 8

    def __init__(
        self, path="<stream>", data_offset: int = 0, width=None, height=None, legacy=False
    ) -> None:
        self.path = path
        self._words = WordSplitter(path, data_offset, "<u8", "EVT 2.1")
        self.width, self.height = width, height
        self.legacy = legacy
        self.have_time = False
        self.time_high = 0
        self.loops = 0
        self.base = 0
        self.triggers = np.zeros(0, dtype=TRIGGER_DTYPE)

    def decode(self, chunk: bytes) -> np.ndarray:
        """The CD events of the whole words in the pending bytes plus ``chunk``."""
        w, start = self._words.split(chunk)
        if self.legacy:
            w = (w >> np.uint64(32)) | (w << np.uint64(32))
        return self._decode_words(w, start)

    def finish(self) -> None:
        """The end of the data: raises if it ends inside a word."""
        self._words.finish()

    def _decode_words(self, w: np.ndarray, start: int) -> np.ndarray:
        hi = (w >> np.uint64(32)).astype(np.uint32)
        typ = (hi >> 28).astype(np.uint8)
        bad = ~_KNOWN[typ]
        if bad.any():
            i = int(np.argmax(bad))
            raise unknown_word_error(self.path, start + 8 * i, "EVT 2.1", int(typ[i]))
        is_th = typ == TIME_HIGH
        high, loops, bases, ok_from = time_bases(self, is_th, hi, _LOOP_THRESHOLD)

        cd = np.flatnonzero(typ <= EVT_POS)
        cd = cd[cd >= ok_from]
        # One event per set bit of each word's 32-pixel mask, lowest bit (smallest x) first.
        bits = ((w[cd, None] >> _BITS) & np.uint64(1)).astype(bool)
        row, col = np.nonzero(bits)
        word = cd[row]
        hw = hi[word]
        out = np.empty(len(word), dtype=EVENT_DTYPE)
        x = ((hw >> 11) & 0x7FF) + col
        y = hw & 0x7FF
        check_geometry(self.path, x, y, self.width, self.height, lambda i: start + 8 * word[i])
        out["x"], out["y"] = x, y
        out["p"] = typ[word]
        out["t"] = ffill_at(is_th, bases, self.base, word) + ((hw >> 22) & 0x3F)

        self.triggers = triggers(typ == EXT_TRIGGER, ok_from, hi, is_th, bases, self.base)
        carry_time(self, high, loops, bases)
        return out
