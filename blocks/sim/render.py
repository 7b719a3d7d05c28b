"""Light on the pixels near stars, over the times of one simulation window.

Only pixels within a few PSF widths of a star (over the whole window) are computed; the
rest of the sensor sees the flat background. Star boxes move only when a star crosses a
pixel boundary, so the pixel bookkeeping is reused from one window to the next.
"""

from __future__ import annotations

import math

import numpy as np

from ultrafine.blocks.sim.psf import pixel_fractions


class StarRenderer:
    """Renders stars into the pixels of their boxes; keeps the box layout between calls."""

    def __init__(self, sigma_px: float, width: int, height: int, background_e_per_s: float) -> None:
        self.sigma, self.width, self.height = sigma_px, width, height
        self.background = background_e_per_s
        self.reach = int(math.ceil(4.0 * sigma_px))
        self._key: tuple | None = None
        self._slot: np.ndarray | None = None

    def __call__(self, x: np.ndarray, y: np.ndarray, flux: np.ndarray):
        """(flat pixel indices, intensity in e-/s of shape (n_times, n_pixels)) for star
        positions ``x``, ``y`` of shape (n_times, n_stars)."""
        n_t = x.shape[0]
        x_lo = np.floor(x.min(axis=0)).astype(np.int64) - self.reach
        y_lo = np.floor(y.min(axis=0)).astype(np.int64) - self.reach
        bw = int((np.ceil(x.max(axis=0)).astype(np.int64) - x_lo).max()) + self.reach + 1
        bh = int((np.ceil(y.max(axis=0)).astype(np.int64) - y_lo).max()) + self.reach + 1
        key = (x_lo.tobytes(), y_lo.tobytes(), bw, bh)
        if key != self._key:
            self._layout(x_lo, y_lo, bw, bh)
            self._key = key
        # the box corners broadcast over the times inside pixel_fractions
        fx = pixel_fractions(x, x_lo[None, :], bw, self.sigma)  # (t, s, bw)
        fy = pixel_fractions(y, y_lo[None, :], bh, self.sigma)  # (t, s, bh)
        light = (flux[None, :, None, None] * fy[:, :, :, None] * fx[:, :, None, :]).reshape(n_t, -1)
        if self._take is not None:
            light = light[:, self._take]
        if self._inverse is not None:  # boxes overlap: add up the stars on shared pixels
            m = self.idx.size
            rows = (np.arange(n_t)[:, None] * m + self._inverse[None, :]).ravel()
            light = np.bincount(rows, weights=light.ravel(), minlength=n_t * m).reshape(n_t, m)
        return self.idx, light + self.background

    def _layout(self, x_lo: np.ndarray, y_lo: np.ndarray, bw: int, bh: int) -> None:
        px = x_lo[:, None, None] + np.arange(bw)[None, None, :]
        py = y_lo[:, None, None] + np.arange(bh)[None, :, None]
        flat = (py * self.width + px).ravel()
        inside = ((px >= 0) & (px < self.width) & (py >= 0) & (py < self.height)).ravel()
        self._take = None if inside.all() else np.flatnonzero(inside)
        if self._take is not None:
            flat = flat[self._take]
        if _boxes_overlap(x_lo, y_lo, bw, bh):
            self.idx, self._inverse = self._dedupe(flat)
        else:
            self.idx, self._inverse = flat, None

    def _dedupe(self, flat: np.ndarray):
        """(distinct pixels, index of each entry's pixel among them), without sorting: a
        sensor-sized scratch map remembers one entry per pixel (np.unique sorts, 3x slower)."""
        if self._slot is None:
            self._slot = np.full(self.width * self.height, -1, dtype=np.int64)
        k = np.arange(flat.size)
        self._slot[flat] = k  # where pixels repeat, the last entry wins
        rep = self._slot[flat]
        self._slot[flat] = -1
        is_rep = rep == k
        compact = np.cumsum(is_rep) - 1
        return flat[is_rep], compact[rep]


def _boxes_overlap(x_lo: np.ndarray, y_lo: np.ndarray, bw: int, bh: int) -> bool:
    ox = np.abs(x_lo[:, None] - x_lo[None, :]) < bw
    oy = np.abs(y_lo[:, None] - y_lo[None, :]) < bh
    both = ox & oy
    np.fill_diagonal(both, False)
    return bool(both.any())
