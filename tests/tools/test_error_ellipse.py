"""The k-sigma error ellipse of the closed-loop residual (the paper's Fig. 12)."""

from __future__ import annotations

import math
import random

import pytest

from ultrafine.tools.error_ellipse import error_ellipse


def synthetic(n, sx, sy, rho, seed=3, cx=1.0, cy=-2.0):
    rnd = random.Random(seed)
    xs, ys = [], []
    for _ in range(n):
        a, b = rnd.gauss(0, 1), rnd.gauss(0, 1)
        xs.append(cx + sx * a)
        ys.append(cy + sy * (rho * a + math.sqrt(1 - rho * rho) * b))
    return xs, ys


def test_error_ellipse_known_covariance():
    # exact: points on the axes give a diagonal covariance
    ell = error_ellipse([-2.0, 2.0, 0.0, 0.0], [0.0, 0.0, -1.0, 1.0])
    assert ell.cov == pytest.approx((2.0, 0.5, 0.0))
    assert ell.major == pytest.approx(3 * math.sqrt(2.0))
    assert ell.minor == pytest.approx(3 * math.sqrt(0.5))
    assert ell.angle == pytest.approx(0.0)
    # sampled: sigma 2 and 1 with correlation 0.6; eigenvalues of [[4, 1.2], [1.2, 1]]
    xs, ys = synthetic(200_000, 2.0, 1.0, 0.6)
    ell = error_ellipse(xs, ys)
    root = math.hypot(1.5, 1.2)
    assert ell.cx == pytest.approx(1.0, abs=0.02) and ell.cy == pytest.approx(-2.0, abs=0.02)
    assert ell.cov == pytest.approx((4.0, 1.0, 1.2), abs=0.05)
    assert ell.major == pytest.approx(3 * math.sqrt(2.5 + root), rel=0.01)
    assert ell.minor == pytest.approx(3 * math.sqrt(2.5 - root), rel=0.01)
    assert ell.angle == pytest.approx(0.5 * math.atan2(2.4, 3.0), abs=0.01)
    # a 2-D Gaussian's 3-sigma ellipse holds 1 - exp(-4.5) of it
    inside = sum(ell.contains(x, y) for x, y in zip(xs, ys, strict=True)) / len(xs)
    assert inside == pytest.approx(1 - math.exp(-4.5), abs=0.002)
    # its outline: every point at Mahalanobis distance 3
    px, py = ell.points(37)
    vxx, vyy, vxy = ell.cov
    det = vxx * vyy - vxy * vxy
    for x, y in zip(px, py, strict=True):
        dx, dy = x - ell.cx, y - ell.cy
        d2 = (vyy * dx * dx - 2 * vxy * dx * dy + vxx * dy * dy) / det
        assert math.sqrt(d2) == pytest.approx(3.0, rel=1e-9)
    with pytest.raises(ValueError):
        error_ellipse([], [])
