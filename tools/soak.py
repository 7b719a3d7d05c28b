"""The soak run (fault matrix, docs/faults.md): the closed loop for hours, faults at random.

    python -m ultrafine.tools.soak --graph-hours 2 --out soak/          # virtual time
    python -m ultrafine.tools.soak --real-time-s 120 --out soak-rt/     # real time, CAN

Virtual time runs graphs/soak-closed-loop.yaml (the paper's 10 Hz loop on the simulated
sky and stepper stage, without the growing evaluation table) in segments of
``--segment-s`` graph seconds, one engine throughout; real time runs
graphs/sim-closed-loop-can.yaml (the stage behind the CANopen driver and a simulated
drive on a python-can virtual bus) and adds drive faults, heartbeat losses and loop
pauses. Faults come from ``soak_faults`` at random (seeded); after each segment
``soak_probe`` samples memory, file descriptors, handler latency, queues and the true
residual. The summary (``soak.json``, ``soak.md``) gives each fault's recovery time (the
first valid estimate within ``RECOVERED_PX`` of the setpoint after the fault ends) and
the drift tests: memory, descriptors and latency must not grow with the hours.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from importlib import resources
from pathlib import Path
from typing import Any

from ultrafine.runtime.execution.engine import ProcessEngine
from ultrafine.runtime.loading.loader import load_graph

from . import soak_faults, soak_probe
from .soak_report import markdown

RECOVERED_PX = 2.0  # the loop's own error is ~0.4 px: this is back in control
BOUNDS_PER_H = {
    "rss_mb": 10.0,
    "py_objects": 2000.0,
    "fds": 0.5,
    "handler_mean_us": 20.0,
    "queue_now": 1.0,
}


class Recovery:
    """Per fault: graph seconds from its end to the first valid estimate near the setpoint."""

    def __init__(self, engine: Any, faults: list[soak_faults.Fault]) -> None:
        self.faults, self.times = faults, [math.nan] * len(faults)
        self._next = 0
        engine.blocks["kalman"]._outputs["state"].connect(self._state)
        self.clock = engine.clock

    def _state(self, s: Any) -> None:
        now = self.clock.now_us()
        while self._next < len(self.faults) and now >= self.faults[self._next].end_us:
            f = self.faults[self._next]
            if s.valid and math.hypot(s.x_px, s.y_px) < RECOVERED_PX:
                self.times[self._next] = (now - f.end_us) / 1e6
                self._next += 1
            elif self._next + 1 < len(self.faults) and now >= self.faults[self._next + 1].start_us:
                self._next += 1  # the next fault came first: never recovered from this one
            else:
                return


def graph_path(name: str) -> Path:
    return Path(str(resources.files("ultrafine.graphs") / name))


def run(
    out: Path,
    graph_s: float,
    *,
    real_time: bool = False,
    seed: int = 1,
    segment_s: float = 60.0,
    gap_s: tuple[float, float] = (20.0, 60.0),
    kinds: tuple[str, ...] | None = None,
    quiet: bool = False,
) -> dict[str, Any]:
    """Run the soak, write ``soak.json`` and ``soak.md`` into ``out``; return the summary."""
    out.mkdir(parents=True, exist_ok=True)
    name = "sim-closed-loop-can.yaml" if real_time else "soak-closed-loop.yaml"
    graph = load_graph(graph_path(name), {"duration_s": graph_s}, seed, graph_s)
    if kinds is None:
        kinds = soak_faults.EVENT_FAULTS + soak_faults.COMMAND_FAULTS
        kinds += soak_faults.DRIVE_FAULTS if real_time else ()
    faults = soak_faults.plan(kinds, graph_s, seed, gap_s=gap_s, warmup_s=min(10.0, graph_s / 4))
    engine = ProcessEngine(graph, next(iter(graph.processes)), out / "run")
    soak_faults.FaultInjector(engine, faults, seed)
    recovery = Recovery(engine, faults)
    probe = soak_probe.Probe(engine)
    wall0 = time.perf_counter()
    try:
        if not engine.begin():
            raise RuntimeError("; ".join(engine.failures))
        if real_time:
            engine.clock.t0_ns = time.monotonic_ns()
        t_s, status = 0.0, "ok"
        while t_s < graph_s - 1e-9:
            t_s = min(t_s + segment_s, graph_s)
            if not engine.advance(int(round(t_s * 1e6))):
                status = f"stopped: {engine.scheduler.stop_reason}"
                break
            s = probe.sample()
            if not quiet:
                print(
                    f"soak: {s['graph_s']:8.0f} s graph, {s['wall_s']:7.0f} s wall, "
                    f"{s['rss_mb']:6.1f} MB, {s['fds']} fds, {s['handler_mean_us']:6.1f} us, "
                    f"residual {s['residual_arcsec']:.2f} arcsec",
                    file=sys.stderr,
                    flush=True,
                )
    finally:
        engine.stop_blocks()
    summary = {
        "graph": name,
        "real_time": real_time,
        "seed": seed,
        "graph_s": probe.samples[-1]["graph_s"] if probe.samples else 0.0,
        "wall_s": time.perf_counter() - wall0,
        "status": status if not engine.failures else "failed: " + "; ".join(engine.failures),
        "segment_s": segment_s,
        "faults": [
            {"kind": f.kind, "start_s": f.start_us / 1e6, "end_s": f.end_us / 1e6, "recovery_s": r}
            for f, r in zip(faults, recovery.times, strict=True)
        ],
        "drift": [soak_probe.drift(probe.samples, k, b) for k, b in BOUNDS_PER_H.items()],
        "samples": probe.samples,
        "metrics": engine.metrics,
        "cycle_slips": engine.slips,
        "edges": {i.edge.label: i.counters.to_json() for i in engine.inboxes},
        "warnings": len(engine.warnings),
    }
    (out / "soak.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    (out / "soak.md").write_text(markdown(summary))
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ultrafine.tools.soak", description=__doc__)
    ap.add_argument("--graph-hours", type=float, help="virtual time: graph hours to run")
    ap.add_argument("--real-time-s", type=float, help="real time (CAN graph): seconds to run")
    ap.add_argument("--segment-s", type=float, help="graph seconds between samples")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, required=True, help="folder for soak.json, soak.md")
    a = ap.parse_args(argv)
    if (a.graph_hours is None) == (a.real_time_s is None):
        ap.error("give one of --graph-hours and --real-time-s")
    real = a.real_time_s is not None
    graph_s = a.real_time_s if real else a.graph_hours * 3600.0
    segment = a.segment_s or (10.0 if real else 60.0)
    gap = (5.0, 15.0) if real else (20.0, 60.0)  # a short real-time run: faults more often
    summary = run(a.out, graph_s, real_time=real, seed=a.seed, segment_s=segment, gap_s=gap)
    print((a.out / "soak.md").read_text())
    bad = [d["key"] for d in summary["drift"] if d["ok"] is False]
    return 1 if bad or summary["status"] != "ok" else 0


if __name__ == "__main__":
    sys.exit(main())
