"""What the benchmarks share: targets, verdicts and the JSON they write."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ultrafine.runtime.execution.results import host_info, versions

#: name -> (label, unit, target or None, "max" (at most) or "min" (at least))
Targets = dict[str, tuple[str, str, float | None, str]]


def ns_percentile_ms(ns, q: float) -> float:
    """The ``q``-th percentile of times in ns, in ms."""
    return float(np.percentile(ns, q)) / 1e6


def verdict_for(targets: Targets) -> Callable[[str, float], str]:
    """A function giving 'ok', 'MISSED' or '-' (no target) for one measurement."""

    def verdict(name: str, value: float) -> str:
        _, _, target, sense = targets[name]
        if target is None:
            return "-"
        good = value <= target if sense == "max" else value >= target
        return "ok" if good else "MISSED"

    return verdict


def write_json(
    path: str | Path, quick: bool, targets: Targets, values: dict[str, float], **extra: Any
) -> None:
    """All numbers of a benchmark run, with the machine, versions, targets and verdicts."""
    verdict = verdict_for(targets)
    out = {
        "quick": quick,
        "host": host_info(),
        "versions": versions(),
        "measurements": values,
        **extra,
        "targets": {k: {"value": t[2], "unit": t[1], "bound": t[3]} for k, t in targets.items()},
        "verdicts": {k: verdict(k, values[k]) for k in targets if k in values},
    }
    Path(path).write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")


def run_bench(
    argv: list[str],
    *,
    name: str,
    doc: str | None,
    quick_help: str,
    measure: Callable[[bool], tuple[dict[str, float], Any]],
    report: Callable[[dict[str, float], Any, dict, dict], str],
    targets: Targets,
    details_key: str,
    extra: dict[str, Any] | None = None,
    errors: tuple[type[BaseException], ...] = (RuntimeError,),
) -> int:
    """The ``ultrafine bench NAME [--quick] [--json PATH]`` entry point every benchmark has:
    measure, print the report, optionally write the JSON; 1 if a run fails, else 0."""
    parser = argparse.ArgumentParser(prog=f"ultrafine bench {name}", description=doc)
    parser.add_argument("--quick", action="store_true", help=quick_help)
    parser.add_argument("--json", metavar="PATH", help="also write all numbers as JSON")
    args = parser.parse_args(argv)
    try:
        values, details = measure(args.quick)
    except errors as exc:
        print(f"ultrafine: {exc}", file=sys.stderr)
        return 1
    print(report(values, details, host_info(), versions()))
    if args.json:
        write_json(
            args.json, args.quick, targets, values, **{details_key: details}, **(extra or {})
        )
    return 0
