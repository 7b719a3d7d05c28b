"""Pointing error statistics for the live view: the 3-sigma ellipse and plot decimation."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np


def ellipse_3sigma(x_arcsec: np.ndarray, y_arcsec: np.ndarray) -> dict[str, float] | None:
    """The 3-sigma ellipse of the points (x, y): centre (the mean), semi-axes ``a_arcsec``
    >= ``b_arcsec`` (3 times the square roots of the covariance's eigenvalues), and the
    angle of the major axis from +x (rad); also the per-axis sigmas. None for < 3 points."""
    x, y = np.asarray(x_arcsec, dtype=float), np.asarray(y_arcsec, dtype=float)
    if x.size < 3:
        return None
    cov = np.cov(np.vstack([x, y]))
    vals, vecs = np.linalg.eigh(cov)  # ascending
    vals = np.maximum(vals, 0.0)
    major = vecs[:, 1]
    return {
        "cx_arcsec": float(x.mean()),
        "cy_arcsec": float(y.mean()),
        "a_arcsec": 3.0 * math.sqrt(vals[1]),
        "b_arcsec": 3.0 * math.sqrt(vals[0]),
        "angle_rad": math.atan2(major[1], major[0]),
        "sigma_x_arcsec": math.sqrt(max(cov[0, 0], 0.0)),
        "sigma_y_arcsec": math.sqrt(max(cov[1, 1], 0.0)),
        "n": int(x.size),
    }


def thin(items: Sequence[Any], max_points: int) -> Sequence[Any]:
    """Every k-th item so that at most ``max_points`` remain, the newest always kept."""
    n = len(items)
    if n <= max_points:
        return items
    step = math.ceil(n / max_points)
    return items[(n - 1) % step :: step]


def rounded(values: Any, digits: int = 3) -> list[float | None]:
    """A JSON-able list: floats rounded, NaN and inf as None."""
    a = np.round(np.asarray(values, dtype=float), digits)
    finite = np.isfinite(a)
    if finite.all():
        return a.tolist()
    return [v if ok else None for v, ok in zip(a.tolist(), finite.tolist(), strict=True)]
