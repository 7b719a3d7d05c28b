"""Running the tasks of ``ultrafine reproduce``: cached ones skipped, the rest in parallel.

:func:`run_task` runs one task in this process (a graph through
:func:`~ultrafine.tools.result_runs.run_graph_task`, or the compute benchmark of
:mod:`~ultrafine.tools.bench_pipeline`); :func:`run_all` looks every task up in the
cache, runs the missing ones ``jobs`` at a time, each in a fresh spawned process with the
wall-time and memory caps of :func:`~ultrafine.tools.result_runs.run_tasks` (longest
first, so that the last job to finish is a short one), stores the new results and
reports progress.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from ultrafine.tools import result_runs
from ultrafine.tools.reproduce_cache import Cache, task_key
from ultrafine.tools.reproduce_progress import Progress

ROWS = "rows"  # the result field holding the kept rows file


def _identity(task: dict[str, Any], out: dict[str, Any]) -> dict[str, Any]:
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
        return _identity(task, _run_pipeline(task))

    def prepare(graph: Any, out: dict[str, Any]) -> str:
        for block in graph.blocks.values():  # what the plots need of the evaluation
            if block.type == "ClosedLoopEvaluation":
                out["settle_s"] = float(block.params.get("settle_s", 0.0))
        return task["rows_file"] or "trajectory.csv"

    out = result_runs.run_graph_task(
        task,
        dict(task["sets"]),
        rows_field=ROWS,
        keep_rows=bool(task["rows_file"]),
        prefix="ultrafine-reproduce-",
        prepare=prepare,
        columns=task["columns"] or None,
    )
    return _identity(task, out)


def _run_pipeline(task: dict[str, Any]) -> dict[str, Any]:
    from ultrafine.tools import bench_pipeline

    out = result_runs.failed_result(task, ROWS, "")
    wall0 = time.perf_counter()
    try:
        values, counts = bench_pipeline.measure(quick=task["sets"]["sequence_s"] < 35.0)
        out.update(status="ok", problems=[], metrics={**values, **counts})
    except Exception as exc:  # a broken benchmark must not stop the other runs
        out["problems"] = [f"{type(exc).__name__}: {exc}"]
    out["wall_s"] = time.perf_counter() - wall0
    return out


def run_all(
    tasks: list[dict[str, Any]],
    *,
    jobs: int,
    cache: Cache,
    machine: str,
    timeout_s: float | None,
    stream: TextIO | None = None,
    fresh: frozenset[str] = frozenset(),
) -> list[dict[str, Any]]:
    """Every task's result, in task order; each has ``cached`` (true: from the cache).
    The experiments named in ``fresh`` are computed again even where cached."""
    from ultrafine.runtime.loader import GraphError

    stream = stream if stream is not None else sys.stderr
    progress = Progress(tasks, jobs, stream)
    results: list[dict[str, Any] | None] = [None] * len(tasks)
    keys: dict[int, str] = {}
    todo: list[int] = []
    for i, task in enumerate(tasks):
        try:
            keys[i] = task_key(task, machine)
        except GraphError as exc:  # a bad graph fails its runs, the others go on
            res = _identity(task, result_runs.failed_result(task, ROWS, str(exc)))
            results[i] = {**res, "cached": False}
            progress.finished(i, res)
            continue
        hit = None if task["experiment"] in fresh else cache.get(keys[i])
        if hit is not None:
            results[i] = {**hit, "cached": True, "task_id": i}
            progress.finished(i, hit, cached=True)
        else:
            todo.append(i)
    todo.sort(key=lambda i: -progress.expected_s(tasks[i]))

    def on_done(res: dict[str, Any], done: int, total: int) -> str:
        progress.finished(int(res["task_id"]), res)
        return ""

    ran = result_runs.run_tasks(
        [tasks[i] for i in todo],
        jobs,
        log=lambda line: None,
        timeout_s=timeout_s,
        memory_gb=result_runs.default_memory_limit_gb(jobs),
        run=run_task,
        summary=on_done,
        no_rows=ROWS,
    )
    for i, res in zip(todo, ran, strict=True):
        res = _identity(tasks[i], res)
        cache.put(keys[i], res)
        results[i] = {**res, "cached": False}
    return [r for r in results if r is not None]
