"""The run folder: run.json (what ran, where, how fast) and metrics.json (what it measured)."""

from __future__ import annotations

import datetime as dt
import json
import os
import platform
import socket
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

from ultrafine.runtime.execution.stats import DurationHistogram
from ultrafine.runtime.files import write_text_atomic
from ultrafine.runtime.graph import Graph


def default_out_dir(graph: Graph) -> Path:
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return Path("runs") / f"{graph.name}-{stamp}"


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in (
        "ultrafine",
        "numpy",
        "eclipse-zenoh",
        "opencv-python-headless",
        "filterpy",
        "pyyaml",
        "python-can",
        "numba",
    ):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    return out


def host_info() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "hostname": socket.gethostname(),
        "platform": platform.platform(),
        "cpu": cpu,
        "cpus": os.cpu_count(),
        "python": sys.version.split()[0],
    }


def block_table(graph: Graph, reports: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per block: calls, median_ms, p99_ms, max_ms, busy_s and share of all handler time."""
    rows: dict[str, dict[str, Any]] = {}
    for rep in reports:
        for name, data in rep["histograms"].items():
            hist = DurationHistogram.from_json(data)
            rows[name] = {
                "type": graph.blocks[name].type,
                "process": rep["process"],
                **hist.summary(),
                "cycle_slips": rep["cycle_slips"].get(name, 0),
                "blocked_reports": rep["blocked"].get(name, 0),
            }
    total = sum(r["busy_s"] for r in rows.values()) or 1.0
    for row in rows.values():
        row["share"] = row["busy_s"] / total
    return {name: rows[name] for name in graph.blocks if name in rows}


def merge_metrics(reports: list[dict[str, Any]]) -> dict[str, float]:
    merged: dict[str, float] = {}
    for rep in sorted(reports, key=lambda r: r["process"]):
        merged.update(rep["metrics"])
    return dict(sorted(merged.items()))


def write_run(
    out_dir: Path,
    graph: Graph,
    reports: list[dict[str, Any]],
    wall_s: float,
    status: str,
    problems: list[str],
    started_utc: str | None = None,
) -> dict[str, Any]:
    """Write run.json and metrics.json into ``out_dir``; return the run.json content."""
    out_dir.mkdir(parents=True, exist_ok=True)
    graph_time_s = max((r["graph_time_s"] for r in reports), default=0.0)
    edges: dict[str, Any] = {}
    for rep in reports:
        edges.update(rep["edges"])
    run = {
        "graph": graph.resolved(),
        "seed": graph.seed,
        "status": status,
        "problems": problems,
        "warnings": [w for r in reports for w in r.get("warnings", [])],
        "versions": versions(),
        "host": host_info(),
        "started_utc": started_utc,
        "wall_s": wall_s,
        "graph_time_s": graph_time_s,
        "realtime_factor": graph_time_s / wall_s if wall_s > 0 else None,
        "messages": sum(r["messages"] for r in reports),
        "stop_reasons": {r["process"]: r["stop_reason"] for r in reports},
        "blocks": block_table(graph, reports),
        "edges": edges,
    }
    _write_json(out_dir / "run.json", run)
    _write_json(out_dir / "metrics.json", merge_metrics(reports))
    return run


def _write_json(path: Path, data: Any) -> None:
    write_text_atomic(path, json.dumps(data, indent=2, sort_keys=True) + "\n")
