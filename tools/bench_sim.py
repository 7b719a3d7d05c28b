"""``ultrafine bench sim``: speed of the simulated sky and event camera (blocks/sim).

1. ``circle``: the paper's 45 s circle trajectory at the default settings
   (graphs/sim-events.yaml, trajectory=circle, noise=1e-8), run through the real framework
   by :func:`ultrafine.runtime.execution.runner.run_graph` three times; the median realtime factor
   (graph time / wall time of the run, start-up included) and the camera's per-tick median
   from run.json.
2. ``noise``: the event generator when background activity dominates (shot noise at
   ``NOISE_SHOT_HZ`` per pixel on the full sensor, a still sky): events per second of wall
   time, the camera block alone in a :class:`~ultrafine.runtime.execution.harness.BlockHarness`,
   timing only its ticks.
3. scaling: the cost per tick as the number of stars in view grows (``mag_limit``) and as
   the event rate grows (``shot_rate_hz``), each a short circle run of the same graph.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path

from ultrafine.blocks.sim.event_camera import EventCameraSim
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.tools.benchkit import Targets, run_bench, verdict_for

GRAPH = Path(__file__).resolve().parent.parent / "graphs" / "sim-events.yaml"
NOISE_SHOT_HZ = 20.0  # per pixel: 18 million noise events per second of graph time
MAG_LIMITS = (8.6, 9.0, 9.5, 10.0)  # 3 .. 15 stars in view at the default pointing (G <= 10)
SHOT_RATES_HZ = (0.05, 0.5, 2.0, 5.0)  # per pixel
# name -> (label, unit, target, "max" if the value must stay at or below it else "min")
TARGETS: Targets = {
    "circle_realtime_x": ("45 s circle, realtime factor", "x", 20.0, "min"),
    "circle_camera_median_ms": ("45 s circle, camera per tick", "ms", None, "max"),
    "noise_events_per_s": ("dense noise, events per wall s", "Mev/s", 10.0, "min"),
}


def run_sim(duration_s: float, overrides: dict, work: Path, name: str) -> dict:
    """One run of graphs/sim-events.yaml on the circle; (realtime factor, camera median ms,
    metrics). Raise RuntimeError if the run failed."""
    sets = {"trajectory": "circle", "noise": 1e-8, "duration_s": duration_s, **overrides}
    outcome = run_graph(load_graph(GRAPH, sets), work / name, quiet=True)
    if outcome.exit_code != 0:
        raise RuntimeError(f"sim run {name!r} failed: {outcome.run['problems']}")
    run = json.loads((outcome.out_dir / "run.json").read_text())
    metrics = json.loads((outcome.out_dir / "metrics.json").read_text())
    return {
        "realtime_x": duration_s / run["wall_s"],
        "camera_median_ms": run["blocks"]["camera"]["median_ms"],
        "stars_in_view": metrics["stars_in_view"],
        "event_rate_hz": metrics["event_rate_hz"],
    }


def noise_events_per_s(n_ticks: int) -> tuple[float, int]:
    """(events per second of tick wall time, events) of the camera alone under dense noise."""
    cam = BlockHarness(EventCameraSim, {"shot_rate_hz": NOISE_SHOT_HZ}, name="camera", seed=1)
    period = int(round(1e6 / cam.block.packet_hz))
    cam.tick(at_us=0)  # no window behind it
    wall = 0.0
    for k in range(1, n_ticks + 1):
        t0 = time.perf_counter()
        cam.tick(at_us=k * period)
        wall += time.perf_counter() - t0
    events = sum(p.events.size for p in cam.outputs["events"])
    return events / wall, events


def measure(quick: bool, work: Path) -> tuple[dict[str, float], dict[str, list[dict]]]:
    """All measurements by TARGETS name, and the two scaling tables."""
    circle_s, repeats = (2.0, 1) if quick else (45.0, 3)
    runs = [run_sim(circle_s, {}, work, f"circle-{i}") for i in range(repeats)]
    rate, _ = noise_events_per_s(3 if quick else 25)
    values = {
        "circle_realtime_x": statistics.median(r["realtime_x"] for r in runs),
        "circle_camera_median_ms": statistics.median(r["camera_median_ms"] for r in runs),
        "noise_events_per_s": rate / 1e6,
    }
    short_s = 1.0 if quick else 5.0
    mags = MAG_LIMITS[-2:] if quick else MAG_LIMITS
    shots = SHOT_RATES_HZ[:2] if quick else SHOT_RATES_HZ
    tables = {
        "stars": [
            {"mag_limit": m, **run_sim(short_s, {"camera.mag_limit": m}, work, f"mag-{m:g}")}
            for m in mags
        ],
        "event_rate": [
            {"shot_rate_hz": s, **run_sim(short_s, {"camera.shot_rate_hz": s}, work, f"shot-{s:g}")}
            for s in shots
        ],
    }
    return values, tables


verdict = verdict_for(TARGETS)


def _table(rows: list[dict], key: str, label: str) -> list[str]:
    out = [f"{label:>14}{'stars in view':>15}{'events/s':>12}{'ms/tick':>10}{'realtime':>10}"]
    for r in rows:
        out.append(
            f"{r[key]:>14g}{r['stars_in_view']:>15.0f}{r['event_rate_hz']:>12.4g}"
            f"{r['camera_median_ms']:>10.3f}{r['realtime_x']:>9.1f}x"
        )
    return out


def report(values: dict[str, float], tables: dict, host: dict, vers: dict) -> str:
    """The printed tables: machine and versions, the measurements beside their targets, then
    how the cost scales with stars and with the event rate."""
    lines = [
        f"machine: {host['cpu']}, {host['cpus']} cores ({host['platform']})",
        f"python {vers['python']}, numpy {vers.get('numpy', '?')}, "
        f"ultrafine {vers.get('ultrafine', '?')}",
        "",
        f"{'measurement':<34}{'value':>9} {'':<6}{'target':<14}{'':>6}".rstrip(),
    ]
    for name, (label, unit, target, sense) in TARGETS.items():
        goal = "" if target is None else f"{'<=' if sense == 'max' else '>='} {target:g} {unit}"
        lines.append(
            f"{label:<34}{values[name]:>9.2f} {unit:<6}{goal:<14}{verdict(name, values[name]):>6}"
        )
    lines += ["", "cost vs stars in view (circle, default noise):"]
    lines += _table(tables["stars"], "mag_limit", "mag_limit")
    lines += ["", "cost vs event rate (circle, mag_limit 10):"]
    lines += _table(tables["event_rate"], "shot_rate_hz", "shot_rate_hz")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Entry point of ``ultrafine bench sim [--quick] [--json PATH]``; 0 unless a run fails."""

    def measure_in_tmp(quick: bool):
        with tempfile.TemporaryDirectory(prefix="ultrafine-bench-sim-") as tmp:
            return measure(quick, Path(tmp))

    return run_bench(
        argv,
        name="sim",
        doc=__doc__,
        quick_help="short runs (for tests)",
        measure=measure_in_tmp,
        report=report,
        targets=TARGETS,
        details_key="scaling",
    )
