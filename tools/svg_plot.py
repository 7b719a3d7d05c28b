"""A small hand-written SVG line plot (no matplotlib): stacked panels of x-y series.

Each :class:`Panel` has linear or log axes, optional hand-placed x ticks (value, label),
and :class:`Series` drawn as lines, markers or both; a legend sits to the right of each
panel. Points with a missing (None) or, on a log axis, non-positive value are left out and
break the line there. :func:`plot_svg` returns the document as a string.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from xml.sax.saxutils import escape

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf")
DASHES = {"solid": None, "dashed": "6,4", "dotted": "2,3", "dashdot": "8,3,2,3"}
MARKERS = ("circle", "square", "triangle", "diamond")


@dataclasses.dataclass
class Series:
    """One line of a panel: ``xs`` and ``ys`` of the same length (None: no point)."""

    label: str
    xs: Sequence[float | None]
    ys: Sequence[float | None]
    color: str = PALETTE[0]
    dash: str = "solid"  # a key of DASHES
    line: bool = True
    marker: str | None = "circle"  # a MARKERS entry or None
    width: float = 1.8


@dataclasses.dataclass
class Panel:
    """One set of axes."""

    series: list[Series]
    title: str = ""
    xlabel: str = ""
    ylabel: str = ""
    xlog: bool = False
    ylog: bool = False
    xticks: list[tuple[float, str]] | None = None  # None: chosen automatically
    xlim: tuple[float, float] | None = None
    ylim: tuple[float, float] | None = None


def _fmt(v: float) -> str:
    return f"{v:.2f}".rstrip("0").rstrip(".")


def _tick_label(v: float) -> str:
    if v == 0:
        return "0"
    if abs(v) >= 1e4 or abs(v) < 1e-3:
        mantissa, exp = f"{v:.0e}".split("e")
        return f"{mantissa}e{int(exp)}"
    return f"{v:g}"


def nice_ticks(lo: float, hi: float, n: int = 6) -> list[float]:
    """About ``n`` round linear tick values covering [lo, hi]."""
    if hi <= lo:
        hi = lo + 1.0
    raw = (hi - lo) / max(n - 1, 1)
    mag = 10 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw)
    first = math.ceil(lo / step - 1e-9) * step
    ticks, v = [], first
    while v <= hi + step * 1e-9:
        ticks.append(0.0 if abs(v) < step * 1e-9 else v)
        v += step
    return ticks


def log_ticks(lo: float, hi: float) -> list[float]:
    """Powers of ten from below ``lo`` to above ``hi`` (both > 0)."""
    a, b = math.floor(math.log10(lo) + 1e-9), math.ceil(math.log10(hi) - 1e-9)
    if b <= a:
        b = a + 1
    return [10.0**k for k in range(a, b + 1)]


def _ok(v: float | None, log: bool) -> bool:
    return v is not None and math.isfinite(v) and (v > 0 or not log)


def _range(values: list[float], log: bool, lim: tuple[float, float] | None):
    if lim is not None:
        return lim
    if not values:
        return (1.0, 10.0) if log else (0.0, 1.0)
    lo, hi = min(values), max(values)
    if log:
        ticks = log_ticks(lo, hi)
        return ticks[0], ticks[-1]
    if hi == lo:
        lo, hi = lo - 1.0, hi + 1.0
    pad = 0.05 * (hi - lo)
    return lo - pad, hi + pad


def _marker(kind: str, x: float, y: float, color: str, r: float = 3.5) -> str:
    if kind == "square":
        return (
            f'<rect x="{_fmt(x - r)}" y="{_fmt(y - r)}" width="{_fmt(2 * r)}" '
            f'height="{_fmt(2 * r)}" fill="{color}"/>'
        )
    if kind == "triangle":
        pts = f"{_fmt(x)},{_fmt(y + r * 1.3)} {_fmt(x - r * 1.2)},{_fmt(y - r)} "
        pts += f"{_fmt(x + r * 1.2)},{_fmt(y - r)}"
        return f'<polygon points="{pts}" fill="{color}"/>'
    if kind == "diamond":
        pts = f"{_fmt(x)},{_fmt(y - r * 1.3)} {_fmt(x + r * 1.3)},{_fmt(y)} "
        pts += f"{_fmt(x)},{_fmt(y + r * 1.3)} {_fmt(x - r * 1.3)},{_fmt(y)}"
        return f'<polygon points="{pts}" fill="{color}"/>'
    return f'<circle cx="{_fmt(x)}" cy="{_fmt(y)}" r="{_fmt(r)}" fill="{color}"/>'


def _panel(p: Panel, x0: float, y0: float, w: float, h: float, legend_x: float) -> list[str]:
    """SVG elements of one panel whose plot area is (x0, y0, w, h)."""
    xs = [x for s in p.series for x in s.xs if _ok(x, p.xlog)]
    ys = [y for s in p.series for y in s.ys if _ok(y, p.ylog)]
    if p.xticks and p.xlim is None:
        xs += [v for v, _ in p.xticks]
    xlo, xhi = _range(xs, p.xlog, p.xlim)
    ylo, yhi = _range(ys, p.ylog, p.ylim)
    if p.xlog and p.xticks and p.xlim is None:  # a little room around the outer ticks
        span = math.log10(xhi) - math.log10(xlo)
        xlo, xhi = xlo / 10 ** (0.04 * span), xhi * 10 ** (0.04 * span)
    fx = (lambda v: math.log10(v)) if p.xlog else (lambda v: v)
    fy = (lambda v: math.log10(v)) if p.ylog else (lambda v: v)

    def px(v: float) -> float:
        return x0 + (fx(v) - fx(xlo)) / (fx(xhi) - fx(xlo)) * w

    def py(v: float) -> float:
        return y0 + h - (fy(v) - fy(ylo)) / (fy(yhi) - fy(ylo)) * h

    out = [
        '<g class="panel">',
        f'<rect x="{x0}" y="{y0}" width="{w}" height="{h}" fill="white" stroke="#444"/>',
    ]
    # grid and ticks
    xt = p.xticks or [
        (v, _tick_label(v))
        for v in (log_ticks(xlo, xhi) if p.xlog else nice_ticks(xlo, xhi))
        if xlo <= v <= xhi
    ]
    for v, label in xt:
        if not xlo <= v <= xhi:
            continue
        x = px(v)
        out.append(
            f'<line class="grid" x1="{_fmt(x)}" y1="{y0}" x2="{_fmt(x)}" y2="{y0 + h}" '
            'stroke="#ddd" stroke-width="1"/>'
        )
        out.append(
            f'<text class="tick" x="{_fmt(x)}" y="{y0 + h + 16}" text-anchor="middle">'
            f"{escape(label)}</text>"
        )
    yt = log_ticks(ylo, yhi) if p.ylog else nice_ticks(ylo, yhi)
    tol = 1e-9 * (abs(yhi) + abs(ylo))
    for v in yt:
        if not ylo - tol <= v <= yhi + tol:
            continue
        y = py(v)
        out.append(
            f'<line class="grid" x1="{x0}" y1="{_fmt(y)}" x2="{x0 + w}" y2="{_fmt(y)}" '
            'stroke="#ddd" stroke-width="1"/>'
        )
        out.append(
            f'<text class="tick" x="{x0 - 6}" y="{_fmt(y + 4)}" text-anchor="end">'
            f"{escape(_tick_label(v))}</text>"
        )
    if p.title:
        out.append(
            f'<text class="title" x="{_fmt(x0 + w / 2)}" y="{y0 - 10}" text-anchor="middle" '
            f'font-size="14" font-weight="bold">{escape(p.title)}</text>'
        )
    if p.xlabel:
        out.append(
            f'<text class="xlabel" x="{_fmt(x0 + w / 2)}" y="{y0 + h + 36}" '
            f'text-anchor="middle">{escape(p.xlabel)}</text>'
        )
    if p.ylabel:
        cx, cy = x0 - 52, y0 + h / 2
        out.append(
            f'<text class="ylabel" x="{_fmt(cx)}" y="{_fmt(cy)}" text-anchor="middle" '
            f'transform="rotate(-90 {_fmt(cx)} {_fmt(cy)})">{escape(p.ylabel)}</text>'
        )
    # series, clipped to the plot area
    clip = f"clip{int(x0)}_{int(y0)}"
    out.append(
        f'<clipPath id="{clip}"><rect x="{x0}" y="{y0}" width="{w}" height="{h}"/></clipPath>'
    )
    out.append(f'<g clip-path="url(#{clip})">')
    for s in p.series:
        pts = [
            (px(x), py(y)) if _ok(x, p.xlog) and _ok(y, p.ylog) else None
            for x, y in zip(s.xs, s.ys, strict=True)
        ]
        dash = DASHES.get(s.dash)
        dash_attr = f' stroke-dasharray="{dash}"' if dash else ""
        if s.line:
            run: list[tuple[float, float]] = []
            for pt in [*pts, None]:
                if pt is not None:
                    run.append(pt)
                    continue
                if len(run) >= 2:
                    coords = " ".join(f"{_fmt(a)},{_fmt(b)}" for a, b in run)
                    out.append(
                        f'<polyline class="series" points="{coords}" fill="none" '
                        f'stroke="{s.color}" stroke-width="{s.width}"{dash_attr}>'
                        f"<title>{escape(s.label)}</title></polyline>"
                    )
                run = []
        if s.marker:
            out.extend(_marker(s.marker, a, b, s.color) for a, b in (q for q in pts if q))
    out.append("</g>")
    # legend
    ly = y0 + 6
    for s in p.series:
        ly += 18
        dash = DASHES.get(s.dash)
        dash_attr = f' stroke-dasharray="{dash}"' if dash else ""
        if s.line:
            out.append(
                f'<line x1="{legend_x}" y1="{_fmt(ly - 4)}" x2="{legend_x + 26}" '
                f'y2="{_fmt(ly - 4)}" stroke="{s.color}" stroke-width="{s.width}"{dash_attr}/>'
            )
        if s.marker:
            out.append(_marker(s.marker, legend_x + 13, ly - 4, s.color))
        out.append(
            f'<text class="legend" x="{legend_x + 32}" y="{_fmt(ly)}">{escape(s.label)}</text>'
        )
    out.append("</g>")
    return out


def plot_svg(
    panels: list[Panel],
    *,
    width: int = 900,
    panel_height: int = 320,
    legend_width: int = 230,
    title: str = "",
    note: str = "",
) -> str:
    """The SVG document of ``panels`` stacked top to bottom."""
    left, right, top, gap = 78, legend_width, 36 + (24 if title else 0), 76
    w = width - left - right
    height = top + len(panels) * (panel_height + gap) + (16 if note else 0)
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">',
        f'<rect width="{width}" height="{height}" fill="white"/>',
    ]
    if title:
        out.append(
            f'<text class="figure-title" x="{width / 2}" y="22" text-anchor="middle" '
            f'font-size="16" font-weight="bold">{escape(title)}</text>'
        )
    for i, p in enumerate(panels):
        y0 = top + i * (panel_height + gap)
        out.extend(_panel(p, left, y0, w, panel_height, left + w + 14))
    if note:
        out.append(
            f'<text class="note" x="{left}" y="{height - 8}" font-size="11" fill="#555">'
            f"{escape(note)}</text>"
        )
    out.append("</svg>")
    return "\n".join(out) + "\n"
