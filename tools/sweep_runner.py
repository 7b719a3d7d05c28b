"""The one runner of ``ultrafine sweep`` and ``ultrafine reproduce``: cached runs skipped,
the rest in parallel, here or on a Dask cluster.

:func:`run_all` looks every task up in the cache and runs the missing ones: locally
``jobs`` at a time, each in a fresh spawned process with the wall-time and memory caps of
:func:`~ultrafine.tools.run_pool.run_tasks` (longest first, so that the last job to finish
is a short one); or, with ``cluster``, on the workers of a Dask scheduler
(:mod:`~ultrafine.tools.sweep_cluster`), where each run goes as data and comes back as
JSON. Each new result is cached as it arrives, so a sweep cut short keeps what it finished.
"""

from __future__ import annotations

import sys
from typing import Any, TextIO

from ultrafine.tools import run_pool
from ultrafine.tools.reproduce_cache import Cache, task_key
from ultrafine.tools.reproduce_progress import Progress
from ultrafine.tools.reproduce_task import ROWS, identity, run_task


def run_all(
    tasks: list[dict[str, Any]],
    *,
    jobs: int,
    cache: Cache,
    machine: str,
    timeout_s: float | None,
    stream: TextIO | None = None,
    fresh: frozenset[str] = frozenset(),
    cluster: str | None = None,
) -> list[dict[str, Any]]:
    """Every task's result, in task order; each has ``cached`` (true: from the cache).
    The experiments named in ``fresh`` are computed again even where cached; ``cluster``
    (``tcp://HOST:PORT``) runs them on that Dask scheduler's workers."""
    from ultrafine.runtime.loading.loader import GraphError

    stream = stream if stream is not None else sys.stderr
    if any(t["task_id"] != i for i, t in enumerate(tasks)):
        raise ValueError("tasks must be numbered 0, 1, ... in order (task_id)")
    progress = Progress(tasks, jobs, stream)
    results: list[dict[str, Any] | None] = [None] * len(tasks)
    keys: dict[int, str] = {}
    todo: list[int] = []
    for i, task in enumerate(tasks):
        try:
            keys[i] = task_key(task, machine)
        except GraphError as exc:  # a bad graph fails its runs, the others go on
            res = identity(task, run_pool.failed_result(task, ROWS, str(exc)))
            results[i] = {**res, "cached": False}
            progress.finished(i, res)
            continue
        hit = None if task["experiment"] in fresh else cache.get(keys[i])
        if hit is not None:  # labelled as this run: another sweep may have stored it
            results[i] = {**identity(task, hit), "cached": True}
            progress.finished(i, hit, cached=True)
        else:
            todo.append(i)
    todo.sort(key=lambda i: -progress.expected_s(tasks[i]))

    def store(i: int, res: dict[str, Any]) -> None:
        res = identity(tasks[i], res)
        if tasks[i]["kind"] == "pipeline" and res.get("status") == "ok":
            # a timing is only clean if nothing else ran beside it: say how many could have
            res["metrics"]["runs_alongside"] = min(jobs, len(todo)) - 1
        cache.put(keys[i], res)
        results[i] = {**res, "cached": False}
        progress.finished(i, res)

    def by_id(res: dict[str, Any]) -> None:  # results come in the order they finish
        store(int(res["task_id"]), res)

    here = todo
    if cluster:  # the graphs there; a benchmark times this machine, so it runs here
        from ultrafine.tools.sweep_cluster import run_on_cluster

        here = [i for i in todo if tasks[i]["kind"] != "graph"]
        there = [tasks[i] for i in todo if tasks[i]["kind"] == "graph"]
        run_on_cluster(there, cluster, timeout_s, by_id, progress.set_jobs)
    if here:

        def on_done(res: dict[str, Any], done: int, total: int) -> str:
            by_id(res)
            return ""

        run_pool.run_tasks(
            [tasks[i] for i in here],
            jobs,
            log=lambda line: None,
            timeout_s=timeout_s,
            memory_gb=run_pool.default_memory_limit_gb(jobs),
            run=run_task,
            summary=on_done,
            no_rows=ROWS,
        )
    return [r for r in results if r is not None]
