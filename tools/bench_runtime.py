"""``ultrafine bench runtime``: latency and throughput of the runtime, through the real framework.

Each measurement is a real graph (blocks below, typed ``ultrafine.tools.bench_runtime:...``)
written to a temporary YAML file and run by
:func:`ultrafine.runtime.execution.runner.run_graph`, so it goes through the engine, the
scheduler, the supervisor, the worker processes and zenoh:

1. ``hop``: one in-process hop, publish -> start of the receiving handler, in virtual time in
   one process; one message per timer tick, so a message never waits behind others.
2. ``two_process``: small messages between two processes over zenoh on loopback, sent at a
   moderate rate; one-way latency from the sender's ``time.monotonic_ns()`` (system-wide).
3. ``throughput``: 1 MB (10**6 bytes) uint8 arrays between the two processes, sent back to
   back; bytes over the time between the first and the last arrival.

The sink publishes its statistics with ``self.metric``; they are read back from metrics.json.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ultrafine.runtime.block import Block, Input, Output, every, on
from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.runtime.messages import Blob
from ultrafine.runtime.params import Param
from ultrafine.tools.benchkit import Targets, run_bench, verdict_for

STAMPS = ("perf_counter_ns", "monotonic_ns")
MB = 1_000_000
HERE = "ultrafine.tools.bench_runtime"
# name -> (label, unit, target, "max" if the value must stay at or below it else "min")
TARGETS: Targets = {
    "hop_median_us": ("in-process hop, median", "us", 10.0, "max"),
    "hop_p99_us": ("in-process hop, p99", "us", None, "max"),
    "two_process_p50_us": ("2 processes, small msg, p50", "us", 300.0, "max"),
    "two_process_p99_us": ("2 processes, small msg, p99", "us", 1000.0, "max"),
    "throughput_1mb_mb_s": ("2 processes, 1 MB msgs", "MB/s", 200.0, "min"),
}


class StampSource(Block):
    """Publishes ``burst`` Blobs per tick, each stamped with the sender's clock at publish."""

    out = Output(Blob, doc="stamped messages")
    rate_hz = Param(1000.0, doc="timer rate", unit="Hz", gt=0)
    burst = Param(1, doc="messages per tick", min=1)
    payload_bytes = Param(0, doc="uint8 payload per message (0: none)", unit="B", min=0)
    stamp = Param("monotonic_ns", doc="time function that stamps sent_ns", choices=STAMPS)
    prefix = Param("bench", doc="metric name prefix: <prefix>_sent counts what was published")

    def start(self) -> None:
        self._now = getattr(time, self.stamp)
        self._data = np.ones(self.payload_bytes, np.uint8) if self.payload_bytes else None

    def stop(self) -> None:
        self.metric(f"{self.prefix}_sent", self.out.count)

    @every("rate_hz")
    def send(self, t_us: int) -> None:
        """Publish ``burst`` messages, stamping each just before it is published."""
        out, now, data = self.out, self._now, self._data
        for _ in range(self.burst):
            out.publish(Blob(t_us=t_us, data=data, sent_ns=now()))


class StampSink(Block):
    """Latency (handler-start stamp minus ``sent_ns``) and arrival rate, as ``<prefix>_*``."""

    inp = Input(Blob, doc="stamped messages")
    prefix = Param("bench", doc="metric name prefix")
    stamp = Param("monotonic_ns", doc="time function, the same as the sender's", choices=STAMPS)
    after_s = Param(0.0, doc="ignore messages sent before this graph time", unit="s", min=0)

    def start(self) -> None:
        self._now = getattr(time, self.stamp)
        self._after_us = int(round(self.after_s * 1e6))
        self._received = 0
        self._lat_ns: list[int] = []
        self._arrivals: list[tuple[int, int]] = []  # (stamp ns, payload bytes)

    @on(inp)
    def receive(self, msg: Blob) -> None:
        """Stamp the arrival first, then keep the latency and the payload size."""
        now = self._now()  # first thing in the handler
        self._received += 1
        if msg.t_us < self._after_us:
            return
        self._lat_ns.append(now - msg.sent_ns)
        self._arrivals.append((now, 0 if msg.data is None else msg.data.nbytes))

    def stop(self) -> None:
        p, lat_us = self.prefix, np.asarray(self._lat_ns, dtype=np.float64) / 1e3
        self.metric(f"{p}_received", self._received)
        self.metric(f"{p}_count", lat_us.size)
        if lat_us.size:
            self.metric(f"{p}_p50_us", float(np.median(lat_us)))
            self.metric(f"{p}_p99_us", float(np.percentile(lat_us, 99)))
        if len(self._arrivals) >= 2:
            (t_first, b_first), (t_last, _) = self._arrivals[0], self._arrivals[-1]
            nbytes = sum(b for _, b in self._arrivals) - b_first  # what came after the first
            if nbytes and t_last > t_first:
                self.metric(f"{p}_mb_s", nbytes / MB / ((t_last - t_first) / 1e9))


def run_bench_graph(
    name: str, duration_s: float, source: dict, sink: dict, two_process: bool, work: Path
) -> dict[str, float]:
    """Run a source -> sink graph (one process in virtual time, or two in real time);
    return its metrics.json. Raise RuntimeError if the run failed."""
    doc: dict[str, Any] = {
        "name": name,
        "clock": "realtime" if two_process else "virtual",
        "duration_s": duration_s,
        "blocks": [
            {"name": "src", "type": f"{HERE}:StampSource", "params": {"prefix": name, **source}},
            {"name": "sink", "type": f"{HERE}:StampSink", "params": {"prefix": name, **sink}},
        ],
        "connections": [{"from": "src.out", "to": "sink.inp"}],
    }
    if two_process:
        doc["blocks"][0]["process"], doc["blocks"][1]["process"] = "sender", "receiver"
    path = work / f"{name}.yaml"
    path.write_text(json.dumps(doc, indent=1))  # JSON is YAML
    outcome = run_graph(load_graph(path), work / f"run-{name}", quiet=True)
    if outcome.exit_code != 0:
        raise RuntimeError(f"benchmark graph {name!r} failed: {outcome.run['problems']}")
    return json.loads((outcome.out_dir / "metrics.json").read_text())


def measure(quick: bool, work: Path) -> tuple[dict[str, float], dict[str, int]]:
    """Run the three benchmarks; return (measurements by TARGETS name, message counts)."""
    n_hop = 20_000 if quick else 200_000
    hop_rate_hz = 1e6  # graph time only: virtual time runs as fast as the CPU allows
    lat_s, tput_s = (1.0, 1.0) if quick else (5.0, 3.0)
    perf = {"stamp": "perf_counter_ns"}
    hop = run_bench_graph(
        "hop",
        (n_hop + n_hop // 10) / hop_rate_hz,  # the first tenth is warm-up
        {"rate_hz": hop_rate_hz, **perf},
        {"after_s": n_hop / 10 / hop_rate_hz, **perf},
        False,
        work,
    )
    small = run_bench_graph(
        "two_process", lat_s + 0.5, {"rate_hz": 1000.0}, {"after_s": 0.5}, True, work
    )
    big = run_bench_graph(
        "throughput",
        tput_s + 0.3,
        {"rate_hz": 1000.0, "burst": 4, "payload_bytes": MB},  # far more than goes through
        {"after_s": 0.3},
        True,
        work,
    )
    metrics = {**hop, **small, **big}
    names = {
        "hop_median_us": "hop_p50_us",
        "hop_p99_us": "hop_p99_us",
        "two_process_p50_us": "two_process_p50_us",
        "two_process_p99_us": "two_process_p99_us",
        "throughput_1mb_mb_s": "throughput_mb_s",
    }
    missing = [metric for metric in names.values() if metric not in metrics]
    if missing:
        raise RuntimeError(f"no result for {missing}; metrics: {metrics}")
    values = {name: metrics[metric] for name, metric in names.items()}
    counts = {k: int(v) for k, v in metrics.items() if k.endswith(("_sent", "_received", "_count"))}
    return values, counts


verdict = verdict_for(TARGETS)


def report(values: dict[str, float], counts: dict[str, int], host: dict, vers: dict) -> str:
    """The printed table: machine and versions, then each measurement beside its target."""
    lines = [
        f"machine: {host['cpu']}, {host['cpus']} cores ({host['platform']})",
        f"python {vers['python']}, numpy {vers.get('numpy', '?')}, "
        f"zenoh {vers.get('eclipse-zenoh', '?')}, ultrafine {vers.get('ultrafine', '?')}",
        "",
        f"{'measurement':<32}{'value':>9} {'':<5}{'target':<14}{'':>6}".rstrip(),
    ]
    for name, (label, unit, target, sense) in TARGETS.items():
        goal = "" if target is None else f"{'<=' if sense == 'max' else '>='} {target:g} {unit}"
        lines.append(
            f"{label:<32}{values[name]:>9.1f} {unit:<5}{goal:<14}{verdict(name, values[name]):>6}"
        )
    per_bench = [
        f"{b} " + "/".join(str(counts.get(f"{b}_{k}", 0)) for k in ("sent", "received", "count"))
        for b in ("hop", "two_process", "throughput")
    ]
    lines.append("messages sent/received/measured after warm-up: " + ", ".join(per_bench))
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Entry point of ``ultrafine bench runtime [--quick] [--json PATH]``; 0 unless a run fails."""

    def measure_in_tmp(quick: bool):
        with tempfile.TemporaryDirectory(prefix="ultrafine-bench-") as tmp:
            return measure(quick, Path(tmp))

    return run_bench(
        argv,
        name="runtime",
        doc=__doc__,
        quick_help="small counts (for tests)",
        measure=measure_in_tmp,
        report=report,
        targets=TARGETS,
        details_key="counts",
    )
