"""The open-loop results report: statistics, markdown, SVG plots, and one short real run."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import pytest

from ultrafine.tools import open_loop_results as olr
from ultrafine.tools.cli import BENCHES
from ultrafine.tools.svg_plot import Panel, Series, plot_svg

SVG = "{http://www.w3.org/2000/svg}"


def fake(mode, trajectory, noise, rmse, seed=1, tracked=1.0, status="ok"):
    metrics = {} if rmse is None else {"rmse_arcsec": rmse, "rmse_x_arcsec": rmse / 2}
    metrics.update(rmse_y_arcsec=0.25, max_error_arcsec=9.5, tracked_fraction=tracked)
    return {
        "mode": mode,
        "trajectory": trajectory,
        "noise": noise,
        "seed": seed,
        "status": status,
        "problems": [] if status == "ok" else ["tracker blew up"],
        "metrics": metrics,
    }


@pytest.mark.parametrize(
    ("df", "expected"),
    [(1, 12.7062), (2, 4.3027), (3, 3.1824), (4, 2.7764), (9, 2.2622), (29, 2.0452)],
)
def test_t_quantile_matches_tables(df, expected):
    assert olr.t_quantile(0.975, df) == pytest.approx(expected, abs=1e-4)


def test_t_quantile_symmetric_and_other_levels():
    assert olr.t_quantile(0.025, 5) == pytest.approx(-olr.t_quantile(0.975, 5))
    assert olr.t_quantile(0.995, 3) == pytest.approx(5.8409, abs=1e-4)
    assert olr.t_quantile(0.5, 7) == pytest.approx(0.0, abs=1e-9)
    assert olr.t_cdf(0.0, 3) == pytest.approx(0.5)


def test_mean_ci_known_values():
    mean, half = olr.mean_ci([1.0, 2.0, 3.0])
    assert mean == 2.0
    assert half == pytest.approx(4.302653 / math.sqrt(3), rel=1e-6)  # s = 1
    mean, half = olr.mean_ci([2.0, 4.0])
    assert mean == 3.0 and half == pytest.approx(12.706205 * math.sqrt(2) / math.sqrt(2))
    assert olr.mean_ci([5.0]) == (5.0, None)


def sample_cells():
    results = [
        fake("10hz", "linear", 1e-9, 0.5),
        fake("10hz", "linear", 1e-7, 3.5, tracked=0.75),  # misses 3, meets the paper's 10
        fake("10hz", "circle", 1e-7, 12.0),  # misses both
        fake("10hz", "circle", 1e-9, None, status="failed"),  # a failed run: missed
        *(fake("hf", "linear", 1e-6, v, seed=s) for s, v in enumerate((3.0, 4.0, 5.0), 1)),
        fake("hf", "linear", 0.0, 0.2),
    ]
    return olr.aggregate(results)


def test_aggregate_groups_and_computes_ci():
    cells = sample_cells()
    by = {(c.mode, c.trajectory, c.noise): c for c in cells}
    hf = by[("hf", "linear", 1e-6)]
    assert hf.runs == 3 and hf.rmse == pytest.approx(4.0)
    assert hf.rmse_ci == pytest.approx(4.302653 / math.sqrt(3), rel=1e-6)
    assert by[("10hz", "linear", 1e-9)].rmse_ci is None
    failed = by[("10hz", "circle", 1e-9)]
    assert failed.failed == 1 and failed.rmse is None and "tracker blew up" in failed.problems[0]
    assert [c.mode for c in cells] == ["10hz"] * 4 + ["hf"] * 2  # modes, then trajectories


def test_marks():
    by = {(c.mode, c.trajectory, c.noise): c for c in sample_cells()}
    assert olr.target_mark(by[("10hz", "linear", 1e-9)]) == "met"
    assert olr.target_mark(by[("10hz", "linear", 1e-7)]) == "MISSED"
    assert olr.paper_mark(by[("10hz", "linear", 1e-7)]) == "met"
    assert olr.paper_mark(by[("10hz", "circle", 1e-7)]) == "MISSED"
    assert olr.target_mark(by[("10hz", "circle", 1e-9)]) == "MISSED"  # no result at all
    assert olr.target_mark(by[("hf", "linear", 1e-6)]) == "met"  # mean 4 <= 5
    assert olr.paper_mark(by[("hf", "linear", 1e-6)]) == "met"  # below the jitter RMS
    assert olr.target_mark(by[("hf", "linear", 0.0)]) == ""  # no target there
    assert olr.mark(1.0, 1.0) == "met" and olr.mark(10.0, 10.0, strict=True) == "MISSED"


def test_render_markdown_tables_and_marks():
    meta = {
        "command": "python -m ultrafine.tools.open_loop_results --out docs/results.md",
        "date": "2030-01-02 03:04 UTC",
        "commit": "abc123",
        "cpu": "Test CPU",
        "cpus": 2,
        "seeds": 3,
        "durations": {"10hz": 20.0, "hf": 10.0},
        "plot": "results-open-loop.svg",
        "failures": ["10hz circle noise 1e-09 seed 1: failed: tracker blew up"],
    }
    md = olr.render_markdown(sample_cells(), meta)
    assert md.startswith("# Open-loop tracking results")
    for text in ("generated", meta["command"], "2030-01-02", "abc123", "Test CPU", "20 s", "10 s"):
        assert text in md, text
    lines = md.splitlines()
    # the 10 Hz matrix: columns 1e-9 and 1e-7, with marks
    header = next(line for line in lines if line.startswith("| trajectory | 1e-9 | 1e-7 |"))
    start = lines.index(header)
    linear = lines[start + 2]
    assert linear.startswith("| linear |")
    assert "0.50 met" in linear and "3.50 **MISSED**" in linear
    circle = lines[start + 3]
    assert "12.0 **MISSED**" in circle and "failed" in circle
    assert lines[start + 4] == "| *target* | <= 1 | <= 3 |"
    assert lines[start + 5] == "| *paper* | < 10 | < 10 |"
    # the detail row of linear 1e-7: target missed, paper met, tracked fraction
    row = next(line for line in lines if line.startswith("| linear | 1e-7 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[3] == "3.50" and cells[7] == "0.750"
    assert cells[10] == "**MISSED**" and cells[12] == "met"
    # the high-frequency cell with its 95 % interval: 4.00 +- 2.48
    hf = next(line for line in lines if line.startswith("| linear | 1e-6 |"))
    assert "4.00 ± 2.48" in hf and "<= 5" in hf and hf.count("met") == 2
    assert "- our targets: 2 of 5 cells met" in md
    assert "- paper's claims: 3 of 5 cells met" in md
    assert "## Failed runs" in md and "tracker blew up" in md
    assert "![RMSE vs noise level](results-open-loop.svg)" in md


def parse_svg(text):
    root = ET.fromstring(text.split("?>", 1)[1] if text.startswith("<?xml") else text)
    assert root.tag == f"{SVG}svg"
    return root


def test_rmse_plot_is_valid_svg_with_lines_and_references():
    root = parse_svg(olr.rmse_plot_svg(sample_cells()))
    texts = [t.text or "" for t in root.iter(f"{SVG}text")]
    lines = root.findall(f".//{SVG}polyline")
    labels = [p.find(f"{SVG}title").text for p in lines]
    assert "linear, 10 Hz open loop + KF" in labels
    assert "circle, 10 Hz open loop + KF" in texts  # one valid point: a marker, no line
    assert "linear, 100 Hz high-frequency, no KF" in labels
    assert any(label.startswith("paper, 10 Hz") for label in labels)  # the 10 arcsec line
    assert any(label.startswith("target, 10 Hz") for label in labels)
    assert any("target, 100 Hz" in t for t in texts)  # a marker only: in the legend
    for tick in ("0", "1e-9", "1e-7", "1e-6"):
        assert tick in texts, tick
    assert "RMSE (arcsec)" in texts
    # the 10 arcsec line is horizontal, the log axes place 1 and 10 a decade apart
    paper = next(p for p in lines if p.find(f"{SVG}title").text.startswith("paper"))
    ys = {pt.split(",")[1] for pt in paper.get("points").split()}
    assert len(ys) == 1


def test_tracking_plot_and_plot_module():
    rows = [
        {"t_us": t * 1e5, "est_x_px": t, "est_y_px": -t, "true_x_px": t, "true_y_px": -t}
        for t in range(10)
    ]
    root = parse_svg(olr.tracking_plot_svg(rows, "example"))
    assert len(root.findall(f".//{SVG}polyline")) == 4  # x and y, estimate and truth
    texts = [t.text for t in root.iter(f"{SVG}text")]
    assert "x (px)" in texts and "y (px)" in texts and "example" in texts
    # missing and, on log axes, non-positive points break the line
    svg = plot_svg([Panel([Series("s", [1, 2, 3, 4, 5], [1, None, 2, 0, 3])], ylog=True)])
    assert len(parse_svg(svg).findall(f".//{SVG}polyline")) == 0  # no two neighbours left
    assert len(parse_svg(svg).findall(f".//{SVG}circle")) == 3 + 1  # points + legend marker


def test_bench_entry():
    assert BENCHES["open-loop"] == "ultrafine.tools.open_loop_results"


def test_short_real_run(tmp_path):
    out = tmp_path / "docs" / "results.md"
    cells, meta = olr.generate(
        out, duration_s=1.5, seeds=1, trajectories=["circle"], noises=[1e-8], log=lambda s: None
    )
    assert meta["failures"] == []
    assert [(c.mode, c.trajectory, c.noise) for c in cells] == [
        ("10hz", "circle", 1e-8),
        ("hf", "circle", 1e-8),
    ]
    md = out.read_text()
    for c in cells:
        assert c.runs == 1 and c.rmse is not None and math.isfinite(c.rmse) and c.rmse >= 0
        assert 0 < c.tracked <= 1
        row = next(
            line
            for line in md.splitlines()
            if line.startswith("| circle | 1e-8 |") and olr._num(c.rmse_x) in line
        )
        assert olr._num(c.rmse) in row and olr._frac(c.tracked) in row
    assert "1.5 s of graph time" in md
    parse_svg((out.parent / "results-open-loop.svg").read_text())
    example = parse_svg((out.parent / "results-tracking-example.svg").read_text())
    assert example.findall(f".//{SVG}polyline")
    assert "results-tracking-example.svg" in md
