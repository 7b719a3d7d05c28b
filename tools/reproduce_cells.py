"""The runs of ``ultrafine reproduce`` grouped into cells, and the paper's numbers beside them.

A :class:`Cell` is one (experiment, point): its runs over the seeds, every numeric metric
as the mean and the half-width of its 95 % confidence interval (Student's t; none for a
single run). :class:`Cells` finds a cell by experiment and point values. The paper's
numbers come from where the single-purpose reports keep them (NOTES.md's reading).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from typing import Any

from ultrafine.tools.bench_pipeline import PAPER as PAPER_TABLE5
from ultrafine.tools.paper_numbers import (
    ASTERIA_RMS_ARCSEC,
    PAPER_10HZ_ARCSEC,
    PAPER_TABLE4,
    jitter_rms_arcsec,
    paper_claim,
)
from ultrafine.tools.stats import mean_ci

__all__ = [
    "ASTERIA_RMS_ARCSEC",
    "PAPER_10HZ_ARCSEC",
    "PAPER_TABLE4",
    "PAPER_TABLE5",
    "Cell",
    "Cells",
    "farthest_from_one",
    "jitter_rms_arcsec",
    "open_loop_bound",
    "ratio",
    "self_ratio",
]

SELF_TOLERANCE = 1.5  # issue 17: the self-assessment within this factor of the true σ

# the open-loop experiments and the modes whose paper claims (paper_numbers.paper_claim) they test
OPEN_LOOP_MODES = {"open_10hz": "10hz", "open_hf": "hf"}


def open_loop_bound(experiment: str, noise: float) -> float | None:
    """The RMSE the paper's claim bounds an open-loop cell by (None: it claims nothing)."""
    claim = paper_claim(OPEN_LOOP_MODES[experiment], noise)
    return None if claim is None else claim[1]


@dataclasses.dataclass
class Cell:
    """One (experiment, point) over its seeds."""

    experiment: str
    point: dict[str, Any]
    runs: int
    failed: int
    metrics: dict[str, tuple[float, float | None]]  # name -> (mean, 95 % half-width)
    values: dict[str, list[float]]  # name -> per-seed values
    problems: list[str]
    rows: list[dict[str, float]] | None  # the kept rows of the first seed, if any
    settle_s: float | None

    def mean(self, name: str) -> float | None:
        got = self.metrics.get(name)
        return None if got is None else got[0]

    def ci(self, name: str) -> float | None:
        got = self.metrics.get(name)
        return None if got is None else got[1]

    def worst(self, name: str) -> float | None:
        """The largest per-seed value of ``name`` (None without one)."""
        got = self.values.get(name)
        return max(got) if got else None

    def text(self, name: str, digits: int = 3) -> str:
        """``mean ± ci`` (``mean`` for one run, ``-`` without a value)."""
        got = self.metrics.get(name)
        if got is None:
            return "-"
        mean, ci = got
        return _num(mean, digits) + ("" if ci is None else f" ± {_num(ci, 2)}")


def _num(x: float, digits: int) -> str:
    if not math.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}" if abs(x) < 1000 else f"{x:.0f}"


def ratio(ours: float | None, paper: float | None) -> str:
    """``ours / paper`` as ``0.52x`` (``-`` when either is missing)."""
    if ours is None or paper is None or paper == 0:
        return "-"
    return f"{ours / paper:.2f}x"


class Cells:
    """The cells of a reproduce run, found by experiment and point."""

    def __init__(self, results: Iterable[dict[str, Any]]) -> None:
        groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
        for r in results:
            groups.setdefault((r["experiment"], _point_key(r["point"])), []).append(r)
        self.cells: list[Cell] = [_cell(runs) for runs in groups.values()]

    def of(self, experiment: str) -> list[Cell]:
        return [c for c in self.cells if c.experiment == experiment]

    def find(self, experiment: str, **point: Any) -> Cell | None:
        """The cell whose point has these values (None: not run, e.g. in --quick)."""
        for c in self.of(experiment):
            if all(_same(c.point.get(k), v) for k, v in point.items()):
                return c
        return None

    def to_json(self) -> list[dict[str, Any]]:
        return [
            {
                "experiment": c.experiment,
                "point": c.point,
                "runs": c.runs,
                "failed": c.failed,
                "metrics": {k: {"mean": m, "ci95": ci} for k, (m, ci) in c.metrics.items()},
                "values": c.values,
                "problems": c.problems,
            }
            for c in self.cells
        ]


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-15)
    return a == b


def _point_key(point: dict[str, Any]) -> str:
    return repr(sorted(point.items()))


def _cell(runs: list[dict[str, Any]]) -> Cell:
    ok = [r for r in runs if r.get("status") == "ok"]
    values: dict[str, list[float]] = {}
    for r in ok:
        for k, v in r.get("metrics", {}).items():
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                values.setdefault(k, []).append(float(v))
    first = min(runs, key=lambda r: r["seed"])
    kept = next((r for r in ok if r.get("rows")), None)
    return Cell(
        experiment=first["experiment"],
        point=dict(first["point"]),
        runs=len(runs),
        failed=len(runs) - len(ok),
        metrics={k: mean_ci(v) for k, v in values.items()},
        values=values,
        problems=[
            f"seed {r['seed']}: {'; '.join(r.get('problems') or [])}"
            for r in runs
            if r.get("status") != "ok"
        ],
        rows=kept.get("rows") if kept else None,
        settle_s=kept.get("settle_s") if kept else None,
    )


def self_ratio(cell: Cell, axis: str) -> float | None:
    """The worst seed's true σ over the self-assessed σ along ``axis`` (the one farthest
    from 1 either way); None without both metrics."""
    true = cell.values.get(f"sigma_{axis}_arcsec", [])
    own = cell.values.get(f"sigma_{axis}_self_arcsec", [])
    pairs = [(t, s) for t, s in zip(true, own, strict=False) if s > 0]
    if not pairs or len(true) != len(own):
        return None
    return farthest_from_one(t / s for t, s in pairs)


def farthest_from_one(ratios: Iterable[float]) -> float:
    """The ratio farthest from 1 either way (2 and 0.5 are as far)."""
    return max(ratios, key=lambda r: max(r, 1 / r))
