"""The open-loop results matrix: what is run, what is expected of it, and its cells.

The modes (graph, duration, how it is scored), trajectories, noise levels and seeds; our
targets and the paper's claims per (mode, noise); :class:`Cell`, the runs of one
(mode, trajectory, noise) over the seeds, as built from run results by :func:`aggregate`;
and the met / MISSED marks of a cell against a bound.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ultrafine.tools.result_stats import mean_ci

REPO = Path(__file__).resolve().parent.parent
GRAPHS = REPO / "graphs"
TRAJECTORIES = ("linear", "square", "circle")
NOISES = (0.0, 1e-9, 1e-8, 1e-7, 1e-6)
SEED0 = 1  # seeds 1..N (1 is the graphs' default)
# NOTES.md convention: a paper noise level L is a per-axis jitter of 84.4 * L / 1e-6 arcsec
JITTER_ARCSEC_PER_LEVEL = 84.4 / 1e-6
EXAMPLE = ("10hz", "circle", 1e-8)  # the tracking example plotted from trajectory.csv


@dataclasses.dataclass(frozen=True)
class Mode:
    key: str
    label: str
    graph: str
    default_duration_s: float
    scored: str


MODES = {
    "10hz": Mode(
        "10hz",
        "10 Hz open loop + KF",
        "sim-open-loop.yaml",
        20.0,
        "against the truth without the jitter (truth_kind nominal)",
    ),
    "hf": Mode(
        "hf",
        "100 Hz high-frequency, no KF",
        "sim-high-frequency.yaml",
        10.0,
        "against the truth with the jitter (truth_kind total)",
    ),
}

# our targets on rmse_arcsec (the radial RMS), at or below: (mode, noise) -> arcsec
TARGETS: dict[tuple[str, float], float] = {
    ("10hz", 1e-9): 1.0,
    ("10hz", 1e-8): 1.0,
    ("10hz", 1e-7): 3.0,
    ("hf", 1e-6): 5.0,
}
PAPER_10HZ_ARCSEC = 10.0  # paper: open loop at 10 Hz with KF "below 10 arcsec up to 1e-7"


def jitter_rms_arcsec(noise: float) -> float:
    """The radial RMS of the jitter itself (both axes): the error of not tracking it."""
    return JITTER_ARCSEC_PER_LEVEL * noise * math.sqrt(2.0)


def paper_claim(mode: str, noise: float) -> tuple[str, float] | None:
    """(claim in words, bound the RMSE must stay below) or None where the paper says nothing."""
    if mode == "10hz" and noise <= 1e-7:
        return f"< {PAPER_10HZ_ARCSEC:g}", PAPER_10HZ_ARCSEC
    if mode == "hf" and noise == 1e-6:
        bound = jitter_rms_arcsec(noise)
        return f"tracks the jitter (< its {bound:.0f} RMS)", bound
    return None


@dataclasses.dataclass
class Cell:
    """The runs of one (mode, trajectory, noise) over the seeds."""

    mode: str
    trajectory: str
    noise: float
    runs: int
    failed: int
    rmse: float | None  # mean over the runs that produced an RMSE
    rmse_ci: float | None  # half-width of the 95 % interval (None for one run)
    rmse_x: float | None
    rmse_y: float | None
    max_error: float | None
    tracked: float | None
    batches: float | None
    rmse_values: list[float]
    problems: list[str] = dataclasses.field(default_factory=list)  # of the failed runs

    @property
    def target(self) -> float | None:
        return TARGETS.get((self.mode, self.noise))

    @property
    def paper(self) -> tuple[str, float] | None:
        return paper_claim(self.mode, self.noise)


def mean_metric(ok: Iterable[dict[str, Any]], name: str) -> float | None:
    """The mean of the metric ``name`` over the runs that have it (None: none has)."""
    values = metric_values(ok, name)
    return statistics.fmean(values) if values else None


def group_runs(
    results: Iterable[dict[str, Any]], modes: Iterable[str]
) -> list[tuple[tuple[str, str, float], list[dict[str, Any]], list[dict[str, Any]]]]:
    """Run results (dicts with mode, trajectory, noise, status, metrics) grouped by
    (mode, trajectory, noise), ordered by mode (as in ``modes``), trajectory and noise:
    ((mode, trajectory, noise), its runs, those of them that finished ok)."""
    groups: dict[tuple[str, str, float], list[dict[str, Any]]] = {}
    for r in results:
        groups.setdefault((r["mode"], r["trajectory"], float(r["noise"])), []).append(r)
    mode_order = {m: i for i, m in enumerate(modes)}
    traj_order = {t: i for i, t in enumerate(TRAJECTORIES)}
    ordered = sorted(
        groups.items(),
        key=lambda kv: (mode_order.get(kv[0][0], 99), traj_order.get(kv[0][1], 99), kv[0]),
    )
    return [(key, runs, [r for r in runs if r.get("status") == "ok"]) for key, runs in ordered]


def metric_values(ok: Iterable[dict[str, Any]], name: str) -> list[float]:
    """The metric ``name`` of each run that has it."""
    return [float(r["metrics"][name]) for r in ok if name in r["metrics"]]


def cell_fields(
    key: tuple[str, str, float], runs: list[dict[str, Any]], ok: list[dict[str, Any]]
) -> dict[str, Any]:
    """What every cell says of its runs: mode, trajectory, noise, runs, failed, problems."""
    mode, trajectory, noise = key
    return {
        "mode": mode,
        "trajectory": trajectory,
        "noise": noise,
        "runs": len(runs),
        "failed": len(runs) - len(ok),
        "problems": run_problems(runs),
    }


def run_problems(runs: Iterable[dict[str, Any]]) -> list[str]:
    """One line per failed run: its seed and problems."""
    return [
        f"seed {r.get('seed', '?')}: {'; '.join(r.get('problems') or []) or 'failed'}"
        for r in runs
        if r.get("status") != "ok"
    ]


def aggregate(results: Iterable[dict[str, Any]]) -> list[Cell]:
    """Group run results (dicts with mode, trajectory, noise, status, metrics) into cells,
    ordered by mode, trajectory and noise."""
    cells = []
    for key, runs, ok in group_runs(results, MODES):
        rmse_values = metric_values(ok, "rmse_arcsec")
        mean, ci = mean_ci(rmse_values) if rmse_values else (None, None)
        cells.append(
            Cell(
                **cell_fields(key, runs, ok),
                rmse=mean,
                rmse_ci=ci,
                rmse_x=mean_metric(ok, "rmse_x_arcsec"),
                rmse_y=mean_metric(ok, "rmse_y_arcsec"),
                max_error=mean_metric(ok, "max_error_arcsec"),
                tracked=mean_metric(ok, "tracked_fraction"),
                batches=mean_metric(ok, "batches"),
                rmse_values=rmse_values,
            )
        )
    return cells


def mark(value: float | None, bound: float | None, strict: bool = False) -> str:
    """'met', 'MISSED' (also for no estimate at all) or '' where there is no bound."""
    if bound is None:
        return ""
    if value is None:
        return "MISSED"
    good = value < bound if strict else value <= bound
    return "met" if good else "MISSED"


def target_mark(cell: Cell) -> str:
    return mark(cell.rmse, cell.target)


def paper_mark(cell: Cell) -> str:
    claim = cell.paper
    return mark(cell.rmse, claim[1] if claim else None, strict=True)


def noise_label(noise: float) -> str:
    return "0 (none)" if noise == 0 else f"{noise:.0e}".replace("e-0", "e-")


def seeds_text(seeds: int) -> str:
    return f"seeds {SEED0}..{SEED0 + seeds - 1}" if seeds > 1 else f"seed {SEED0}"
