"""``ultrafine bench loop``: latency from a window's last event to the stage command it gives.

The latency of one window is the wall-clock time from the moment the batcher has the
window's last event (the packet that completes the window is delivered to it) to the moment
the PID publishes the StageCommand computed from that window, through the real blocks of
graphs/sim-closed-loop-v2.yaml: batcher -> tracker (perception v2, EventStarTracker) -> pid,
in one process. Target: p99 <= 1 ms at every loop rate.

1. Harness measurement (the timed one). The graph is loaded with each loop rate (``10hz``:
   100 ms windows, one per loop period, as in the paper; ``100hz`` and ``500hz``: sliding
   40 ms windows, Batcher ``window_hz`` / ``window_ms``; ``500hz_200ms``: the flexure
   configuration of the results, 500 Hz with sliding 200 ms windows, flexure stage and a
   0.7 um 5 Hz dither) and its blocks, with the graph's
   parameters and seed, are each put in a :class:`~ultrafine.runtime.execution.harness.BlockHarness`
   and wired by hand, the output of one fed into the next, the loop closed as in the graph
   (pointing -> camera; pid -> stage; stage state -> camera, tracker, pid). The simulated
   sky (pointing, camera) and the stage run outside the timed part; the timed part starts
   with ``time.perf_counter_ns`` just before ``batcher.feed`` of the completing packet and
   ends in a sink on the PID's ``command`` output, when the command is published. Between
   the two, a mark after each block's call gives its stage (the stages add up to the
   latency exactly; the harness's dispatch, a few hundred ns, is in them). The loop is closed
   so that the PID and the tracker see the stage states they see in the graph (the tracker
   takes the stage's shift out of the events, the PID aims from the stage's position) and
   the tracker sees a stabilised image.
   Windows without a command (the tracker acquiring, an invalid estimate) have no latency.
2. Engine cross-check. The same graph runs in the real engine (virtual clock, one process)
   for each rate; run.json's per-block handler time medians and p99s of the three blocks
   are summed along the chain. They are handler times only (the engine's own delivery
   between blocks is not in them), over every window (those without a command too), and a
   sum of p99s is not the p99 of the sum (the two are equal only when every block is slow
   on the same windows), so the two measurements agree on the medians, roughly on the tails.

Shares: a stage's total time over the latency's total (they add up to 1), and its median.
"""

from __future__ import annotations

import json
import tempfile
import time
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path

import numpy as np

from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.graph import Graph
from ultrafine.runtime.loading.loader import GraphError, load_graph
from ultrafine.tools.benchkit import Targets, run_bench, verdict_for
from ultrafine.tools.benchkit import ns_percentile_ms as _ms

GRAPH = Path(__file__).resolve().parent.parent / "graphs" / "sim-closed-loop-v2.yaml"
TARGET_P99_MS = 1.0
# the timed chain: block, the input it is fed on, the output the next block gets
CHAIN = (
    ("batcher", "packets", "events"),
    ("tracker", "events", "state"),
    ("pid", "estimate", "command"),
)
STAGES = tuple(name for name, _, _ in CHAIN)


@dataclass(frozen=True)
class Rate:
    label: str
    loop_hz: float
    window_ms: float  # 0: one loop period (the graph's var)
    duration_s: float
    quick_s: float
    extra: tuple[tuple[str, object], ...] = ()  # more graph vars
    note: str = ""  # said with the window in the report

    @property
    def window(self) -> str:
        """The window, as the report names it: ``40 ms`` or ``200 ms, flexure``."""
        win = f"{self.window_ms:g} ms" if self.window_ms else f"{1e3 / self.loop_hz:g} ms"
        return f"{win}, {self.note}" if self.note else win


FLEXURE = (("stage", "flexure"), ("dither_um", 0.7), ("dither_hz", 5.0))
RATES = (
    Rate("10hz", 10.0, 0.0, 60.0, 2.0),  # the paper: 100 ms windows at 10 Hz
    Rate("100hz", 100.0, 40.0, 20.0, 1.0),
    Rate("500hz", 500.0, 40.0, 8.0, 0.7),
    # the flexure configuration of the results: sliding 200 ms windows at 500 Hz
    Rate("500hz_200ms", 500.0, 200.0, 8.0, 1.0, FLEXURE, "flexure"),
)
ENGINE_QUICK_S = 1.0


def _targets() -> Targets:
    out: Targets = {}
    for r in RATES:
        name = f"{r.loop_hz:g} Hz ({r.window})"
        out[f"{r.label}_median_ms"] = (f"{name}: latency median", "ms", None, "max")
        out[f"{r.label}_p95_ms"] = (f"{name}: latency p95", "ms", None, "max")
        out[f"{r.label}_p99_ms"] = (f"{name}: latency p99", "ms", TARGET_P99_MS, "max")
        out[f"{r.label}_engine_median_sum_ms"] = (
            f"{name}: engine, sum of medians",
            "ms",
            None,
            "max",
        )
        out[f"{r.label}_engine_p99_sum_ms"] = (f"{name}: engine, sum of p99s", "ms", None, "max")
    return out


# name -> (label, unit, target, "max" if the value must stay at or below it else "min")
TARGETS: Targets = _targets()
verdict = verdict_for(TARGETS)


def load(rate: Rate, duration_s: float) -> Graph:
    """graphs/sim-closed-loop-v2.yaml at ``rate``; checks that the chain is the graph's."""
    graph = load_graph(
        GRAPH,
        {"loop_hz": rate.loop_hz, "window_ms": rate.window_ms, **dict(rate.extra)},
        duration_s=duration_s,
    )
    edges = {(e.src, e.src_port, e.dst, e.dst_port) for e in graph.edges}
    for (a, _, out), (b, inp, _) in pairwise(CHAIN):
        if (a, out, b, inp) not in edges:
            raise RuntimeError(f"{GRAPH.name} has no edge {a}.{out} -> {b}.{inp}")
    return graph


class Loop:
    """The closed loop of the graph, one harness per block, wired by hand; the chain from
    the batcher to the PID timed per window."""

    def __init__(self, graph: Graph) -> None:
        names = ("pointing", "camera", *STAGES, "stage")
        # an output the graph leaves unwired stays unwired (a block may skip its work, as
        # the batcher does for ``frame``)
        wired = {(e.src, e.src_port) for e in graph.edges}
        self.h = {
            n: BlockHarness(graph.blocks[n].cls, graph.blocks[n].params, name=n, seed=graph.seed,
                            outputs=tuple(p for p in graph.blocks[n].cls.OUTPUTS
                                          if (n, p) in wired))  # fmt: skip
            for n in names
        }
        self._published: list[int] = []
        self.h["pid"].block._outputs["command"].connect(
            lambda _msg: self._published.append(time.perf_counter_ns())
        )
        self.latency: list[int] = []
        self.stages: list[list[int]] = []
        self.windows = self.events = 0
        self.events_per_window: list[int] = []
        self.stars_per_window: list[int] = []

    def run(self, duration_s: float) -> None:
        pointing, camera, stage = self.h["pointing"], self.h["camera"], self.h["stage"]
        period = int(round(1e6 / camera.block.packet_hz))
        until_us = int(round(duration_s * 1e6))
        drift, states, packets = (
            pointing.outputs["drift"],
            stage.outputs["state"],
            camera.outputs["events"],
        )
        for t in range(0, until_us + 1, period):
            stage.run_timers(until_us=t)  # the stage's states up to now, to their readers
            for st in states:
                for n, port in (("camera", "stage"), ("tracker", "stage"), ("pid", "stage")):
                    h = self.h[n]
                    h.feed(port, st, at_us=max(h.now_us, st.t_us))
            states.clear()
            while pointing.now_us <= t:  # the drift of the coming window, before the camera
                pointing.run_timers(until_us=pointing.now_us + period)
                for msg in drift:
                    camera.feed("drift", msg, at_us=camera.now_us)  # samples ahead
                drift.clear()
            camera.tick(at_us=t)
            for pkt in packets:
                self.window(pkt, t)
            packets.clear()
            commands = self.h["pid"].outputs["command"]
            for cmd in commands:
                stage.feed("command", cmd, at_us=t)
            commands.clear()
        for h in self.h.values():
            h.stop()

    def window(self, pkt, t: int) -> None:
        """One packet through the chain: a latency (and its stages) per command it gives."""
        clock, h = time.perf_counter_ns, self.h
        frames = h["batcher"].outputs["events"]
        t0 = clock()
        h["batcher"].feed("packets", pkt, t)
        start = clock()
        for frame in frames:  # one per packet here (a packet per loop period)
            marks = [t0, start]
            msg = frame
            for name, inp, out in CHAIN[1:-1]:
                got = h[name].outputs[out]
                h[name].feed(inp, msg, t)
                marks.append(clock())
                msg = got[-1]
                got.clear()
                if name == "tracker":
                    self.stars_per_window.append(msg.inliers)
            before = len(self._published)
            h["pid"].feed("estimate", msg, t)
            if len(self._published) > before:
                marks.append(self._published[-1])
                self.latency.append(marks[-1] - t0)
                self.stages.append(list(np.diff(marks)))
            self.windows += 1
            self.events_per_window.append(len(frame.events))
            start = clock()
        frames.clear()


def harness_measure(rate: Rate, duration_s: float) -> tuple[dict[str, float], dict]:
    loop = Loop(load(rate, duration_s))
    wall0 = time.perf_counter()
    loop.run(duration_s)
    wall_s = time.perf_counter() - wall0
    if len(loop.latency) < 2:
        raise RuntimeError(f"{rate.label}: the loop gave {len(loop.latency)} commands")
    lat = np.asarray(loop.latency, dtype=np.float64)
    st = np.asarray(loop.stages, dtype=np.float64)
    p = rate.label
    values = {
        f"{p}_median_ms": _ms(lat, 50),
        f"{p}_p95_ms": _ms(lat, 95),
        f"{p}_p99_ms": _ms(lat, 99),
        f"{p}_max_ms": float(lat.max()) / 1e6,
        f"{p}_mean_ms": float(lat.mean()) / 1e6,
    }
    for i, name in enumerate(STAGES):
        values[f"{p}_{name}_median_ms"] = _ms(st[:, i], 50)
        values[f"{p}_{name}_p99_ms"] = _ms(st[:, i], 99)
        values[f"{p}_{name}_share"] = float(st[:, i].sum() / lat.sum())
    # the stages of the slowest 1 %: what the tail is made of
    tail = st[lat >= np.percentile(lat, 99)]
    for i, name in enumerate(STAGES):
        values[f"{p}_{name}_tail_share"] = float(tail[:, i].sum() / tail.sum())
    counts = {
        "duration_s": duration_s,
        "loop_hz": rate.loop_hz,
        "window_ms": rate.window_ms or 1e3 / rate.loop_hz,
        "windows": loop.windows,
        "commands": len(loop.latency),
        "events_per_window_median": float(np.median(loop.events_per_window)),
        "stars_per_window_median": float(np.median(loop.stars_per_window)),
        "wall_s": wall_s,
    }
    return values, counts


def engine_measure(rate: Rate, duration_s: float, work: Path) -> tuple[dict[str, float], dict]:
    graph = load(rate, duration_s)
    outcome = run_graph(graph, work / rate.label, quiet=True)
    if outcome.exit_code != 0:
        raise RuntimeError(f"{rate.label}: the engine run failed: {outcome.run.get('problems')}")
    blocks = json.loads((work / rate.label / "run.json").read_text())["blocks"]
    p = rate.label
    values = {
        f"{p}_engine_median_sum_ms": sum(blocks[n]["median_ms"] for n in STAGES),
        f"{p}_engine_p99_sum_ms": sum(blocks[n]["p99_ms"] for n in STAGES),
    }
    for n in STAGES:
        values[f"{p}_engine_{n}_median_ms"] = blocks[n]["median_ms"]
        values[f"{p}_engine_{n}_p99_ms"] = blocks[n]["p99_ms"]
    calls = {n: blocks[n]["calls"] for n in STAGES}
    return values, {"duration_s": duration_s, "calls": calls}


def measure(quick: bool) -> tuple[dict[str, float], dict]:
    values: dict[str, float] = {}
    counts: dict = {}
    with tempfile.TemporaryDirectory(prefix="ultrafine-bench-loop-") as tmp:
        for rate in RATES:
            v, c = harness_measure(rate, rate.quick_s if quick else rate.duration_s)
            ve, ce = engine_measure(rate, ENGINE_QUICK_S if quick else rate.duration_s, Path(tmp))
            values |= v | ve
            counts[rate.label] = {**c, "engine": ce}
    return values, counts


def _engine_head(r: Rate, counts: dict) -> str:
    return f"{r.label} ({counts[r.label]['engine']['duration_s']:g} s)"


def report(values: dict[str, float], counts: dict, host: dict, vers: dict) -> str:
    v = values
    lines = [
        f"machine: {host['cpu']}, {host['cpus']} cores ({host['platform']})",
        f"python {vers['python']}, numpy {vers.get('numpy', '?')}, "
        f"opencv {vers.get('opencv-python-headless', '?')}, filterpy {vers.get('filterpy', '?')}, "
        f"ultrafine {vers.get('ultrafine', '?')}",
        f"graph: {GRAPH.name} (circle, noise 1e-8), blocks in harnesses, loop closed by hand; "
        "latency = batcher.feed of the completing packet -> PID publishes the command",
        "",
        f"{'loop':<8}{'window':>18}{'windows':>9}{'commands':>10}{'median':>9}{'p95':>9}"
        f"{'p99':>9}{'max':>9}   target p99",
    ]
    for r in RATES:
        c, p = counts[r.label], r.label
        lines.append(
            f"{r.loop_hz:>5g} Hz{r.window:>18}{c['windows']:>9}{c['commands']:>10}"
            f"{v[f'{p}_median_ms']:>9.3f}{v[f'{p}_p95_ms']:>9.3f}{v[f'{p}_p99_ms']:>9.3f}"
            f"{v[f'{p}_max_ms']:>9.3f}   <= {TARGET_P99_MS:g} ms "
            f"{verdict(f'{p}_p99_ms', v[f'{p}_p99_ms'])}"
        )
    lines += [
        "(ms; events per window, median: "
        + ", ".join(f"{r.label} {counts[r.label]['events_per_window_median']:.0f}" for r in RATES)
        + ")",
        "",
        "stages (harness): median ms, p99 ms, share of the total latency, share of the slowest 1 %",
        f"{'stage':<12}" + "".join(f"{r.label + ' med / p99 / share / tail':>36}" for r in RATES),
    ]
    for name in STAGES:
        cells = []
        for r in RATES:
            p = f"{r.label}_{name}"
            cells.append(
                f"{v[p + '_median_ms']:.3f} / {v[p + '_p99_ms']:.3f} / "
                f"{100 * v[p + '_share']:4.1f}% / {100 * v[p + '_tail_share']:4.1f}%"
            )
        lines.append(f"{name:<12}" + "".join(f"{c:>36}" for c in cells))
    lines += [
        "",
        "engine cross-check (run.json handler times, virtual clock): median / p99 ms per block",
        f"{'block':<12}" + "".join(f"{_engine_head(r, counts):>24}" for r in RATES),
    ]
    for name in STAGES:
        cells = [
            f"{v[f'{r.label}_engine_{name}_median_ms']:.3f} / "
            f"{v[f'{r.label}_engine_{name}_p99_ms']:.3f}"
            for r in RATES
        ]
        lines.append(f"{name:<12}" + "".join(f"{c:>24}" for c in cells))
    sums = [
        f"{v[f'{r.label}_engine_median_sum_ms']:.3f} / {v[f'{r.label}_engine_p99_sum_ms']:.3f}"
        for r in RATES
    ]
    lines.append(f"{'sum':<12}" + "".join(f"{c:>24}" for c in sums))
    harness = [
        f"{sum(v[f'{r.label}_{n}_median_ms'] for n in STAGES):.3f} / {v[f'{r.label}_p99_ms']:.3f}"
        for r in RATES
    ]
    lines.append(f"{'harness':<12}" + "".join(f"{c:>24}" for c in harness))
    lines.append("(harness: sum of stage medians / latency p99)")
    lines += ["", f"{'measurement':<44}{'value':>9} {'':<4}{'target':<12}{'':>6}".rstrip()]
    for name, (label, unit, target, sense) in TARGETS.items():
        goal = "" if target is None else f"{'<=' if sense == 'max' else '>='} {target:g} {unit}"
        lines.append(
            f"{label:<44}{v[name]:>9.3f} {unit:<4}{goal:<12}{verdict(name, v[name]):>6}".rstrip()
        )
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Entry point of ``ultrafine bench loop [--quick] [--json PATH]``; 0 unless a run fails."""
    return run_bench(
        argv,
        name="loop",
        doc=__doc__,
        quick_help="short runs (for tests): seconds, not minutes",
        measure=measure,
        report=report,
        targets=TARGETS,
        details_key="counts",
        extra={"graph": str(GRAPH.name), "stages": list(STAGES)},
        errors=(RuntimeError, GraphError),
    )
