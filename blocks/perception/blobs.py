"""Blob finding and measurement on sparse weighted pixels (no dense image, no labelling)."""

from __future__ import annotations

import numpy as np

BLOB_DTYPE = np.dtype(
    [
        ("x", "f8"),
        ("y", "f8"),
        ("weight", "f8"),
        ("n_pixels", "i4"),
        ("sigma_major", "f8"),
        ("sigma_minor", "f8"),
        ("t_mean", "f8"),
    ]
)
_DY, _DX = (d.ravel() for d in np.mgrid[-1:2, -1:2])  # the 3 x 3 neighbours, row-major


def find_blobs(
    x, y, w, t, width: int, height: int, cell: int, radius: float, min_weight: float
) -> np.ndarray:
    """Blobs of pixel weight: coarse cells whose 3 x 3 neighbourhood holds at least
    ``min_weight`` and is a local maximum, each measured on the pixels within ``radius``
    of its centroid, re-centred until the window sits on the blob (a window off centre
    cuts the blob unevenly and pulls the centroid towards itself)."""
    if x.size == 0:
        return np.zeros(0, BLOB_DTYPE)
    cw, ch = -(-width // cell), -(-height // cell)
    cx, cy = x.astype(np.int64) // cell, y.astype(np.int64) // cell
    cells, inverse = np.unique(cy * cw + cx, return_inverse=True)
    cell_w = np.bincount(inverse, weights=w, minlength=cells.size)
    # 3 x 3 sums over the occupied cells, by lookups in the sorted occupied list: all 9
    # neighbours at once, (9, n), the centre at row 4
    ccx, ccy = cells % cw, cells // cw
    nx, ny = ccx[None, :] + _DX[:, None], ccy[None, :] + _DY[:, None]
    nb = ny * cw + nx
    valid = (nx >= 0) & (nx < cw) & (ny >= 0) & (ny < ch)
    pos = np.minimum(np.searchsorted(cells, nb), cells.size - 1)
    found = valid & (cells[pos] == nb)
    val = np.where(found, cell_w[pos], 0.0)
    total = val.sum(axis=0)  # row by row, in the neighbours' order
    # ties go to the smaller cell index so that one cell wins
    beats = np.where(nb < cells, val >= cell_w, val > cell_w) & found
    beats[4] = False  # the cell itself
    peaks = np.flatnonzero((total >= min_weight) & ~beats.any(axis=0))
    if peaks.size == 0:
        return np.zeros(0, BLOB_DTYPE)
    # first centroid: the 3 x 3 cells around each peak
    px = ccx[peaks] * cell + (cell - 1) / 2.0  # pixels 4k .. 4k+3 have their centre at 4k+1.5
    py = ccy[peaks] * cell + (cell - 1) / 2.0
    r0 = 1.5 * cell
    fx, fy = x.astype(np.float64), y.astype(np.float64)
    for r in (r0, radius, radius):  # the last pass re-centres on a centred window
        px, py, stats = _measure(fx, fy, w, t, px, py, r)
    out = np.zeros(peaks.size, BLOB_DTYPE)
    out["x"], out["y"] = px, py
    out["weight"], out["n_pixels"], out["sigma_major"], out["sigma_minor"], out["t_mean"] = stats
    return out[out["weight"] >= min_weight]


def _measure(x, y, w, t, px, py, r):
    """Weighted centroid and second moments of the pixels within a square of half-size r
    (a square, not a circle: cheaper, and symmetric, which is what keeps it unbiased)."""
    dx = x[None, :] - px[:, None]
    dy = y[None, :] - py[:, None]
    inside = (np.abs(dx) <= r) & (np.abs(dy) <= r)
    ww = np.where(inside, w[None, :], 0.0)
    sw = ww.sum(axis=1)
    safe = np.where(sw > 0, sw, 1.0)
    wdx, wdy = ww * dx, ww * dy  # (ww * dx) * dx is what ww * dx * dx computes
    mx = wdx.sum(axis=1) / safe
    my = wdy.sum(axis=1) / safe
    cxx = (wdx * dx).sum(axis=1) / safe - mx * mx
    cyy = (wdy * dy).sum(axis=1) / safe - my * my
    cxy = (wdx * dy).sum(axis=1) / safe - mx * my
    half_tr, det = (cxx + cyy) / 2, cxx * cyy - cxy * cxy
    disc = np.sqrt(np.maximum(half_tr * half_tr - det, 0.0))
    major = np.sqrt(np.maximum(half_tr + disc, 0.0))
    minor = np.sqrt(np.maximum(half_tr - disc, 0.0))
    t_mean = (ww * t[None, :]).sum(axis=1) / safe
    n_pix = inside.sum(axis=1)
    return px + mx, py + my, (sw, n_pix, major, minor, t_mean)
