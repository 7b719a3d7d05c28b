"""The closed-loop results report: cells, marks, markdown, the error ellipse, SVG, one run."""

from __future__ import annotations

import math
import random
import xml.etree.ElementTree as ET

import pytest

from ultrafine.tools import closed_loop_results as clr
from ultrafine.tools.cli import BENCHES
from ultrafine.tools.closed_loop_cells import PAPER_TABLE4, aggregate, axis_marks, cell_mark
from ultrafine.tools.closed_loop_plots import ellipse_plot_svg, error_ellipse, error_time_svg
from ultrafine.tools.closed_loop_report import render_markdown, summary_counts

SVG = "{http://www.w3.org/2000/svg}"


def fake(mode, trajectory, noise, sx, sy, seed=1, status="ok"):
    metrics = {}
    if sx is not None:
        metrics.update(sigma_x_arcsec=sx, sigma_y_arcsec=sy)
    metrics.update(
        sigma_x_measured_arcsec=0.5,
        sigma_y_measured_arcsec=0.6,
        rms_radial_arcsec=7.25,
        settle_time_s=1.5,
        saturated_fraction=0.125,
    )
    return {
        "mode": mode,
        "trajectory": trajectory,
        "noise": noise,
        "seed": seed,
        "status": status,
        "problems": [] if status == "ok" else ["stage fell off"],
        "metrics": metrics if status == "ok" else {},
    }


def sample_cells():
    return aggregate(
        [
            fake("stepper10", "linear", 1e-9, 1.0, 2.0),  # beats 3.36 / 2.61: met
            fake("stepper10", "circle", 1e-8, 3.74, 1.0),  # equals the paper on x: missed
            fake("stepper10", "square", 1e-7, None, None, status="failed"),
            *(fake("flexure500", "circle", 1e-8, v, 0.5, seed=s) for s, v in [(1, 0.8), (2, 1.0)]),
            fake("flexure500", "linear", 1e-7, 3.9, 4.1),  # y over 4: missed
        ]
    )


def test_benches_registered():
    assert BENCHES["closed-loop"] == "ultrafine.tools.closed_loop_results"


def test_paper_table4_complete():
    assert len(PAPER_TABLE4) == 18
    assert PAPER_TABLE4[("circle", "x", 1e-9)] == 7.79
    assert PAPER_TABLE4[("square", "y", 1e-7)] == 5.22


def test_aggregate_and_marks():
    by = {(c.mode, c.trajectory, c.noise): c for c in sample_cells()}
    lin = by[("stepper10", "linear", 1e-9)]
    assert cell_mark(lin) == "met"
    assert lin.ratio("x") == pytest.approx(1.0 / 3.36)
    assert lin.settle_time == 1.5 and lin.saturated == 0.125
    circ = by[("stepper10", "circle", 1e-8)]
    assert axis_marks(circ) == {"x": "MISSED", "y": "met"}  # beaten means strictly below
    failed = by[("stepper10", "square", 1e-7)]
    assert failed.failed == 1 and failed.sigma["x"] is None and cell_mark(failed) == "MISSED"
    assert "stage fell off" in failed.problems[0]
    flex = by[("flexure500", "circle", 1e-8)]
    assert flex.runs == 2 and flex.sigma["x"] == pytest.approx(0.9)
    assert flex.sigma_ci["x"] == pytest.approx(12.706205 * math.sqrt(0.02) / math.sqrt(2))
    assert cell_mark(flex) == "met"  # 0.9 <= 1
    assert axis_marks(by[("flexure500", "linear", 1e-7)]) == {"x": "met", "y": "MISSED"}
    assert summary_counts(sample_cells(), "stepper10") == (1, 3)
    assert summary_counts(sample_cells(), "flexure500") == (1, 2)


def test_markdown_contents():
    meta = {
        "command": "python -m ultrafine.tools.closed_loop_results --out x.md",
        "date": "2030-01-01 00:00 UTC",
        "commit": "abc123",
        "cpu": "Test CPU",
        "cpus": 2,
        "seeds": 2,
        "graph": ("graphs/sim-closed-loop.yaml", "0123456789ab"),
        "durations": {"stepper10": 20.0, "flexure500": 8.0},
        "settle_s": 2.0,
        "ellipse_plot": "x-ellipse.svg",
        "time_plot": "x-error-time.svg",
        "example": {
            "settle_s": 2.0,
            "n": 100,
            "cx": 0.1,
            "cy": -0.2,
            "major": 3.0,
            "minor": 1.5,
            "inside": 0.99,
            "in_circle": 1.0,
        },
        "failures": ["stepper10 square noise 1e-07 seed 1: failed: stage fell off"],
    }
    md = render_markdown(sample_cells(), meta)
    for text in (
        "# Closed-loop pointing results",
        "python -m ultrafine.tools.closed_loop_results --out x.md",
        "2030-01-01 00:00 UTC",
        "abc123",
        "Test CPU, 2 cores",
        "sha256 0123456789ab",
        "20 s of graph time per run",
        "8 s of graph time per run",
        "`stage=flexure`",
        "`loop_hz=500`",
        "`window_ms=200`",
        "`dither_um=0.7`",
        "stepper stage, 10 Hz (paper Table 4 configuration): 1 of 3 cells met",
        "flexure stage, 500 Hz, 200 ms event window, 0.7 um dither at 5 Hz: 1 of 2 cells met",
        "stepper10 circle 1e-8 (x)",
        "flexure500 linear 1e-7 (y)",
        "![3-sigma error ellipse](x-ellipse.svg)",
        "![error against time](x-error-time.svg)",
        "semi-axes 3.00 and 1.50 arcsec",
        "## Failed runs",
        "stage fell off",
        "x < 3.36, y < 2.61",  # the stepper target is the paper's cell
        "<= 4",
    ):
        assert text in md, text
    # the linear 1e-9 stepper row: our sigma, the paper, the ratio, the marks
    row = next(r for r in md.splitlines() if r.startswith("| linear | 1e-9 |"))
    cols = [c.strip() for c in row.strip("|").split("|")]
    assert cols[2:4] == ["1.00", "2.00"]  # true
    assert cols[4:6] == ["0.50", "0.60"]  # measured
    assert cols[6:9] == ["7.25", "1.50", "0.125"]  # rms radial, settle, saturated
    assert cols[9:13] == ["3.36", "2.61", f"{1 / 3.36:.2f}", f"{2 / 2.61:.2f}"]
    assert cols[-1] == "met"
    circle = next(r for r in md.splitlines() if r.startswith("| circle | 1e-8 |"))
    assert "**MISSED** (x)" in circle
    flex = next(r for r in md.splitlines() if r.startswith("| circle | 1e-8 |") and "0.90" in r)
    assert "0.90 ± " in flex  # two seeds: a confidence interval
    matrix = next(r for r in md.splitlines() if r.startswith("| circle | x |"))
    assert "3.74 **MISSED**" in matrix and "| 1.00 |" in matrix  # ours, then ratio 1.00
    # every table row has as many cells as its header
    for block in md.split("\n\n"):
        rows = [r for r in block.splitlines() if r.startswith("|")]
        if rows:
            assert len({r.count("|") for r in rows}) == 1, block


def synthetic(n, sx, sy, rho, seed=3, cx=1.0, cy=-2.0):
    rnd = random.Random(seed)
    xs, ys = [], []
    for _ in range(n):
        a, b = rnd.gauss(0, 1), rnd.gauss(0, 1)
        xs.append(cx + sx * a)
        ys.append(cy + sy * (rho * a + math.sqrt(1 - rho * rho) * b))
    return xs, ys


def test_error_ellipse_known_covariance():
    # exact: points on the axes give a diagonal covariance
    ell = error_ellipse([-2.0, 2.0, 0.0, 0.0], [0.0, 0.0, -1.0, 1.0])
    assert ell.cov == pytest.approx((2.0, 0.5, 0.0))
    assert ell.major == pytest.approx(3 * math.sqrt(2.0))
    assert ell.minor == pytest.approx(3 * math.sqrt(0.5))
    assert ell.angle == pytest.approx(0.0)
    # sampled: sigma 2 and 1 with correlation 0.6; eigenvalues of [[4, 1.2], [1.2, 1]]
    xs, ys = synthetic(200_000, 2.0, 1.0, 0.6)
    ell = error_ellipse(xs, ys)
    root = math.hypot(1.5, 1.2)
    assert ell.cx == pytest.approx(1.0, abs=0.02) and ell.cy == pytest.approx(-2.0, abs=0.02)
    assert ell.cov == pytest.approx((4.0, 1.0, 1.2), abs=0.05)
    assert ell.major == pytest.approx(3 * math.sqrt(2.5 + root), rel=0.01)
    assert ell.minor == pytest.approx(3 * math.sqrt(2.5 - root), rel=0.01)
    assert ell.angle == pytest.approx(0.5 * math.atan2(2.4, 3.0), abs=0.01)
    # a 2-D Gaussian's 3-sigma ellipse holds 1 - exp(-4.5) of it
    inside = sum(ell.contains(x, y) for x, y in zip(xs, ys, strict=True)) / len(xs)
    assert inside == pytest.approx(1 - math.exp(-4.5), abs=0.002)
    # its outline: every point at Mahalanobis distance 3
    px, py = ell.points(37)
    vxx, vyy, vxy = ell.cov
    det = vxx * vyy - vxy * vxy
    for x, y in zip(px, py, strict=True):
        dx, dy = x - ell.cx, y - ell.cy
        d2 = (vyy * dx * dx - 2 * vxy * dx * dy + vxx * dy * dy) / det
        assert math.sqrt(d2) == pytest.approx(3.0, rel=1e-9)
    with pytest.raises(ValueError):
        error_ellipse([], [])


def residual_rows(n=600, settle_s=2.0):
    xs, ys = synthetic(n, 1.5, 2.5, -0.3, cx=0.0, cy=0.0)
    return [
        {"t_us": 20_000.0 * i, "err_x_arcsec": x, "err_y_arcsec": y}
        for i, (x, y) in enumerate(zip(xs, ys, strict=True))
    ]


def test_svgs_are_valid():
    rows = residual_rows()
    for text in (ellipse_plot_svg(rows, 2.0, "circle & <1e-8>"), error_time_svg(rows, 2.0, "t")):
        root = ET.fromstring(text)
        assert root.tag == f"{SVG}svg"
        assert root.findall(f".//{SVG}polyline")
    root = ET.fromstring(ellipse_plot_svg(rows, 2.0, "e"))
    legend = " ".join(t.text or "" for t in root.iter(f"{SVG}text"))
    assert "3σ ellipse" in legend and '10" circle' in legend
    with pytest.raises(ValueError):
        ellipse_plot_svg(rows, 1e9, "nothing after settle")


def test_short_real_run(tmp_path):
    out = tmp_path / "cl.md"
    cells, meta = clr.generate(
        out,
        duration_s=2.0,
        trajectories=["circle"],
        noises=[1e-8],
        modes=["stepper10"],
        command="python -m ultrafine.tools.closed_loop_results --duration 2",
        log=lambda line: None,
    )
    assert not meta["failures"]
    assert len(cells) == 1 and cells[0].runs == 1 and cells[0].failed == 0
    md = out.read_text(encoding="utf-8")
    assert "--duration 2" in md and "2 s of graph time per run" in md
    assert "| circle | 1e-8 |" in md
    ET.fromstring((tmp_path / "cl-error-time.svg").read_text(encoding="utf-8"))
    c = cells[0]
    if c.sigma["x"] is not None:  # only when the run outlasts the evaluation's settle_s
        assert c.sigma["x"] >= 0 and c.ratio("x") == pytest.approx(c.sigma["x"] / 3.74)
    else:
        assert "no estimate" in md and "have no σ" in md
