"""Optics and sensor geometry: gnomonic projection of stars onto the focal plane.

Image coordinates follow NOTES.md: +x right, +y down, origin at the centre of the top-left
pixel. With roll 0 the sky appears as through a telescope onto an unmirrored sensor: north
up (-y) and east left (-x); a positive roll turns the image clockwise on the sensor.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ultrafine.blocks.sensor import SENSOR

ARCSEC_PER_RAD = 180.0 / math.pi * 3600.0


@dataclasses.dataclass(frozen=True)
class Optics:
    """Focal length and sensor; defaults are NOTES.md's (IMX636, 1.5 deg horizontal FOV)."""

    width_px: int = SENSOR.width_px
    height_px: int = SENSOR.height_px
    pitch_um: float = SENSOR.pitch_um
    focal_mm: float = SENSOR.focal_mm

    @property
    def ifov_arcsec(self) -> float:
        """Angle seen by one pixel (4.219 arcsec for the defaults)."""
        return self.pitch_um * 1e-3 / self.focal_mm * ARCSEC_PER_RAD

    @property
    def centre_px(self) -> tuple[float, float]:
        return (self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0

    @property
    def half_diagonal_deg(self) -> float:
        half_w = self.width_px * self.pitch_um * 1e-3 / 2
        half_h = self.height_px * self.pitch_um * 1e-3 / 2
        return math.degrees(math.atan(math.hypot(half_w, half_h) / self.focal_mm))


def gnomonic(ra_deg, dec_deg, ra0_deg: float, dec0_deg: float):
    """Standard coordinates (xi east, eta north; radians on the tangent plane) of stars
    around the boresight (ra0, dec0), and a mask of those in front of the camera."""
    ra, dec = np.radians(ra_deg), np.radians(dec_deg)
    ra0, dec0 = math.radians(ra0_deg), math.radians(dec0_deg)
    dra = ra - ra0
    cos_c = math.sin(dec0) * np.sin(dec) + math.cos(dec0) * np.cos(dec) * np.cos(dra)
    xi = np.cos(dec) * np.sin(dra) / cos_c
    eta = (math.cos(dec0) * np.sin(dec) - math.sin(dec0) * np.cos(dec) * np.cos(dra)) / cos_c
    return xi, eta, cos_c > 0


def project(
    optics: Optics, ra_deg, dec_deg, ra0_deg: float, dec0_deg: float, roll_deg: float = 0.0
):
    """Pixel coordinates (x, y) of stars for a boresight (ra0, dec0) and roll; stars behind
    the camera get NaN."""
    xi, eta, front = gnomonic(ra_deg, dec_deg, ra0_deg, dec0_deg)
    scale = optics.focal_mm / (optics.pitch_um * 1e-3)  # px per radian on the tangent plane
    u, v = -xi * scale, -eta * scale  # east left, north up
    r = math.radians(roll_deg)
    cx, cy = optics.centre_px
    x = cx + u * math.cos(r) - v * math.sin(r)
    y = cy + u * math.sin(r) + v * math.cos(r)
    return np.where(front, x, np.nan), np.where(front, y, np.nan)
