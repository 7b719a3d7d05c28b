"""One progress bar over all the runs of ``ultrafine reproduce``, with the time left.

The time left is the expected wall time of the runs not yet finished, shared by the jobs.
A run's expected wall time is its graph time times its experiment's wall seconds per graph
second, learnt from the experiment's finished runs (a prior per experiment before that).
On a terminal the bar redraws itself on one line; elsewhere (a CI log) each finished run
prints one line.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, TextIO

# wall seconds per graph second on a 2-core machine, before any run has been measured
PRIOR_WALL_PER_GRAPH_S = {
    "open_10hz": 0.35,
    "open_hf": 0.5,
    "closed_stepper10": 0.6,
    "closed_stepper10_v2": 0.3,
    "closed_flexure500": 4.0,
    "realistic": 2.8,
    "realistic_seeds": 2.8,
    "compute": 4.0,
    "sweep_rate_flexure": 3.0,
    "sweep_defaults": 2.5,
    "sweep_window_kf": 1.0,
    "sweep_window_hf": 1.0,
}
DEFAULT_PRIOR = 0.5
STARTUP_S = 3.0  # a spawned process imports numpy, opencv and the blocks
BAR_WIDTH = 24


def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class Progress:
    """Counts finished runs of ``tasks`` and estimates the time left with ``jobs`` workers."""

    def __init__(self, tasks: Sequence[dict[str, Any]], jobs: int, stream: TextIO) -> None:
        self.tasks, self.jobs, self.stream = list(tasks), max(1, jobs), stream
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.done: set[int] = set()
        self.cached = 0
        self.failed = 0
        self.learnt: dict[str, list[float]] = {}  # experiment -> wall per graph second
        self.t0 = time.perf_counter()

    def set_jobs(self, jobs: int) -> None:
        """How many runs go at a time (a cluster's worker threads, once it is reached)."""
        self.jobs = max(1, jobs)

    def expected_s(self, task: dict[str, Any]) -> float:
        """The task's expected wall time in seconds."""
        seen = self.learnt.get(task["experiment"])
        rate = (
            sorted(seen)[len(seen) // 2]
            if seen
            else PRIOR_WALL_PER_GRAPH_S.get(task["experiment"], DEFAULT_PRIOR)
        )
        return STARTUP_S + rate * float(task["duration_s"])

    def left_s(self) -> float:
        return sum(self.expected_s(t) for i, t in enumerate(self.tasks) if i not in self.done) / (
            self.jobs
        )

    def finished(self, index: int, result: dict[str, Any], cached: bool = False) -> None:
        """Note run ``index`` as finished and redraw."""
        self.done.add(index)
        task = self.tasks[index]
        if cached:
            self.cached += 1
        else:
            wall = float(result.get("wall_s") or 0.0)
            if result.get("status") == "ok" and task["duration_s"] > 0 and wall > 0:
                rate = max(0.0, wall - STARTUP_S) / float(task["duration_s"])
                self.learnt.setdefault(task["experiment"], []).append(rate)
        if result.get("status") != "ok":
            self.failed += 1
        self._draw(task, result, cached)

    def _draw(self, task: dict[str, Any], result: dict[str, Any], cached: bool) -> None:
        n, total = len(self.done), len(self.tasks)
        filled = int(BAR_WIDTH * n / max(1, total))
        how = "cached" if cached else f"{float(result.get('wall_s') or 0):.1f} s"
        line = (
            f"[{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {n}/{total} runs"
            f" ({self.cached} cached, {self.failed} failed)"
            f"  elapsed {_clock(time.perf_counter() - self.t0)}  left ~{_clock(self.left_s())}"
        )
        last = f"{task['experiment']} seed {task['seed']}: {result.get('status')} ({how})"
        if self.tty:
            self.stream.write(f"\r\033[K{line}  {last}"[:200])
            if n == total:
                self.stream.write("\n")
        else:
            self.stream.write(f"{line}  {last}\n")
        self.stream.flush()
