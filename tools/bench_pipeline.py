"""``ultrafine bench pipeline``: compute time per batch of the perception pipeline (paper Table 5).

1. The paper's 35 s benchmark sequence is simulated once, outside the timed part:
   :class:`~ultrafine.blocks.sim.pointing_disturbance.PointingDisturbance` (circle trajectory,
   noise 1e-8) drives :class:`~ultrafine.blocks.sim.event_camera.EventCameraSim` (default
   1280 x 720 sensor and pointing; one packet per 10 ms), and its packets are kept in memory.
2. The packets go through a :class:`~ultrafine.blocks.perception.batcher.Batcher` (10 ms
   windows, its ``frame`` output), timed per packet (one packet, one batch).
3. Each batch's frame goes through the pipeline, each block alone in a
   :class:`~ultrafine.runtime.execution.harness.BlockHarness`, wired by hand, each call timed with
   ``time.perf_counter_ns``: denoise (HotPixelFilter + MedianFilter, sparse backend), star
   detection (StarDetector), association + estimation (StarTracker + TranslationKalmanFilter).
   The system time of a batch is the sum of its stages.
4. For comparison the MedianFilter's ``opencv`` backend (dense ``cv2.medianBlur``) is timed on
   the same frames (the hot-pixel filter's output); it is not part of the system time.
5. Perception v2, as ``graphs/replay-open-loop.yaml`` runs it (batcher -> EventStarTracker,
   ``tools/perception_chain.py``), is timed per packet on the same packets, and the paper's
   method (``tools/reference_pipeline.py``) on the same batches: the ratios against the
   reference are v2's (the stages above are the paper's pipeline, kept for Table 5).

Shares are the stage's median over the system's median, as the paper gives them (per batch
the system time is at least each stage's, so a share lies between 0 and 1).
"""

from __future__ import annotations

import time

import numpy as np

from ultrafine.blocks.messages.perception import EventFrame
from ultrafine.blocks.perception.batcher import Batcher
from ultrafine.blocks.perception.hot_pixels import HotPixelFilter
from ultrafine.blocks.perception.kalman import TranslationKalmanFilter
from ultrafine.blocks.perception.median_filter import MedianFilter
from ultrafine.blocks.perception.star_detector import StarDetector
from ultrafine.blocks.perception.star_tracker import StarTracker
from ultrafine.blocks.sim.event_camera import EventCameraSim
from ultrafine.blocks.sim.pointing_disturbance import PointingDisturbance
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.tools.benchkit import Targets, run_bench, verdict_for
from ultrafine.tools.benchkit import ns_percentile_ms as _ms
from ultrafine.tools.perception_chain import ReplayChain
from ultrafine.tools.reference_pipeline import ReferenceTracker

SEQUENCE_S = 35.0  # the paper's benchmark sequence
QUICK_S = 3.0
WINDOW_MS = 10.0
SEED = 1  # the graphs' default seed, with the graphs' block names
SIM_PARAMS = {"trajectory": "circle", "noise": 1e-8}
CAMERA_PARAMS = {"packet_hz": 1000.0 / WINDOW_MS}
# as in graphs/sim-open-loop.yaml (the paper's open-loop pipeline), with 10 ms windows
TRACKER_PARAMS = {"latency_ms": 35.0, "origin_after_s": 0.5}
STAGES = ("denoise", "detection", "association")
# the paper's Table 5 (per batch, ms): system, star detection, median filtering (GPU)
PAPER = {
    "desktop (i7-8700 + Titan X)": (3.26, 1.21, 1.77),
    "Jetson Nano": (20.39, 4.39, 14.58),
}
DESKTOP_MS = PAPER["desktop (i7-8700 + Titan X)"][0]
# name -> (label, unit, target, "max" if the value must stay at or below it else "min")
TARGETS: Targets = {
    "system_median_ms": ("system time per batch, median", "ms", 0.3, "max"),
    "system_p99_ms": ("system time per batch, p99", "ms", 1.0, "max"),
    "system_rate_hz": ("rate it allows (1 / median)", "Hz", None, "min"),
    "detection_median_ms": ("star detection, median", "ms", None, "max"),
    "denoise_median_ms": ("median filtering (denoise), median", "ms", None, "max"),
    "association_median_ms": ("association + estimation, median", "ms", None, "max"),
    "with_batcher_median_ms": ("system + batcher, median", "ms", None, "max"),
    "with_batcher_p99_ms": ("system + batcher, p99", "ms", None, "max"),
    "opencv_median_ms": ("median filter, OpenCV dense, median", "ms", None, "max"),
    "v2_median_ms": ("perception v2 (+ batcher), median", "ms", None, "max"),
    "v2_p99_ms": ("perception v2 (+ batcher), p99", "ms", None, "max"),
    "reference_median_ms": ("reference (paper method), median", "ms", None, "max"),
    "reference_ratio": ("v2 (+ batcher) / reference, median", "x", 0.05, "max"),
    "p99_over_reference": ("v2 (+ batcher) p99 / reference median", "x", 0.1, "max"),
}


def simulate(duration_s: float, seed: int = SEED) -> list:
    """The event packets of ``duration_s`` of the circle sequence, one per window."""
    pointing = BlockHarness(PointingDisturbance, SIM_PARAMS, name="pointing", seed=seed)
    camera = BlockHarness(EventCameraSim, CAMERA_PARAMS, name="camera", seed=seed)
    period = int(round(1e6 / camera.block.packet_hz))
    until_us = int(round(duration_s * 1e6))
    for t in range(0, until_us + 1, period):
        while pointing.now_us <= t:  # the drift of the coming window, before the camera needs it
            before = len(pointing.outputs["drift"])
            pointing.run_timers(until_us=pointing.now_us + period)
            for msg in pointing.outputs["drift"][before:]:
                camera.feed("drift", msg, at_us=max(camera.now_us, msg.t_us))
        camera.tick(at_us=t)
    camera.stop()
    return camera.outputs["events"]


class Pipeline:
    """The perception blocks, one harness each, wired by hand and timed per call."""

    def __init__(self, seed: int = SEED) -> None:
        self.batcher = BlockHarness(Batcher, {"window_ms": WINDOW_MS}, name="batcher", seed=seed)
        self.hot = BlockHarness(HotPixelFilter, name="hot_pixels", seed=seed)
        self.median = BlockHarness(MedianFilter, {"backend": "sparse"}, name="median", seed=seed)
        self.dense_median = BlockHarness(
            MedianFilter, {"backend": "opencv"}, name="dense", seed=seed
        )
        self.detector = BlockHarness(StarDetector, name="detector", seed=seed)
        self.tracker = BlockHarness(StarTracker, TRACKER_PARAMS, name="tracker", seed=seed)
        self.kalman = BlockHarness(TranslationKalmanFilter, name="kalman", seed=seed)
        self.mismatches = 0  # batches where the sparse and the dense median filters differ

    def batches(self, packets: list) -> tuple[list[EventFrame], list[int]]:
        """Frames of the batches, and the batcher's time per frame (ns; a packet that closed
        several windows has its time split between them)."""
        out, frames, times = self.batcher.outputs["frame"], [], []
        for pkt in packets:
            before = len(out)
            t0 = time.perf_counter_ns()
            self.batcher.feed("packets", pkt)
            dt = time.perf_counter_ns() - t0
            new = out[before:]
            frames += new
            times += [dt // max(len(new), 1)] * len(new)
        self.batcher.outputs["events"].clear()
        return frames, times

    def run(self, frame: EventFrame) -> tuple[dict[str, int], EventFrame, EventFrame]:
        """One batch through the pipeline: ns per stage, the hot-pixel filter's output and
        the median filter's."""
        clock, at = time.perf_counter_ns, frame.t_us  # every block sees the batch at its arrival
        t0 = clock()
        self.hot.feed("frame", frame, at)
        clean = self.hot.outputs["out"][-1]
        t1 = clock()
        self.median.feed("frame", clean, at)
        denoised = self.median.outputs["out"][-1]
        t2 = clock()
        self.detector.feed("frame", denoised, at)
        stars = self.detector.outputs["stars"][-1]
        t3 = clock()
        self.tracker.feed("stars", stars, at)
        self.kalman.feed("measurement", self.tracker.outputs["estimate"][-1], at)
        t4 = clock()
        for h in (self.hot, self.median):
            h.outputs["out"].clear()
        ns = {
            "hot_pixels": t1 - t0,
            "median_sparse": t2 - t1,
            "denoise": t2 - t0,
            "detection": t3 - t2,
            "association": t4 - t3,
        }
        return ns, clean, denoised

    def dense(self, clean: EventFrame, sparse: EventFrame) -> int:
        """The OpenCV median filter on a hot-pixel filtered frame: ns (run in a pass of its
        own: its dense 1280 x 720 images would push the sparse stages' data out of cache)."""
        t0 = time.perf_counter_ns()
        self.dense_median.feed("frame", clean, clean.t_us)
        dt = time.perf_counter_ns() - t0
        self.mismatches += not _same_pixels(sparse, self.dense_median.outputs["out"].pop())
        return dt


def per_call_ns(fn, items: list) -> np.ndarray:
    """ns of each ``fn(item)``, in order."""
    out = np.zeros(len(items))
    for i, item in enumerate(items):
        t0 = time.perf_counter_ns()
        fn(item)
        out[i] = time.perf_counter_ns() - t0
    return out


def reference_ns(frames: list[EventFrame]) -> np.ndarray:
    """The paper's method (tools/reference_pipeline.py) on the same batches: ns per batch,
    from the batch's event pixels to its filtered estimate."""
    ref = ReferenceTracker(frames[0].width, frames[0].height)
    return per_call_ns(lambda f: ref.window(f.x, f.y, f.t_us), frames)


def v2_ns(packets: list) -> np.ndarray:
    """Perception v2 (batcher -> EventStarTracker) on the same packets: ns per packet."""
    return per_call_ns(ReplayChain(WINDOW_MS, TRACKER_PARAMS).window, packets)


def _same_pixels(a: EventFrame, b: EventFrame) -> bool:
    key = lambda f: np.sort(f.y.astype(np.int64) * f.width + f.x)  # noqa: E731
    return len(a) == len(b) and np.array_equal(key(a), key(b))


def measure(quick: bool) -> tuple[dict[str, float], dict]:
    """All measurements by TARGETS name (plus the shares and the split of the denoise stage),
    and the counts behind them."""
    duration_s = QUICK_S if quick else SEQUENCE_S
    t0 = time.perf_counter()
    packets = simulate(duration_s)
    sim_s = time.perf_counter() - t0
    pipe = Pipeline()
    frames, batcher_ns = pipe.batches(packets)
    if not frames:
        raise RuntimeError("the simulation gave no batches")
    runs = [pipe.run(f) for f in frames]
    ns = {k: np.array([r[0][k] for r in runs], dtype=np.float64) for k in runs[0][0]}
    ns["opencv"] = np.array([pipe.dense(clean, med) for _, clean, med in runs], dtype=np.float64)
    ns["reference"] = reference_ns(frames)
    system = ns["denoise"] + ns["detection"] + ns["association"]
    with_batcher = system + np.asarray(batcher_ns, dtype=np.float64)
    sys_med = _ms(system, 50)
    values = {
        "system_median_ms": sys_med,
        "system_p99_ms": _ms(system, 99),
        "system_rate_hz": 1e3 / sys_med,
        "system_mean_ms": float(system.mean()) / 1e6,
        "batcher_median_ms": _ms(np.asarray(batcher_ns, dtype=np.float64), 50),
        "with_batcher_median_ms": _ms(with_batcher, 50),
        "with_batcher_p99_ms": _ms(with_batcher, 99),
        "with_batcher_rate_hz": 1e3 / _ms(with_batcher, 50),
        "hot_pixels_median_ms": _ms(ns["hot_pixels"], 50),
        "median_sparse_median_ms": _ms(ns["median_sparse"], 50),
        "opencv_median_ms": _ms(ns["opencv"], 50),
        "opencv_p99_ms": _ms(ns["opencv"], 99),
        "reference_median_ms": _ms(ns["reference"], 50),
        "reference_p99_ms": _ms(ns["reference"], 99),
    }
    v2 = v2_ns(packets)
    values["v2_median_ms"], values["v2_p99_ms"] = _ms(v2, 50), _ms(v2, 99)
    values["reference_ratio"] = values["v2_median_ms"] / values["reference_median_ms"]
    values["p99_over_reference"] = values["v2_p99_ms"] / values["reference_median_ms"]
    for stage in STAGES:
        values[f"{stage}_median_ms"] = _ms(ns[stage], 50)
        values[f"{stage}_p99_ms"] = _ms(ns[stage], 99)
        values[f"{stage}_share"] = values[f"{stage}_median_ms"] / sys_med  # as the paper
        values[f"{stage}_share_of_total"] = float(ns[stage].sum() / system.sum())
    events = np.array([int(f.count.sum()) for f in frames])
    estimates = pipe.kalman.outputs["state"]
    counts = {
        "sequence_s": duration_s,
        "simulation_s": sim_s,
        "batches": len(frames),
        "events": int(events.sum()),
        "events_per_batch_median": float(np.median(events)),
        "events_per_batch_mean": float(events.mean()),
        "pixels_per_batch_median": float(np.median([len(f) for f in frames])),
        "stars_per_batch_median": float(
            np.median([len(s) for s in pipe.detector.outputs["stars"]])
        ),
        "valid_estimates": sum(bool(s.valid) for s in estimates),
        "median_mismatches": pipe.mismatches,
    }
    return values, counts


verdict = verdict_for(TARGETS)


def _pct(share: float) -> str:
    return f"({100 * share:.1f}%)"


def report(values: dict[str, float], counts: dict, host: dict, vers: dict) -> str:
    """The printed tables: machine and versions, Table 5 with the paper's rows beside ours,
    then each measurement beside its target."""
    v = values
    ours = f"this machine, 1 core ({host['cpus']} here)"
    lines = [
        f"machine: {host['cpu']}, {host['cpus']} cores ({host['platform']})",
        f"python {vers['python']}, numpy {vers.get('numpy', '?')}, "
        f"opencv {vers.get('opencv-python-headless', '?')}, filterpy {vers.get('filterpy', '?')}, "
        f"ultrafine {vers.get('ultrafine', '?')}",
        f"sequence: {counts['sequence_s']:g} s circle, noise 1e-8, {WINDOW_MS:g} ms batches: "
        f"{counts['batches']} batches, {counts['events_per_batch_median']:.0f} events "
        f"({counts['pixels_per_batch_median']:.0f} pixels) per batch (median), "
        f"{counts['stars_per_batch_median']:.0f} stars detected; "
        f"{counts['valid_estimates']} valid estimates",
        "",
        "Table 5 (per batch; ours: medians over the batches, CPU only, sparse median filter)",
        f"{'machine':<36}{'system time (rate)':<22}{'star detection (%)':<22}"
        f"{'median filtering (%)':<22}",
    ]
    for machine, (system, det, med) in PAPER.items():
        lines.append(
            f"{machine:<36}{f'{system:.2f} ms ({1e3 / system:.0f} Hz)':<22}"
            f"{f'{det:.2f} ms {_pct(det / system)}':<22}{f'{med:.2f} ms {_pct(med / system)}':<22}"
        )
    rows = [
        (ours, v["system_median_ms"], v["detection_median_ms"], v["denoise_median_ms"]),
        ("  + batcher", v["with_batcher_median_ms"], None, None),
    ]
    for machine, system, det, med in rows:
        cells = [f"{system:.3f} ms ({1e3 / system:.0f} Hz)"]
        for stage in (det, med):
            cells.append("" if stage is None else f"{stage:.3f} ms {_pct(stage / system)}")
        lines.append(f"{machine:<36}{cells[0]:<22}{cells[1]:<22}{cells[2]:<22}".rstrip())
    lines.append(
        f"{'  median filter, OpenCV dense':<36}{'':<22}{'':<22}"
        f"{v['opencv_median_ms']:.3f} ms (vs sparse {v['median_sparse_median_ms']:.3f})"
    )
    lines += [
        f"denoise = hot pixels {v['hot_pixels_median_ms']:.3f} ms + median filter "
        f"{v['median_sparse_median_ms']:.3f} ms; association + estimation "
        f"{v['association_median_ms']:.3f} ms {_pct(v['association_share'])}; "
        f"batcher {v['batcher_median_ms']:.3f} ms",
        f"sparse and OpenCV median filters differ on {counts['median_mismatches']} of "
        f"{counts['batches']} batches",
        f"speed-up over the paper's desktop: {DESKTOP_MS / v['system_median_ms']:.1f}x "
        "(target >= 10x)",
        f"perception v2 (batcher -> EventStarTracker, the replay graph's): "
        f"{v['v2_median_ms']:.3f} ms median, {v['v2_p99_ms']:.3f} ms p99 per batch",
        f"against the paper's method on the same batches, same run "
        f"(tools/reference_pipeline.py: dense frame, OpenCV median, connected components, "
        f"RANSAC, Kalman filter): {v['reference_median_ms']:.3f} ms median, v2 + batcher "
        f"{v['reference_ratio']:.3f}x of it (target <= 0.05), its p99 "
        f"{v['p99_over_reference']:.3f}x the reference's median (target <= 0.1)",
        "",
        f"{'measurement':<38}{'value':>9} {'':<4}{'target':<12}{'':>6}".rstrip(),
    ]
    for name, (label, unit, target, sense) in TARGETS.items():
        goal = "" if target is None else f"{'<=' if sense == 'max' else '>='} {target:g} {unit}"
        val = v[name]
        text = f"{val:>9.0f}" if unit == "Hz" else f"{val:>9.3f}"
        lines.append(f"{label:<38}{text} {unit:<4}{goal:<12}{verdict(name, val):>6}")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Entry point of ``ultrafine bench pipeline [--quick] [--json PATH]``; 0 unless a run
    fails."""
    paper = {
        m: {"system_ms": s, "detection_ms": d, "median_ms": md} for m, (s, d, md) in PAPER.items()
    }
    return run_bench(
        argv,
        name="pipeline",
        doc=__doc__,
        quick_help=f"{QUICK_S:g} s sequence (for tests)",
        measure=measure,
        report=report,
        targets=TARGETS,
        details_key="counts",
        extra={"paper": paper},
    )
