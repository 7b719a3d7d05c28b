"""What both result reports say about how they were made, and the command line both share.

:func:`run_meta` collects the header metadata of a generation (command, date, git commit,
machine, seeds, jobs, limits, wall time, failed runs); :func:`meta_lines` renders its
common header lines in the markdown; :func:`main` is the shared entry point
(``--out``, ``--duration``, ``--seeds``, ``--jobs``, ``--timeout``, ``--max-memory-gb``) of
:mod:`ultrafine.tools.open_loop_results` and :mod:`ultrafine.tools.closed_loop_results`.
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import shlex
import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from ultrafine.tools.result_cells import REPO, seeds_text
from ultrafine.tools.result_runs import DEFAULT_TIMEOUT_S


def git_commit(exclude: tuple[Path, ...] = ()) -> str:
    """The checkout's HEAD (12 hex digits), noting uncommitted changes (other than in the
    ``exclude`` paths: a report's own outputs, say)."""
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        inside = [Path(p).resolve() for p in exclude]  # git refuses paths outside the repo
        skip = [f":(exclude){p}" for p in inside if p.is_relative_to(REPO.resolve())]
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", str(REPO), *skip],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    if dirty:
        return f"{sha} with uncommitted changes"
    return sha


def file_sha(path: Path) -> str:
    """The first 12 hex digits of the file's sha256, or 'missing'."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()[:12]
    except OSError:
        return "missing"


def failure_lines(results: Iterable[dict[str, Any]]) -> list[str]:
    """One line per run that did not finish ok."""
    return [
        f"{r['mode']} {r['trajectory']} noise {r['noise']:g} seed {r['seed']}: "
        f"{r['status']}: {'; '.join(r['problems']) or 'no metrics'}"
        for r in results
        if r["status"] != "ok"
    ]


def run_meta(
    results: list[dict[str, Any]],
    *,
    command: str,
    seeds: int,
    jobs: int,
    timeout_s: float | None,
    memory_gb: float,
    wall0: float,
    durations: dict[str, float],
    **extra: Any,
) -> dict[str, Any]:
    """The report's metadata: the common keys, then ``extra`` (the tool's own), then the
    failed runs; ``wall0`` is the :func:`time.perf_counter` at the generation's start."""
    from ultrafine.runtime.results import host_info

    host = host_info()
    meta: dict[str, Any] = {
        "command": command,
        "date": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": git_commit(),
        "cpu": host["cpu"],
        "cpus": host["cpus"],
        "python": host["python"],
        "seeds": seeds,
        "jobs": jobs,
        "limits": f"{timeout_s:g} s and {memory_gb:.1f} GB per run" if timeout_s else None,
        "wall_s": time.perf_counter() - wall0,
        "durations": durations,
    }
    meta.update(extra)
    meta["failures"] = failure_lines(results)
    return meta


def meta_lines(meta: dict[str, Any], seeds: int) -> list[str]:
    """The header's list items: date, commit, machine, seeds (jobs, wall time, limits)."""
    wall = meta.get("wall_s")
    return [
        f"- date: {meta.get('date', '?')}",
        f"- commit: {meta.get('commit', '?')}",
        f"- machine: {meta.get('cpu', '?')}, {meta.get('cpus', '?')} cores"
        + (f", Python {meta['python']}" if meta.get("python") else ""),
        f"- seeds per cell: {seeds} ({seeds_text(seeds)})"
        + (f"; --jobs {meta['jobs']}" if "jobs" in meta else "")
        + (f"; total wall time {wall / 60:.1f} min" if wall is not None else "")
        + (f"; limits {meta['limits']}" if meta.get("limits") else ""),
    ]


def failures_section(failures: list[str]) -> list[str]:
    """The report's closing list of failed runs (nothing when there are none)."""
    return ["## Failed runs", ""] + [f"- {f}" for f in failures] + [""] if failures else []


def main(
    argv: list[str] | None,
    *,
    module: str,
    description: str,
    out_default: str,
    duration_help: str,
    generate: Callable[..., tuple[list[Any], dict[str, Any]]],
) -> int:
    """The tools' entry point: parse the options, run ``generate`` (the tool's); 0 when
    every run finished, 1 when some run failed (report still written)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    prog = f"python -m {module}"
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--out", default=out_default, help="markdown file to write")
    parser.add_argument("--duration", type=float, metavar="S", help=duration_help)
    parser.add_argument("--seeds", type=int, default=1, metavar="N", help="seeds per cell")
    parser.add_argument("--jobs", type=int, default=1, metavar="N", help="runs in parallel")
    parser.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"kill a run after S s of wall time (default {DEFAULT_TIMEOUT_S:g})",
    )
    parser.add_argument(
        "--max-memory-gb",
        type=float,
        metavar="GB",
        help="address space per run (default: 70%% of the memory over --jobs, at most 8)",
    )
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.jobs < 1 or (args.duration is not None and args.duration <= 0):
        parser.error("--seeds and --jobs must be >= 1 and --duration > 0")
    command = shlex.join(["python", "-m", module, *argv])
    cells, meta = generate(
        Path(args.out),
        duration_s=args.duration,
        seeds=args.seeds,
        jobs=args.jobs,
        command=command,
        timeout_s=args.timeout,
        memory_gb=args.max_memory_gb,
    )
    print(f"wrote {args.out} ({len(cells)} cells, {meta['wall_s']:.0f} s)", file=sys.stderr)
    return 1 if meta["failures"] else 0
