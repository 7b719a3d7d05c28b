"""The summary at the top of the reproduce report: each claim of the paper, met or not.

Counted over the cells the run has (a ``--quick`` run has fewer): the open-loop claims,
the Table 4 cells beaten, the Table 5 rate and the realistic exposure against ASTERIA.
"""

from __future__ import annotations

from ultrafine.tools.reproduce_cells import (
    ASTERIA_RMS_ARCSEC,
    PAPER_TABLE4,
    PAPER_TABLE5,
    SELF_TOLERANCE,
    Cells,
    farthest_from_one,
    jitter_rms_arcsec,
    open_loop_bound,
    self_ratio,
)


def _count(pairs: list[tuple[float | None, float]]) -> tuple[int, int]:
    """(cells below their bound, cells with a value)."""
    valued = [(v, b) for v, b in pairs if v is not None]
    return sum(v < b for v, b in valued), len(valued)


def summary(cells: Cells) -> list[str]:
    """Markdown bullets, one per claim the run has cells for."""
    lines = []
    ol = [
        (c.mean("rmse_arcsec"), open_loop_bound("open_10hz", c.point["noise"]))
        for c in cells.of("open_10hz")
        if c.point["noise"] > 0 and open_loop_bound("open_10hz", c.point["noise"]) is not None
    ]
    if ol:
        met, n = _count(ol)
        lines.append(f"- open loop, 10 Hz + KF, below 10 arcsec up to 1e-7: {met} of {n} cells")
    hf = [
        (c.mean("rmse_arcsec"), open_loop_bound("open_hf", c.point["noise"]))
        for c in cells.of("open_hf")
        if open_loop_bound("open_hf", c.point["noise"]) is not None
    ]
    if hf:
        met, n = _count(hf)
        worst = max(v for v, _ in hf if v is not None) if any(v for v, _ in hf) else None
        lines.append(
            f"- high-frequency mode tracks the 1e-6 jitter ({jitter_rms_arcsec(1e-6):.0f} arcsec "
            f"RMS): {met} of {n} cells"
            + (f", worst RMSE {worst:.2f} arcsec" if worst is not None else "")
        )
    for exp, what in (
        ("closed_stepper10", "closed loop, stepper 10 Hz (the paper's setup)"),
        ("closed_stepper10_v2", "closed loop, stepper 10 Hz on perception v2"),
        ("closed_flexure500", "closed loop, flexure 500 Hz"),
    ):
        pairs = [
            (
                c.mean(f"sigma_{axis}_arcsec"),
                PAPER_TABLE4[(c.point["trajectory"], axis, c.point["noise"])],
            )
            for c in cells.of(exp)
            for axis in ("x", "y")
        ]
        worst = [
            (
                c.worst(f"sigma_{axis}_arcsec"),
                PAPER_TABLE4[(c.point["trajectory"], axis, c.point["noise"])],
            )
            for c in cells.of(exp)
            for axis in ("x", "y")
        ]
        if pairs:
            met, n = _count(pairs)
            met_worst, _ = _count(worst)
            lines.append(f"- {what}: true σ below the paper's Table 4 in {met} of {n} axis-cells "
                         f"({met_worst} at the worst seed)")  # fmt: skip
    own = [
        self_ratio(c, axis)
        for exp in ("closed_stepper10", "closed_flexure500", "realistic", "realistic_seeds")
        for c in cells.of(exp)
        if not exp.startswith("realistic") or c.point.get("feedforward_gain")
        for axis in ("x", "y")
    ]
    own = [r for r in own if r is not None]
    if own:
        held = sum(1 / SELF_TOLERANCE <= r <= SELF_TOLERANCE for r in own)
        far = farthest_from_one(own)
        lines.append(
            f"- self-assessment (no ground truth) within {SELF_TOLERANCE}x of the true σ at "
            f"the worst seed: {held} of {len(own)} axis-cells (farthest: true / self {far:.2f})"
        )
    comp = cells.find("compute")
    if comp is not None and comp.mean("system_median_ms") is not None:
        desk = next(iter(PAPER_TABLE5.values()))[0]
        ours = comp.mean("system_median_ms")
        lines.append(
            f"- compute per batch (Table 5): {ours:.2f} ms median on one CPU core against the "
            f"paper's {desk:.2f} ms with a GPU ({ours / desk:.2f}x)"
        )
    real = [c for c in cells.of("realistic") if c.point.get("feedforward_gain")]
    for c in real + cells.of("realistic_seeds"):
        sx, sy = c.mean("sigma_x_arcsec"), c.mean("sigma_y_arcsec")
        if sx is not None and sy is not None:
            # judged at the worst seed (one seed: its own figure)
            wx, wy = c.worst("sigma_x_arcsec"), c.worst("sigma_y_arcsec")
            verdict = "met" if max(wx, wy) <= ASTERIA_RMS_ARCSEC else "**missed**"
            seeds = f", mean of {c.runs} seeds, worst {wx:.2f} / {wy:.2f}" if c.runs > 1 else ""
            lines.append(
                f"- realistic exposure ({c.point.get('duration_s', 0):g} s): σ {sx:.2f} / {sy:.2f} "
                f"arcsec per axis{seeds} against ASTERIA's {ASTERIA_RMS_ARCSEC} RMS: {verdict} "
                f"({max(wx, wy) / ASTERIA_RMS_ARCSEC:.2f}x)"
            )
    return ["## Summary", "", *lines, ""] if lines else []
