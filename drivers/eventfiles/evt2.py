"""Prophesee EVT 2.0 decoder: 32-bit little-endian words, type in bits 31..28.

Word types: 0x0 CD_OFF / 0x1 CD_ON (time low 6 bits in 27..22, x in 21..11, y in 10..0),
0x8 EVT_TIME_HIGH (the upper 28 bits of a 34-bit time in us), 0xA EXT_TRIGGER (time low in
27..22, id in 12..8, value bit 0), 0xE OTHERS and 0xF CONTINUED (skipped). A TIME_HIGH that
falls back by more than half its range counts one loop of 2**34 us.

Events before the first TIME_HIGH have no time and are dropped (as OpenEB does).
"""

from __future__ import annotations

import numpy as np

from ..event_records import EVENT_DTYPE
from ._common import TRIGGER_DTYPE, WordSplitter, check_geometry, ffill_at, unknown_word_error

CD_OFF, CD_ON, TIME_HIGH, EXT_TRIGGER, OTHERS, CONTINUED = 0x0, 0x1, 0x8, 0xA, 0xE, 0xF
_KNOWN = np.zeros(16, dtype=bool)
_KNOWN[[CD_OFF, CD_ON, TIME_HIGH, EXT_TRIGGER, OTHERS, CONTINUED]] = True
_TIME_LOOP = 1 << 34
_LOOP_THRESHOLD = 1 << 27


def triggers(
    is_trigger: np.ndarray,
    ok_from: int,
    words: np.ndarray,
    is_th: np.ndarray,
    bases: np.ndarray,
    base: int,
) -> np.ndarray:
    """External trigger edges from EVT 2.0 trigger words (also the upper halves of EVT 2.1's):
    value in bit 0, channel in bits 8-12, time low bits in 22-27 on the running time base."""
    at = np.flatnonzero(is_trigger)
    at = at[at >= ok_from]
    wt = words[at]
    tr = np.empty(len(at), dtype=TRIGGER_DTYPE)
    tr["p"] = wt & 1
    tr["id"] = (wt >> 8) & 0x1F
    tr["t"] = ffill_at(is_th, bases, base, at) + ((wt >> 22) & 0x3F)
    return tr


def time_bases(decoder, is_th: np.ndarray, words: np.ndarray, loop_fall: int):
    """The TIME_HIGH words of a chunk of EVT 2.0 words (or EVT 2.1's upper halves):
    (their 28-bit values, the loop count at each, the time base in us at each, the index
    from which events have a time). A fall of at least ``loop_fall`` from one TIME_HIGH to
    the next is a loop of the 2^34 us counter; the decoder's carried state starts it."""
    high = (words[is_th] & 0x0FFFFFFF).astype(np.int64)
    if not len(high):
        return high, high, high, 0 if decoder.have_time else len(words)
    prev = np.empty_like(high)
    prev[0] = decoder.time_high if decoder.have_time else high[0]
    prev[1:] = high[:-1]
    loops = decoder.loops + np.cumsum(prev - high >= loop_fall)
    bases = (high << 6) + loops * _TIME_LOOP
    return high, loops, bases, 0 if decoder.have_time else int(np.argmax(is_th))


def carry_time(decoder, high: np.ndarray, loops: np.ndarray, bases: np.ndarray) -> None:
    """Keep the last TIME_HIGH of a chunk (its value, loop count and time base) for the next."""
    if len(high):
        decoder.have_time = True
        decoder.time_high = int(high[-1])
        decoder.loops = int(loops[-1])
        decoder.base = int(bases[-1])


class Evt2Decoder:
    """Decode EVT 2.0 data chunk by chunk; the state carries over between chunks."""

    word_size = 4

    def __init__(self, path="<stream>", data_offset: int = 0, width=None, height=None) -> None:
        self.path = path
        self._words = WordSplitter(path, data_offset, "<u4", "EVT2")
        self.width, self.height = width, height
        self.have_time = False
        self.time_high = 0
        self.loops = 0
        self.base = 0
        self.triggers = np.zeros(0, dtype=TRIGGER_DTYPE)

    def decode(self, chunk: bytes) -> np.ndarray:
        """The CD events of the whole words in the pending bytes plus ``chunk``."""
        return self._decode_words(*self._words.split(chunk))

    def finish(self) -> None:
        """The end of the data: raises if it ends inside a word."""
        self._words.finish()

    def _decode_words(self, w: np.ndarray, start: int) -> np.ndarray:
        typ = (w >> 28).astype(np.uint8)
        bad = ~_KNOWN[typ]
        if bad.any():
            i = int(np.argmax(bad))
            raise unknown_word_error(self.path, start + 4 * i, "EVT2", int(typ[i]))
        is_th = typ == TIME_HIGH
        high, loops, bases, ok_from = time_bases(self, is_th, w, _LOOP_THRESHOLD + 1)

        ev = np.flatnonzero(typ <= CD_ON)
        ev = ev[ev >= ok_from]
        we = w[ev]
        out = np.empty(len(ev), dtype=EVENT_DTYPE)
        x, y = (we >> 11) & 0x7FF, we & 0x7FF
        check_geometry(self.path, x, y, self.width, self.height, lambda i: start + 4 * int(ev[i]))
        out["x"], out["y"] = x, y
        out["p"] = typ[ev]
        out["t"] = ffill_at(is_th, bases, self.base, ev) + ((we >> 22) & 0x3F)

        self.triggers = triggers(typ == EXT_TRIGGER, ok_from, w, is_th, bases, self.base)
        carry_time(self, high, loops, bases)
        return out
