"""``ultrafine bench open-loop``: regenerate docs/results.md, the open-loop tracking results.

For every trajectory (linear, square, circle) and paper noise level (0, 1e-9 .. 1e-6) it
runs two graphs through :func:`ultrafine.runtime.runner.run_graph`, each run in a fresh
process and a temporary run folder:

- ``10hz``: graphs/sim-open-loop.yaml, 100 ms batches + Kalman filter, scored against the
  truth without the jitter (the low-frequency motion);
- ``hf``: graphs/sim-high-frequency.yaml, 100 Hz, 10 ms batches, no filter, scored against
  the truth with the jitter.

With ``--seeds N`` each cell is run with seeds 1..N and reported as the mean, with a 95 %
confidence interval (Student's t) when N > 1. The report (markdown) puts each cell beside
our targets and the paper's claims (../shared/reference/NOTES.md) and marks it met or
missed; two hand-written SVG plots go beside it: RMSE vs noise level, and one tracking
example (circle at 1e-8, 10 Hz). No number in the report is written here: all come from
the runs, so rerunning the command after a change to the graphs or blocks refreshes them.

    python -m ultrafine.tools.open_loop_results --out docs/results.md [--duration S]
        [--seeds N] [--jobs N]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime as dt
import hashlib
import json
import math
import multiprocessing
import multiprocessing.connection as mp_connection
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ultrafine.tools.svg_plot import PALETTE, Panel, Series, plot_svg

REPO = Path(__file__).resolve().parent.parent
GRAPHS = REPO / "graphs"
TRAJECTORIES = ("linear", "square", "circle")
NOISES = (0.0, 1e-9, 1e-8, 1e-7, 1e-6)
SEED0 = 1  # seeds 1..N (1 is the graphs' default)
# NOTES.md convention: a paper noise level L is a per-axis jitter of 84.4 * L / 1e-6 arcsec
JITTER_ARCSEC_PER_LEVEL = 84.4 / 1e-6
EXAMPLE = ("10hz", "circle", 1e-8)  # the tracking example plotted from trajectory.csv
CONFIDENCE = 0.95
DEFAULT_TIMEOUT_S = 240.0  # wall time per run before it is killed (cells take seconds)


@dataclasses.dataclass(frozen=True)
class Mode:
    key: str
    label: str
    graph: str
    default_duration_s: float
    scored: str


MODES = {
    "10hz": Mode(
        "10hz",
        "10 Hz open loop + KF",
        "sim-open-loop.yaml",
        20.0,
        "against the truth without the jitter (truth_kind nominal)",
    ),
    "hf": Mode(
        "hf",
        "100 Hz high-frequency, no KF",
        "sim-high-frequency.yaml",
        10.0,
        "against the truth with the jitter (truth_kind total)",
    ),
}

# our targets on rmse_arcsec (the radial RMS), at or below: (mode, noise) -> arcsec
TARGETS: dict[tuple[str, float], float] = {
    ("10hz", 1e-9): 1.0,
    ("10hz", 1e-8): 1.0,
    ("10hz", 1e-7): 3.0,
    ("hf", 1e-6): 5.0,
}
PAPER_10HZ_ARCSEC = 10.0  # paper: open loop at 10 Hz with KF "below 10 arcsec up to 1e-7"


def jitter_rms_arcsec(noise: float) -> float:
    """The radial RMS of the jitter itself (both axes): the error of not tracking it."""
    return JITTER_ARCSEC_PER_LEVEL * noise * math.sqrt(2.0)


def paper_claim(mode: str, noise: float) -> tuple[str, float] | None:
    """(claim in words, bound the RMSE must stay below) or None where the paper says nothing."""
    if mode == "10hz" and noise <= 1e-7:
        return f"< {PAPER_10HZ_ARCSEC:g}", PAPER_10HZ_ARCSEC
    if mode == "hf" and noise == 1e-6:
        bound = jitter_rms_arcsec(noise)
        return f"tracks the jitter (< its {bound:.0f} RMS)", bound
    return None


# ---- statistics ---------------------------------------------------------------------------
def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the regularised incomplete beta function (modified Lentz)."""
    tiny, qab, qap, qam = 1e-300, a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        m2 = 2 * m
        for aa in (
            m * (b - m) * x / ((qam + m2) * (a + m2)),
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
        ):
            d = 1.0 + aa * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + aa / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def betainc(a: float, b: float, x: float) -> float:
    """The regularised incomplete beta function I_x(a, b)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    lbeta = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
    front = math.exp(lbeta + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def t_cdf(t: float, df: float) -> float:
    """Student's t distribution function with ``df`` degrees of freedom."""
    tail = 0.5 * betainc(df / 2.0, 0.5, df / (df + t * t))
    return 1.0 - tail if t >= 0 else tail


def t_quantile(p: float, df: float) -> float:
    """The ``p`` quantile of Student's t with ``df`` degrees of freedom (bisection)."""
    if not 0.0 < p < 1.0 or df <= 0:
        raise ValueError(f"t_quantile needs 0 < p < 1 and df > 0, got p={p}, df={df}")
    if p < 0.5:
        return -t_quantile(1.0 - p, df)
    lo, hi = 0.0, 1.0
    while t_cdf(hi, df) < p:
        lo, hi = hi, hi * 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if t_cdf(mid, df) < p:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * max(1.0, hi):
            break
    return 0.5 * (lo + hi)


def mean_ci(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, float | None]:
    """(mean, half-width of the two-sided t confidence interval; None for fewer than 2)."""
    n = len(values)
    if n == 0:
        raise ValueError("mean_ci of no values")
    mean = statistics.fmean(values)
    if n < 2:
        return mean, None
    s = statistics.stdev(values)
    return mean, t_quantile(0.5 + confidence / 2.0, n - 1) * s / math.sqrt(n)


# ---- runs -----------------------------------------------------------------------------------
def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """Run one (mode, trajectory, noise, seed) in this process, in a temporary run folder;
    return its metrics (and the trajectory rows if ``task['keep_trajectory']``)."""
    from ultrafine.runtime.loader import GraphError, load_graph
    from ultrafine.runtime.runner import run_graph

    out = _failed(task, "")
    out["problems"] = []
    sets = {"trajectory": task["trajectory"], "noise": float(task["noise"])}
    sets["duration_s"] = float(task["duration_s"])
    wall0 = time.perf_counter()
    try:
        graph = load_graph(Path(task["graph"]), sets, seed=task["seed"])
        with tempfile.TemporaryDirectory(prefix="ultrafine-open-loop-") as tmp:
            outcome = run_graph(graph, Path(tmp) / "run", quiet=True)
            run_dir = outcome.out_dir
            out["status"] = outcome.run["status"]
            out["problems"] = list(outcome.run["problems"])
            out["metrics"] = json.loads((run_dir / "metrics.json").read_text())
            traj = run_dir / "trajectory.csv"
            if task.get("keep_trajectory") and traj.exists():
                with open(traj, newline="", encoding="utf-8") as f:
                    out["trajectory_rows"] = [
                        {k: float(v) for k, v in row.items()} for row in csv.DictReader(f)
                    ]
    except GraphError as exc:
        out["problems"] = [str(p) for p in exc.problems]
    except Exception as exc:  # a broken block must not stop the other cells
        out["problems"] = [f"{type(exc).__name__}: {exc}"]
    out["wall_s"] = time.perf_counter() - wall0
    return out


def make_tasks(
    modes: Iterable[str],
    trajectories: Iterable[str],
    noises: Iterable[float],
    seeds: int,
    duration_s: float | None,
) -> list[dict[str, Any]]:
    """One task per (mode, trajectory, noise, seed); the example cell keeps its trajectory."""
    tasks = []
    for mode in modes:
        m = MODES[mode]
        for trajectory in trajectories:
            for noise in noises:
                for seed in range(SEED0, SEED0 + seeds):
                    tasks.append(
                        {
                            "mode": mode,
                            "graph": str(GRAPHS / m.graph),
                            "trajectory": trajectory,
                            "noise": float(noise),
                            "seed": seed,
                            "duration_s": duration_s or m.default_duration_s,
                            "keep_trajectory": (mode, trajectory, noise) == EXAMPLE
                            and seed == SEED0,
                        }
                    )
    return tasks


def default_memory_limit_gb(jobs: int) -> float:
    """Address-space cap per run: 70 % of the machine's memory shared by the jobs, <= 8 GB."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError, AttributeError):
        return 8.0
    return max(1.0, min(8.0, 0.7 * total / max(1, jobs)))


def run_tasks(
    tasks: list[dict[str, Any]],
    jobs: int,
    log=None,
    *,
    timeout_s: float | None = None,
    memory_gb: float | None = None,
) -> list[dict[str, Any]]:
    """Run every task in a fresh spawned process, ``jobs`` at a time; results in task order.

    A run that goes past ``timeout_s`` of wall time is killed, one that needs more than
    ``memory_gb`` of address space fails inside (MemoryError), one that dies without an
    answer gives a failed result: either way the other runs go on."""
    log = log if log is not None else (lambda line: print(line, file=sys.stderr, flush=True))
    ctx = multiprocessing.get_context("spawn")
    results: list[dict[str, Any] | None] = [None] * len(tasks)
    pending = list(enumerate(tasks))
    running: dict[Any, tuple[int, Any, float]] = {}  # receiving end -> (index, process, t0)
    limit = int(memory_gb * 2**30) if memory_gb else None

    def finish(i: int, res: dict[str, Any]) -> None:
        results[i] = res
        rmse = res["metrics"].get("rmse_arcsec") if res["status"] == "ok" else None
        log(
            f"[{sum(r is not None for r in results)}/{len(tasks)}] {res['mode']} "
            f"{res['trajectory']} noise {res['noise']:g} seed {res['seed']}: {res['status']}, "
            f"rmse {'-' if rmse is None else f'{rmse:.3g}'} arcsec ({res['wall_s']:.1f} s)"
            + (f": {'; '.join(res['problems'])[:200]}" if res["status"] != "ok" else "")
        )

    try:
        while pending or running:
            while pending and len(running) < max(1, jobs):
                i, task = pending.pop(0)
                receiver, sender = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_child, args=(task, sender, limit), daemon=True)
                proc.start()
                sender.close()  # the child holds its end: EOF here when it is gone
                running[receiver] = (i, proc, time.perf_counter())
            for receiver in mp_connection.wait(list(running), timeout=0.5):
                i, proc, t0 = running.pop(receiver)
                try:
                    res = receiver.recv()
                except EOFError:
                    res = _failed(
                        tasks[i],
                        f"the run's process died without a result (exit code {proc.exitcode}"
                        + (", killed: out of memory?" if proc.exitcode == -9 else "")
                        + ")",
                    )
                    res["wall_s"] = time.perf_counter() - t0
                receiver.close()
                proc.join()
                finish(i, res)
            now = time.perf_counter()
            for receiver, (i, proc, t0) in list(running.items()):
                if timeout_s is not None and now - t0 > timeout_s:
                    proc.kill()
                    proc.join()
                    receiver.close()
                    del running[receiver]
                    res = _failed(tasks[i], f"timed out: killed after {timeout_s:g} s")
                    res["wall_s"] = now - t0
                    finish(i, res)
    finally:
        for receiver, (_, proc, _) in running.items():  # on an interrupt: stop them all
            proc.kill()
            proc.join()
            receiver.close()
    return [r for r in results if r is not None]


def _failed(task: dict[str, Any], problem: str) -> dict[str, Any]:
    out = {k: task[k] for k in ("mode", "trajectory", "noise", "seed", "duration_s")}
    out.update(status="failed", problems=[problem], metrics={}, wall_s=0.0, trajectory_rows=None)
    return out


def _child(task: dict[str, Any], sender, memory_limit: int | None = None) -> None:
    if memory_limit:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
    sender.send(run_one(task))
    sender.close()


# ---- cells ----------------------------------------------------------------------------------
@dataclasses.dataclass
class Cell:
    """The runs of one (mode, trajectory, noise) over the seeds."""

    mode: str
    trajectory: str
    noise: float
    runs: int
    failed: int
    rmse: float | None  # mean over the runs that produced an RMSE
    rmse_ci: float | None  # half-width of the 95 % interval (None for one run)
    rmse_x: float | None
    rmse_y: float | None
    max_error: float | None
    tracked: float | None
    batches: float | None
    rmse_values: list[float]
    problems: list[str] = dataclasses.field(default_factory=list)  # of the failed runs

    @property
    def target(self) -> float | None:
        return TARGETS.get((self.mode, self.noise))

    @property
    def paper(self) -> tuple[str, float] | None:
        return paper_claim(self.mode, self.noise)


def _mean(values: list[float]) -> float | None:
    return statistics.fmean(values) if values else None


def aggregate(results: Iterable[dict[str, Any]]) -> list[Cell]:
    """Group run results (dicts with mode, trajectory, noise, status, metrics) into cells,
    ordered by mode, trajectory and noise."""
    groups: dict[tuple[str, str, float], list[dict[str, Any]]] = {}
    for r in results:
        groups.setdefault((r["mode"], r["trajectory"], float(r["noise"])), []).append(r)
    mode_order = {m: i for i, m in enumerate(MODES)}
    traj_order = {t: i for i, t in enumerate(TRAJECTORIES)}
    cells = []
    for (mode, trajectory, noise), runs in sorted(
        groups.items(),
        key=lambda kv: (mode_order.get(kv[0][0], 99), traj_order.get(kv[0][1], 99), kv[0]),
    ):
        ok = [r for r in runs if r.get("status") == "ok"]

        def col(name: str, ok=ok) -> list[float]:
            return [float(r["metrics"][name]) for r in ok if name in r["metrics"]]

        rmse_values = col("rmse_arcsec")
        mean, ci = mean_ci(rmse_values) if rmse_values else (None, None)
        cells.append(
            Cell(
                mode=mode,
                trajectory=trajectory,
                noise=noise,
                runs=len(runs),
                failed=len(runs) - len(ok),
                rmse=mean,
                rmse_ci=ci,
                rmse_x=_mean(col("rmse_x_arcsec")),
                rmse_y=_mean(col("rmse_y_arcsec")),
                max_error=_mean(col("max_error_arcsec")),
                tracked=_mean(col("tracked_fraction")),
                batches=_mean(col("batches")),
                rmse_values=rmse_values,
                problems=[
                    f"seed {r.get('seed', '?')}: {'; '.join(r.get('problems') or []) or 'failed'}"
                    for r in runs
                    if r.get("status") != "ok"
                ],
            )
        )
    return cells


def mark(value: float | None, bound: float | None, strict: bool = False) -> str:
    """'met', 'MISSED' (also for no estimate at all) or '' where there is no bound."""
    if bound is None:
        return ""
    if value is None:
        return "MISSED"
    good = value < bound if strict else value <= bound
    return "met" if good else "MISSED"


def target_mark(cell: Cell) -> str:
    return mark(cell.rmse, cell.target)


def paper_mark(cell: Cell) -> str:
    claim = cell.paper
    return mark(cell.rmse, claim[1] if claim else None, strict=True)


# ---- markdown ---------------------------------------------------------------------------------
def noise_label(noise: float) -> str:
    return "0 (none)" if noise == 0 else f"{noise:.0e}".replace("e-0", "e-")


def _num(v: float | None) -> str:
    """An arcsec value: 2 decimals below 10, 1 below 100, none above."""
    if v is None:
        return "-"
    if v != 0 and abs(v) < 0.01:
        return f"{v:.1e}"
    return f"{v:.2f}" if abs(v) < 10 else f"{v:.1f}" if abs(v) < 100 else f"{v:.0f}"


def _frac(v: float | None) -> str:
    return "-" if v is None else f"{v:.3f}"


def _bold_missed(text: str) -> str:
    return f"**{text}**" if text == "MISSED" else text


def _table(header: list[str], rows: list[list[str]], align: str | None = None) -> list[str]:
    align = align or "l" + "r" * (len(header) - 1)
    sep = ["---:" if a == "r" else "---" for a in align]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(sep) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def _rmse_text(cell: Cell) -> str:
    if cell.rmse is None:
        return "failed" if cell.failed == cell.runs else "no estimate"
    text = _num(cell.rmse)
    if cell.rmse_ci is not None:
        text += f" ± {_num(cell.rmse_ci)}"
    if cell.failed:
        text += f" ({cell.failed} of {cell.runs} runs failed)"
    return text


def render_markdown(cells: list[Cell], meta: dict[str, Any]) -> str:
    """The report: header from ``meta``, summary, per-mode matrix and detail tables.

    ``meta`` keys (all optional): command, date, commit, cpu, cpus, python, seeds, jobs,
    wall_s, durations ({mode: s}), graphs ({mode: (path, sha)}), plot, example_plot,
    failures (list of str).
    """
    seeds = int(meta.get("seeds", max((c.runs for c in cells), default=1)))
    lines = [
        "# Open-loop tracking results",
        "",
        "<!-- generated by tools/open_loop_results.py; do not edit by hand, rerun it -->",
        "",
        "Generated, not written by hand: every number below comes from running the graphs.",
        f"Regenerate with `{meta.get('command', 'python -m ultrafine.tools.open_loop_results')}`.",
        "",
        f"- date: {meta.get('date', '?')}",
        f"- commit: {meta.get('commit', '?')}",
        f"- machine: {meta.get('cpu', '?')}, {meta.get('cpus', '?')} cores"
        + (f", Python {meta['python']}" if meta.get("python") else ""),
    ]
    wall = meta.get("wall_s")
    lines.append(
        f"- seeds per cell: {seeds} "
        + (f"(seeds {SEED0}..{SEED0 + seeds - 1})" if seeds > 1 else f"(seed {SEED0})")
        + (f"; --jobs {meta['jobs']}" if "jobs" in meta else "")
        + (f"; total wall time {wall / 60:.1f} min" if wall is not None else "")
        + (f"; limits {meta['limits']}" if meta.get("limits") else "")
    )
    durations = meta.get("durations", {})
    graphs = meta.get("graphs", {})
    for key, m in MODES.items():
        if not any(c.mode == key for c in cells):
            continue
        path, sha = graphs.get(key, (f"graphs/{m.graph}", None))
        dur = durations.get(key, m.default_duration_s)
        lines.append(
            f"- {m.label}: `{path}`"
            + (f" (sha256 {sha})" if sha else "")
            + f", {dur:g} s of graph time per run, scored {m.scored}"
        )
    lines += [
        "",
        "RMSE is the radial RMS error of the translation estimate in arcsec (first 0.5 s "
        "skipped); tracked is the fraction of batches with a valid estimate. "
        + (
            f"With several seeds a cell shows the mean ± the half-width of the "
            f"{CONFIDENCE:.0%} confidence interval (Student's t); "
            if seeds > 1
            else ""
        )
        + ("marks" if seeds > 1 else "Marks")
        + " compare the mean with the bound.",
        f"Noise level L is the paper's; our reading (NOTES.md) is a per-axis jitter of "
        f"{JITTER_ARCSEC_PER_LEVEL * 1e-6:g} arcsec × L / 1e-6, redrawn every 10 ms.",
        "",
    ]
    # summary
    tgt = [c for c in cells if c.target is not None]
    pap = [c for c in cells if c.paper is not None]
    lines += ["## Summary", ""]
    lines.append(
        f"- our targets: {sum(target_mark(c) == 'met' for c in tgt)} of {len(tgt)} cells met "
        "(10 Hz: <= 1 arcsec at 1e-9 and 1e-8, <= 3 at 1e-7; high-frequency: <= 5 at 1e-6)"
    )
    lines.append(
        f"- paper's claims: {sum(paper_mark(c) == 'met' for c in pap)} of {len(pap)} cells "
        f"met (10 Hz with KF below {PAPER_10HZ_ARCSEC:g} arcsec up to 1e-7; "
        "high-frequency tracks the 1e-6 jitter)"
    )
    missed = [c for c in tgt if target_mark(c) != "met"] + [
        c for c in pap if paper_mark(c) != "met"
    ]
    if missed:
        seen: list[str] = []
        for c in missed:
            s = f"{MODES[c.mode].label} {c.trajectory} {noise_label(c.noise)}"
            if s not in seen:
                seen.append(s)
        lines.append("- missed: " + "; ".join(seen))
    failures = meta.get("failures") or []
    if failures:
        lines.append(f"- failed runs: {len(failures)} (listed at the end)")
    lines.append("")
    if meta.get("plot"):
        lines += [f"![RMSE vs noise level]({meta['plot']})", ""]

    for key, m in MODES.items():
        mc = [c for c in cells if c.mode == key]
        if not mc:
            continue
        noises = sorted({c.noise for c in mc})
        trajs = [t for t in TRAJECTORIES if any(c.trajectory == t for c in mc)]
        trajs += sorted({c.trajectory for c in mc} - set(trajs))
        by = {(c.trajectory, c.noise): c for c in mc}
        lines += [f"## {m.label}", "", f"RMSE (arcsec) vs noise level, `graphs/{m.graph}`:", ""]
        rows = []
        for t in trajs:
            row = [t]
            for n in noises:
                c = by.get((t, n))
                if c is None:
                    row.append("")
                    continue
                text, tm = _rmse_text(c), target_mark(c)
                row.append(f"{text} {_bold_missed(tm)}".strip())
            rows.append(row)
        rows.append(
            ["*target*"]
            + [f"<= {TARGETS[(key, n)]:g}" if (key, n) in TARGETS else "-" for n in noises]
        )
        rows.append(["*paper*"] + [(paper_claim(key, n) or ("-",))[0] for n in noises])
        header = ["trajectory"] + [noise_label(n) for n in noises]
        lines += _table(header, rows)
        lines += ["", "Tracked fraction (batches with a valid estimate):", ""]
        lines += _table(
            header,
            [
                [t] + [_frac(by[(t, n)].tracked) if (t, n) in by else "" for n in noises]
                for t in trajs
            ],
        )
        lines += ["", "Per cell:", ""]
        detail = []
        for t in trajs:
            for n in noises:
                c = by.get((t, n))
                if c is None:
                    continue
                claim = c.paper
                detail.append(
                    [
                        t,
                        noise_label(n),
                        _num(JITTER_ARCSEC_PER_LEVEL * n) if n else "0",
                        _rmse_text(c),
                        _num(c.rmse_x),
                        _num(c.rmse_y),
                        _num(c.max_error),
                        _frac(c.tracked),
                        f"{c.runs - c.failed}/{c.runs}",
                        f"<= {c.target:g}" if c.target is not None else "-",
                        _bold_missed(target_mark(c)) or "-",
                        claim[0] if claim else "-",
                        _bold_missed(paper_mark(c)) or "-",
                    ]
                )
        lines += _table(
            [
                "trajectory",
                "noise",
                "jitter σ/axis",
                "RMSE",
                "RMSE x",
                "RMSE y",
                "max error",
                "tracked",
                "runs ok",
                "target",
                "vs target",
                "paper",
                "vs paper",
            ],
            detail,
            align="llrrrrrrrllll",
        )
        lines.append("")
    if meta.get("example_plot"):
        mode, traj, noise = EXAMPLE
        lines += [
            "## Tracking example",
            "",
            f"{MODES[mode].label}, {traj} at noise {noise_label(noise)}, seed {SEED0}: "
            "estimate and truth (as scored) over time, from the run's trajectory.csv.",
            "",
            f"![tracking example]({meta['example_plot']})",
            "",
        ]
    if failures:
        lines += ["## Failed runs", ""] + [f"- {f}" for f in failures] + [""]
    return "\n".join(lines).rstrip("\n") + "\n"


# ---- plots ------------------------------------------------------------------------------------
def _noise_x(noise: float, noises: Sequence[float]) -> float:
    """Position on the log x axis: 0 (no noise) sits one decade below the smallest level."""
    positive = [n for n in noises if n > 0] or [1e-9]
    return noise if noise > 0 else min(positive) / 10.0


def rmse_plot_svg(cells: list[Cell]) -> str:
    """RMSE vs noise level: one line per trajectory and mode, the paper line, our targets."""
    noises = sorted({c.noise for c in cells})
    series: list[Series] = []
    colors = {t: PALETTE[i % len(PALETTE)] for i, t in enumerate(TRAJECTORIES)}
    extra = sorted({c.trajectory for c in cells} - set(colors))
    colors.update({t: PALETTE[(len(TRAJECTORIES) + i) % len(PALETTE)] for i, t in enumerate(extra)})
    styles = {"10hz": ("solid", "circle"), "hf": ("dashed", "square")}
    for key, m in MODES.items():
        for t in colors:
            mc = sorted(
                (c for c in cells if c.mode == key and c.trajectory == t), key=lambda c: c.noise
            )
            if not mc:
                continue
            dash, marker = styles[key]
            series.append(
                Series(
                    f"{t}, {m.label}",
                    [_noise_x(c.noise, noises) for c in mc],
                    [c.rmse for c in mc],
                    color=colors[t],
                    dash=dash,
                    marker=marker,
                )
            )
    up_to = [n for n in noises if n <= 1e-7]
    if up_to and any(c.mode == "10hz" for c in cells):
        xs = [_noise_x(min(up_to), noises), _noise_x(max(up_to), noises)]
        series.append(
            Series(
                f"paper, 10 Hz: < {PAPER_10HZ_ARCSEC:g} up to 1e-7",
                xs,
                [PAPER_10HZ_ARCSEC] * 2,
                color="#555",
                dash="dotted",
                marker=None,
                width=2.0,
            )
        )
    for key, m in MODES.items():
        pts = sorted(n for (k, n) in TARGETS if k == key and n in noises)
        if not pts or not any(c.mode == key for c in cells):
            continue
        series.append(
            Series(
                f"target, {m.label}",
                [_noise_x(n, noises) for n in pts],
                [TARGETS[(key, n)] for n in pts],
                color="#000",
                dash="dashdot" if key == "10hz" else "dotted",
                line=len(pts) > 1,
                marker="triangle" if key == "10hz" else "diamond",
                width=1.2,
            )
        )
    hf_claims = [n for n in noises if paper_claim("hf", n) and any(c.mode == "hf" for c in cells)]
    for n in hf_claims:
        series.append(
            Series(
                f"paper, high-frequency: < jitter RMS at {noise_label(n)}",
                [_noise_x(n, noises)],
                [paper_claim("hf", n)[1]],
                color="#555",
                line=False,
                marker="diamond",
            )
        )
    ticks = [(_noise_x(n, noises), noise_label(n).split(" ")[0]) for n in noises]
    panel = Panel(
        series,
        title="Open-loop tracking RMSE vs noise level",
        xlabel="paper noise level (0: none, placed one decade below)",
        ylabel="RMSE (arcsec)",
        xlog=True,
        ylog=True,
        xticks=ticks,
    )
    return plot_svg([panel], width=1000, panel_height=420, legend_width=330)


def tracking_plot_svg(rows: list[dict[str, float]], title: str) -> str:
    """Estimate vs truth over time, x and y panels, from trajectory.csv rows (px)."""
    t = [r["t_us"] / 1e6 for r in rows]
    panels = []
    for axis in ("x", "y"):
        panels.append(
            Panel(
                [
                    Series(
                        "truth",
                        t,
                        [r[f"true_{axis}_px"] for r in rows],
                        color="#000",
                        marker=None,
                        width=2.4,
                    ),
                    Series(
                        "estimate",
                        t,
                        [r[f"est_{axis}_px"] for r in rows],
                        color=PALETTE[1],
                        dash="dashed",
                        marker=None,
                        width=1.6,
                    ),
                ],
                title=f"{axis} translation",
                xlabel="graph time (s)",
                ylabel=f"{axis} (px)",
            )
        )
    return plot_svg(panels, width=900, panel_height=260, legend_width=140, title=title)


# ---- the command ------------------------------------------------------------------------------
def _git_commit() -> str:
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain"], cwd=REPO, capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    if dirty:
        return f"{sha} with uncommitted changes"
    return sha


def _sha(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()[:12]
    except OSError:
        return "missing"


def generate(
    out: Path,
    *,
    duration_s: float | None = None,
    seeds: int = 1,
    jobs: int = 1,
    trajectories: Sequence[str] = TRAJECTORIES,
    noises: Sequence[float] = NOISES,
    modes: Sequence[str] = tuple(MODES),
    command: str | None = None,
    timeout_s: float | None = DEFAULT_TIMEOUT_S,
    memory_gb: float | None = None,
    log=None,
) -> tuple[list[Cell], dict[str, Any]]:
    """Run the cells, write ``out`` (markdown) and its SVGs beside it; return (cells, meta)."""
    from ultrafine.runtime.results import host_info

    out = Path(out)
    wall0 = time.perf_counter()
    tasks = make_tasks(modes, trajectories, noises, seeds, duration_s)
    memory_gb = memory_gb or default_memory_limit_gb(jobs)
    results = run_tasks(tasks, jobs, log=log, timeout_s=timeout_s, memory_gb=memory_gb)
    cells = aggregate(results)
    host = host_info()
    meta: dict[str, Any] = {
        "command": command or "python -m ultrafine.tools.open_loop_results --out " + str(out),
        "date": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": _git_commit(),
        "cpu": host["cpu"],
        "cpus": host["cpus"],
        "python": host["python"],
        "seeds": seeds,
        "jobs": jobs,
        "limits": f"{timeout_s:g} s and {memory_gb:.1f} GB per run" if timeout_s else None,
        "wall_s": time.perf_counter() - wall0,
        "durations": {m: duration_s or MODES[m].default_duration_s for m in modes},
        "graphs": {m: (f"graphs/{MODES[m].graph}", _sha(GRAPHS / MODES[m].graph)) for m in modes},
        "failures": [
            f"{r['mode']} {r['trajectory']} noise {r['noise']:g} seed {r['seed']}: "
            f"{r['status']}: {'; '.join(r['problems']) or 'no metrics'}"
            for r in results
            if r["status"] != "ok"
        ],
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    plot = out.with_name(f"{out.stem}-open-loop.svg")
    plot.write_text(rmse_plot_svg(cells), encoding="utf-8")
    meta["plot"] = plot.name
    example = next((r for r in results if r.get("trajectory_rows")), None)
    if example is not None:
        mode, traj, noise = EXAMPLE
        ex_path = out.with_name(f"{out.stem}-tracking-example.svg")
        title = f"{MODES[mode].label}: {traj}, noise {noise_label(noise)}, seed {SEED0}"
        ex_path.write_text(tracking_plot_svg(example["trajectory_rows"], title), encoding="utf-8")
        meta["example_plot"] = ex_path.name
    out.write_text(render_markdown(cells, meta), encoding="utf-8")
    return cells, meta


def main(argv: list[str] | None = None) -> int:
    """Entry point; 0 when every run finished, 1 when some run failed (report still written)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="python -m ultrafine.tools.open_loop_results",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument("--out", default="docs/results.md", help="markdown file to write")
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="graph time per run, both modes (default: 20 s at 10 Hz, 10 s high-frequency)",
    )
    parser.add_argument("--seeds", type=int, default=1, metavar="N", help="seeds per cell")
    parser.add_argument("--jobs", type=int, default=1, metavar="N", help="runs in parallel")
    parser.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"kill a run after S s of wall time (default {DEFAULT_TIMEOUT_S:g})",
    )
    parser.add_argument(
        "--max-memory-gb",
        type=float,
        metavar="GB",
        help="address space per run (default: 70%% of the memory over --jobs, at most 8)",
    )
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.jobs < 1 or (args.duration is not None and args.duration <= 0):
        parser.error("--seeds and --jobs must be >= 1 and --duration > 0")
    command = shlex.join(["python", "-m", "ultrafine.tools.open_loop_results", *argv])
    cells, meta = generate(
        Path(args.out),
        duration_s=args.duration,
        seeds=args.seeds,
        jobs=args.jobs,
        command=command,
        timeout_s=args.timeout,
        memory_gb=args.max_memory_gb,
    )
    print(f"wrote {args.out} ({len(cells)} cells, {meta['wall_s']:.0f} s)", file=sys.stderr)
    return 1 if meta["failures"] else 0


if __name__ == "__main__":
    sys.exit(main())
