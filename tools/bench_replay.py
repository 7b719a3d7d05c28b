"""``ultrafine bench replay FILE [--window-ms N] [--truth CSV]``: our perception against the
paper's method, on any event file, window by window.

The file is played in packets of ``--window-ms`` by the replay graph's own source
(``EventFileSource``, as ``graphs/replay-open-loop.yaml`` plays it: graph time from the
first event's window). Each window goes through

* ours: the replay graph's perception blocks with its defaults (batcher, then perception
  v2: EventStarTracker), each in a BlockHarness, wired by hand
  (``tools/perception_chain.py``);
* the reference (tools/reference_pipeline.py): a dense event frame, OpenCV median,
  connected components, nearest neighbour with RANSAC, a constant-velocity Kalman filter;

timed per window with ``time.perf_counter_ns`` in the same process, taking turns every
BLOCK_WINDOWS windows (a second of data at 10 ms): both see the same machine within a second,
and each runs with its own data in cache, as in a graph of its own (window by window, the
reference's dense 1280 x 720 images pushed ours out and doubled our median). It prints
each one's median and p99 per window and the ratios; with
``--truth`` (t_us,x_px,y_px in the file's time base) both RMSEs against the truth after
removing a constant offset, and the fraction of windows with an estimate.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from ultrafine.blocks.io.event_file_source import EventFileSource
from ultrafine.drivers.eventfiles.errors import EventFileError
from ultrafine.drivers.eventfiles.truth_csv import read_truth_csv
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.execution.results import host_info, versions
from ultrafine.runtime.params import ParamError
from ultrafine.tools.benchkit import write_json
from ultrafine.tools.perception_chain import ReplayChain
from ultrafine.tools.reference_pipeline import ReferenceTracker
from ultrafine.tools.replay_scores import SKIP_S, floor_rmse, score

BLOCK_WINDOWS = 100  # the trackers take turns over this many windows


def packets(path: str, window_ms: float):
    """The file's packets of ``window_ms``, as graphs/replay-open-loop.yaml's source plays
    them (EventFileSource: graph time from 0), then the file time at graph time 0."""
    src = BlockHarness(EventFileSource, {"path": path, "packet_hz": 1000.0 / window_ms},
                       name="source", outputs=("events",))  # fmt: skip
    out, period_us = src.outputs["events"], 1e6 * window_ms / 1000.0
    while src.context.stop_requested is None:
        src.run_timers(until_us=src.now_us + round(period_us))
        yield from out
        out.clear()
    src.stop()
    return int(src.metrics["source_t_offset_us"])


def measure(path: str, window_ms: float) -> dict:
    """Per-window times (ns) and estimates (t_us, x, y, valid) of ours and the reference,
    the file played in turns of BLOCK_WINDOWS windows: each tracker runs a block, then the
    other the same block (see the module's docstring)."""
    ours = ReplayChain(window_ms, {"origin_after_s": SKIP_S})
    ref = None
    out = {"ours_ns": [], "ref_ns": [], "ours": [], "ref": [], "events": []}
    clock = time.perf_counter_ns
    played = packets(path, window_ms)
    t_origin, done = 0, False
    while not done:
        block = []
        while len(block) < BLOCK_WINDOWS:
            try:
                block.append(next(played))
            except StopIteration as end:
                t_origin, done = end.value, True
                break
        for packet in block:
            a = clock()
            est = ours.window(packet)
            out["ours_ns"].append(clock() - a)
            out["ours"].append(est)
            out["events"].append(len(packet.events))
        for packet in block:
            ev = packet.events
            ref = ref or ReferenceTracker(packet.width, packet.height)
            a = clock()
            xy, valid = ref.window(ev["x"], ev["y"], packet.t_end_us)
            out["ref_ns"].append(clock() - a)
            mid = (packet.t_start_us + packet.t_end_us) // 2
            out["ref"].append((mid, xy[0], xy[1], valid))
    if not out["events"] or not sum(out["events"]):
        raise EventFileError(path, None, "no events in the file")
    out["t_origin_us"] = t_origin
    return out


def timings(m: dict) -> dict[str, float]:
    """Median and p99 per window (ms) of ours and the reference, and the two ratios."""
    ours, ref = np.array(m["ours_ns"]) / 1e6, np.array(m["ref_ns"]) / 1e6
    v = {
        "ours_median_ms": float(np.median(ours)),
        "ours_p99_ms": float(np.percentile(ours, 99)),
        "reference_median_ms": float(np.median(ref)),
        "reference_p99_ms": float(np.percentile(ref, 99)),
    }
    v["median_ratio"] = v["ours_median_ms"] / v["reference_median_ms"]
    v["p99_over_reference_median"] = v["ours_p99_ms"] / v["reference_median_ms"]
    return v


def scores_of(m: dict, truth: tuple, window_ms: float) -> dict:
    """Both trackers' scores against the truth, and the one-point-per-window floor."""
    scores = {k: score(m[k], truth, m["t_origin_us"]) for k in ("ours", "ref")}
    window_us = int(round(window_ms * 1000))
    scores["floor_rmse_px"] = floor_rmse(truth, m["t_origin_us"], window_us, len(m["ours"]))
    scores["rmse_ratio"] = scores["ours"]["rmse_px"] / scores["ref"]["rmse_px"]
    return scores


def report(path: str, window_ms: float, m: dict, v: dict, scores: dict | None) -> str:
    """The printed report of ``measure``'s ``m``, its ``timings`` ``v`` and ``scores``."""
    host, vers = host_info(), versions()
    lines = [
        f"machine: {host['cpu']}, {host['cpus']} cores ({host['platform']}); python "
        f"{vers['python']}, numpy {vers.get('numpy', '?')}, opencv "
        f"{vers.get('opencv-python-headless', '?')}",
        f"{path}: {len(m['ours_ns'])} windows of {window_ms:g} ms, "
        f"{np.median(m['events']):.0f} events per window (median)",
        "",
        f"{'per window':<28}{'median ms':>10}{'p99 ms':>10}",
        f"{'ours':<28}{v['ours_median_ms']:>10.3f}{v['ours_p99_ms']:>10.3f}",
        f"{'reference (paper method)':<28}{v['reference_median_ms']:>10.3f}"
        f"{v['reference_p99_ms']:>10.3f}",
        f"ratio ours / reference: median {v['median_ratio']:.3f} (target <= 0.05), "
        f"our p99 / reference median {v['p99_over_reference_median']:.3f} (target <= 0.1)",
    ]
    if scores:
        o, r = scores["ours"], scores["ref"]
        lines += [
            "",
            f"{'against the truth':<28}{'RMSE px':>10}{'tracked':>10}",
            f"{'ours':<28}{o['rmse_px']:>10.3f}{o['tracked_fraction']:>10.3f}",
            f"{'reference (paper method)':<28}{r['rmse_px']:>10.3f}{r['tracked_fraction']:>10.3f}",
            f"RMSE ratio ours / reference: {scores['rmse_ratio']:.3f} (target <= 0.5)",
            f"a perfect one-point-per-window tracker: RMSE {scores['floor_rmse_px']:.3f} px "
            "(the truth's mean over each window, at its middle)",
        ]
        if o["steps"]:
            lines.append(
                f"after the {o['steps']} steps of the truth, worst error 50 / 100 ms later: "
                f"ours {o['step_error_50ms_px']:.2f} / {o['step_error_100ms_px']:.2f} px, "
                f"reference {r['step_error_50ms_px']:.2f} / {r['step_error_100ms_px']:.2f} px "
                "(targets 1 / 0.5 px)"
            )
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Entry point of ``ultrafine bench replay``; 2 on bad input, else 0."""
    parser = argparse.ArgumentParser(prog="ultrafine bench replay", description=__doc__)
    parser.add_argument("file", help="event file (what ultrafine inspect reads)")
    parser.add_argument("--window-ms", type=float, default=10.0, help="window length (10 ms)")
    parser.add_argument("--truth", metavar="CSV", help="ground truth t_us,x_px,y_px")
    parser.add_argument("--json", metavar="PATH", help="also write all numbers as JSON")
    args = parser.parse_args(argv)
    if not args.window_ms > 0:
        parser.error("--window-ms must be positive")
    try:
        truth = read_truth_csv(args.truth) if args.truth else None
        m = measure(args.file, args.window_ms)
    except (EventFileError, ParamError) as exc:  # the source names the file and the offset
        print(f"ultrafine: {exc}", file=sys.stderr)
        return 2
    scores = None if truth is None else scores_of(m, truth, args.window_ms)
    v = timings(m)
    print(report(args.file, args.window_ms, m, v, scores))
    if args.json:
        write_json(args.json, False, {}, v, file=args.file, window_ms=args.window_ms,
                   scores=scores)  # fmt: skip
    return 0
