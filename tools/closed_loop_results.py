"""``ultrafine bench closed-loop``: regenerate docs/results-closed-loop.md, the closed loop.

For every trajectory (linear, square, circle) and the paper's Table 4 noise levels (1e-9,
1e-8, 1e-7) it runs graphs/sim-closed-loop.yaml in two configurations, each run in a
fresh process and a temporary run folder:

- ``stepper10``: the paper's Table 4 configuration, stepper stage, 10 Hz loop (20 s);
- ``flexure500``: the flexure stage, 500 Hz loop, 200 ms sliding event window and a 0.7 um
  stage dither at 5 Hz that keeps the stabilised star field visible (8 s).

With ``--seeds N`` each cell is run with seeds 1..N and reported as the mean, with a 95 %
confidence interval (Student's t) when N > 1. The report (markdown) gives per cell the
true and measured σ per axis, RMS radial, settle time and saturated fraction beside the
paper's Table 4 and the ratio ours/paper, marked met or missed against our targets
(stepper 10 Hz: every Table 4 cell beaten by the true residual; flexure 500 Hz: true σ
<= 1 arcsec per axis at 1e-9 and 1e-8, <= 4 at 1e-7). Two hand-written SVG figures go
beside it, after the paper's Fig. 12 (circle at 1e-8, stepper): the 3-sigma ellipse of
the true residual against the 10 arcsec circle, and the error against time. No number
in the report is written here: all come from the runs.

    python -m ultrafine.tools.closed_loop_results --out docs/results-closed-loop.md
        [--duration S] [--seeds N] [--jobs N]
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ultrafine.tools import result_meta
from ultrafine.tools.closed_loop_cells import (
    EXAMPLE,
    GRAPH,
    GRAPHS,
    MODES,
    NOISES,
    SEED0,
    TRAJECTORIES,
    ClCell,
    aggregate,
    noise_label,
)
from ultrafine.tools.closed_loop_plots import (
    CIRCLE_ARCSEC,
    after_settle,
    ellipse_plot_svg,
    error_ellipse,
    error_time_svg,
)
from ultrafine.tools.closed_loop_report import render_markdown
from ultrafine.tools.closed_loop_runs import (
    DEFAULT_TIMEOUT_S,
    default_memory_limit_gb,
    make_tasks,
    run_tasks,
)
from ultrafine.tools.result_meta import file_sha, run_meta

PROG = "python -m ultrafine.tools.closed_loop_results"


def example_summary(rows: list[dict[str, float]], settle_s: float) -> dict[str, Any] | None:
    """The plotted run's ellipse in numbers, for the report (None: nothing after settle)."""
    kept = after_settle(rows, settle_s)
    if not kept:
        return None
    xs, ys = [r["err_x_arcsec"] for r in kept], [r["err_y_arcsec"] for r in kept]
    ell = error_ellipse(xs, ys)
    return {
        "settle_s": settle_s,
        "n": ell.n,
        "cx": ell.cx,
        "cy": ell.cy,
        "major": ell.major,
        "minor": ell.minor,
        "inside": sum(ell.contains(x, y) for x, y in zip(xs, ys, strict=True)) / ell.n,
        "in_circle": sum(math.hypot(x, y) <= CIRCLE_ARCSEC for x, y in zip(xs, ys, strict=True))
        / ell.n,
    }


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
) -> tuple[list[ClCell], dict[str, Any]]:
    """Run the cells, write ``out`` (markdown) and its SVGs beside it; return (cells, meta)."""
    out = Path(out)
    wall0 = time.perf_counter()
    tasks = make_tasks(modes, trajectories, noises, seeds, duration_s)
    memory_gb = memory_gb or default_memory_limit_gb(jobs)
    results = run_tasks(tasks, jobs, log=log, timeout_s=timeout_s, memory_gb=memory_gb)
    cells = aggregate(results)
    settles = sorted({r["settle_s"] for r in results if r.get("settle_s") is not None})
    meta = run_meta(
        results,
        command=command or f"{PROG} --out {out}",
        seeds=seeds,
        jobs=jobs,
        timeout_s=timeout_s,
        memory_gb=memory_gb,
        wall0=wall0,
        durations={m: duration_s or MODES[m].default_duration_s for m in modes},
        graph=(f"graphs/{GRAPH}", file_sha(GRAPHS / GRAPH)),
        settle_s=settles[0] if len(settles) == 1 else None,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    example = next((r for r in results if r.get("residual_rows")), None)
    if example is not None:
        rows, settle_s = example["residual_rows"], float(example.get("settle_s") or 0.0)
        mode, traj, noise = EXAMPLE
        title = f"{MODES[mode].label}: {traj}, noise {noise_label(noise)}, seed {SEED0}"
        meta["example"] = example_summary(rows, settle_s)
        if meta["example"] is not None:
            ell_path = out.with_name(f"{out.stem}-ellipse.svg")
            ell_path.write_text(ellipse_plot_svg(rows, settle_s, title), encoding="utf-8")
            meta["ellipse_plot"] = ell_path.name
        time_path = out.with_name(f"{out.stem}-error-time.svg")
        time_path.write_text(error_time_svg(rows, settle_s, title), encoding="utf-8")
        meta["time_plot"] = time_path.name
    out.write_text(render_markdown(cells, meta), encoding="utf-8")
    return cells, meta


def main(argv: list[str] | None = None) -> int:
    """Entry point; 0 when every run finished, 1 when some run failed (report still written)."""
    return result_meta.main(
        argv,
        module="ultrafine.tools.closed_loop_results",
        description=__doc__.splitlines()[0],
        out_default="docs/results-closed-loop.md",
        duration_help="graph time per run, both modes (default: 20 s at 10 Hz, 8 s at 500 Hz)",
        generate=generate,
    )


if __name__ == "__main__":
    sys.exit(main())
