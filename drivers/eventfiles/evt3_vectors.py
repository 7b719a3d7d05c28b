"""Lookup tables and helpers for the EVT 3.0 decoder's hot path (see evt3.py).

Everything here works on whole 16-bit words through precomputed tables, so that the decoder
makes as few passes over a chunk as it can: per-word numpy passes dominate its cost.
"""

from __future__ import annotations

import numpy as np

_ALL_WORDS = np.arange(1 << 16, dtype=np.uint32)
_TYPE = _ALL_WORDS >> 12
_MASK = np.where(_TYPE == 0x5, _ALL_WORDS & 0xFF, _ALL_WORDS & 0xFFF)  # vector bit masks
_POPCOUNT_12 = np.unpackbits(
    np.arange(4096, dtype="<u2").view(np.uint8).reshape(-1, 2), axis=1, bitorder="little"
).sum(axis=1, dtype=np.int64)

#: Events per word, by the whole word: 1 for ADDR_X (0x2), the number of set mask bits for
#: VECT_12 (0x4, 12 bits) and VECT_8 (0x5, 8 bits), 0 for every other word.
EVENTS_PER_WORD = np.where(
    _TYPE == 0x2, 1, np.where((_TYPE == 0x4) | (_TYPE == 0x5), _POPCOUNT_12[_MASK & 0xFFF], 0)
).astype(np.uint8)

#: For a 12-bit mask m and rank r: the position of m's r-th set bit (lowest first); 0 past them.
_BITPOS = np.zeros((4096, 12), dtype=np.uint16)
_m, _b = np.nonzero((np.arange(4096)[:, None] >> np.arange(12)) & 1)
_BITPOS[_m, np.arange(len(_m)) - (np.cumsum(_POPCOUNT_12) - _POPCOUNT_12)[_m]] = _b
del _m, _b

#: Unknown word types 0x1, 0x9, 0xB, 0xC and 0xD as bits of a 16-bit set.
UNKNOWN_TYPES = np.uint16((1 << 0x1) | (1 << 0x9) | (1 << 0xB) | (1 << 0xC) | (1 << 0xD))


def vector_masks(words: np.ndarray) -> np.ndarray:
    """The event bit masks of VECT_12 / VECT_8 words (12 / 8 low bits)."""
    return _MASK[words].astype(np.uint16)


def expand_masks(masks: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The positions of each mask's set bits, mask after mask, lowest bit first.

    ``counts`` is each mask's number of set bits (0 for masks to skip). A table of bit
    positions by (mask, rank) avoids expanding every mask into 12 booleans first.
    """
    counts = counts.astype(np.int64)
    rows = np.repeat(np.arange(len(masks)), counts)
    first = np.cumsum(counts) - counts
    rank = np.arange(len(rows)) - first[rows]
    return _BITPOS[masks[rows], rank]


def last_index_fill(mask: np.ndarray, ramp: np.ndarray) -> np.ndarray:
    """At each word: 1 + the index of the latest word at or before it where ``mask`` is True,
    or 0 where there is none (index 0 of a value table then holds the carried-in state).

    ``ramp`` is ``arange(1, len(mask) + 1)``; a running maximum of ``ramp * mask`` is a
    forward fill of indices in two fast passes (no cumsum, no boolean compaction).
    """
    idx = ramp * mask
    return np.maximum.accumulate(idx, out=idx)
