"""The soak run's summary as markdown (``soak.md``), from the summary dict of tools/soak.py."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def recovery_table(faults: list[dict[str, Any]]) -> list[str]:
    """Per fault kind: how many, how many recovered, median and worst recovery (s)."""
    rows = ["| fault | injected | recovered | median recovery s | worst s |"]
    rows.append("|---|---|---|---|---|")
    for kind in sorted({f["kind"] for f in faults}):
        times = [f["recovery_s"] for f in faults if f["kind"] == kind]
        ok = [t for t in times if not math.isnan(t)]
        med = f"{np.median(ok):.2f}" if ok else "-"
        worst = f"{max(ok):.2f}" if ok else "-"
        rows.append(f"| {kind} | {len(times)} | {len(ok)} | {med} | {worst} |")
    return rows


def drift_table(drift: list[dict[str, Any]]) -> list[str]:
    rows = [
        "| quantity | after warm-up: first | last | min | max | slope per graph hour | bound "
        "| ok |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for d in drift:
        if "first" not in d:
            rows.append(f"| {d['key']} | - | - | - | - | - | - | {d.get('note', '')} |")
            continue
        rows.append(
            f"| {d['key']} | {d['first']:.1f} | {d['last']:.1f} | {d['min']:.1f} | "
            f"{d['max']:.1f} | {d['slope_per_h']:+.2f} | {d['bound_per_h']} | "
            f"{_verdict(d['ok'])} |"
        )
    return rows


def _verdict(ok: bool | None) -> str:
    return "too short to judge" if ok is None else "yes" if ok else "**no**"


def markdown(s: dict[str, Any]) -> str:
    samples = s["samples"]
    residual = [x["residual_arcsec"] for x in samples]
    queue_max = max((x["queue_max"] for x in samples), default=0)
    lines = [
        f"# Soak run: {s['graph']}, {'real time' if s['real_time'] else 'virtual time'}",
        "",
        f"{s['graph_s']:.0f} s of graph time in {s['wall_s']:.0f} s of wall time "
        f"({s['graph_s'] / max(s['wall_s'], 1e-9):.1f}x), seed {s['seed']}, "
        f"{len(samples)} segments of {s['segment_s']:.0f} s; status: {s['status']}; "
        f"{len(s['faults'])} faults injected; {s['warnings']} warnings.",
        "",
        *recovery_table(s["faults"]),
        "",
        *drift_table(s["drift"]),
        "",
        f"Deepest queue on any edge: {queue_max}. Cycle slips: {sum(s['cycle_slips'].values())}.",
    ]
    if residual:
        lines.append(
            "True residual per segment (standard deviation of the image motion, arcsec, "
            f"faults included): median "
            f"{np.median(residual):.2f}, worst {max(residual):.2f}."
        )
    keys = ("_gated", "_limit_holds", "_out_of_order", "_drive_faults", "_fault_resets")
    shown = {k: v for k, v in sorted(s["metrics"].items()) if any(x in k for x in keys)}
    if shown:
        lines += ["", "Fault counters: " + ", ".join(f"`{k}` {v:g}" for k, v in shown.items())]
    return "\n".join(lines) + "\n"
