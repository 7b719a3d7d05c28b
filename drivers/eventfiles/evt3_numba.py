"""The compiled EVT 3.0 backend: one numba-compiled pass over the words of a chunk.

It produces the same events, triggers and carried state as the numpy backend
(``evt3_numpy.py``; the word types are described in ``evt3.py``). The loop reads only the word
array and writes only into arrays sized beforehand by a counting pass, so garbage input can
neither crash nor hang it: an unknown word type or an event outside the geometry comes back as
an error code with the word's index, raised here with its byte offset. Importing this module
imports numba (a core dependency; ``ULTRAFINE_NO_NUMBA=1`` picks the numpy twin); functions
are compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..event_records import EVENT_DTYPE
from ._common import TRIGGER_DTYPE, geometry_error, unknown_word_error
from .evt3_vectors import EVENTS_PER_WORD

#: State slots, in the order ``Evt3Decoder`` packs its attributes.
STATE = ("have_time", "time_high", "loops", "base", "time", "y", "base_x", "vect_pol")
_NO_LIMIT = 1 << 40
#: Unknown word types 0x1, 0x9, 0xB, 0xC and 0xD as bits.
_UNKNOWN = (1 << 0x1) | (1 << 0x9) | (1 << 0xB) | (1 << 0xC) | (1 << 0xD)
_LOOP_THRESHOLD = 4095 - 10  # as in evt3_numpy.py


@njit(cache=True, nogil=True)
def _count(w, per_word):
    """(upper bound of the events, number of EXT_TRIGGER words)."""
    events = 0
    triggers = 0
    for i in range(w.shape[0]):
        v = w[i]
        events += per_word[v]
        triggers += (v >> 12) == 0xA
    return events, triggers


@njit(cache=True, nogil=True)
def _decode(w, st, width, height, xs, ys, ps, ts, tr_p, tr_id, tr_t):
    """Decode ``w`` into the output arrays, updating the state ``st`` in place.

    Returns (events, triggers, error kind, word index, x, y): error kind 0 for none, 1 for an
    unknown word type (decoding stops there), 2 for an event outside ``width`` x ``height``.
    """
    have_time, time_high, loops, base = st[0], st[1], st[2], st[3]
    t, y, base_x, vect_pol = st[4], st[5], st[6], st[7]
    k = 0
    nt = 0
    bad, bad_x, bad_y = -1, 0, 0
    for i in range(w.shape[0]):
        v = np.int64(w[i])
        typ = v >> 12
        if typ == 0x2:  # ADDR_X: one event
            if have_time:
                x = v & 0x7FF
                if bad < 0 and (x >= width or y >= height):
                    bad, bad_x, bad_y = i, x, y
                xs[k] = x
                ys[k] = y
                ps[k] = (v >> 11) & 1
                ts[k] = t
                k += 1
        elif typ == 0x0:  # ADDR_Y
            y = v & 0x7FF
        elif typ == 0x6:  # TIME_LOW
            if have_time:
                t = base + (v & 0xFFF)
        elif typ == 0x4 or typ == 0x5:  # VECT_12 / VECT_8
            mask = v & 0xFFF if typ == 0x4 else v & 0xFF
            if have_time:
                j = 0
                while mask != 0 and j < 12:
                    if mask & 1:
                        x = (base_x + j) & 0xFFFF
                        if bad < 0 and (x >= width or y >= height):
                            bad, bad_x, bad_y = i, x, y
                        xs[k] = x
                        ys[k] = y
                        ps[k] = vect_pol
                        ts[k] = t
                        k += 1
                    mask >>= 1
                    j += 1
            base_x += 12 if typ == 0x4 else 8
        elif typ == 0x3:  # VECT_BASE_X
            base_x = v & 0x7FF
            vect_pol = (v >> 11) & 1
        elif typ == 0x8:  # TIME_HIGH
            high = v & 0xFFF
            if have_time and time_high - high >= _LOOP_THRESHOLD:
                loops += 1
            time_high = high
            have_time = 1
            base = (high << 12) + (loops << 24)
            t = base
        elif typ == 0xA:  # EXT_TRIGGER
            if have_time:
                tr_p[nt] = v & 1
                tr_id[nt] = (v >> 8) & 0xF
                tr_t[nt] = t
                nt += 1
        elif (_UNKNOWN >> typ) & 1:
            return k, nt, 1, i, 0, 0
        # 0x7, 0xE, 0xF (CONTINUED, OTHERS): skipped.
    st[0], st[1], st[2], st[3] = have_time, time_high, loops, base
    st[4], st[5], st[6], st[7] = t, y, base_x, vect_pol
    if bad >= 0:
        return k, nt, 2, bad, bad_x, bad_y
    return k, nt, 0, 0, 0, 0


def decode_words(dec, w: np.ndarray, start: int) -> np.ndarray:
    """The events of the words ``w`` (first at byte ``start``) for the decoder ``dec``, whose
    state attributes (``STATE``) and ``triggers`` are updated as the numpy backend does."""
    n_ev, n_tr = _count(w, EVENTS_PER_WORD)
    out = np.empty(n_ev, dtype=EVENT_DTYPE)
    tr = np.empty(n_tr, dtype=TRIGGER_DTYPE)
    st = np.array([int(getattr(dec, name)) for name in STATE], dtype=np.int64)
    width = _NO_LIMIT if dec.width is None or dec.height is None else int(dec.width)
    height = _NO_LIMIT if dec.width is None or dec.height is None else int(dec.height)
    k, nt, err, i, x, y = _decode(
        w, st, width, height, out["x"], out["y"], out["p"], out["t"], tr["p"], tr["id"], tr["t"]
    )
    if err == 1:
        raise unknown_word_error(dec.path, start + 2 * i, "EVT3", int(w[i]) >> 12)
    if err == 2:
        raise geometry_error(dec.path, start + 2 * i, x, y, width, height)
    for name, value in zip(STATE, st.tolist(), strict=True):
        setattr(dec, name, value)
    dec.have_time = bool(dec.have_time)
    dec.triggers = tr[:nt]
    return out[:k] if k < n_ev else out
