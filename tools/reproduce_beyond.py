"""Beyond the paper: the sweeps of ``ultrafine reproduce``, one figure and one table each.

Accuracy against the star magnitude limit, the number of stars in view, the batch window,
the loop rate per stage type, and the low-light centroid lag (NOTES.md). :data:`SWEEPS`
says what each plots; :func:`figure` draws one (PNG), :func:`section` writes its report
section around the figure.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ultrafine.tools.reproduce_cells import Cell, Cells
from ultrafine.tools.reproduce_figures import pyplot, save


@dataclasses.dataclass(frozen=True)
class Line:
    experiment: str
    label: str
    x: str  # the point's key (or a metric, with x_metric) on the x axis
    where: tuple[tuple[str, float], ...] = ()  # point values a cell must have


@dataclasses.dataclass(frozen=True)
class Sweep:
    key: str
    title: str
    lines: tuple[Line, ...]
    y: str  # the metric on the y axis
    xlabel: str
    ylabel: str
    logx: bool = False
    x_metric: bool = False  # x is a metric of the cell (its mean), not a point value
    logy: bool = False
    note: str = ""
    table: tuple[str, ...] = ("stars_in_view", "tracked_fraction")  # the table's metrics
    worst: bool = False  # the table gives each metric's worst seed too


SWEEPS = (
    Sweep(
        "magnitude",
        "Accuracy against the star magnitude limit",
        (Line("sweep_magnitude", "circle, 1e-8, 10 Hz + KF", "camera.mag_limit"),),
        "rmse_arcsec",
        "faintest star simulated (G mag)",
        "RMSE (arcsec)",
        note="Fainter limits put more stars in view (metric stars_in_view in the table).",
    ),
    Sweep(
        "stars",
        "Accuracy against the number of stars in view",
        (Line("sweep_stars", "8 boresights x G <= 9, 10", "stars_in_view"),),
        "rmse_arcsec",
        "stars in view",
        "RMSE (arcsec)",
        x_metric=True,
        note="The dashed line is the best fit of a / sqrt(N), the centroiding law.",
    ),
    Sweep(
        "window",
        "Accuracy against the batch window",
        (
            Line("sweep_window_kf", "with KF, vs truth without jitter (circle 1e-8)", "window_ms"),
            Line("sweep_window_hf", "no filter, vs truth with jitter (circle 1e-7)", "window_ms"),
        ),
        "rmse_arcsec",
        "batch window (ms)",
        "RMSE (arcsec)",
        logx=True,
        note="RMSE is over the batches with an estimate: read it with the tracked column. The "
        "10 Hz pipeline's detector wants the events of a 100 ms batch; in windows of a few ms "
        "a slowly moving star makes too few events for it. The high-frequency pipeline follows "
        "the 10 ms jitter only with windows shorter than the jitter's hold.",
    ),
    Sweep(
        "rate",
        "Closed loop against loop rate, per stage type",
        (
            Line("sweep_rate_stepper", "stepper, one loop period of events", "loop_hz"),
            Line("sweep_rate_flexure", "flexure, 200 ms window + dither", "loop_hz"),
        ),
        "rms_radial_arcsec",
        "loop rate (Hz)",
        "true RMS radial residual (arcsec)",
        logx=True,
        logy=True,
        note="Circle trajectory, noise 1e-8 (0.84 arcsec jitter per axis). The stepper "
        "loop uses one loop period of events per estimate; the flexure loop a 200 ms sliding "
        "window and a 0.7 um dither at 5 Hz at every rate.",
    ),
    Sweep(
        "defaults",
        "Closed loop with its defaults only, per stage and loop rate",
        (
            Line("sweep_defaults", "stepper", "loop_hz", (("stage", "stepper"),)),
            Line("sweep_defaults", "flexure", "loop_hz", (("stage", "flexure"),)),
        ),
        "sigma_x_arcsec",
        "loop rate (Hz)",
        "true sigma x (arcsec)",
        logx=True,
        note="`ultrafine run graphs/sim-closed-loop.yaml --set stage=S --set loop_hz=R`, "
        "nothing else: circle, noise 1e-8 (0.84 arcsec of jitter per axis, redrawn every "
        "10 ms: the floor of any loop whose estimates are late). The window, the dither and "
        "their rate follow from the rate (blocks/control/loop_plan.py; docs/control.md). "
        "Target (issue 17): every cell below 3 arcsec per axis.",
        table=("sigma_x_arcsec", "sigma_y_arcsec"),
        worst=True,
    ),
    Sweep(
        "lag",
        "The low-light centroid lag",
        (
            Line(
                "sweep_lag",
                "no compensation (tracker latency_ms 0)",
                "camera.tau_max_us",
                (("tracker.latency_ms", 0.0),),
            ),
            Line(
                "sweep_lag",
                "compensated (tracker latency_ms 42)",
                "camera.tau_max_us",
                (("tracker.latency_ms", 42.0),),
            ),
        ),
        "rmse_arcsec",
        "slowest photoreceptor time constant, tau_max_us (us)",
        "RMSE (arcsec)",
        logx=True,
        note="Circle trajectory (25 arcsec/s, turning), noise 1e-9. A dark pixel's slow "
        "photoreceptor makes faint stars' events trail the star; the tracker's "
        "latency_ms (42 ms at the default tau_max_us, a ground calibration: ultrafine "
        "calibrate latency) shifts the estimate's time to match. "
        "A constant lag along a straight line cancels in the translation from the map origin "
        "(both are lagged alike); on a turning track it does not.",
    ),
)


def _cells(cells: Cells, line: Line) -> list[Cell]:
    return [c for c in cells.of(line.experiment) if all(c.point.get(k) == v for k, v in line.where)]


def _xy(sweep: Sweep, line: Line, cells: list[Cell]) -> list[tuple[float, float, float]]:
    """(x, y, y's 95 % half-width) of the line's cells, sorted by x."""
    pts = []
    for c in cells:
        x = c.mean(line.x) if sweep.x_metric else c.point.get(line.x)
        y = c.mean(sweep.y)
        if x is not None and y is not None:
            pts.append((float(x), y, c.ci(sweep.y) or 0.0))
    return sorted(pts)


def figure(sweep: Sweep, cells: Cells, out_dir: Path) -> str | None:
    """Draw one sweep (None: no data)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4))
    drawn = False
    for line in sweep.lines:
        pts = _xy(sweep, line, _cells(cells, line))
        if not pts:
            continue
        drawn = True
        xs, ys, es = (np.array(v) for v in zip(*pts, strict=True))
        style = "o" if sweep.x_metric else "o-"
        ax.errorbar(xs, ys, yerr=es, fmt=style, capsize=3, label=line.label)
        if sweep.x_metric and len(xs) > 1 and np.all(xs > 0):
            a = float(np.sum(ys / np.sqrt(xs)) / np.sum(1.0 / xs))  # least squares of a/sqrt(N)
            grid = np.linspace(xs.min(), xs.max(), 100)
            ax.plot(grid, a / np.sqrt(grid), "k--", lw=1, label=f"{a:.2f} / sqrt(N)")
    if not drawn:
        plt.close(fig)
        return None
    ax.set(xlabel=sweep.xlabel, ylabel=sweep.ylabel, title=sweep.title)
    if sweep.logx:
        ax.set_xscale("log")
    if sweep.logy:
        ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, out_dir, f"beyond-{sweep.key}.png")


def section(sweep: Sweep, cells: Cells, out_dir: Path, prefix: str) -> list[str]:
    """The sweep's report section: its figure, then a table of every cell."""
    name = figure(sweep, cells, out_dir)
    lines = [f"### {sweep.title}", ""]
    if name is None:
        return lines + ["Not run (or every run failed).", ""]
    lines += [f"![{sweep.title}]({prefix}{name})", ""]
    if sweep.note:
        lines += [sweep.note, ""]
    extra = [m for m in sweep.table if m != sweep.y]
    worst = [f"{m}, worst" for m in (sweep.y, *extra)] if sweep.worst else []
    heads = [sweep.y, *extra, *worst]
    lines += [
        "| experiment | point | runs | " + " | ".join(heads) + " |",
        "| --- | --- | ---: | " + " | ".join("---:" for _ in heads) + " |",
    ]
    seen = set()
    for line in sweep.lines:
        for c in _cells(cells, line):
            if id(c) in seen:
                continue
            seen.add(id(c))
            point = " ".join(
                f"`{k}={v:g}`" if isinstance(v, float) else f"`{k}={v}`" for k, v in c.point.items()
            )
            cols = [c.text(m, 3) for m in (sweep.y, *extra)]
            if sweep.worst:
                cols += [_worst(c, m) for m in (sweep.y, *extra)]
            lines.append(
                f"| {c.experiment} | {point} | {c.runs - c.failed}/{c.runs} | "
                + " | ".join(cols)
                + " |"
            )
    return lines + [""]


def _worst(c: Cell, name: str) -> str:
    """The largest of a metric over the cell's seeds (``-`` without one)."""
    values = c.values.get(name) or []
    return f"{max(values):.3g}" if values else "-"
