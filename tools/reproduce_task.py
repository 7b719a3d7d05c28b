"""One task of ``ultrafine reproduce``, run in this process: what decides a run's result.

:func:`run_task` runs a graph through :func:`~ultrafine.tools.run_pool.run_graph_task`
(keeping the rows file the task names), or the compute benchmark of
:mod:`~ultrafine.tools.bench_pipeline`. This file is part of the cache's code version
(:mod:`~ultrafine.tools.reproduce_cache`): editing it recomputes every run, editing the
scheduling, the report or the figures recomputes none.
"""

from __future__ import annotations

import time
from typing import Any

from ultrafine.tools import run_pool

ROWS = "rows"  # the result field holding the kept rows file


def identity(task: dict[str, Any], out: dict[str, Any]) -> dict[str, Any]:
    """``out`` labelled with the task it belongs to (and an empty rows field by default)."""
    out.update(
        task_id=task["task_id"],
        experiment=task["experiment"],
        point=task["point"],
        seed=task["seed"],
    )
    out.setdefault(ROWS, None)
    return out


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task here; its status, problems, metrics (and rows, when it keeps them)."""
    if task["kind"] == "pipeline":
        return identity(task, _run_pipeline(task))

    def prepare(graph: Any, out: dict[str, Any]) -> str:
        for block in graph.blocks.values():  # what the plots need of the evaluation
            if block.type == "ClosedLoopEvaluation":
                out["settle_s"] = float(block.params.get("settle_s", 0.0))
        return task["rows_file"] or "trajectory.csv"

    out = run_pool.run_graph_task(
        task,
        dict(task["sets"]),
        rows_field=ROWS,
        keep_rows=bool(task["rows_file"]),
        prefix="ultrafine-reproduce-",
        prepare=prepare,
        columns=task["columns"] or None,
    )
    return identity(task, out)


def _run_pipeline(task: dict[str, Any]) -> dict[str, Any]:
    from ultrafine.tools import bench_pipeline

    out = run_pool.failed_result(task, ROWS, "")
    wall0 = time.perf_counter()
    try:
        values, counts = bench_pipeline.measure(quick=task["sets"]["sequence_s"] < 35.0)
        out.update(status="ok", problems=[], metrics={**values, **counts})
    except Exception as exc:  # a broken benchmark must not stop the other runs
        out["problems"] = [f"{type(exc).__name__}: {exc}"]
    out["wall_s"] = time.perf_counter() - wall0
    return out
