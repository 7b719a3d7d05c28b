"""The paper's numbers and NOTES.md's conventions that the reports compare against.

The paper's Table 4 (closed loop), its open-loop claim at 10 Hz, the jitter of a noise
level, ASTERIA's on-orbit RMS (NOTES.md's anchor for a realistic exposure), the pixel's
angle and the 10 arcsec circle of the paper's Fig. 12.
"""

from __future__ import annotations

import math

# NOTES.md convention: a paper noise level L is a per-axis jitter of 84.4 * L / 1e-6 arcsec
JITTER_ARCSEC_PER_LEVEL = 84.4 / 1e-6
ASTERIA_RMS_ARCSEC = 0.5  # ASTERIA's on-orbit RMS over a 20-minute exposure (NOTES.md)
IFOV_ARCSEC = 4.219  # one pixel of the default sensor (blocks/sensor.py)
CIRCLE_ARCSEC = 10.0  # the paper's Fig. 12 reference circle

# the paper's Table 4: closed-loop 1-sigma deviation (arcsec), measured with the event sensor
PAPER_TABLE4: dict[tuple[str, str, float], float] = {
    ("linear", "x", 1e-9): 3.36,
    ("linear", "x", 1e-8): 2.61,
    ("linear", "x", 1e-7): 3.62,
    ("linear", "y", 1e-9): 2.61,
    ("linear", "y", 1e-8): 2.73,
    ("linear", "y", 1e-7): 3.70,
    ("square", "x", 1e-9): 3.28,
    ("square", "x", 1e-8): 3.87,
    ("square", "x", 1e-7): 4.59,
    ("square", "y", 1e-9): 3.74,
    ("square", "y", 1e-8): 4.29,
    ("square", "y", 1e-7): 5.22,
    ("circle", "x", 1e-9): 7.79,
    ("circle", "x", 1e-8): 3.74,
    ("circle", "x", 1e-7): 4.71,
    ("circle", "y", 1e-9): 4.21,
    ("circle", "y", 1e-8): 4.63,
    ("circle", "y", 1e-7): 5.01,
}


PAPER_10HZ_ARCSEC = 10.0  # paper: open loop at 10 Hz with KF "below 10 arcsec up to 1e-7"


def jitter_rms_arcsec(noise: float) -> float:
    """The radial RMS of the jitter itself (both axes): the error of not tracking it."""
    return JITTER_ARCSEC_PER_LEVEL * noise * math.sqrt(2.0)


def paper_claim(mode: str, noise: float) -> tuple[str, float] | None:
    """(claim in words, bound the RMSE must stay below) or None where the paper says nothing."""
    if mode == "10hz" and noise <= 1e-7:
        return f"< {PAPER_10HZ_ARCSEC:g}", PAPER_10HZ_ARCSEC
    if mode == "hf" and noise == 1e-6:
        bound = jitter_rms_arcsec(noise)
        return f"tracks the jitter (< its {bound:.0f} RMS)", bound
    return None
