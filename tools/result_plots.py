"""The open-loop results' SVG figures: RMSE vs noise level, and one tracking example.

Built from :mod:`ultrafine.tools.svg_plot`, which does the generic drawing.
"""

from __future__ import annotations

from collections.abc import Sequence

from ultrafine.tools.result_cells import (
    MODES,
    PAPER_10HZ_ARCSEC,
    TARGETS,
    TRAJECTORIES,
    Cell,
    noise_label,
    paper_claim,
)
from ultrafine.tools.svg_plot import PALETTE, Panel, Series, plot_svg


def _noise_x(noise: float, noises: Sequence[float]) -> float:
    """Position on the log x axis: 0 (no noise) sits one decade below the smallest level."""
    positive = [n for n in noises if n > 0] or [1e-9]
    return noise if noise > 0 else min(positive) / 10.0


def rmse_plot_svg(cells: list[Cell]) -> str:
    """RMSE vs noise level: one line per trajectory and mode, the paper line, our targets."""
    noises = sorted({c.noise for c in cells})
    series: list[Series] = []
    colors = {t: PALETTE[i % len(PALETTE)] for i, t in enumerate(TRAJECTORIES)}
    extra = sorted({c.trajectory for c in cells} - set(colors))
    colors.update({t: PALETTE[(len(TRAJECTORIES) + i) % len(PALETTE)] for i, t in enumerate(extra)})
    styles = {"10hz": ("solid", "circle"), "hf": ("dashed", "square")}
    for key, m in MODES.items():
        for t in colors:
            mc = sorted(
                (c for c in cells if c.mode == key and c.trajectory == t), key=lambda c: c.noise
            )
            if not mc:
                continue
            dash, marker = styles[key]
            series.append(
                Series(
                    f"{t}, {m.label}",
                    [_noise_x(c.noise, noises) for c in mc],
                    [c.rmse for c in mc],
                    color=colors[t],
                    dash=dash,
                    marker=marker,
                )
            )
    up_to = [n for n in noises if n <= 1e-7]
    if up_to and any(c.mode == "10hz" for c in cells):
        xs = [_noise_x(min(up_to), noises), _noise_x(max(up_to), noises)]
        series.append(
            Series(
                f"paper, 10 Hz: < {PAPER_10HZ_ARCSEC:g} up to 1e-7",
                xs,
                [PAPER_10HZ_ARCSEC] * 2,
                color="#555",
                dash="dotted",
                marker=None,
                width=2.0,
            )
        )
    for key, m in MODES.items():
        pts = sorted(n for (k, n) in TARGETS if k == key and n in noises)
        if not pts or not any(c.mode == key for c in cells):
            continue
        series.append(
            Series(
                f"target, {m.label}",
                [_noise_x(n, noises) for n in pts],
                [TARGETS[(key, n)] for n in pts],
                color="#000",
                dash="dashdot" if key == "10hz" else "dotted",
                line=len(pts) > 1,
                marker="triangle" if key == "10hz" else "diamond",
                width=1.2,
            )
        )
    hf_claims = [n for n in noises if paper_claim("hf", n) and any(c.mode == "hf" for c in cells)]
    for n in hf_claims:
        series.append(
            Series(
                f"paper, high-frequency: < jitter RMS at {noise_label(n)}",
                [_noise_x(n, noises)],
                [paper_claim("hf", n)[1]],
                color="#555",
                line=False,
                marker="diamond",
            )
        )
    ticks = [(_noise_x(n, noises), noise_label(n).split(" ")[0]) for n in noises]
    panel = Panel(
        series,
        title="Open-loop tracking RMSE vs noise level",
        xlabel="paper noise level (0: none, placed one decade below)",
        ylabel="RMSE (arcsec)",
        xlog=True,
        ylog=True,
        xticks=ticks,
    )
    return plot_svg([panel], width=1000, panel_height=420, legend_width=330)


def tracking_plot_svg(rows: list[dict[str, float]], title: str) -> str:
    """Estimate vs truth over time, x and y panels, from trajectory.csv rows (px)."""
    t = [r["t_us"] / 1e6 for r in rows]
    panels = []
    for axis in ("x", "y"):
        panels.append(
            Panel(
                [
                    Series(
                        "truth",
                        t,
                        [r[f"true_{axis}_px"] for r in rows],
                        color="#000",
                        marker=None,
                        width=2.4,
                    ),
                    Series(
                        "estimate",
                        t,
                        [r[f"est_{axis}_px"] for r in rows],
                        color=PALETTE[1],
                        dash="dashed",
                        marker=None,
                        width=1.6,
                    ),
                ],
                title=f"{axis} translation",
                xlabel="graph time (s)",
                ylabel=f"{axis} (px)",
            )
        )
    return plot_svg(panels, width=900, panel_height=260, legend_width=140, title=title)
