"""The soak run's short version for CI: 60 s of graph time of the closed loop with faults
every few seconds (virtual time: exact and a few seconds of wall time). Every fault is
recovered from in bounded time, nothing fails, and the summary is written."""

from __future__ import annotations

import json
import math

import pytest

from ultrafine.tools import soak, soak_faults


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("soak")
    kinds = soak_faults.EVENT_FAULTS + soak_faults.COMMAND_FAULTS
    return out, soak.run(out, 60.0, seed=3, segment_s=10.0, gap_s=(2.0, 4.0), kinds=kinds)


def test_every_fault_is_recovered_from_and_nothing_fails(summary):
    _, s = summary
    assert s["status"] == "ok" and s["graph_s"] == 60.0
    kinds = {f["kind"] for f in s["faults"]}
    assert len(s["faults"]) >= 6 and len(kinds) >= 4
    for f in s["faults"]:
        # back from the end stop: 500 um at 100 um/s; after an occlusion the target had
        # stopped (coast_ms) while the sky drifted on: a few loop steps to catch up
        limit = {"stage_limit": 12.0, "occlusion": 3.0}.get(f["kind"], 1.0)
        assert not math.isnan(f["recovery_s"]) and f["recovery_s"] <= limit, f


def test_fault_counters_handles_and_queues(summary):
    _, s = summary
    m = s["metrics"]
    if any(f["kind"] == "reordered_commands" for f in s["faults"]):
        assert m["stage_commands_out_of_order"] >= 1
    if any(f["kind"] == "stage_limit" for f in s["faults"]):
        assert m["stage_limit_holds"] >= 1
    assert {x["fds"] for x in s["samples"]} == {s["samples"][0]["fds"]}  # none leaked
    assert all(x["queue_now"] == 0 for x in s["samples"])  # nothing piles up
    drift = {d["key"]: d for d in s["drift"]}
    assert set(drift) == {"rss_mb", "py_objects", "fds", "handler_mean_us", "queue_now"}
    assert drift["fds"]["ok"] is True  # never changed: judged even on a short run


def test_the_summary_files(summary):
    out, s = summary
    assert json.loads((out / "soak.json").read_text())["faults"] == s["faults"]
    md = (out / "soak.md").read_text()
    assert "| fault | injected | recovered |" in md and "rss_mb" in md


def test_the_command_line_needs_one_mode(tmp_path, capsys):
    with pytest.raises(SystemExit):
        soak.main(["--out", str(tmp_path)])
    assert "one of --graph-hours and --real-time-s" in capsys.readouterr().err
