"""What ``ultrafine reproduce`` runs: the experiments of the paper and beyond, full or quick.

An :class:`Experiment` is one graph swept over a list of points (each point a dict of
graph vars or ``block.param`` overrides, as ``--set`` takes them), each point run with
seeds 1..N; :func:`experiments` gives the full matrix or the ``--quick`` one, and
:func:`make_tasks` turns them into one task per (experiment, point, seed). The paper's own
numbers that the report prints beside ours live in :mod:`~ultrafine.tools.reproduce_paper`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ultrafine.tools.repo_info import GRAPHS

SEED0 = 1  # seeds 1..N (1 is the graphs' default)

TRAJECTORIES = ("linear", "square", "circle")
OPEN_NOISES = (0.0, 1e-9, 1e-8, 1e-7, 1e-6)
TABLE4_NOISES = (1e-9, 1e-8, 1e-7)
# the paper's configuration: one loop period of events per estimate, no dither
STEPPER10 = {"stage": "stepper", "loop_hz": 10.0, "window_ms": 0.0, "dither_um": 0.0}
# a fast flexure loop sees the field through a sliding window, kept visible by a dither
# (the recipe before the defaults followed the rate: a fixed dither)
FLEXURE_FAST = {"stage": "flexure", "window_ms": 200.0, "dither_um": 0.7, "dither_hz": 5.0,
                "dither_adaptive": False}  # fmt: skip
DEFAULT_RATES_HZ = (5.0, 10.0, 50.0, 100.0, 500.0, 1000.0)
# issue 17: the flexure at 500 Hz with the graph's defaults (window, adaptive dither and
# its rate derived from the rate and the stage: blocks/control/loop_plan.py)
FLEXURE500 = {"stage": "flexure", "loop_hz": 500.0}
TRAJECTORY_ROWS = ("t_us", "est_x_px", "est_y_px", "true_x_px", "true_y_px")
RESIDUAL_ROWS = ("t_us", "err_x_arcsec", "err_y_arcsec")
# boresights (ra, dec) for the stars-in-view sweep: sparse and rich parts of the sky
BORESIGHTS = (
    (30.0, 30.0),
    (180.0, 60.0),
    (90.0, -20.0),
    (270.0, -30.0),
    (0.0, 80.0),
    (120.0, 10.0),
    (200.0, -60.0),
    (300.0, 40.0),
)


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One graph over a list of points, ``seeds`` runs each."""

    key: str
    title: str
    graph: str  # a file in graphs/, or "" for the compute benchmark
    points: tuple[dict[str, Any], ...]
    seeds: int
    duration_s: float  # graph time per run unless a point sets duration_s
    base: dict[str, Any] = dataclasses.field(default_factory=dict)  # sets of every point
    keep: tuple[dict[str, Any], ...] = ()  # points whose first seed keeps its rows
    rows_file: str = ""
    columns: tuple[str, ...] = ()
    kind: str = "graph"  # "graph" or "pipeline"
    seed0: int = SEED0  # the first seed (seeds seed0 .. seed0 + seeds - 1)


def _grid(**axes: tuple[Any, ...]) -> tuple[dict[str, Any], ...]:
    points: list[dict[str, Any]] = [{}]
    for name, values in axes.items():
        points = [{**p, name: v} for p in points for v in values]
    return tuple(points)


def experiments(quick: bool = False, seeds: int | None = None) -> list[Experiment]:
    """The experiment matrix; ``quick`` is a reduced one (one seed, fewer points, shorter
    runs) that finishes in minutes; ``seeds`` overrides the seeds of the multi-seed ones."""
    q = quick

    def n(full: int) -> int:
        return 1 if q else (seeds or full)

    def table4(key: str, title: str, graph: str, base: dict[str, Any]) -> Experiment:
        """A closed loop over Table 4's cells, 5 seeds (issue 17: means and the worst)."""
        return Experiment(key, title, graph,
                          _grid(trajectory=traj, noise=(1e-8,) if q else TABLE4_NOISES),
                          n(5), 8.0 if q else 20.0, base=base, keep=(circle_1e8,),
                          rows_file="residual.csv", columns=RESIDUAL_ROWS)  # fmt: skip

    traj = TRAJECTORIES
    circle_1e8 = {"trajectory": "circle", "noise": 1e-8}
    return [
        Experiment(
            "open_10hz",
            "10 Hz open loop + Kalman filter (paper Fig. 10, 11)",
            "sim-open-loop.yaml",
            _grid(trajectory=traj, noise=(1e-8, 1e-7) if q else OPEN_NOISES),
            n(3),
            6.0 if q else 20.0,
            keep=tuple({"trajectory": t, "noise": 1e-8} for t in traj),
            rows_file="trajectory.csv",
            columns=TRAJECTORY_ROWS,
        ),
        Experiment(
            "open_hf",
            "100 Hz high-frequency mode, no filter (paper Fig. 9, 11)",
            "sim-high-frequency.yaml",
            _grid(trajectory=traj, noise=(1e-6,) if q else OPEN_NOISES),
            n(3),
            4.0 if q else 10.0,
            keep=({"trajectory": "circle", "noise": 1e-6},),
            rows_file="trajectory.csv",
            columns=TRAJECTORY_ROWS,
        ),
        Experiment(
            "seeds_open",
            "10 Hz open loop + Kalman filter at 1e-8, seeds 11-20 (none calibrated on)",
            "sim-open-loop.yaml",
            _grid(trajectory=traj),
            n(10),
            6.0 if q else 20.0,
            base={"noise": 1e-8},
            seed0=11,
        ),
        table4("closed_stepper10", "closed loop, stepper stage, 10 Hz (paper Table 4, Fig. 12)",
               "sim-closed-loop.yaml", STEPPER10),  # fmt: skip
        table4("closed_stepper10_v2", "closed loop, stepper stage, 10 Hz, perception v2 "
               "(Table 4 beside)", "sim-closed-loop-v2.yaml", {"stage": "stepper",
               "loop_hz": 10.0}),  # fmt: skip
        Experiment(
            "closed_flexure500",
            "closed loop, flexure stage, 500 Hz, the graph's defaults",
            "sim-closed-loop.yaml",
            ({"trajectory": "circle", "noise": 1e-8},)
            if q
            else _grid(trajectory=traj, noise=TABLE4_NOISES),
            n(5),  # issue 17: means and the worst of 5 seeds
            3.0 if q else 8.0,
            base=FLEXURE500,
            keep=(circle_1e8,),
            rows_file="residual.csv",
            columns=RESIDUAL_ROWS,
        ),
        Experiment(
            "realistic",
            "realistic exposure: ADCS drift + wheel harmonics, flexure, 100 Hz",
            "sim-closed-loop-realistic.yaml",
            ({"feedforward_gain": 0.15, "duration_s": 10.0},)
            if q
            else (
                {"feedforward_gain": 0.15, "duration_s": 1200.0},  # issue 17: 20 minutes
                {"feedforward_gain": 0.0, "duration_s": 60.0},
            ),
            1,
            10.0,
            keep=({"feedforward_gain": 0.15, "duration_s": 10.0 if q else 1200.0},),
            rows_file="residual.csv",
            columns=RESIDUAL_ROWS,
        ),
        Experiment(  # issue 17: means and the worst of 5 seeds (the 20-minute run is one)
            "realistic_seeds",
            "realistic exposure over seeds, 60 s each",
            "sim-closed-loop-realistic.yaml",
            ({"feedforward_gain": 0.15, "duration_s": 10.0 if q else 60.0},),
            n(5),
            10.0 if q else 60.0,
            seed0=2 if q else SEED0,  # quick: another seed than the realistic run's
        ),
        Experiment(
            "compute",
            "compute time per batch on the paper's 35 s sequence (paper Table 5)",
            "",
            ({"sequence_s": 3.0 if q else 35.0},),
            1,
            3.0 if q else 35.0,
            kind="pipeline",
        ),
        Experiment(
            "sweep_magnitude",
            "accuracy against the star magnitude limit (10 Hz + KF)",
            "sim-open-loop.yaml",
            _grid(**{"camera.mag_limit": (9.0, 10.0) if q else (8.5, 9.0, 9.5, 10.0)}),
            n(3),
            6.0 if q else 20.0,
            base=circle_1e8,
        ),
        Experiment(
            "sweep_stars",
            "accuracy against the number of stars in view (10 Hz + KF)",
            "sim-open-loop.yaml",
            tuple(
                {"ra_deg": ra, "dec_deg": dec, "camera.mag_limit": m}
                for (ra, dec) in (BORESIGHTS[:3] if q else BORESIGHTS)
                for m in ((10.0,) if q else (9.0, 10.0))
            ),
            1,
            6.0 if q else 20.0,
            base=circle_1e8,
        ),
        Experiment(
            "sweep_window_kf",
            "accuracy against the batch window, 10 Hz-style + KF",
            "sim-open-loop.yaml",
            _grid(window_ms=(3.0, 10.0, 100.0) if q else (1.0, 3.0, 10.0, 30.0, 100.0)),
            n(3),
            4.0 if q else 10.0,
            base=circle_1e8,
        ),
        Experiment(
            "sweep_window_hf",
            "accuracy against the batch window, no filter, 1e-7 jitter",
            "sim-high-frequency.yaml",
            _grid(window_ms=(3.0, 10.0) if q else (1.0, 3.0, 10.0, 30.0, 100.0)),
            n(3),
            4.0 if q else 10.0,
            base={"trajectory": "circle", "noise": 1e-7},
        ),
        Experiment(
            "sweep_rate_stepper",
            "closed loop against loop rate: stepper stage",
            "sim-closed-loop.yaml",
            _grid(loop_hz=(5.0, 10.0) if q else (2.0, 5.0, 10.0, 20.0, 50.0)),
            n(3),
            6.0 if q else 10.0,
            base={**circle_1e8, "stage": "stepper", "window_ms": 0.0, "dither_um": 0.0},
        ),
        Experiment(
            "sweep_defaults",
            "closed loop with its defaults only, against stage and loop rate",
            "sim-closed-loop.yaml",
            _grid(stage=("stepper", "flexure"),
                  loop_hz=(10.0, 500.0) if q else DEFAULT_RATES_HZ),  # fmt: skip
            n(3),
            3.0 if q else 10.0,
            base=circle_1e8,
        ),
        Experiment(
            "sweep_rate_flexure",
            "closed loop against loop rate: flexure stage",
            "sim-closed-loop.yaml",
            _grid(loop_hz=(100.0, 500.0) if q else (10.0, 50.0, 100.0, 200.0, 500.0)),
            n(2),
            3.0 if q else 8.0,
            base={**circle_1e8, **FLEXURE_FAST},
        ),
        Experiment(
            "sweep_lag",
            "the low-light centroid lag: slowest photoreceptor against compensation",
            "sim-open-loop.yaml",
            _grid(
                **{
                    "camera.tau_max_us": (2000.0, 50000.0)
                    if q
                    else (2000.0, 10000.0, 50000.0, 100000.0),
                    "tracker.latency_ms": (0.0, 42.0),
                }
            ),
            n(3),
            6.0 if q else 20.0,
            base={"trajectory": "circle", "noise": 1e-9},
        ),
    ]


def point_label(point: dict[str, Any]) -> str:
    """``name=value`` pairs, as ``--set`` takes them."""
    return " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in point.items())


def make_tasks(exps: list[Experiment]) -> list[dict[str, Any]]:
    """One task per (experiment, point, seed), in matrix order."""
    tasks = []
    for exp in exps:
        for point in exp.points:
            for seed in range(exp.seed0, exp.seed0 + exp.seeds):
                sets = {**exp.base, **point}
                duration = float(sets.pop("duration_s", exp.duration_s))
                if exp.kind == "graph":
                    sets["duration_s"] = duration
                tasks.append(
                    {
                        "task_id": len(tasks),
                        "experiment": exp.key,
                        "kind": exp.kind,
                        "graph": str(GRAPHS / exp.graph) if exp.graph else "",
                        "point": point,
                        "sets": sets,
                        "seed": seed,
                        "duration_s": duration,
                        "rows_file": exp.rows_file
                        if point in exp.keep and seed == exp.seed0
                        else "",
                        "columns": list(exp.columns),
                        # the keys run_pool.failed_result copies into a failed result
                        "mode": exp.key,
                        "trajectory": str(sets.get("trajectory", "")),
                        "noise": float(sets.get("noise", 0.0)),
                    }
                )
    return tasks
