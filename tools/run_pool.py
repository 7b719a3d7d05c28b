"""Running graph tasks (``ultrafine reproduce``'s runs), each in a fresh spawned process
with time and memory caps.

:func:`run_tasks` runs them ``jobs`` at a time, each in its own process (the ``run``
function given, typically :func:`run_graph_task` in a temporary run folder), killing a run
past its wall-time limit and capping its address space, so that one broken or runaway run
gives a failed result and the others go on.
"""

from __future__ import annotations

import csv
import json
import multiprocessing
import multiprocessing.connection as mp_connection
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

DEFAULT_TIMEOUT_S = 240.0  # wall time per run before it is killed (cells take seconds)


def run_graph_task(
    task: dict[str, Any],
    sets: dict[str, Any],
    *,
    rows_field: str,
    keep_rows: bool,
    prefix: str,
    prepare: Callable[[Any, dict[str, Any]], str] | None = None,
    columns: Sequence[str] | None = None,
) -> dict[str, Any]:
    """Load ``task['graph']`` with ``sets`` and the task's seed, run it in this process in
    a temporary run folder (named ``prefix``...); return its status, problems and metrics,
    and (if ``keep_rows``) the rows of its rows file, as floats (only ``columns`` if given)
    in ``rows_field``. ``prepare(graph, result)`` may note what the loaded graph says in
    the result and names the rows file (default trajectory.csv)."""
    from ultrafine.runtime.execution.runner import run_graph
    from ultrafine.runtime.loading.loader import GraphError, load_graph

    out = failed_result(task, rows_field, "")
    out["problems"] = []
    wall0 = time.perf_counter()
    try:
        graph = load_graph(Path(task["graph"]), sets, seed=task["seed"])
        rows_file = prepare(graph, out) if prepare is not None else "trajectory.csv"
        with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
            outcome = run_graph(graph, Path(tmp) / "run", quiet=True)
            run_dir = outcome.out_dir
            out["status"] = outcome.run["status"]
            out["problems"] = list(outcome.run["problems"])
            out["metrics"] = json.loads((run_dir / "metrics.json").read_text())
            rows_path = run_dir / rows_file
            if keep_rows and rows_path.exists():
                with open(rows_path, newline="", encoding="utf-8") as f:
                    out[rows_field] = [
                        {k: float(row[k]) for k in (columns or row)} for row in csv.DictReader(f)
                    ]
    except GraphError as exc:
        out["problems"] = [str(p) for p in exc.problems]
    except Exception as exc:  # a broken block must not stop the other cells
        out["problems"] = [f"{type(exc).__name__}: {exc}"]
    out["wall_s"] = time.perf_counter() - wall0
    return out


def default_memory_limit_gb(jobs: int) -> float:
    """Address-space cap per run: 70 % of the machine's memory shared by the jobs, <= 8 GB."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError, AttributeError):
        return 8.0
    return max(1.0, min(8.0, 0.7 * total / max(1, jobs)))


def run_tasks(
    tasks: list[dict[str, Any]],
    jobs: int,
    log=None,
    *,
    timeout_s: float | None = None,
    memory_gb: float | None = None,
    run: Callable[[dict[str, Any]], dict[str, Any]],
    summary: Callable[[dict[str, Any], int, int], str] | None = None,
    no_rows: str = "trajectory_rows",
) -> list[dict[str, Any]]:
    """Run every task in a fresh spawned process, ``jobs`` at a time; results in task order.

    A run that goes past ``timeout_s`` of wall time is killed, one that needs more than
    ``memory_gb`` of address space fails inside (MemoryError), one that dies without an
    answer gives a failed result: either way the other runs go on. ``run`` (a module-level
    function, so that a spawned process can import it) runs one task; ``summary`` makes
    its log line; ``no_rows`` names the result's rows field, empty in a failed result."""
    summary = summary or _summary
    log = log if log is not None else (lambda line: print(line, file=sys.stderr, flush=True))
    ctx = multiprocessing.get_context("spawn")
    results: list[dict[str, Any] | None] = [None] * len(tasks)
    pending = list(enumerate(tasks))
    running: dict[Any, tuple[int, Any, float]] = {}  # receiving end -> (index, process, t0)
    limit = int(memory_gb * 2**30) if memory_gb else None

    def finish(i: int, res: dict[str, Any]) -> None:
        results[i] = res
        log(summary(res, sum(r is not None for r in results), len(tasks)))

    try:
        while pending or running:
            while pending and len(running) < max(1, jobs):
                i, task = pending.pop(0)
                receiver, sender = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_child, args=(run, task, sender, limit), daemon=True)
                proc.start()
                sender.close()  # the child holds its end: EOF here when it is gone
                running[receiver] = (i, proc, time.perf_counter())
            for receiver in mp_connection.wait(list(running), timeout=0.5):
                i, proc, t0 = running.pop(receiver)
                try:
                    res = receiver.recv()
                except EOFError:
                    res = failed_result(
                        tasks[i],
                        no_rows,
                        f"the run's process died without a result (exit code {proc.exitcode}"
                        + (", killed: out of memory?" if proc.exitcode == -9 else "")
                        + ")",
                    )
                    res["wall_s"] = time.perf_counter() - t0
                receiver.close()
                proc.join()
                finish(i, res)
            now = time.perf_counter()
            for receiver, (i, proc, t0) in list(running.items()):
                if timeout_s is not None and now - t0 > timeout_s:
                    proc.kill()
                    proc.join()
                    receiver.close()
                    del running[receiver]
                    res = failed_result(
                        tasks[i], no_rows, f"timed out: killed after {timeout_s:g} s"
                    )
                    res["wall_s"] = now - t0
                    finish(i, res)
    finally:
        for receiver, (_, proc, _) in running.items():  # on an interrupt: stop them all
            proc.kill()
            proc.join()
            receiver.close()
    return [r for r in results if r is not None]


def _summary(res: dict[str, Any], done: int, total: int) -> str:
    rmse = res["metrics"].get("rmse_arcsec") if res["status"] == "ok" else None
    return (
        f"[{done}/{total}] {res['mode']} {res['trajectory']} noise {res['noise']:g} seed "
        f"{res['seed']}: {res['status']}, rmse {'-' if rmse is None else f'{rmse:.3g}'} arcsec "
        f"({res['wall_s']:.1f} s)"
        + (f": {'; '.join(res['problems'])[:200]}" if res["status"] != "ok" else "")
    )


def failed_result(task: dict[str, Any], no_rows: str, problem: str) -> dict[str, Any]:
    out = {k: task[k] for k in ("mode", "trajectory", "noise", "seed", "duration_s") if k in task}
    if "task_id" in task:  # lets a caller match results that finish out of order
        out["task_id"] = task["task_id"]
    out.update(status="failed", problems=[problem], metrics={}, wall_s=0.0)
    out[no_rows] = None
    return out


def cap_memory(limit_gb: float | None) -> None:
    """Cap this process's address space (a runaway run fails with MemoryError inside)."""
    if limit_gb:
        import resource

        limit = int(limit_gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _child(run, task: dict[str, Any], sender, memory_limit: int | None = None) -> None:
    if memory_limit:
        cap_memory(memory_limit / 2**30)
    sender.send(run(task))
    sender.close()
