"""Projection against an independent computation (camera-frame vectors) and hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ultrafine.blocks.sim.optics import Optics, project


def unit(ra_deg, dec_deg):
    ra, dec = math.radians(ra_deg), math.radians(dec_deg)
    return np.array([math.cos(dec) * math.cos(ra), math.cos(dec) * math.sin(ra), math.sin(dec)])


def by_vectors(optics, ra, dec, ra0, dec0, roll_deg):
    """Camera frame from the boresight: z along it, east and north on the tangent plane."""
    z = unit(ra0, dec0)
    east = np.array([-math.sin(math.radians(ra0)), math.cos(math.radians(ra0)), 0.0])
    north = np.cross(z, east)
    s = unit(ra, dec)
    xi, eta = s @ east / (s @ z), s @ north / (s @ z)
    f_px = optics.focal_mm / (optics.pitch_um * 1e-3)
    u, v = -xi * f_px, -eta * f_px  # east left, north up on the sensor
    r = math.radians(roll_deg)
    cx, cy = optics.centre_px
    return cx + u * math.cos(r) - v * math.sin(r), cy + u * math.sin(r) + v * math.cos(r)


def test_defaults_match_notes():
    o = Optics()
    assert o.ifov_arcsec == pytest.approx(4.219, abs=5e-4)
    assert o.width_px * o.ifov_arcsec / 3600 == pytest.approx(1.5, abs=0.001)
    assert o.height_px * o.ifov_arcsec / 3600 == pytest.approx(0.844, abs=0.001)


def test_hand_checked_positions():
    o = Optics()
    # 0.1 deg north: tan(0.1 deg) * 237.6 mm / 4.86 um = 0.00174533 * 48888.9 = 85.327 px up
    x, y = project(o, [0.0], [0.1], 0.0, 0.0)
    assert x[0] == pytest.approx(639.5, abs=1e-9) and y[0] == pytest.approx(
        359.5 - 85.327, abs=1e-3
    )
    # 0.1 deg east: 85.327 px left
    x, y = project(o, [0.1], [0.0], 0.0, 0.0)
    assert x[0] == pytest.approx(639.5 - 85.327, abs=1e-3) and y[0] == pytest.approx(359.5)
    # a roll of 90 deg turns north-up into north-right... by our convention (clockwise)
    x, y = project(o, [0.0], [0.1], 0.0, 0.0, roll_deg=90.0)
    assert x[0] == pytest.approx(639.5 + 85.327, abs=1e-3) and y[0] == pytest.approx(359.5)


@pytest.mark.parametrize(
    "ra0,dec0,roll", [(30.0, 60.0, 0.0), (359.8, -45.0, 25.0), (120.0, 89.5, -70.0)]
)
def test_projection_matches_camera_frame_vectors(ra0, dec0, roll):
    o = Optics()
    rng = np.random.default_rng(1)
    dra = rng.uniform(-0.7, 0.7, 20) / max(math.cos(math.radians(dec0)), 0.05)
    ra = np.mod(ra0 + dra, 360.0)
    dec = np.clip(dec0 + rng.uniform(-0.4, 0.4, 20), -90, 90)
    x, y = project(o, ra, dec, ra0, dec0, roll)
    for i in range(20):
        ex, ey = by_vectors(o, ra[i], dec[i], ra0, dec0, roll)
        assert x[i] == pytest.approx(ex, abs=1e-6) and y[i] == pytest.approx(ey, abs=1e-6)


def test_stars_behind_the_camera_are_nan():
    x, y = project(Optics(), [180.0], [0.0], 0.0, 0.0)
    assert np.isnan(x[0]) and np.isnan(y[0])
