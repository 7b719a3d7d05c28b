"""The paper's figures, redrawn from a reproduce run as PNGs (matplotlib, no display).

Each function takes the run's :class:`~ultrafine.tools.reproduce_cells.Cells`, writes one
PNG into ``out_dir`` and returns its file name, or None when the run has no data for it
(an experiment left out, or every run of it failed). The paper's numbers are drawn beside
ours where the paper gives them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ultrafine.tools.error_ellipse import error_ellipse
from ultrafine.tools.paper_numbers import CIRCLE_ARCSEC, IFOV_ARCSEC
from ultrafine.tools.reproduce_cells import (
    PAPER_10HZ_ARCSEC,
    PAPER_TABLE4,
    Cells,
    jitter_rms_arcsec,
)
from ultrafine.tools.reproduce_matrix import TRAJECTORIES

DPI = 110


def pyplot():
    """matplotlib's pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, out_dir: Path, name: str) -> str:
    fig.tight_layout()
    fig.savefig(out_dir / name, dpi=DPI)
    pyplot().close(fig)
    return name


def rmse_vs_noise(cells: Cells, out_dir: Path) -> str | None:
    """Fig. 11: RMSE against noise level, 10 Hz + KF and high-frequency, per trajectory."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    drawn = False
    for ax, exp, title in zip(
        axes, ("open_10hz", "open_hf"), ("10 Hz + KF", "100 Hz, no filter"), strict=True
    ):
        for traj in TRAJECTORIES:
            cs = sorted(
                (c for c in cells.of(exp) if c.point["trajectory"] == traj and c.point["noise"]),
                key=lambda c: c.point["noise"],
            )
            cs = [c for c in cs if c.mean("rmse_arcsec") is not None]
            if not cs:
                continue
            drawn = True
            ax.errorbar(
                [c.point["noise"] for c in cs],
                [c.mean("rmse_arcsec") for c in cs],
                yerr=[c.ci("rmse_arcsec") or 0.0 for c in cs],
                marker="o",
                capsize=3,
                label=f"ours: {traj}",
            )
        levels = np.array([1e-9, 1e-8, 1e-7, 1e-6])
        jitter = [jitter_rms_arcsec(level) for level in levels]
        ax.plot(levels, jitter, "k:", label="jitter RMS (not tracking it)")
        if exp == "open_10hz":
            ax.plot([1e-9, 1e-7], [PAPER_10HZ_ARCSEC] * 2, "r--", lw=2, label="paper: < 10 arcsec")
        ax.set(
            xscale="log",
            yscale="log",
            xlabel="paper noise level",
            title=title,
            ylabel="RMSE (arcsec, radial)",
        )
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    if not drawn:
        plt.close(fig)
        return None
    return save(fig, out_dir, "fig11-rmse-vs-noise.png")


def tracking_insets(cells: Cells, out_dir: Path) -> str | None:
    """Fig. 10: estimated against true track per trajectory (10 Hz + KF, 1e-8), with a zoom."""
    plt = pyplot()
    found = [(t, cells.find("open_10hz", trajectory=t, noise=1e-8)) for t in TRAJECTORIES]
    found = [(t, c) for t, c in found if c is not None and c.rows]
    if not found:
        return None
    fig, axes = plt.subplots(1, len(found), figsize=(4.2 * len(found), 4.2), squeeze=False)
    for ax, (traj, cell) in zip(axes[0], found, strict=True):
        rows = cell.rows
        tx = np.array([r["true_x_px"] for r in rows]) * IFOV_ARCSEC
        ty = np.array([r["true_y_px"] for r in rows]) * IFOV_ARCSEC
        ex = np.array([r["est_x_px"] for r in rows]) * IFOV_ARCSEC
        ey = np.array([r["est_y_px"] for r in rows]) * IFOV_ARCSEC
        ax.plot(tx, ty, "k-", lw=1, label="truth")
        ax.plot(ex, ey, ".", ms=3, color="tab:blue", label="estimate")
        ax.set(title=f"{traj}, 1e-8", xlabel="x (arcsec)", ylabel="y (arcsec)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=8, loc="best")
        mid = len(rows) // 2
        sl = slice(max(0, mid - 10), mid + 10)
        inset = ax.inset_axes([0.6, 0.05, 0.37, 0.37])
        inset.plot(tx[sl], ty[sl], "k-", lw=1)
        inset.plot(ex[sl], ey[sl], ".", ms=4, color="tab:blue")
        inset.set_xticks([])
        inset.set_yticks([])
        inset.set_title("2 s zoom", fontsize=7)
    return save(fig, out_dir, "fig10-tracking.png")


def high_frequency(cells: Cells, out_dir: Path) -> str | None:
    """Fig. 9: the 100 Hz estimate following the 1e-6 jitter (1 s of x and y)."""
    cell = cells.find("open_hf", trajectory="circle", noise=1e-6)
    if cell is None or not cell.rows:
        return None
    plt = pyplot()
    rows = cell.rows
    t = np.array([r["t_us"] for r in rows]) / 1e6
    keep = (t >= t[0] + 1.0) & (t <= t[0] + 2.0)
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for ax, axis in zip(axes, ("x", "y"), strict=True):
        true = np.array([r[f"true_{axis}_px"] for r in rows]) * IFOV_ARCSEC
        est = np.array([r[f"est_{axis}_px"] for r in rows]) * IFOV_ARCSEC
        ax.plot(t[keep], true[keep], "k-", lw=1, label="truth (jitter included)")
        ax.plot(t[keep], est[keep], ".", ms=4, color="tab:red", label="100 Hz estimate")
        ax.set(ylabel=f"{axis} (arcsec)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title("high-frequency mode: circle, noise 1e-6 (84 arcsec jitter per axis)")
    axes[1].set_xlabel("time (s)")
    return save(fig, out_dir, "fig9-high-frequency.png")


def closed_loop(cells: Cells, out_dir: Path, exp: str = "closed_stepper10") -> list[str]:
    """Fig. 12: the 3-sigma ellipse of the residual and the error against time (circle 1e-8)."""
    cell = cells.find(exp, trajectory="circle", noise=1e-8)
    if cell is None or not cell.rows:
        return []
    plt = pyplot()
    settle = cell.settle_s or 0.0
    rows = [r for r in cell.rows if r["t_us"] / 1e6 >= settle]
    if len(rows) < 3:
        return []
    xs = np.array([r["err_x_arcsec"] for r in rows])
    ys = np.array([r["err_y_arcsec"] for r in rows])
    t = np.array([r["t_us"] for r in rows]) / 1e6
    ell = error_ellipse(list(xs), list(ys))
    paper = (PAPER_TABLE4[("circle", "x", 1e-8)], PAPER_TABLE4[("circle", "y", 1e-8)])
    fig, ax = plt.subplots(figsize=(5.2, 5))
    ax.plot(xs, ys, ".", ms=3, alpha=0.5, label="residual")
    a = np.linspace(0, 2 * np.pi, 200)
    ax.plot(CIRCLE_ARCSEC * np.cos(a), CIRCLE_ARCSEC * np.sin(a), "k--", label="10 arcsec")
    ex, ey = ell.points(200)
    ax.plot(ex, ey, "r-", label=f"ours 3σ, semi-axes {ell.major:.1f} x {ell.minor:.1f}")
    ax.plot(
        3 * paper[0] * np.cos(a),
        3 * paper[1] * np.sin(a),
        "g:",
        label=f"paper 3σ (Table 4 σx, σy): {3 * paper[0]:.1f} x {3 * paper[1]:.1f}",
    )
    ax.set(
        aspect="equal",
        xlabel="error x (arcsec)",
        ylabel="error y (arcsec)",
        title=f"{exp}: circle, 1e-8",
    )
    ax.legend(fontsize=8, loc="upper right")
    ellipse = save(fig, out_dir, f"fig12-ellipse-{exp}.png")
    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(t, xs, lw=0.8, label="x")
    ax.plot(t, ys, lw=0.8, label="y")
    ax.plot(t, np.hypot(xs, ys), lw=0.8, color="k", alpha=0.6, label="radial")
    ax.axhline(CIRCLE_ARCSEC, color="k", ls="--", lw=0.8)
    ax.set(xlabel="time (s)", ylabel="error (arcsec)", title=f"{exp}: error against time")
    ax.legend(fontsize=8, ncol=3)
    ax.grid(alpha=0.3)
    return [ellipse, save(fig, out_dir, f"fig12-error-time-{exp}.png")]


def realistic(cells: Cells, out_dir: Path) -> str | None:
    """The realistic exposure's residual against time, with ASTERIA's 0.5 arcsec."""
    cell = next((c for c in cells.of("realistic") if c.rows), None)
    if cell is None:
        return None
    plt = pyplot()
    t = np.array([r["t_us"] for r in cell.rows]) / 1e6
    step = max(1, len(t) // 20000)
    fig, ax = plt.subplots(figsize=(9, 3.6))
    for axis in ("x", "y"):
        ax.plot(
            t[::step],
            np.array([r[f"err_{axis}_arcsec"] for r in cell.rows])[::step],
            lw=0.5,
            label=axis,
        )
    for s in (-0.5, 0.5):
        ax.axhline(s, color="r", ls="--", lw=0.8)
    ax.set(
        xlabel="time (s)",
        ylabel="true residual (arcsec)",
        title="realistic exposure with wheel feed-forward (red: ±0.5 arcsec, ASTERIA RMS)",
    )
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save(fig, out_dir, "realistic-error-time.png")
