"""``ultrafine bench link``: latency and event throughput between two hosts over a veth link.

Two network namespaces joined by a veth pair (:mod:`ultrafine.runtime.hosts.netns`, root
needed) stand for the Jetson and the desktop; each runs its side of a graph with
``ultrafine run GRAPH --host NAME``, so the figures go through everything a deployment
does: the workers, the hosts' gateway sessions, zenoh over TCP on the link.

1. ``small``: 1 kHz of small messages, jetson -> desktop; one-way latency from the
   sender's ``time.monotonic_ns()`` (one kernel: one monotonic clock in every namespace)
   to the start of the receiving handler, p50 and p99.
2. ``events``: event packets of ``n`` events (13 bytes each, as EventPacket carries them;
   sent as raw payloads of that size) back to back; payload MB/s and Mevents/s between
   the first and last arrival.

The zenoh-level figure (sender's wall time to the receiving process, offset-corrected;
what ``ultrafine run`` prints) is reported beside the handler-level one.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from ultrafine.runtime.hosts.netns import VethPair
from ultrafine.tools.benchkit import Targets, run_bench, verdict_for

SRC = "ultrafine.tools.bench_runtime"
EVENT_BYTES = 13
TARGETS: Targets = {
    "small_p50_us": ("veth, small msg, p50", "us", 1000.0, "max"),
    "small_p99_us": ("veth, small msg, p99", "us", 5000.0, "max"),
    "link_p50_us": ("veth, zenoh-level p50", "us", None, "max"),
    "events_mb_s": ("veth, event packets", "MB/s", 50.0, "min"),
    "events_mev_s": ("veth, events", "Mev/s", 4.0, "min"),
}


def _graph(path: Path, duration_s: float, source: dict, name: str) -> None:
    doc = {
        "name": f"bench-link-{name}",
        "clock": "realtime",
        "duration_s": duration_s,
        "hosts": {
            "jetson": {"listen": ["tcp/10.77.0.1:7447"], "connect": ["tcp/10.77.0.2:7447"]},
            "desktop": {"listen": ["tcp/10.77.0.2:7447"], "connect": ["tcp/10.77.0.1:7447"]},
        },
        "blocks": [
            {
                "name": "src",
                "type": f"{SRC}:StampSource",
                "host": "jetson",
                "params": {"prefix": name, **source},
            },
            {
                "name": "sink",
                "type": f"{SRC}:StampSink",
                "host": "desktop",
                "params": {"prefix": name, "after_s": 0.3},
            },
        ],  # fmt: skip
        "connections": [{"from": "src.out", "to": "sink.inp"}],
    }
    path.write_text(json.dumps(doc, indent=1))  # JSON is YAML


def _run(pair: VethPair, work: Path, name: str, duration_s: float, source: dict) -> dict:
    graph = work / f"{name}.yaml"
    _graph(graph, duration_s, source, name)
    procs = []
    for side, host in enumerate(("jetson", "desktop")):
        cmd = pair.exec_prefix(side) + [sys.executable, "-m", "ultrafine.tools.cli", "run"]
        cmd += [str(graph), "--host", host, "--quiet", "--out", str(work / f"{name}-{host}")]
        procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT))
    try:
        outs = [p.communicate(timeout=duration_s + 90)[0].decode() for p in procs]
    finally:
        for p in procs:
            p.kill() if p.poll() is None else None
    if any(p.returncode != 0 for p in procs):
        raise RuntimeError(f"benchmark {name!r} failed:\n" + "\n".join(outs))
    run = json.loads((work / f"{name}-desktop" / "run.json").read_text())
    metrics = json.loads((work / f"{name}-desktop" / "metrics.json").read_text())
    metrics.update(json.loads((work / f"{name}-jetson" / "metrics.json").read_text()))
    link = run.get("links", {}).get("src.out @ desktop", {})
    return {**metrics, f"{name}_link_p50_us": link.get("p50_ms", 0.0) * 1e3}


def measure(quick: bool) -> tuple[dict[str, float], dict[str, int]]:
    """Run both benchmarks across a fresh veth pair; (measurements, message counts)."""
    try:
        pair = VethPair()
    except (OSError, subprocess.SubprocessError) as exc:
        why = (getattr(exc, "stderr", None) or str(exc)).strip()
        raise RuntimeError(f"bench link needs network namespaces (root): {why}") from None
    n_events = 50_000  # one 10 Hz packet at 500 kev/s, 650 kB
    seconds = 1.5 if quick else 4.0
    try:
        with tempfile.TemporaryDirectory(prefix="ultrafine-bench-link-") as tmp:
            small = _run(pair, Path(tmp), "small", seconds, {"rate_hz": 1000.0})
            events = _run(
                pair,
                Path(tmp),
                "events",
                seconds,
                {"rate_hz": 200.0, "burst": 2, "payload_bytes": n_events * EVENT_BYTES},
            )
    finally:
        pair.close()
    values = {
        "small_p50_us": small["small_p50_us"],
        "small_p99_us": small["small_p99_us"],
        "link_p50_us": small["small_link_p50_us"],
        "events_mb_s": events["events_mb_s"],
        "events_mev_s": events["events_mb_s"] * 1e6 / EVENT_BYTES / 1e6,
    }
    ends = ("_sent", "_received", "_count")
    counts = {k: int(v) for d in (small, events) for k, v in d.items() if k.endswith(ends)}
    counts["events_per_packet"] = n_events
    return values, counts


verdict = verdict_for(TARGETS)


def report(values: dict[str, float], counts: dict[str, int], host: dict, vers: dict) -> str:
    """The printed table: machine, versions, each measurement beside its target."""
    lines = [
        f"machine: {host['cpu']}, {host['cpus']} cores ({host['platform']})",
        f"python {vers['python']}, zenoh {vers.get('eclipse-zenoh', '?')}; two network "
        "namespaces joined by a veth pair, one host each",
        "",
        f"{'measurement':<30}{'value':>10} {'':<6}{'target':<14}",
    ]
    for name, (label, unit, target, sense) in TARGETS.items():
        goal = "" if target is None else f"{'<=' if sense == 'max' else '>='} {target:g} {unit}"
        lines.append(
            f"{label:<30}{values[name]:>10.2f} {unit:<6}{goal:<14}{verdict(name, values[name]):>6}"
        )
    lines.append(
        "messages sent/received: "
        + ", ".join(
            f"{b} {counts.get(f'{b}_sent', 0)}/{counts.get(f'{b}_received', 0)}"
            for b in ("small", "events")
        )  # fmt: skip
    )
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Entry point of ``ultrafine bench link [--quick] [--json PATH]``."""
    return run_bench(
        argv,
        name="link",
        doc=__doc__,
        quick_help="short runs (for tests)",
        measure=measure,
        report=report,
        targets=TARGETS,
        details_key="counts",
    )
