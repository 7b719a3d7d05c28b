"""The k-sigma error ellipse of 2-D points (the paper's Fig. 12: the closed-loop residual)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence


@dataclasses.dataclass(frozen=True)
class Ellipse:
    """The k-sigma ellipse of 2-D points: centre, semi-axes (major >= minor), the major
    axis's angle from +x (rad), the (population) covariance, and the point count."""

    cx: float
    cy: float
    major: float
    minor: float
    angle: float
    cov: tuple[float, float, float]  # var x, var y, cov xy
    k: float
    n: int

    def points(self, count: int = 181) -> tuple[list[float], list[float]]:
        """``count`` points around the ellipse (closed: the last equals the first)."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        xs, ys = [], []
        for i in range(count):
            t = 2 * math.pi * i / (count - 1)
            u, v = self.major * math.cos(t), self.minor * math.sin(t)
            xs.append(self.cx + c * u - s * v)
            ys.append(self.cy + s * u + c * v)
        return xs, ys

    def contains(self, x: float, y: float) -> bool:
        c, s = math.cos(self.angle), math.sin(self.angle)
        dx, dy = x - self.cx, y - self.cy
        u, v = c * dx + s * dy, -s * dx + c * dy
        if self.minor == 0 or self.major == 0:
            return False
        return (u / self.major) ** 2 + (v / self.minor) ** 2 <= 1.0


def error_ellipse(xs: Sequence[float], ys: Sequence[float], k: float = 3.0) -> Ellipse:
    """The ``k``-sigma ellipse of the points: semi-axes k * sqrt(eigenvalues of the
    population covariance), so its axes' sigmas match np.std (ddof 0) of the data."""
    n = len(xs)
    if n == 0 or n != len(ys):
        raise ValueError(f"error_ellipse needs equal, non-empty xs and ys ({n}, {len(ys)})")
    mx, my = math.fsum(xs) / n, math.fsum(ys) / n
    vxx = math.fsum((x - mx) ** 2 for x in xs) / n
    vyy = math.fsum((y - my) ** 2 for y in ys) / n
    vxy = math.fsum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / n
    mean, diff = (vxx + vyy) / 2, (vxx - vyy) / 2
    root = math.hypot(diff, vxy)
    l1, l2 = mean + root, max(mean - root, 0.0)
    angle = 0.5 * math.atan2(2 * vxy, vxx - vyy)
    return Ellipse(mx, my, k * math.sqrt(l1), k * math.sqrt(l2), angle, (vxx, vyy, vxy), k, n)
