"""``ultrafine sweep GRAPH --grid VAR=V1,V2,... [--grid ...] [--seeds N] [--set NAME=VALUE ...]
[--jobs N] [--cluster ADDRESS] [--out DIR]``: a design study (docs/sweep.md).

It runs every combination of the grid's values, each with seeds 1..N, of any graph, and
writes ``DIR/results.json`` (``{"runs": [{"vars", "seed", "metrics", ...}]}``),
``DIR/results.csv`` (one row a run) and ``DIR/report.md`` (every metric per cell, mean and
95 % interval, and a figure of ``--metric`` against each grid var). Runs go through the
runner of ``ultrafine reproduce`` (:mod:`~ultrafine.tools.sweep_runner`): cached by what
decides their result, a progress line with the time left, a wall-time and memory cap per
run, a failed run reported and the others going on; ``--cluster tcp://HOST:PORT`` sends
them to a Dask scheduler's workers instead of ``--jobs`` local processes.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import platform
import sys
from pathlib import Path
from typing import Any

from ultrafine.runtime.loading.yamlsrc import parse_scalar
from ultrafine.tools.cli import parse_sets

DEFAULT_OUT = "sweep"


def _bad(message: str) -> int:
    """Say what is wrong with the arguments; the exit status of bad arguments."""
    print(f"ultrafine sweep: {message}", file=sys.stderr)
    return 2


def parse_grid(specs: list[str]) -> dict[str, list[Any]]:
    """``VAR=V1,V2`` (repeatable) as {var: [values]}; a var given twice is an error."""
    grid: dict[str, list[Any]] = {}
    for spec in specs:
        name, sep, values = spec.partition("=")
        name = name.strip()
        if not sep or not name or not values.strip():
            raise SystemExit(_bad(f"--grid expects VAR=V1,V2,..., got {spec!r}"))
        if name in grid:
            raise SystemExit(_bad(f"--grid {name} is given twice"))
        grid[name] = [parse_scalar(v.strip()) for v in values.split(",")]
    return grid


def make_tasks(graph: Path, grid: dict[str, list[Any]], sets: dict[str, Any],
               seeds: int, seed0: int) -> list[dict[str, Any]]:  # fmt: skip
    """One task per (grid point, seed), in grid order; a point's values override ``sets``."""
    from ultrafine.runtime.loading.loader import GraphError, load_graph

    tasks = []
    for values in itertools.product(*grid.values()) if grid else [()]:
        point = dict(zip(grid, values, strict=True))
        run_sets = {**sets, **point}
        try:  # the graph time, for the time left (a bad point fails its runs later)
            duration = load_graph(graph, run_sets).duration_s or 0.0
        except GraphError:
            duration = 0.0
        for seed in range(seed0, seed0 + seeds):
            tasks.append({
                "task_id": len(tasks), "experiment": graph.stem, "kind": "graph",
                "graph": str(graph), "point": point, "sets": run_sets, "seed": seed,
                "duration_s": float(duration), "rows_file": "", "columns": [],
            })  # fmt: skip
    return tasks


def write_results(out: Path, grid: dict[str, list[Any]], results: list[dict[str, Any]]) -> None:
    """results.json and results.csv: one entry, one row, a run."""
    runs = [{"vars": r["point"], "seed": r["seed"], "status": r.get("status"),
             "metrics": r.get("metrics") or {}, "problems": r.get("problems") or [],
             "wall_s": r.get("wall_s"), "cached": bool(r.get("cached"))}
            for r in results]  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps({"runs": runs}, indent=1) + "\n")
    metrics = sorted({k for r in runs for k in r["metrics"]})
    with open(out / "results.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow([*grid, "seed", "status", "wall_s", "cached", *metrics])
        for r in runs:
            values = [r["metrics"].get(m) for m in metrics]
            w.writerow([*(r["vars"].get(v) for v in grid), r["seed"], r["status"],
                        r["wall_s"], r["cached"], *values])  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="ultrafine sweep", description=__doc__.split("\n\n")[1])
    ap.add_argument("graph", help="graph YAML file")
    ap.add_argument("--grid", action="append", default=[], metavar="VAR=V1,V2,...",
                    help="a var (or block.param) and its values (repeatable)")
    ap.add_argument("--seeds", type=int, default=1, help="seeds per point: 1..N (1)")
    ap.add_argument("--seed0", type=int, default=1, help="the first seed (1)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="a var or block.param for every run (repeatable)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at a time, locally (1)")
    ap.add_argument("--cluster", metavar="ADDRESS", help="a Dask scheduler: tcp://HOST:PORT")
    ap.add_argument("--out", default=DEFAULT_OUT, help=f"output folder ({DEFAULT_OUT})")
    ap.add_argument("--metric", help="the metric of the figure (default: the first one)")
    ap.add_argument("--timeout-s", type=float, default=None, help="wall time per run (240)")
    ap.add_argument("--cache", help="result cache folder (~/.cache/ultrafine/reproduce)")
    ap.add_argument("--no-cache", action="store_true", help="compute every run again")
    args = ap.parse_args(argv)  # fmt: skip
    from ultrafine.tools.reproduce_cache import Cache, default_cache_dir
    from ultrafine.tools.sweep_report import write_report
    from ultrafine.tools.sweep_runner import run_all

    graph = Path(args.graph).resolve()
    if not graph.is_file():
        return _bad(f"{args.graph}: no such graph file")
    if args.seeds < 1 or args.jobs < 1:
        return _bad("--seeds and --jobs must be at least 1")
    grid, sets = parse_grid(args.grid), parse_sets(args.set)
    tasks = make_tasks(graph, grid, sets, args.seeds, args.seed0)
    cache = Cache(None if args.no_cache else Path(args.cache or default_cache_dir()))
    machine = f"{platform.node()} {platform.machine()}"
    results = run_all(tasks, jobs=args.jobs, cache=cache, machine=machine,
                      timeout_s=args.timeout_s, cluster=args.cluster)  # fmt: skip
    out = Path(args.out)
    write_results(out, grid, results)
    command = "ultrafine sweep " + " ".join(argv if argv is not None else sys.argv[1:])
    write_report(out, graph, grid, results, command, args.metric)
    failed = sum(r.get("status") != "ok" for r in results)
    print(f"ultrafine sweep: {len(results)} runs, {failed} failed: {out / 'report.md'}",
          file=sys.stderr)  # fmt: skip
    return 1 if failed else 0
