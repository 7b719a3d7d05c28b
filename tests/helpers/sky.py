"""Hand-made star fields for the simulator tests: a tiny Tycho-2 file and projections."""

from __future__ import annotations

import math
from pathlib import Path

from ultrafine.blocks.sim.optics import Optics

RA0, DEC0 = 10.0, 0.0


def tycho_record(n: int, ra: float, dec: float, vt: float) -> str:
    """One line in the CDS I/259 tyc2.dat layout (only the fields ultrafine reads are real)."""
    f = [
        f"0001 {n:05d} 1",
        " ",
        f"{ra:12.8f}",
        f"{dec:12.8f}",
        "    0.0",
        "    0.0",
        " 50",
        " 50",
        " 1.0",
        " 1.0",
        "2000.00",
        "2000.00",
        " 4",
        "1.0",
        "1.0",
        "1.0",
        "1.0",
        f"{vt:6.3f}",
        "0.010",
        f"{vt:6.3f}",
        "0.010",
        "999",
        " ",
        "         ",
        f"{ra:12.8f}",
        f"{dec:12.8f}",
        "1.00",
        "1.00",
        "  1.0",
        "  1.0",
        " 1.0",
        " 1.0",
    ]
    return "|".join(f)


def star_at(dx_px: float, dy_px: float, optics: Optics | None = None) -> tuple[float, float]:
    """(ra, dec) of a star seen dx, dy px from the sensor centre (small offsets, roll 0)."""
    optics = optics or Optics()
    f_px = optics.focal_mm / (optics.pitch_um * 1e-3)
    xi, eta = -dx_px / f_px, -dy_px / f_px
    dec0 = math.radians(DEC0)
    rho = math.hypot(xi, eta)
    c = math.atan(rho)
    dec = math.asin(
        math.cos(c) * math.sin(dec0) + (eta * math.sin(c) * math.cos(dec0) / rho if rho else 0)
    )
    ra = RA0 + math.degrees(
        math.atan2(
            xi * math.sin(c),
            rho * math.cos(dec0) * math.cos(c) - eta * math.sin(dec0) * math.sin(c),
        )
    )
    return ra % 360.0, math.degrees(dec)


def write_field(path: Path, stars: list[tuple[float, float, float]]) -> Path:
    """A tyc2.dat with stars (dx_px, dy_px, magnitude) around (RA0, DEC0)."""
    lines = [tycho_record(i + 1, *star_at(dx, dy), mag) for i, (dx, dy, mag) in enumerate(stars)]
    path.write_text("\n".join(lines) + "\n")
    return path
