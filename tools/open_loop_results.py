"""``ultrafine bench open-loop``: regenerate docs/results-open-loop.md (open-loop tracking).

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

    python -m ultrafine.tools.open_loop_results --out docs/results-open-loop.md [--duration S]
        [--seeds N] [--jobs N]
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ultrafine.tools import result_meta
from ultrafine.tools.result_cells import (
    EXAMPLE,
    GRAPHS,
    MODES,
    NOISES,
    SEED0,
    TRAJECTORIES,
    Cell,
    aggregate,
    mark,
    noise_label,
    paper_mark,
    target_mark,
)
from ultrafine.tools.result_meta import file_sha, run_meta
from ultrafine.tools.result_plots import rmse_plot_svg, tracking_plot_svg
from ultrafine.tools.result_report import _frac, _num, render_markdown
from ultrafine.tools.result_runs import (
    DEFAULT_TIMEOUT_S,
    default_memory_limit_gb,
    make_tasks,
    run_tasks,
)
from ultrafine.tools.result_stats import mean_ci, t_cdf, t_quantile

# the pieces live in result_*.py; these names stay importable from here (the tests use them)
__all__ = [
    "Cell",
    "aggregate",
    "generate",
    "main",
    "mark",
    "mean_ci",
    "paper_mark",
    "render_markdown",
    "rmse_plot_svg",
    "t_cdf",
    "t_quantile",
    "target_mark",
    "tracking_plot_svg",
    "_frac",
    "_num",
]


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
    out = Path(out)
    wall0 = time.perf_counter()
    tasks = make_tasks(modes, trajectories, noises, seeds, duration_s)
    memory_gb = memory_gb or default_memory_limit_gb(jobs)
    results = run_tasks(tasks, jobs, log=log, timeout_s=timeout_s, memory_gb=memory_gb)
    cells = aggregate(results)
    meta = run_meta(
        results,
        command=command or "python -m ultrafine.tools.open_loop_results --out " + str(out),
        seeds=seeds,
        jobs=jobs,
        timeout_s=timeout_s,
        memory_gb=memory_gb,
        wall0=wall0,
        durations={m: duration_s or MODES[m].default_duration_s for m in modes},
        graphs={m: (f"graphs/{MODES[m].graph}", file_sha(GRAPHS / MODES[m].graph)) for m in modes},
    )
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
    return result_meta.main(
        argv,
        module="ultrafine.tools.open_loop_results",
        description=__doc__.splitlines()[0],
        out_default="docs/results-open-loop.md",
        duration_help=(
            "graph time per run, both modes (default: 20 s at 10 Hz, 10 s high-frequency)"
        ),
        generate=generate,
    )


if __name__ == "__main__":
    sys.exit(main())
