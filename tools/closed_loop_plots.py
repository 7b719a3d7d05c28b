"""The closed-loop results' SVG figures, in the style of the paper's Fig. 12.

From one run's residual.csv rows (t_us, err_x_arcsec, err_y_arcsec): the 3-sigma error
ellipse of the true residual after the settle time against the 10 arcsec circle, and the
error against time (x and y). :func:`error_ellipse` is the computation; the drawing is
:mod:`ultrafine.tools.svg_plot`'s.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from ultrafine.tools.svg_plot import PALETTE, Panel, Series, plot_svg

CIRCLE_ARCSEC = 10.0  # the paper's Fig. 12 reference circle
MAX_POINTS = 1500  # per series drawn; the residual is decimated to this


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


def after_settle(rows: list[dict[str, float]], settle_s: float) -> list[dict[str, float]]:
    """The residual rows at or after ``settle_s`` of graph time (the metrics' window)."""
    return [r for r in rows if r["t_us"] >= settle_s * 1e6]


def _decimate(rows: list[dict[str, float]], limit: int = MAX_POINTS) -> list[dict[str, float]]:
    step = max(1, math.ceil(len(rows) / limit))
    return rows[::step]


def ellipse_plot_svg(rows: list[dict[str, float]], settle_s: float, title: str) -> str:
    """The residual after ``settle_s`` in the focal plane, its 3-sigma ellipse and the
    10 arcsec circle (square axes, centred on zero)."""
    kept = after_settle(rows, settle_s)
    if not kept:
        raise ValueError(f"no residual after the settle time ({settle_s:g} s)")
    xs, ys = [r["err_x_arcsec"] for r in kept], [r["err_y_arcsec"] for r in kept]
    ell = error_ellipse(xs, ys)
    ex, ey = ell.points()
    cx = [CIRCLE_ARCSEC * math.cos(2 * math.pi * i / 180) for i in range(181)]
    cy = [CIRCLE_ARCSEC * math.sin(2 * math.pi * i / 180) for i in range(181)]
    shown = _decimate(kept)
    reach = max([CIRCLE_ARCSEC, *map(abs, ex), *map(abs, ey)]) * 1.15
    lim = (-reach, reach)
    inside = sum(ell.contains(x, y) for x, y in zip(xs, ys, strict=True)) / len(xs)
    panel = Panel(
        [
            Series(
                "true residual (after settle)",
                [r["err_x_arcsec"] for r in shown],
                [r["err_y_arcsec"] for r in shown],
                color="#9ecae1",
                marker=None,
                width=0.7,
            ),
            Series(
                f'3σ ellipse ({ell.major:.2f} × {ell.minor:.2f}", holds {inside:.1%})',
                ex,
                ey,
                color=PALETTE[1],
                marker=None,
                width=2.2,
            ),
            Series(f'{CIRCLE_ARCSEC:g}" circle', cx, cy, color="#000", dash="dashed", marker=None),
            Series("mean", [ell.cx], [ell.cy], color=PALETTE[1], line=False, marker="diamond"),
        ],
        title="true residual in the focal plane",
        xlabel="error x (arcsec)",
        ylabel="error y (arcsec)",
        xlim=lim,
        ylim=lim,
    )
    side, legend = 440, 290
    return plot_svg(
        [panel],
        width=78 + side + legend,
        panel_height=side,
        legend_width=legend,
        title=title,
        note=f"{len(xs)} samples from {settle_s:g} s; σx {math.sqrt(ell.cov[0]):.2f}, "
        f"σy {math.sqrt(ell.cov[1]):.2f} arcsec",
    )


def error_time_svg(rows: list[dict[str, float]], settle_s: float, title: str) -> str:
    """The true residual against graph time, x and y panels, the settle time marked."""
    if not rows:
        raise ValueError("no residual rows")
    shown = _decimate(rows)
    t = [r["t_us"] / 1e6 for r in shown]
    panels = []
    for i, axis in enumerate(("x", "y")):
        e = [r[f"err_{axis}_arcsec"] for r in shown]
        lo, hi = min([*e, -CIRCLE_ARCSEC]), max([*e, CIRCLE_ARCSEC])
        span = (t[0], t[-1])
        panels.append(
            Panel(
                [
                    Series(f"error {axis}", t, e, color=PALETTE[i], marker=None, width=1.2),
                    Series(
                        f'±{CIRCLE_ARCSEC:g}"',
                        [span[0], span[1], None, span[0], span[1]],
                        [CIRCLE_ARCSEC, CIRCLE_ARCSEC, None, -CIRCLE_ARCSEC, -CIRCLE_ARCSEC],
                        color="#000",
                        dash="dashed",
                        marker=None,
                        width=1.0,
                    ),
                    Series(
                        f"statistics from {settle_s:g} s",
                        [settle_s, settle_s],
                        [lo, hi],
                        color="#555",
                        dash="dotted",
                        marker=None,
                        width=1.2,
                    ),
                ],
                title=f"{axis} error",
                xlabel="graph time (s)",
                ylabel=f"error {axis} (arcsec)",
            )
        )
    return plot_svg(panels, width=900, panel_height=240, legend_width=170, title=title)
