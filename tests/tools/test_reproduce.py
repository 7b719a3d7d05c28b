"""``ultrafine reproduce``: the matrix, the cache, the runs and the report, for real."""

from __future__ import annotations

import io
import json
import subprocess
import sys

import pytest

from ultrafine.tools.reproduce import main
from ultrafine.tools.reproduce_cache import Cache, code_version, task_key
from ultrafine.tools.reproduce_cells import Cells
from ultrafine.tools.reproduce_matrix import Experiment, experiments, make_tasks
from ultrafine.tools.reproduce_progress import Progress
from ultrafine.tools.sweep_runner import run_all


@pytest.mark.parametrize("quick", [True, False])
def test_matrix_covers_the_paper_and_keeps_rows_of_points_it_runs(quick):
    exps = experiments(quick)
    keys = {e.key for e in exps}
    assert {
        "open_10hz",
        "open_hf",
        "closed_stepper10",
        "closed_flexure500",
        "realistic",
        "compute",
    } <= keys
    assert {
        "sweep_magnitude",
        "sweep_stars",
        "sweep_window_kf",
        "sweep_rate_stepper",
        "sweep_rate_flexure",
        "sweep_lag",
    } <= keys
    for e in exps:
        for kept in e.keep:  # a kept point that is not run would silently lose its figure
            assert kept in e.points, (e.key, kept)
    tasks = make_tasks(exps)
    assert [t["task_id"] for t in tasks] == list(range(len(tasks)))
    if not quick:
        t4 = [t for t in tasks if t["experiment"] == "closed_stepper10"]
        assert len({(t["trajectory"], t["noise"]) for t in t4}) == 9  # every Table 4 cell
        assert all(e.seeds >= 3 for e in exps if e.key.startswith(("open_", "closed_")))


def _tiny(seeds: int = 2, **point) -> Experiment:
    return Experiment(
        "open_10hz",
        "tiny",
        "sim-open-loop.yaml",
        ({"trajectory": "circle", "noise": 1e-8, **point},),
        seeds,
        1.5,
        keep=({"trajectory": "circle", "noise": 1e-8, **point},),
        rows_file="trajectory.csv",
        columns=("t_us", "est_x_px", "true_x_px"),
    )


def test_cache_key_follows_the_resolved_graph():
    a, b = make_tasks([_tiny()])
    (c,) = make_tasks([_tiny(1, window_ms=50.0)])
    assert task_key(a, "m") == task_key(dict(a), "m")
    assert task_key(a, "m") != task_key(b, "m")  # another seed
    assert task_key(a, "m") != task_key(c, "m")  # another var
    assert len(code_version()) == 64


def test_cache_stores_only_ok_results_and_survives_a_corrupt_entry(tmp_path):
    cache = Cache(tmp_path)
    cache.put("ab" * 32, {"status": "failed"})
    assert cache.get("ab" * 32) is None
    cache.put("cd" * 32, {"status": "ok", "metrics": {"x": 1.0}})
    assert cache.get("cd" * 32)["metrics"] == {"x": 1.0}
    (tmp_path / "cd" / f"{'cd' * 32}.json").write_text("{not json")
    assert cache.get("cd" * 32) is None
    assert Cache(None).get("cd" * 32) is None


def test_runs_in_parallel_then_from_the_cache_with_the_same_numbers(tmp_path):
    bad = Experiment(
        "open_hf", "bad", "sim-high-frequency.yaml", ({"trajectory": "zigzag"},), 1, 1.0
    )
    tasks = make_tasks([_tiny(), bad])
    for t, i in zip(tasks, range(len(tasks)), strict=True):
        t["task_id"] = i
    log = io.StringIO()
    first = run_all(tasks, jobs=2, cache=Cache(tmp_path), machine="m", timeout_s=120, stream=log)
    assert [r["status"] for r in first] == ["ok", "ok", "failed"]
    assert "zigzag" in " ".join(first[2]["problems"])  # the loader's error, not a crash
    assert first[0]["rows"] and set(first[0]["rows"][0]) == {"t_us", "est_x_px", "true_x_px"}
    assert first[1]["rows"] is None  # only the first seed keeps rows
    assert "3/3 runs" in log.getvalue() and "left ~" in log.getvalue()
    again = run_all(
        tasks, jobs=2, cache=Cache(tmp_path), machine="m", timeout_s=120, stream=io.StringIO()
    )
    assert [r["cached"] for r in again] == [True, True, False]
    assert again[0]["metrics"] == first[0]["metrics"]
    redo = run_all(
        tasks[:1],
        jobs=1,
        cache=Cache(tmp_path),
        machine="m",
        timeout_s=120,
        stream=io.StringIO(),
        fresh=frozenset({"open_10hz"}),
    )
    assert not redo[0]["cached"] and redo[0]["metrics"] == first[0]["metrics"]  # seeded
    cells = Cells(first)
    cell = cells.find("open_10hz", trajectory="circle", noise=1e-8)
    assert cell.runs == 2 and cell.ci("rmse_arcsec") is not None  # two seeds: an interval
    assert cells.find("open_10hz", trajectory="square") is None


def test_progress_learns_the_cost_of_an_experiment():
    tasks = make_tasks([_tiny(3)])
    progress = Progress(tasks, jobs=1, stream=io.StringIO())
    before = progress.expected_s(tasks[1])
    progress.finished(0, {"status": "ok", "wall_s": 3.0 + 15.0})  # 10 s per graph second
    assert progress.expected_s(tasks[1]) > before
    assert progress.left_s() == pytest.approx(2 * (3.0 + 10.0 * 1.5))


def test_command_writes_report_figures_and_json_then_reuses_the_cache(tmp_path):
    out, cache, pub = tmp_path / "out", tmp_path / "cache", tmp_path / "docs" / "results.md"
    args = [
        "--quick",
        "--only",
        "closed_stepper10",
        "--jobs",
        "2",
        "--out",
        str(out),
        "--cache",
        str(cache),
        "--publish",
        str(pub),
    ]
    assert main(args) == 0
    report = (out / "report.md").read_text()
    for paper in ("2.61", "2.73", "3.87", "4.29", "3.74", "4.63"):  # Table 4 at 1e-8
        assert f"| {paper} |" in report
    assert "fig12-ellipse-closed_stepper10.png" in report
    assert (out / "fig12-ellipse-closed_stepper10.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "](../out/fig12-ellipse-closed_stepper10.png)" in pub.read_text()
    # issue 17's page of the realistic exposure, beside the report: none in this matrix
    assert "No realistic exposure" in (pub.parent / "results-realistic.md").read_text()
    data = json.loads((out / "results.json").read_text())
    assert data["meta"]["runs"] == {"total": 3, "cached": 0, "computed": 3, "failed": 0}
    sig = {c["point"]["trajectory"]: c["metrics"]["sigma_x_arcsec"]["mean"] for c in data["cells"]}
    assert set(sig) == {"linear", "square", "circle"} and all(v > 0 for v in sig.values())
    # the loop's own estimate of its error, beside the truth (issue 17: within 1.5x)
    own = {c["point"]["trajectory"]: c["metrics"]["sigma_x_self_arcsec"]["mean"]
           for c in data["cells"]}  # fmt: skip
    assert all(0.5 < sig[t] / own[t] < 2.0 for t in sig), (sig, own)
    assert "- self-assessment (no ground truth) within 1.5x of the true σ" in report
    assert main(args) == 0
    data = json.loads((out / "results.json").read_text())
    assert data["meta"]["runs"]["cached"] == 3


def test_cli_verb_and_bad_arguments():
    cmd = [sys.executable, "-m", "ultrafine.tools.cli", "reproduce"]
    listed = subprocess.run([*cmd, "--list"], capture_output=True, text=True, timeout=60)
    assert listed.returncode == 0 and "closed_stepper10" in listed.stdout
    bad = subprocess.run([*cmd, "--only", "nope"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "unknown experiment(s) nope" in bad.stderr
    assert main(["--jobs", "0"]) == 2


def test_the_seeds_experiment_runs_seeds_11_to_20_and_reports_each():
    (seeds,) = [e for e in experiments(False) if e.key == "seeds_open"]
    tasks = make_tasks([seeds])
    assert sorted({t["seed"] for t in tasks}) == list(range(11, 21))
    assert {t["trajectory"] for t in tasks} == {"linear", "square", "circle"}
    from ultrafine.tools.reproduce_report import _seeds

    results = [{"experiment": "seeds_open", "point": {"trajectory": "square"}, "seed": s,
                "status": "ok", "metrics": {"rmse_arcsec": 0.5 + 0.01 * s}}
               for s in range(11, 21)]  # fmt: skip
    (row,) = [line for line in _seeds(Cells(results)) if line.startswith("| square")]
    assert "| 10 | 0.655 | 0.700 | 0.610 |" in row and row.endswith("0.69 0.70 |")


META = {  # what a report's header reads of a run of the matrix
    "command": "ultrafine reproduce", "quick": False, "date": "2026-12-24 15:00 UTC",
    "commit": "abc", "code": "0123456789abcdef", "cpu": "cpu", "cpus": 2,
    "platform": "linux", "python": "3.11", "jobs": 2, "wall_s": 60.0, "runs_wall_s": 120.0,
    "runs": {"total": 6, "computed": 6, "cached": 0, "failed": 0},
}  # fmt: skip


def test_the_realistic_exposure_is_judged_at_its_worst_seed(tmp_path):
    """Issue 17: means and the worst of 5 seeds; the verdict against ASTERIA's 0.5 arcsec
    follows the worst seed, not the mean."""
    (exp,) = [e for e in experiments(False) if e.key == "realistic_seeds"]
    assert exp.seeds == 5 and exp.points[0]["feedforward_gain"] > 0
    from ultrafine.tools.reproduce_report import _realistic, render_realistic
    from ultrafine.tools.reproduce_summary import summary

    def run(experiment, seed, sx, sy, duration_s):
        point = {"feedforward_gain": 0.15, "duration_s": duration_s}
        return {"experiment": experiment, "point": point, "seed": seed, "status": "ok",
                "metrics": {"sigma_x_arcsec": sx, "sigma_y_arcsec": sy}}  # fmt: skip

    results = [run("realistic", 1, 0.49, 0.48, 1200.0)]
    results += [run("realistic_seeds", s, 0.45, 0.46, 60.0) for s in (1, 2, 3, 4)]
    results.append(run("realistic_seeds", 5, 0.53, 0.47, 60.0))
    cells = Cells(results)
    (row,) = [line for line in _realistic(cells, "", None) if "mean of 5 seeds" in line]
    assert "(worst σx / σy 0.53 / 0.47) | 60 | 0.466" in row
    page = render_realistic(cells, META, tmp_path).splitlines()  # results-realistic.md
    assert page[0].startswith("# The realistic exposure") and "## The exposure" in page
    assert row in page and any(line.startswith("| wheel feed-forward | 1200 |") for line in page)
    lines = [line for line in summary(cells) if "realistic exposure" in line]
    assert "(1200 s): σ 0.49 / 0.48" in lines[0] and ": met (0.98x)" in lines[0]
    assert "mean of 5 seeds, worst 0.53 / 0.47" in lines[1] and "**missed** (1.06x)" in lines[1]
