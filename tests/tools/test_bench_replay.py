"""``ultrafine bench replay``: ours and the paper's method on the same windows of a file."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.tools import bench_replay


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """2 s of the simulator's circle, recorded as an outside user would (EVT 3.0 + truth)."""
    out = tmp_path_factory.mktemp("rec")
    graph_file = Path(__file__).resolve().parents[2] / "graphs" / "sim-record-events.yaml"
    graph = load_graph(graph_file, {"duration_s": 2.0, "seed": 4})
    assert run_graph(graph, out, quiet=True).exit_code == 0
    return out


def test_both_are_timed_per_window_and_scored_against_the_truth(recording, tmp_path, capsys):
    events, truth = str(recording / "events.raw"), str(recording / "truth.csv")
    code = bench_replay.main([events, "--truth", truth, "--json", str(tmp_path / "b.json")])
    text = capsys.readouterr().out
    assert code == 0, text
    windows = int(re.search(r"(\d+) windows of 10 ms", text).group(1))
    assert 190 <= windows <= 201 and "ratio ours / reference: median" in text
    data = json.loads((tmp_path / "b.json").read_text())
    m = data["measurements"]
    assert m["ours_median_ms"] > 0 and m["reference_median_ms"] > 0
    assert m["median_ratio"] == pytest.approx(m["ours_median_ms"] / m["reference_median_ms"])
    ours, ref = data["scores"]["ours"], data["scores"]["ref"]
    # both track the simulator's field: a tracker that lost it would be off by pixels
    # (ours takes its map only after the replay graph's skip_s, then takes a while to lock)
    assert ours["tracked_fraction"] > 0.5 and ref["tracked_fraction"] > 0.9
    assert ours["rmse_px"] < 1.0 and ref["rmse_px"] < 1.0
    assert "machine:" in text and "RMSE ratio ours / reference" in text


def test_other_windows_and_bad_input(recording, tmp_path, capsys):
    assert bench_replay.main([str(recording / "events.raw"), "--window-ms", "50"]) == 0
    assert 38 <= int(re.search(r"(\d+) windows of 50 ms", capsys.readouterr().out).group(1)) <= 41
    (tmp_path / "junk.raw").write_bytes(b"\x00\x01garbage")
    assert bench_replay.main([str(tmp_path / "junk.raw")]) == 2
    assert "junk.raw" in capsys.readouterr().err
    assert bench_replay.main([str(tmp_path / "none.raw")]) == 2
    assert "none.raw" in capsys.readouterr().err
