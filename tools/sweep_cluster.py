"""Runs of ``ultrafine sweep`` (and ``reproduce``) on a Dask cluster (docs/sweep.md).

Each run is shipped as data: the task (its overrides and seed) with the text of its graph
file and of every part the graph uses, so that a worker needs only ``pip install
ultrafine``, not this checkout. The worker writes the files into a temporary folder and runs
the graph in a child process of its own (a wall-time limit and an address-space cap, as
locally), and returns the result as JSON-able data. A worker that dies mid-run loses nothing:
the scheduler gives its runs to another worker, and the results already back are cached.

Dask pickles the tasks it sends (the function and its arguments), so its scheduler port is
for a trusted network or TLS; the pointing data plane never unpickles anything.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ultrafine.tools import run_pool
from ultrafine.tools.reproduce_task import ROWS

RETRIES = 2  # a run whose worker raised (not died: the scheduler reschedules those)
CONNECT_TIMEOUT_S = 20.0


def graph_files(task: dict[str, Any]) -> tuple[str, dict[str, str]]:
    """The task's graph file and the files of its parts, as (graph name, {name: text}),
    names relative to the folder that holds them all."""
    from ultrafine.runtime.loading.loader import load_graph

    graph_path = Path(task["graph"]).resolve()
    graph = load_graph(graph_path, dict(task["sets"]), seed=task["seed"])
    paths = [graph_path]
    stack = list(graph.parts.values())
    while stack:
        part = stack.pop()
        paths.append(Path(part.path).resolve())
        stack += list(part.parts.values())
    base = Path(os.path.commonpath([str(p.parent) for p in paths]))
    files = {str(p.relative_to(base)): p.read_text(encoding="utf-8") for p in dict.fromkeys(paths)}
    return str(graph_path.relative_to(base)), files


def shipped(task: dict[str, Any]) -> dict[str, Any]:
    """The task as it travels: its graph by content, not by a path of this machine."""
    name, files = graph_files(task)
    return {**task, "graph": name, "files": files}


def run_shipped(payload: dict[str, Any], timeout_s: float | None) -> dict[str, Any]:
    """On a worker: write the graph's files, run the task in a child process, return its
    result (a failed one if the child fails, runs out of time or memory)."""
    task = {k: v for k, v in payload.items() if k != "files"}
    with tempfile.TemporaryDirectory(prefix="ultrafine-sweep-") as tmp:
        for name, text in payload["files"].items():
            path = Path(tmp) / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
        task["graph"] = str(Path(tmp) / payload["graph"])
        task_file = Path(tmp) / "task.json"
        task_file.write_text(json.dumps(task), encoding="utf-8")
        limit = timeout_s or run_pool.DEFAULT_TIMEOUT_S
        try:
            child = [sys.executable, "-m", "ultrafine.tools.sweep_cluster", str(task_file)]
            done = subprocess.run(child, capture_output=True, text=True, timeout=limit + 30)
        except subprocess.TimeoutExpired:
            return run_pool.failed_result(task, ROWS, f"killed after {limit:.0f} s of wall time")
        if done.returncode != 0 or not done.stdout.strip():
            tail = (done.stderr or "").strip().splitlines()[-3:]
            why = f"the run's process exited with status {done.returncode}: " + " | ".join(tail)
            return run_pool.failed_result(task, ROWS, why)
        return json.loads(done.stdout.strip().splitlines()[-1])


def run_on_cluster(
    tasks: list[dict[str, Any]],
    address: str,
    timeout_s: float | None,
    on_result: Callable[[dict[str, Any]], None],
    on_workers: Callable[[int], None] | None = None,
) -> None:
    """Run ``tasks`` on the Dask scheduler at ``address``; ``on_result`` gets each result
    as it comes back (in the order they finish), ``on_workers`` the cluster's threads."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SystemExit(
            "ultrafine: --cluster needs Dask: pip install 'ultrafine[cluster]'"
        ) from None
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TypeError, ValueError) as exc:  # TypeError: tls:// without a TLS setup
        hint = " (a tls:// address needs Dask's TLS configuration: docs/sweep.md)" if (
            address.startswith("tls://") and isinstance(exc, TypeError)) else ""
        why = f"ultrafine: cannot reach the Dask scheduler at {address}: {exc}{hint}"
        raise SystemExit(why) from None
    with client:
        if on_workers is not None:
            on_workers(max(1, sum(client.nthreads().values())))
        by_future = {}
        for task in tasks:
            future = client.submit(run_shipped, shipped(task), timeout_s, pure=False,
                                   retries=RETRIES, key=f"ultrafine-run-{task['task_id']}-"
                                   f"{os.getpid()}")  # fmt: skip
            by_future[future] = task
        for future in as_completed(by_future):
            task = by_future[future]
            try:
                result = future.result()
            except Exception as exc:  # the cluster gave up on it: a failed run, not a crash
                result = run_pool.failed_result(task, ROWS, f"on the cluster: {exc}")
            on_result(result)


def main(argv: list[str] | None = None) -> int:
    """The child process of :func:`run_shipped`: run one task file, print its result."""
    from ultrafine.tools.reproduce_task import run_task

    argv = sys.argv[1:] if argv is None else argv
    task = json.loads(Path(argv[0]).read_text(encoding="utf-8"))
    run_pool.cap_memory(run_pool.default_memory_limit_gb(1))
    print(json.dumps(run_task(task)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
