"""Vectorised EVT 3.0 encoding of one batch of time-sorted events (see evt3_writer.py).

Each event gets the words that must precede it (TIME_HIGH, TIME_LOW, ADDR_Y when they change)
and its own word (ADDR_X), or, for a run of at least three events with the same time, row and
polarity whose x rise inside one 12-pixel window, one VECT_12 (or VECT_8) word for the whole
run (after a VECT_BASE_X unless it continues the previous window of the same run). Word counts
per event give each word's place; the words are then scattered there in a few passes. Event
order is kept, so a decoder gives back exactly the written array.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TIME_HIGH, TIME_LOW, ADDR_Y, ADDR_X, VECT_BASE_X = 0x8000, 0x6000, 0x0000, 0x2000, 0x3000
VECT_12, VECT_8 = 0x4000, 0x5000
_LOOP_HIGHS = 1 << 12  # TIME_HIGH values per 2**24 us loop
#: A window holding this many events is written as a vector word (two words with its base).
_MIN_VECTOR_EVENTS = 3


@dataclass
class EncoderState:
    """What the words written so far leave a decoder with."""

    high: int = 0  # absolute TIME_HIGH (t >> 12, loops included) last written
    t: int = -1  # time last written (-1: none yet)
    y: int = -1  # row last written (-1: none yet)


def _time_high_words(prev_high: int, high: int) -> list[int]:
    """TIME_HIGH words from ``prev_high`` to ``high`` (absolute, in 4096 us steps).

    Crossing a 2**24 us loop boundary, 4095 then 0 is written for each boundary so that a
    decoder sees the counter fall back by the whole range and counts exactly one loop each.
    """
    words = []
    for loop in range(prev_high // _LOOP_HIGHS + 1, high // _LOOP_HIGHS + 1):
        words += [TIME_HIGH | 0xFFF, TIME_HIGH]
        prev_high = loop * _LOOP_HIGHS
    if high != prev_high or not words:
        words.append(TIME_HIGH | (high & 0xFFF))
    return words


def encode(ev: np.ndarray, state: EncoderState) -> np.ndarray:
    """The EVT3 words of ``ev`` (EVENT_DTYPE, sorted by t, t >= state.t), updating ``state``."""
    n = len(ev)
    if n == 0:
        return np.zeros(0, dtype="<u2")
    t = ev["t"].astype(np.int64)
    x = ev["x"].astype(np.int64)
    y = ev["y"].astype(np.int64)
    p = ev["p"].astype(np.int64) & 1
    high = t >> 12
    prev_t = np.empty(n, np.int64)
    prev_t[0], prev_t[1:] = state.t, t[:-1]
    prev_y = np.empty(n, np.int64)
    prev_y[0], prev_y[1:] = state.y, y[:-1]
    prev_high = np.empty(n, np.int64)
    prev_high[0], prev_high[1:] = state.high, high[:-1]
    new_t = t != prev_t
    new_high = high != prev_high
    new_y = y != prev_y

    # Runs: same t, y, p as the previous event and a larger x. Windows: runs cut at x // 12.
    same_run = ~new_t & ~new_y
    same_run[1:] &= (p[1:] == p[:-1]) & (x[1:] > x[:-1])
    same_run[0] = False
    win = x // 12
    group_start = ~same_run
    group_start[1:] |= win[1:] != win[:-1]
    gs = np.flatnonzero(group_start)
    g_count = np.diff(np.append(gs, n))
    g_vec = g_count >= _MIN_VECTOR_EVENTS
    g_win = win[gs]
    g_mask = np.bitwise_or.reduceat(np.left_shift(1, x - 12 * win), gs)
    # A vector window continues the previous one (no new base) when it is the next window of
    # the same run and the previous was a vector too.
    g_run_cont = same_run[gs]
    chained = np.zeros(len(gs), bool)
    chained[1:] = g_vec[1:] & g_vec[:-1] & g_run_cont[1:] & (g_win[1:] == g_win[:-1] + 1)
    # VECT_8 (the same size) where no window continues from it and its bits fit.
    next_chained = np.append(chained[1:], False)
    use8 = g_vec & ~next_chained & (g_mask < 256)

    # Words per event: time-high words, TIME_LOW, ADDR_Y, then its own (0 inside a vector).
    ev_vec = np.repeat(g_vec, g_count)
    own = np.where(ev_vec, 0, 1)
    own[gs[g_vec]] = np.where(chained[g_vec], 1, 2)
    is_wrap = new_high & ((high >> 12) != (prev_high >> 12))
    wraps = np.flatnonzero(is_wrap)
    n_high = new_high.astype(np.int64)
    extra_high = {int(i): _time_high_words(int(prev_high[i]), int(high[i])) for i in wraps}
    for i, words in extra_high.items():
        n_high[i] = len(words)
    counts = n_high + new_t + new_y + own
    first = np.cumsum(counts) - counts
    out = np.empty(int(counts.sum()), dtype="<u2")

    plain_high = np.flatnonzero(new_high & ~is_wrap)
    out[first[plain_high]] = TIME_HIGH | (high[plain_high] & 0xFFF)
    for i, words in extra_high.items():
        out[first[i] : first[i] + len(words)] = words
    pos = first + n_high
    i_t = np.flatnonzero(new_t)
    out[pos[i_t]] = TIME_LOW | (t[i_t] & 0xFFF)
    pos += new_t
    i_y = np.flatnonzero(new_y)
    out[pos[i_y]] = ADDR_Y | y[i_y]
    pos += new_y
    single = np.flatnonzero(~ev_vec)
    out[pos[single]] = ADDR_X | (p[single] << 11) | x[single]
    vg = gs[g_vec]
    base = vg[~chained[g_vec]]
    out[pos[base]] = VECT_BASE_X | (p[base] << 11) | (12 * win[base])
    kind = np.where(use8[g_vec], VECT_8, VECT_12)
    out[pos[vg] + own[vg] - 1] = kind | g_mask[g_vec]

    state.high, state.t, state.y = int(high[-1]), int(t[-1]), int(y[-1])
    return out
