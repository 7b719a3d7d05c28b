"""Pixel-integrated Gaussian point spread function, and star brightness from magnitude."""

from __future__ import annotations

import numpy as np

_SQRT1_2 = 0.7071067811865476


def erf(x: np.ndarray) -> np.ndarray:
    """Error function (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7): numpy has none."""
    s = np.sign(x)
    a = np.abs(x)
    t = 1.0 / (1.0 + 0.3275911 * a)
    poly = t * (
        0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429)))
    )
    return s * (1.0 - poly * np.exp(-a * a))


def pixel_fractions(centre: np.ndarray, first_px: np.ndarray, n_px: int, sigma_px: float):
    """Fraction of a unit Gaussian (centre, sigma) falling in pixels first_px .. first_px+n-1.

    ``centre`` and ``first_px`` have one entry per star (or per star and time); the result
    has one more axis of length ``n_px``. Pixel i covers [i - 0.5, i + 0.5).
    """
    edges = first_px[..., None] + (np.arange(n_px + 1) - 0.5)
    cdf = 0.5 * (1.0 + erf((edges - centre[..., None]) * (_SQRT1_2 / sigma_px)))
    return cdf[..., 1:] - cdf[..., :-1]  # np.diff, without its per-call overhead


def flux_e_per_s(mag: np.ndarray, flux_mag0_e_per_s: float) -> np.ndarray:
    """Photo-electrons per second collected from a star of magnitude ``mag``."""
    return flux_mag0_e_per_s * 10.0 ** (-0.4 * np.asarray(mag, dtype=float))
