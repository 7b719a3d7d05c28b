"""``ultrafine reproduce``: one command runs the paper's experiments and ours, and reports them.

    ultrafine reproduce [--quick] [--jobs N] [--out DIR] [--seeds N] [--only KEY,...]
                        [--cache DIR | --no-cache] [--fresh KEY,...] [--publish FILE]
                        [--timeout S] [--list]

Runs the matrix of :mod:`~ultrafine.tools.reproduce_matrix` (open loop at 10 Hz with the
Kalman filter and the 100 Hz high-frequency mode against the paper's noise levels; the
closed loop on the stepper stage at 10 Hz and the flexure stage at 500 Hz; a realistic
exposure; the compute-time table on the paper's 35 s sequence; and the sweeps beyond the
paper), several seeds per cell, the runs in parallel over ``--jobs`` processes, results
cached by each run's resolved graph and the code version (a rerun computes only what
changed). Writes ``DIR/report.md`` with the PNG figures beside it and ``DIR/results.json``
with every number; ``--publish FILE`` writes the same report to FILE with its figure
links pointing into DIR (``docs/results.md`` is made so), and the realistic exposure's
section alone to ``results-realistic.md`` beside it. ``--quick``: a reduced matrix
in a few minutes. Exit status 0 when every run finished, 1 when some failed (the report
is written all the same), 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import shlex
import sys
import time
from pathlib import Path

from ultrafine.tools.repo_info import git_commit
from ultrafine.tools.reproduce_cache import Cache, code_version, default_cache_dir
from ultrafine.tools.reproduce_cells import Cells
from ultrafine.tools.reproduce_matrix import experiments, make_tasks
from ultrafine.tools.reproduce_report import render, render_realistic
from ultrafine.tools.reproduce_task import ROWS
from ultrafine.tools.sweep_runner import run_all

REALISTIC_PAGE = "results-realistic.md"  # beside the published report
DEFAULT_TIMEOUT_S = 7200.0  # per run: the 20-minute realistic exposure is longest (~45 min)


def parse(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="ultrafine reproduce", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a reduced matrix (minutes)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel runs")
    p.add_argument("--out", type=Path, default=Path("reproduce"), help="output folder")
    p.add_argument("--seeds", type=int, default=None, help="seeds per cell (full matrix)")
    p.add_argument("--only", default="", help="comma-separated experiment keys to run")
    p.add_argument("--cache", type=Path, default=None, help="cache folder")
    p.add_argument("--no-cache", action="store_true", help="compute every run")
    p.add_argument("--fresh", default="", help="experiment keys to compute again even where cached")
    p.add_argument(
        "--publish",
        type=Path,
        default=None,
        help="also write the report here (and results-realistic.md beside it)",
    )
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, help="seconds per run")
    p.add_argument("--list", action="store_true", help="list the experiments and exit")
    p.add_argument("--cluster", help="run the graphs on this Dask scheduler (tcp://HOST:PORT)")
    args = p.parse_args(argv)
    if args.jobs < 1 or (args.seeds is not None and args.seeds < 1) or args.timeout <= 0:
        p.error("--jobs and --seeds must be at least 1 and --timeout positive")
    return args


def _keys(text: str, exps: list) -> set[str] | None:
    """The experiment keys of a comma-separated list (None, after an error: unknown keys)."""
    keys = {k.strip() for k in text.split(",") if k.strip()}
    unknown = keys - {e.key for e in exps}
    if unknown:
        print(
            f"ultrafine reproduce: unknown experiment(s) {', '.join(sorted(unknown))}; "
            f"known: {', '.join(e.key for e in exps)}",
            file=sys.stderr,
        )
        return None
    return keys


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        args = parse(argv)
    except SystemExit as exc:
        return 2 if exc.code else 0  # --help exits 0, a bad argument 2
    exps = experiments(args.quick, args.seeds)
    if args.list:
        for e in exps:
            print(f"{e.key:20s} {len(e.points)} points x {e.seeds} seeds  {e.title}")
        return 0
    wanted, fresh = _keys(args.only, exps), _keys(args.fresh, exps)
    if wanted is None or fresh is None:
        return 2
    if wanted:
        exps = [e for e in exps if e.key in wanted]
    from ultrafine.runtime.execution.results import host_info

    host = host_info()
    wall0 = time.perf_counter()
    tasks = make_tasks(exps)
    cache = Cache(None if args.no_cache else (args.cache or default_cache_dir()))
    print(
        f"ultrafine reproduce: {len(tasks)} runs in {len(exps)} experiments, --jobs "
        f"{args.jobs}, cache {cache.root or 'off'}",
        file=sys.stderr,
        flush=True,
    )
    results = run_all(
        tasks,
        jobs=args.jobs,
        cache=cache,
        machine=f"{host['hostname']} {host['cpu']}",
        timeout_s=args.timeout,
        fresh=frozenset(fresh),
        cluster=args.cluster,
    )
    cells = Cells(results)
    meta = {
        "command": "ultrafine reproduce " + shlex.join(argv) if argv else "ultrafine reproduce",
        "quick": args.quick,
        "date": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": git_commit(exclude=(args.out, *_published(args.publish))),
        "code": code_version(),
        **{k: host[k] for k in ("cpu", "cpus", "platform", "python", "hostname")},
        "jobs": args.jobs,
        "wall_s": time.perf_counter() - wall0,
        "runs_wall_s": sum(float(r.get("wall_s") or 0.0) for r in results),
        "runs": {
            "total": len(results),
            "cached": sum(r["cached"] for r in results),
            "computed": sum(not r["cached"] for r in results),
            "failed": sum(r.get("status") != "ok" for r in results),
        },
    }
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text(render(cells, meta, out), encoding="utf-8")
    if args.publish is not None:
        prefix = os.path.relpath(out.resolve(), args.publish.resolve().parent)
        args.publish.parent.mkdir(parents=True, exist_ok=True)
        args.publish.write_text(render(cells, meta, out, prefix=f"{prefix}/"), encoding="utf-8")
        realistic = args.publish.parent / REALISTIC_PAGE
        realistic.write_text(
            render_realistic(cells, meta, out, prefix=f"{prefix}/"), encoding="utf-8"
        )
    runs = [{k: v for k, v in r.items() if k != ROWS} for r in results]
    (out / "results.json").write_text(
        json.dumps({"meta": meta, "cells": cells.to_json(), "runs": runs}, indent=1),
        encoding="utf-8",
    )
    failed = meta["runs"]["failed"]
    print(
        f"wrote {out / 'report.md'} and {out / 'results.json'} "
        f"({meta['wall_s'] / 60:.1f} min, {failed} failed runs)",
        file=sys.stderr,
    )
    return 1 if failed else 0


def _published(publish: Path | None) -> tuple[Path, ...]:
    """The files ``--publish`` writes (the report and the realistic page beside it)."""
    return () if publish is None else (publish, publish.parent / REALISTIC_PAGE)


if __name__ == "__main__":
    sys.exit(main())
