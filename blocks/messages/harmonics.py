"""A model of periodic image motion (reaction-wheel harmonics) for feed-forward."""

from __future__ import annotations

from typing import Any

import numpy as np

from ultrafine.runtime.messages import Message, array, message, scalar


@message
class HarmonicModel(Message):
    """Image motion as a sum of sinusoids: along x,
    ``sum_k cos_x_px[k] cos(2 pi f_k t) + sin_x_px[k] sin(2 pi f_k t)`` (t in s of graph
    time), likewise along y. ``freqs_hz`` are the harmonics' frequencies; ``updates`` counts
    the estimator's refinements so far.
    """

    freqs_hz: Any = array("<f8", "(k,)", "the harmonics' frequencies")
    cos_x_px: Any = array("<f8", "(k,)", "cosine amplitude of each harmonic along x")
    sin_x_px: Any = array("<f8", "(k,)", "sine amplitude of each harmonic along x")
    cos_y_px: Any = array("<f8", "(k,)", "cosine amplitude of each harmonic along y")
    sin_y_px: Any = array("<f8", "(k,)", "sine amplitude of each harmonic along y")
    updates: int = scalar(0, "the estimator's refinements so far")

    def at(self, t_s: float) -> tuple[float, float, float, float]:
        """(x_px, y_px, vx_px_s, vy_px_s) of the modelled motion at graph time ``t_s``."""
        if self.freqs_hz is None or not len(self.freqs_hz):
            return 0.0, 0.0, 0.0, 0.0
        w = 2 * np.pi * np.asarray(self.freqs_hz, dtype=float)
        c, s = np.cos(w * t_s), np.sin(w * t_s)
        cx, sx = np.asarray(self.cos_x_px), np.asarray(self.sin_x_px)
        cy, sy = np.asarray(self.cos_y_px), np.asarray(self.sin_y_px)
        return (
            float(cx @ c + sx @ s),
            float(cy @ c + sy @ s),
            float(w @ (sx * c - cx * s)),
            float(w @ (sy * c - cy * s)),
        )

    def positions_px(self, t_s: np.ndarray) -> np.ndarray:
        """The modelled motion (px; columns x, y) at each of the graph times ``t_s``."""
        t_s = np.asarray(t_s, dtype=float)
        if self.freqs_hz is None or not len(self.freqs_hz):
            return np.zeros((len(t_s), 2))
        wt = np.outer(t_s, 2 * np.pi * np.asarray(self.freqs_hz, dtype=float))
        c, s = np.cos(wt), np.sin(wt)
        x = c @ np.asarray(self.cos_x_px) + s @ np.asarray(self.sin_x_px)
        y = c @ np.asarray(self.cos_y_px) + s @ np.asarray(self.sin_y_px)
        return np.column_stack([x, y])


@message
class WheelSpeeds(Message):
    """The reaction wheels' harmonics' frequencies now, as the ADCS reports them (its
    tachometers): one per harmonic, in the order of the harmonic estimator's ``freqs_hz``."""

    freqs_hz: Any = array("<f8", "(k,)", "each harmonic's frequency now")
