"""The closed-loop results matrix: what is run, what is expected of it, and its cells.

Two modes of graphs/sim-closed-loop.yaml (the paper's Table 4 configuration, stepper stage
at 10 Hz; and the flexure stage at 500 Hz with a 200 ms sliding event window and a
0.7 um stage dither that keeps the stabilised field visible), the
trajectories and noise levels of Table 4, the paper's Table 4 numbers, our targets on the
true residual, and :class:`ClCell`: the runs of one (mode, trajectory, noise) over the
seeds, as built from run results by :func:`aggregate`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from typing import Any

from ultrafine.tools.result_cells import (
    GRAPHS,
    SEED0,
    TRAJECTORIES,
    cell_fields,
    group_runs,
    mark,
    mean_metric,
    metric_values,
    noise_label,
    seeds_text,
)
from ultrafine.tools.result_stats import mean_ci

__all__ = [
    "AXES",
    "EXAMPLE",
    "GRAPH",
    "GRAPHS",
    "MODES",
    "NOISES",
    "PAPER_TABLE4",
    "SEED0",
    "TRAJECTORIES",
    "ClCell",
    "ClMode",
    "aggregate",
    "axis_marks",
    "cell_mark",
    "noise_label",
    "seeds_text",
    "target",
]

GRAPH = "sim-closed-loop.yaml"
NOISES = (1e-9, 1e-8, 1e-7)  # the paper's Table 4 columns
AXES = ("x", "y")
EXAMPLE = ("stepper10", "circle", 1e-8)  # the paper's Fig. 12: residual.csv kept and plotted


@dataclasses.dataclass(frozen=True)
class ClMode:
    key: str
    label: str
    sets: dict[str, Any]  # graph vars besides trajectory, noise, duration_s
    default_duration_s: float
    target_text: str


MODES = {
    "stepper10": ClMode(
        "stepper10",
        "stepper stage, 10 Hz (paper Table 4 configuration)",
        {"stage": "stepper", "loop_hz": 10.0, "window_ms": 0.0},
        20.0,
        "true sigma below the paper's Table 4 value, per axis",
    ),
    "flexure500": ClMode(
        "flexure500",
        "flexure stage, 500 Hz, 200 ms event window, 0.7 um dither at 5 Hz",
        {
            "stage": "flexure",
            "loop_hz": 500.0,
            "window_ms": 200.0,
            "dither_um": 0.7,
            "dither_hz": 5.0,
        },
        8.0,
        "true sigma <= 1 arcsec per axis at 1e-9 and 1e-8, <= 4 at 1e-7",
    ),
}

# the paper's Table 4: closed-loop 1-sigma deviation (arcsec), measured with the event sensor
PAPER_TABLE4: dict[tuple[str, str, float], float] = {
    ("linear", "x", 1e-9): 3.36,
    ("linear", "x", 1e-8): 2.61,
    ("linear", "x", 1e-7): 3.62,
    ("linear", "y", 1e-9): 2.61,
    ("linear", "y", 1e-8): 2.73,
    ("linear", "y", 1e-7): 3.70,
    ("square", "x", 1e-9): 3.28,
    ("square", "x", 1e-8): 3.87,
    ("square", "x", 1e-7): 4.59,
    ("square", "y", 1e-9): 3.74,
    ("square", "y", 1e-8): 4.29,
    ("square", "y", 1e-7): 5.22,
    ("circle", "x", 1e-9): 7.79,
    ("circle", "x", 1e-8): 3.74,
    ("circle", "x", 1e-7): 4.71,
    ("circle", "y", 1e-9): 4.21,
    ("circle", "y", 1e-8): 4.63,
    ("circle", "y", 1e-7): 5.01,
}
FLEXURE_TARGETS = {1e-9: 1.0, 1e-8: 1.0, 1e-7: 4.0}  # true sigma per axis, at or below


def target(mode: str, trajectory: str, axis: str, noise: float) -> tuple[float, bool] | None:
    """(bound on the true sigma of that axis, strict) or None where we set no target."""
    if mode == "stepper10":
        paper = PAPER_TABLE4.get((trajectory, axis, noise))
        return None if paper is None else (paper, True)  # "beaten": strictly below
    if mode == "flexure500" and noise in FLEXURE_TARGETS:
        return FLEXURE_TARGETS[noise], False
    return None


@dataclasses.dataclass
class ClCell:
    """The runs of one (mode, trajectory, noise) over the seeds; values are seed means."""

    mode: str
    trajectory: str
    noise: float
    runs: int
    failed: int
    sigma: dict[str, float | None]  # true residual, per axis
    sigma_ci: dict[str, float | None]  # 95 % half-width (None for one run)
    measured: dict[str, float | None]  # the filter's estimate: the paper's measurement
    rms_radial: float | None
    settle_time: float | None
    saturated: float | None
    problems: list[str] = dataclasses.field(default_factory=list)

    def paper(self, axis: str) -> float | None:
        return PAPER_TABLE4.get((self.trajectory, axis, self.noise))

    def ratio(self, axis: str) -> float | None:
        """Our true sigma over the paper's Table 4 value."""
        p, s = self.paper(axis), self.sigma.get(axis)
        return None if p is None or s is None else s / p

    def target(self, axis: str) -> tuple[float, bool] | None:
        return target(self.mode, self.trajectory, axis, self.noise)


def aggregate(results: Iterable[dict[str, Any]]) -> list[ClCell]:
    """Group run results (dicts with mode, trajectory, noise, seed, status, metrics) into
    cells, ordered by mode, trajectory and noise."""
    cells = []
    for key, runs, ok in group_runs(results, MODES):
        sigma, sigma_ci = {}, {}
        for axis in AXES:
            values = metric_values(ok, f"sigma_{axis}_arcsec")
            sigma[axis], sigma_ci[axis] = mean_ci(values) if values else (None, None)
        cells.append(
            ClCell(
                **cell_fields(key, runs, ok),
                sigma=sigma,
                sigma_ci=sigma_ci,
                measured={a: mean_metric(ok, f"sigma_{a}_measured_arcsec") for a in AXES},
                rms_radial=mean_metric(ok, "rms_radial_arcsec"),
                settle_time=mean_metric(ok, "settle_time_s"),
                saturated=mean_metric(ok, "saturated_fraction"),
            )
        )
    return cells


def axis_marks(cell: ClCell) -> dict[str, str]:
    """Per axis: 'met', 'MISSED' or '' (no target)."""
    out = {}
    for axis in AXES:
        t = cell.target(axis)
        out[axis] = mark(cell.sigma.get(axis), t[0] if t else None, strict=t[1] if t else False)
    return out


def cell_mark(cell: ClCell) -> str:
    """'met' when every axis with a target meets it, 'MISSED' otherwise, '' with none."""
    marks = [m for m in axis_marks(cell).values() if m]
    if not marks:
        return ""
    return "met" if all(m == "met" for m in marks) else "MISSED"
