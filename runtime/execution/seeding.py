"""Random generators for blocks: one independent, reproducible stream per block."""

from __future__ import annotations

import zlib

import numpy as np


def block_rng(seed: int, block_name: str) -> np.random.Generator:
    """The generator of block ``block_name`` in a graph seeded with ``seed``.

    crc32 of the name, not hash(): Python salts string hashes per process, and the stream
    must be the same in every process and on every run.
    """
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(block_name.encode())]))
