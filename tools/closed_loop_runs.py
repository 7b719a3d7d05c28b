"""Running the closed-loop result tasks, each in a fresh spawned process with time/memory caps.

The same scheme as :mod:`ultrafine.tools.result_runs` (whose run function is the open
loop's): :func:`make_tasks` lists one task per (mode, trajectory, noise, seed);
:func:`run_tasks` runs them ``jobs`` at a time, each in its own process
(:func:`run_one`, in a temporary run folder), killing a run past its wall-time limit and
capping its address space, so that one broken run gives a failed result and the others go on.
"""

from __future__ import annotations

import functools
from typing import Any

from ultrafine.tools import result_runs
from ultrafine.tools.closed_loop_cells import EXAMPLE, GRAPH, MODES
from ultrafine.tools.result_runs import DEFAULT_TIMEOUT_S, default_memory_limit_gb

__all__ = ["DEFAULT_TIMEOUT_S", "default_memory_limit_gb", "make_tasks", "run_one", "run_tasks"]

RESIDUAL_COLUMNS = ("t_us", "err_x_arcsec", "err_y_arcsec")


def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """Run one (mode, trajectory, noise, seed) in this process, in a temporary run folder;
    return its metrics, the evaluation's settle_s, and (if ``task['keep_residual']``) the
    residual rows (t_us, err_x_arcsec, err_y_arcsec)."""
    sets = dict(MODES[task["mode"]].sets)
    sets.update(
        trajectory=task["trajectory"],
        noise=float(task["noise"]),
        duration_s=float(task["duration_s"]),
    )
    return result_runs.run_graph_task(
        task,
        sets,
        rows_field="residual_rows",
        keep_rows=bool(task.get("keep_residual")),
        prefix="ultrafine-closed-loop-",
        prepare=_evaluation_params,
        columns=RESIDUAL_COLUMNS,
    )


def _evaluation_params(graph: Any, out: dict[str, Any]) -> str:
    """Note the evaluation's settle_s and settle band in ``out``; its residual file's name."""
    evaluation = next((b for b in graph.blocks.values() if b.type == "ClosedLoopEvaluation"), None)
    params = evaluation.params if evaluation is not None else {}
    out["settle_s"] = float(params.get("settle_s", 0.0))
    out["settle_band_arcsec"] = params.get("settle_band_arcsec")
    return str(params.get("filename", "residual.csv"))


# one task per (mode, trajectory, noise, seed); the example cell keeps its residual
make_tasks = functools.partial(
    result_runs.make_tasks, table=MODES, example=EXAMPLE, graph=GRAPH, keep="keep_residual"
)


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


# result_runs.run_tasks with the closed loop's run function, log line and rows field
run_tasks = functools.partial(
    result_runs.run_tasks, run=run_one, summary=_log_line, no_rows="residual_rows"
)
