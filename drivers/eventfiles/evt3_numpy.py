"""The numpy backend of the EVT 3.0 decoder (``evt3.py`` describes the word types).

Vectorised over a chunk's words: a few full-length passes (running maxima for the latest time
and ADDR_Y word before each word, a table look-up of events per word, one ``np.repeat`` giving
the word of each event) and the rest on the few time and vector words only.
"""

from __future__ import annotations

import numpy as np

from ..event_records import EVENT_DTYPE
from ._common import TRIGGER_DTYPE, check_geometry, ffill_at, unknown_word_error
from .evt3_vectors import (
    EVENTS_PER_WORD,
    UNKNOWN_TYPES,
    expand_masks,
    last_index_fill,
    vector_masks,
)

ADDR_Y, ADDR_X, VECT_BASE_X, VECT_12, VECT_8 = 0x0, 0x2, 0x3, 0x4, 0x5
TIME_LOW, TIME_HIGH, EXT_TRIGGER = 0x6, 0x8, 0xA
_TIME_LOOP = 1 << 24
#: A TIME_HIGH this much (in 4096 us steps) below the last one means the counter wrapped.
_LOOP_THRESHOLD = 4095 - 10


def decode_words(dec, w: np.ndarray, start: int) -> np.ndarray:
    """The events of the words ``w`` (first at byte ``start``) for the decoder ``dec``, whose
    state attributes and ``triggers`` are updated."""
    n = len(w)
    if n == 0:
        dec.triggers = np.zeros(0, dtype=TRIGGER_DTYPE)
        return np.zeros(0, dtype=EVENT_DTYPE)
    typ = w >> 12
    if ((UNKNOWN_TYPES >> typ) & 1).any():
        i = int(np.argmax((UNKNOWN_TYPES >> typ) & 1))
        raise unknown_word_error(dec.path, start + 2 * i, "EVT3", int(typ[i]))
    # Per-word passes dominate the cost, so the full-length work is: two running maxima
    # (the latest ADDR_Y and time word before each word), one table look-up (events per
    # word), one np.repeat (the word of each event) and the gathers into the output.
    # Everything else runs on the few time and vector words only.
    ramp = np.arange(1, n + 1, dtype=np.int32 if n < 2**31 - 1 else np.int64)

    # Time: TIME_HIGH sets the base (with loops), TIME_LOW adds the low bits to it.
    is_th = typ == TIME_HIGH
    is_time = is_th | (typ == TIME_LOW)
    tw = np.flatnonzero(is_time)
    tw_val = (w[tw] & 0x0FFF).astype(np.int64)
    th_in_tw = is_th[tw]
    high = tw_val[th_in_tw]
    if len(high):
        prev = np.empty_like(high)
        prev[0] = dec.time_high if dec.have_time else high[0]
        prev[1:] = high[:-1]
        loops = dec.loops + np.cumsum(prev - high >= _LOOP_THRESHOLD)
        bases = (high << 12) + loops * _TIME_LOOP
    else:
        loops = bases = high
    base_at = ffill_at(th_in_tw, bases, dec.base, np.arange(len(tw)))
    tvals = np.where(th_in_tw, base_at, base_at + tw_val)
    # Words before the first TIME_HIGH have no time base: their events are dropped.
    time_ok_from = 0 if dec.have_time else (int(tw[np.argmax(th_in_tw)]) if len(high) else n)
    # Value tables indexed by 1 + word index, slot 0 holding the carried-in state.
    t_table = np.empty(n + 1, dtype=np.int64)
    t_table[0] = dec.time
    t_table[1 + tw] = tvals
    t_at = last_index_fill(is_time, ramp)

    # Vector base x: VECT_BASE_X sets it, each VECT_12 / VECT_8 advances it by 12 / 8.
    vw = np.flatnonzero((typ - VECT_BASE_X) <= VECT_8 - VECT_BASE_X)  # 0x3..0x5 words
    vwords = w[vw]
    vt = vwords >> 12
    is_bx = vt == VECT_BASE_X
    inc = np.where(vt == VECT_12, 12, np.where(vt == VECT_8, 8, 0)).astype(np.int64)
    ci = np.cumsum(inc) - inc  # advance before each word
    keys = (vwords[is_bx] & 0x7FF).astype(np.int64) - ci[is_bx]
    bx_pol = ((vwords[is_bx] >> 11) & 1).astype(np.uint8)
    is_vec = ~is_bx
    vec = vw[is_vec]
    ok = vec >= time_ok_from
    vec, vec_words = vec[ok], vwords[is_vec][ok]
    vec_base = ffill_at(is_bx, keys, dec.base_x, np.flatnonzero(is_vec)[ok]) + ci[is_vec][ok]
    vec_pol = ffill_at(is_bx, bx_pol, dec.vect_pol, np.flatnonzero(is_vec)[ok])

    # The word of each event: ADDR_X words give one, vectors one per set mask bit.
    counts = EVENTS_PER_WORD.take(w)
    counts[:time_ok_from] = 0
    word_of = np.repeat(ramp, counts)  # 1 + word index, as in the value tables
    word0 = word_of - 1
    out = np.empty(len(word_of), dtype=EVENT_DTYPE)
    out["t"] = t_table.take(t_at.take(word0))
    y_table = np.empty(n + 1, dtype=np.uint16)
    y_table[0] = dec.y
    y_table[1:] = w & 0x7FF
    y_at = last_index_fill(typ == ADDR_Y, ramp)
    y_out = y_table.take(y_at.take(word0))
    out["y"] = y_out
    # ADDR_X words hold x and polarity; put the vectors' base x and polarity in their place.
    xw = w & 0x7FF
    pw = ((w >> 11) & 1).astype(np.uint8)
    xw[vec] = vec_base
    pw[vec] = vec_pol
    x_out = xw.take(word0)
    if len(vec):
        cols = expand_masks(vector_masks(vec_words), counts.take(vec))
        vpos = np.flatnonzero((typ.take(word0) - VECT_12) <= VECT_8 - VECT_12)  # vector events
        x_out[vpos] += cols
    check_geometry(
        dec.path, x_out, y_out, dec.width, dec.height, lambda i: start + 2 * int(word0[i])
    )
    out["x"] = x_out
    out["p"] = pw.take(word0)

    # Triggers.
    trig = np.flatnonzero(typ == EXT_TRIGGER)
    trig = trig[trig >= time_ok_from]
    tr = np.empty(len(trig), dtype=TRIGGER_DTYPE)
    tr["p"] = w[trig] & 1
    tr["id"] = (w[trig] >> 8) & 0xF
    tr["t"] = t_table.take(t_at.take(trig))
    dec.triggers = tr

    # Carry the state into the next chunk.
    if len(high):
        dec.have_time = True
        dec.time_high = int(high[-1])
        dec.loops = int(loops[-1])
        dec.base = int(bases[-1])
    if len(tw) and dec.have_time:
        dec.time = int(tvals[-1])
    dec.y = int(y_table[y_at[-1]])
    if len(keys):
        dec.base_x = int(keys[-1])
        dec.vect_pol = int(bx_pol[-1])
    if len(ci):
        dec.base_x += int(ci[-1] + inc[-1])
    return out
