"""What the benchmarks share: targets, verdicts and the JSON they write."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ultrafine.runtime.results import host_info, versions

#: name -> (label, unit, target or None, "max" (at most) or "min" (at least))
Targets = dict[str, tuple[str, str, float | None, str]]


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
