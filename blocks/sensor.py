"""The sensor package's geometry, defined once: NOTES.md's Prophesee IMX636 (1280 x 720
pixels of 4.86 um) behind a 237.6 mm focal length (1.5 deg horizontal field, 4.219 arcsec a
pixel). Every block parameter and message field that needs it takes its default from here;
a graph for another sensor sets the blocks' params (width_px, height_px, pitch_um,
focal_mm)."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class SensorGeometry:
    """Pixels, pixel pitch and focal length of the camera that watches the stars."""

    width_px: int = 1280
    height_px: int = 720
    pitch_um: float = 4.86
    focal_mm: float = 237.6


SENSOR = SensorGeometry()
