"""The shared pieces of the two result reports: header metadata, failures, CLI."""

from __future__ import annotations

import os
import shutil
import time

import pytest

from ultrafine.tools import closed_loop_results as clr
from ultrafine.tools import open_loop_results as olr
from ultrafine.tools import result_meta


def test_failure_lines_and_section():
    results = [
        {"mode": "m", "trajectory": "t", "noise": 1e-8, "seed": 2, "status": "ok", "problems": []},
        {
            "mode": "m",
            "trajectory": "t",
            "noise": 1e-8,
            "seed": 3,
            "status": "failed",
            "problems": [],
        },
    ]
    lines = result_meta.failure_lines(results)
    assert lines == ["m t noise 1e-08 seed 3: failed: no metrics"]
    assert result_meta.failures_section([]) == []
    assert result_meta.failures_section(lines) == ["## Failed runs", "", "- " + lines[0], ""]


def test_run_meta_order_and_extra():
    meta = result_meta.run_meta(
        [],
        command="c",
        seeds=2,
        jobs=3,
        timeout_s=240.0,
        memory_gb=8.0,
        wall0=time.perf_counter(),
        durations={"a": 1.0},
        graph=("g", "sha"),
    )
    keys = list(meta)
    assert keys[:6] == ["command", "date", "commit", "cpu", "cpus", "python"]
    assert keys[-3:] == ["durations", "graph", "failures"]
    assert meta["limits"] == "240 s and 8.0 GB per run" and meta["failures"] == []


def test_meta_lines():
    lines = result_meta.meta_lines({"date": "d", "jobs": 2, "wall_s": 90.0}, 3)
    assert lines[0] == "- date: d" and lines[2] == "- machine: ?, ? cores"
    assert lines[3] == "- seeds per cell: 3 (seeds 1..3); --jobs 2; total wall time 1.5 min"


@pytest.mark.parametrize("tool", [olr, clr])
def test_main_passes_options(tool, tmp_path):
    seen = {}

    def fake_generate(out, **kw):
        seen.update(kw, out=out)
        return [], {"wall_s": 1.0, "failures": []}

    module = tool.__name__
    rc = result_meta.main(
        ["--out", str(tmp_path / "x.md"), "--seeds", "2", "--jobs", "3"],
        module=module,
        description="d",
        out_default="x",
        duration_help="h",
        generate=fake_generate,
    )
    assert rc == 0 and seen["seeds"] == 2 and seen["jobs"] == 3
    assert seen["command"] == f"python -m {module} --out {tmp_path / 'x.md'} --seeds 2 --jobs 3"
    with pytest.raises(SystemExit):
        result_meta.main(
            ["--seeds", "0"],
            module=module,
            description="d",
            out_default="x",
            duration_help="h",
            generate=fake_generate,
        )


def test_git_commit_ignores_excluded_outputs_and_paths_outside_the_checkout(tmp_path):
    from ultrafine.tools.result_cells import REPO
    from ultrafine.tools.result_meta import git_commit

    before = git_commit()
    if before.startswith("unknown"):
        pytest.skip("not a git checkout")
    assert git_commit(exclude=(tmp_path,)) == before  # outside the repo: not an error
    out = REPO / f".test-outputs-{os.getpid()}"
    try:
        out.mkdir()
        (out / "report.md").write_text("a report's own output\n")
        assert git_commit(exclude=(out,)) == before
        assert git_commit().endswith("with uncommitted changes")
    finally:
        shutil.rmtree(out, ignore_errors=True)
