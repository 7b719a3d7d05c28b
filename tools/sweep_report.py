"""``DIR/report.md`` of ``ultrafine sweep``: every metric per cell (mean and 95 % interval
over the seeds) and a figure of one metric against each grid var."""

from __future__ import annotations

import datetime as dt
import itertools
import platform
from pathlib import Path
from typing import Any

from ultrafine.tools.reproduce_figures import pyplot, save
from ultrafine.tools.stats import mean_ci

PREFERRED = ("rmse_arcsec", "rms_radial_arcsec", "sigma_x_arcsec")  # the figure's default
MAX_LINES = 8  # lines per panel: more combinations of the other vars are averaged over


def cells(grid: dict[str, list[Any]], results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One cell per grid point, in grid order: its values, runs, failed runs and, per
    metric, (mean, half-width of the 95 % interval or None) over its ok runs."""
    out = []
    for values in itertools.product(*grid.values()) if grid else [()]:
        point = dict(zip(grid, values, strict=True))
        runs = [r for r in results if r["point"] == point]
        ok = [r for r in runs if r.get("status") == "ok"]
        names = sorted({k for r in ok for k in (r.get("metrics") or {})})
        stats = {}
        for name in names:
            vals = [float(r["metrics"][name]) for r in ok if _number(r["metrics"].get(name))]
            if vals:
                stats[name] = mean_ci(vals)
        out.append({"point": point, "runs": len(runs), "failed": len(runs) - len(ok),
                    "stats": stats})  # fmt: skip
    return out


def _matches(point: dict[str, Any], others: list[str], combo: tuple | None) -> bool:
    """The point has the other vars' values ``combo`` (None: any)."""
    return combo is None or all(point[o] == w for o, w in zip(others, combo, strict=True))


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _fmt(mean: float, half: float | None) -> str:
    text = f"{mean:.4g}"
    return text if half is None else f"{text} ± {half:.2g}"


def _table(grid: dict[str, list[Any]], table: list[dict[str, Any]]) -> list[str]:
    metrics = sorted({m for c in table for m in c["stats"]})
    head = [*grid, "runs", "failed", *(f"`{m}`" for m in metrics)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in table:
        row = [str(c["point"][v]) for v in grid] + [str(c["runs"]), str(c["failed"])]
        row += [_fmt(*c["stats"][m]) if m in c["stats"] else "-" for m in metrics]
        lines.append("| " + " | ".join(row) + " |")
    return lines


def figure(out: Path, grid: dict[str, list[Any]], table: list[dict[str, Any]],
           metric: str) -> str | None:  # fmt: skip
    """``metric`` against each grid var: a panel per var, a line per combination of the
    other vars (their mean where there are too many), error bars the 95 % interval."""
    if not grid or not any(metric in c["stats"] for c in table):
        return None
    plt = pyplot()
    fig, axes = plt.subplots(1, len(grid), figsize=(4.6 * len(grid), 3.6), squeeze=False)
    for ax, var in zip(axes[0], grid, strict=True):
        others = [v for v in grid if v != var]
        combos = list(itertools.product(*(grid[v] for v in others)))
        xs = list(range(len(grid[var])))
        numeric = all(_number(v) for v in grid[var])
        if numeric:
            xs = [float(v) for v in grid[var]]
        for combo in combos if len(combos) <= MAX_LINES else [None]:
            ys, errs = [], []
            for value in grid[var]:
                picked = [c for c in table if c["point"][var] == value and metric in c["stats"]
                          and _matches(c["point"], others, combo)]  # fmt: skip
                means = [c["stats"][metric][0] for c in picked]
                ys.append(sum(means) / len(means) if means else float("nan"))
                halves = [c["stats"][metric][1] or 0.0 for c in picked]
                errs.append(max(halves) if halves and combo is not None else 0.0)
            label = ("mean over " + ", ".join(others)) if combo is None else (
                ", ".join(f"{o}={w}" for o, w in zip(others, combo, strict=True)) or None)
            ax.errorbar(xs, ys, yerr=errs, marker="o", capsize=3, label=label)
        if numeric and min(xs) > 0 and max(xs) / min(xs) >= 10:
            ax.set_xscale("log")  # noise levels, rates: decades apart
            ax.minorticks_off()
            ax.set_xticks(xs, [f"{v:g}" for v in xs])
        means = [c["stats"][metric][0] for c in table if metric in c["stats"]]
        if means and min(means) > 0 and max(means) / min(means) >= 50:
            ax.set_yscale("log")  # an error that grows by decades
        ax.set_xlabel(var)
        ax.set_ylabel(metric)
        if not numeric:
            ax.set_xticks(xs, [str(v) for v in grid[var]])
        if others:
            ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    return save(fig, out, f"{metric}.png")


def write_report(
    out: Path,
    graph: Path,
    grid: dict[str, list[Any]],
    results: list[dict[str, Any]],
    command: str,
    metric: str | None,
) -> Path:
    """Write ``out/report.md`` (and its figure); return its path."""
    table = cells(grid, results)
    names = sorted({m for c in table for m in c["stats"]})
    chosen = metric or next((m for m in PREFERRED if m in names), names[0] if names else None)
    png = figure(out, grid, table, chosen) if chosen else None
    failed = [r for r in results if r.get("status") != "ok"]
    wall = sum(float(r.get("wall_s") or 0.0) for r in results if not r.get("cached"))
    lines = [
        f"# Sweep of `{graph.name}`",
        "",
        f"Generated by `{command}` on {dt.datetime.now(dt.timezone.utc):%Y-%m-%d %H:%M} UTC; "
        f"machine: {platform.node()} ({platform.machine()}), Python {platform.python_version()}."
        f" {len(results)} runs ({sum(bool(r.get('cached')) for r in results)} from the cache, "
        f"{len(failed)} failed); {wall:.0f} s of run time computed.",
        "",
        "Each cell: the mean over its seeds ± the half-width of the 95 % confidence interval "
        "(Student's t; none for one seed).",
        "",
        *_table(grid, table),
        "",
    ]
    if png:
        lines += [f"![{chosen} against each grid var]({png})", ""]
    if failed:
        lines += ["## Failed runs", ""]
        lines += [f"- {r['point']} seed {r['seed']}: {'; '.join(r.get('problems') or [])}"
                  for r in failed] + [""]  # fmt: skip
    path = out / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
