"""Running the closed-loop result tasks, each in a fresh spawned process with time/memory caps.

The same scheme as :mod:`ultrafine.tools.result_runs` (whose run function is the open
loop's): :func:`make_tasks` lists one task per (mode, trajectory, noise, seed);
:func:`run_tasks` runs them ``jobs`` at a time, each in its own process
(:func:`run_one`, in a temporary run folder), killing a run past its wall-time limit and
capping its address space, so that one broken run gives a failed result and the others go on.
"""

from __future__ import annotations

import csv
import json
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ultrafine.tools import result_runs
from ultrafine.tools.closed_loop_cells import EXAMPLE, GRAPH, GRAPHS, MODES, SEED0
from ultrafine.tools.result_runs import DEFAULT_TIMEOUT_S, default_memory_limit_gb

__all__ = ["DEFAULT_TIMEOUT_S", "default_memory_limit_gb", "make_tasks", "run_one", "run_tasks"]

RESIDUAL_COLUMNS = ("t_us", "err_x_arcsec", "err_y_arcsec")


def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """Run one (mode, trajectory, noise, seed) in this process, in a temporary run folder;
    return its metrics, the evaluation's settle_s, and (if ``task['keep_residual']``) the
    residual rows (t_us, err_x_arcsec, err_y_arcsec)."""
    from ultrafine.runtime.loader import GraphError, load_graph
    from ultrafine.runtime.runner import run_graph

    out = result_runs.failed_result(task, "residual_rows", "")
    out["problems"] = []
    sets = dict(MODES[task["mode"]].sets)
    sets.update(
        trajectory=task["trajectory"],
        noise=float(task["noise"]),
        duration_s=float(task["duration_s"]),
    )
    wall0 = time.perf_counter()
    try:
        graph = load_graph(Path(task["graph"]), sets, seed=task["seed"])
        evaluation = next(
            (b for b in graph.blocks.values() if b.type == "ClosedLoopEvaluation"), None
        )
        params = evaluation.params if evaluation is not None else {}
        out["settle_s"] = float(params.get("settle_s", 0.0))
        out["settle_band_arcsec"] = params.get("settle_band_arcsec")
        with tempfile.TemporaryDirectory(prefix="ultrafine-closed-loop-") as tmp:
            outcome = run_graph(graph, Path(tmp) / "run", quiet=True)
            run_dir = outcome.out_dir
            out["status"] = outcome.run["status"]
            out["problems"] = list(outcome.run["problems"])
            out["metrics"] = json.loads((run_dir / "metrics.json").read_text())
            residual = run_dir / str(params.get("filename", "residual.csv"))
            if task.get("keep_residual") and residual.exists():
                with open(residual, newline="", encoding="utf-8") as f:
                    out["residual_rows"] = [
                        {k: float(row[k]) for k in RESIDUAL_COLUMNS} for row in csv.DictReader(f)
                    ]
    except GraphError as exc:
        out["problems"] = [str(p) for p in exc.problems]
    except Exception as exc:  # a broken block must not stop the other cells
        out["problems"] = [f"{type(exc).__name__}: {exc}"]
    out["wall_s"] = time.perf_counter() - wall0
    return out


def make_tasks(
    modes: Iterable[str],
    trajectories: Iterable[str],
    noises: Iterable[float],
    seeds: int,
    duration_s: float | None,
) -> list[dict[str, Any]]:
    """One task per (mode, trajectory, noise, seed); the example cell keeps its residual."""
    tasks = []
    for mode in modes:
        m = MODES[mode]
        for trajectory in trajectories:
            for noise in noises:
                for seed in range(SEED0, SEED0 + seeds):
                    tasks.append(
                        {
                            "mode": mode,
                            "graph": str(GRAPHS / GRAPH),
                            "trajectory": trajectory,
                            "noise": float(noise),
                            "seed": seed,
                            "duration_s": duration_s or m.default_duration_s,
                            "keep_residual": (mode, trajectory, noise) == EXAMPLE and seed == SEED0,
                        }
                    )
    return tasks


def _log_line(res: dict[str, Any], done: int, total: int) -> str:
    m = res["metrics"] if res["status"] == "ok" else {}

    def f(name: str) -> str:
        return f"{m[name]:.3g}" if name in m else "-"

    line = (
        f"[{done}/{total}] {res['mode']} {res['trajectory']} noise {res['noise']:g} "
        f"seed {res['seed']}: {res['status']}, sigma x {f('sigma_x_arcsec')} "
        f"y {f('sigma_y_arcsec')} arcsec ({res['wall_s']:.1f} s)"
    )
    if res["status"] != "ok":
        line += f": {'; '.join(res['problems'])[:200]}"
    return line


def run_tasks(
    tasks: list[dict[str, Any]],
    jobs: int,
    log=None,
    *,
    timeout_s: float | None = None,
    memory_gb: float | None = None,
):
    """:func:`ultrafine.tools.result_runs.run_tasks` with the closed loop's run function."""
    return result_runs.run_tasks(
        tasks,
        jobs,
        log,
        timeout_s=timeout_s,
        memory_gb=memory_gb,
        run=run_one,
        summary=_log_line,
        no_rows="residual_rows",
    )
