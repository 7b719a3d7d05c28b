"""Prophesee EVT 3.0 decoder: 16-bit little-endian words, type in bits 15..12.

Word types: 0x0 ADDR_Y (y in 10..0), 0x2 ADDR_X (x in 10..0, polarity bit 11: one event),
0x3 VECT_BASE_X (base x and polarity for vectors), 0x4 VECT_12 / 0x5 VECT_8 (a bit mask of
events at base x + bit, then base x advances by 12 / 8), 0x6 TIME_LOW and 0x8 TIME_HIGH (low and
high 12 bits of a 24-bit time in us), 0xA EXT_TRIGGER (value bit 0, id 11..8), 0xE OTHERS and
0x7 / 0xF CONTINUED (skipped). The 24-bit time wraps every 16.7 s: as in OpenEB, a TIME_HIGH
that falls back by nearly the whole range counts one more loop of 2**24 us. A TIME_LOW only ever
sets the low bits under the current TIME_HIGH, so its own wraps add nothing.

Events before the first TIME_HIGH have no time and are dropped (as OpenEB does).
"""

from __future__ import annotations

import numpy as np

from ..messages.events import EVENT_DTYPE
from ._common import TRIGGER_DTYPE, ffill_at, last_or
from .errors import EventFileError

ADDR_Y, ADDR_X, VECT_BASE_X, VECT_12, VECT_8 = 0x0, 0x2, 0x3, 0x4, 0x5
TIME_LOW, CONTINUED_4, TIME_HIGH, EXT_TRIGGER, OTHERS, CONTINUED_12 = 0x6, 0x7, 0x8, 0xA, 0xE, 0xF
_KNOWN = np.zeros(16, dtype=bool)
_KNOWN[[ADDR_Y, ADDR_X, VECT_BASE_X, VECT_12, VECT_8, TIME_LOW, CONTINUED_4, TIME_HIGH]] = True
_KNOWN[[EXT_TRIGGER, OTHERS, CONTINUED_12]] = True

_TIME_LOOP = 1 << 24
#: A TIME_HIGH this much (in 4096 us steps) below the last one means the counter wrapped.
_LOOP_THRESHOLD = 4095 - 10
_BITS_U16 = np.arange(12, dtype=np.uint16)


class Evt3Decoder:
    """Decode EVT 3.0 data chunk by chunk; the state carries over between chunks."""

    word_size = 2

    def __init__(self, path="<stream>", data_offset: int = 0, width=None, height=None) -> None:
        self.path = path
        self.offset = data_offset  # file offset of the next word
        self.width, self.height = width, height
        self._rest = b""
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
        """The CD events of the whole words in ``self._rest + chunk``."""
        data = self._rest + bytes(chunk) if self._rest else chunk
        n = len(data) // 2
        self._rest = bytes(data[2 * n :])
        w = np.frombuffer(data, dtype="<u2", count=n)
        start = self.offset
        self.offset += 2 * n
        return self._decode_words(w, start)

    def finish(self) -> None:
        """The end of the data: raises if it ends inside a word."""
        if self._rest:
            raise EventFileError(
                self.path,
                self.offset,
                f"file ends inside a 16-bit EVT3 word ({len(self._rest)} byte)",
            )

    def _decode_words(self, w: np.ndarray, start: int) -> np.ndarray:
        if len(w) == 0:
            self.triggers = np.zeros(0, dtype=TRIGGER_DTYPE)
            return np.zeros(0, dtype=EVENT_DTYPE)
        typ = (w >> 12).astype(np.uint8)
        val = w & 0x0FFF
        bad = ~_KNOWN[typ]
        if bad.any():
            i = int(np.argmax(bad))
            raise EventFileError(
                self.path, start + 2 * i, f"not EVT3 data: unknown word type 0x{typ[i]:X}"
            )

        # Time: TIME_HIGH sets the base (with loops), TIME_LOW adds the low bits to it.
        is_th = typ == TIME_HIGH
        is_time = is_th | (typ == TIME_LOW)
        high = val[is_th].astype(np.int64)
        if len(high):
            prev = np.empty_like(high)
            prev[0] = self.time_high if self.have_time else high[0]
            prev[1:] = high[:-1]
            loops = self.loops + np.cumsum(prev - high >= _LOOP_THRESHOLD)
            bases = (high << 12) + loops * _TIME_LOOP
        else:
            loops = bases = high
        tw = np.flatnonzero(is_time)
        th_in_tw = is_th[tw]
        base_at = ffill_at(th_in_tw, bases, self.base, np.arange(len(tw)))
        tvals = np.where(th_in_tw, base_at, base_at + val[tw])
        # Which time words come after the first TIME_HIGH (earlier ones have no base).
        first_th = int(np.argmax(is_th)) if len(high) else len(w)
        time_ok_from = 0 if self.have_time else first_th

        # Vector base x: VECT_BASE_X sets it, each VECT_12 / VECT_8 advances it by 12 / 8.
        is_bx = typ == VECT_BASE_X
        inc = np.where(typ == VECT_12, 12, np.where(typ == VECT_8, 8, 0)).astype(np.int64)
        ci = np.cumsum(inc) - inc  # advance before each word
        bx_idx = np.flatnonzero(is_bx)
        keys = val[bx_idx].astype(np.int64) & 0x7FF
        keys -= ci[bx_idx]
        bx_pol = (val[bx_idx] >> 11).astype(np.uint8)

        is_ev = (typ == ADDR_X) | (typ == VECT_12) | (typ == VECT_8)
        ev = np.flatnonzero(is_ev)
        ev = ev[ev >= time_ok_from]
        is_y = typ == ADDR_Y
        ys = ffill_at(is_y, (val[is_y] & 0x7FF).astype(np.uint16), self.y, ev)
        ts = ffill_at(is_time, tvals, self.time, ev)
        et = typ[ev]
        ev_val = val[ev]
        single = et == ADDR_X
        vec = np.flatnonzero(~single)
        vmask = ev_val[vec] & np.where(et[vec] == VECT_8, 0xFF, 0xFFF).astype(np.uint16)
        bits = ((vmask[:, None] >> _BITS_U16) & 1).astype(bool)
        counts = np.ones(len(ev), dtype=np.int64)
        counts[vec] = bits.sum(axis=1)
        starts = np.cumsum(counts) - counts
        out = np.empty(int(counts.sum()), dtype=EVENT_DTYPE)
        ys_all = np.repeat(ys, counts)
        ts_all = np.repeat(ts, counts)
        out["y"] = ys_all
        out["t"] = ts_all
        s_idx = np.flatnonzero(single)
        s_pos = starts[s_idx]
        sv = ev_val[s_idx]
        out["x"][s_pos] = sv & 0x7FF
        out["p"][s_pos] = sv >> 11
        if len(vec):
            base_ev = ffill_at(is_bx, keys, self.base_x, ev[vec]) + ci[ev[vec]]
            pol_v = ffill_at(is_bx, bx_pol, self.vect_pol, ev[vec])
            rows, cols = np.nonzero(bits)
            vcount = counts[vec]
            rank = np.arange(len(rows)) - np.repeat(np.cumsum(vcount) - vcount, vcount)
            pos = starts[vec][rows] + rank
            out["x"][pos] = base_ev[rows] + cols
            out["p"][pos] = pol_v[rows]

        # Triggers.
        trig = np.flatnonzero(typ == EXT_TRIGGER)
        trig = trig[trig >= time_ok_from]
        tr = np.empty(len(trig), dtype=TRIGGER_DTYPE)
        tr["p"] = val[trig] & 1
        tr["id"] = (val[trig] >> 8) & 0xF
        tr["t"] = ffill_at(is_time, tvals, self.time, trig)
        self.triggers = tr

        # Carry the state into the next chunk.
        if len(high):
            self.have_time = True
            self.time_high = int(high[-1])
            self.loops = int(loops[-1])
            self.base = int(bases[-1])
        if len(tw) and self.have_time:
            self.time = int(tvals[-1])
        self.y = int(last_or(val[is_y], self.y) & 0x7FF)
        if len(bx_idx):
            self.base_x = int(keys[-1])
            self.vect_pol = int(bx_pol[-1])
        self.base_x = self.base_x + int(ci[-1] + inc[-1]) if len(ci) else self.base_x
        self.base_x = int(self.base_x)
        return out
