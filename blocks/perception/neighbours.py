"""Counting a pixel's neighbours in a sparse set of pixels, with a padded scratch grid."""

from __future__ import annotations

import numpy as np


class PixelGrid:
    """A (height + 2r) x (width + 2r) scratch grid: mark pixels, look up neighbourhoods,
    unmark. Marking and reading touch only the pixels involved, never the whole grid."""

    def __init__(self, width: int, height: int, radius: int = 1, dtype=np.uint32) -> None:
        """``dtype``: of the marks (a narrow one keeps the grid in cache: uint8 for 0/1)."""
        self.width, self.height, self.r = width, height, radius
        self.stride = width + 2 * radius
        self.grid = np.zeros((height + 2 * radius) * self.stride, dtype=dtype)
        d = np.arange(-radius, radius + 1)
        self.offsets = (d[:, None] * self.stride + d[None, :]).ravel()  # row-major k x k

    def flat(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return (y.astype(np.int64) + self.r) * self.stride + x.astype(np.int64) + self.r

    def unflat(self, f: np.ndarray):
        return f % self.stride - self.r, f // self.stride - self.r

    def mark(self, f: np.ndarray, value: np.ndarray | int = 1) -> None:
        self.grid[f] = value

    def clear(self, f: np.ndarray) -> None:
        self.grid[f] = 0

    def neighbourhood_sum(self, f: np.ndarray, include_centre: bool = True) -> np.ndarray:
        """Sum of the marked values in the (2r+1)^2 window around each flat index."""
        offsets = self.offsets if include_centre else self.offsets[self.offsets != 0]
        # one gather of the whole ((2r+1)^2, n) window, summed exactly in int64 (summing
        # down the columns is several times faster than along rows this short)
        return self.grid[offsets[:, None] + f].sum(axis=0, dtype=np.int64)

    def inside(self, f: np.ndarray) -> np.ndarray:
        x, y = self.unflat(f)
        return (x >= 0) & (x < self.width) & (y >= 0) & (y < self.height)
