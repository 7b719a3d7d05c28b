"""The monitor in a real graph: it does not perturb the loop, and ``ultrafine view`` serves
its page for a recording of the same run."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

from ultrafine.blocks.monitor.recording_view import MONITOR_PORTS, RecordedRun, RecordingSource
from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import load_graph

REPO = Path(__file__).resolve().parents[3]

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]
DURATION_S = 3.0


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """sim-closed-loop without the monitor; sim-closed-loop-monitor in virtual time, recorded."""
    out = tmp_path_factory.mktemp("monitor")
    base = load_graph(REPO / "graphs/sim-closed-loop.yaml", duration_s=DURATION_S)
    run_graph(base, out / "base", quiet=True)
    watched = load_graph(
        REPO / "graphs/sim-closed-loop-monitor.yaml",
        {"clock": "virtual", "monitor_port": 0, "stage.travel_um": 40.0},
        duration_s=DURATION_S,
        extra_record=MONITOR_PORTS.split(),
    )
    monitored = run_graph(watched, out / "monitor", quiet=True)
    return out, monitored


def test_metrics_are_byte_identical_with_and_without_the_monitor(runs, repo):
    out, monitored = runs
    assert monitored.exit_code == 0
    assert (out / "monitor" / "monitor_url.txt").read_text().startswith("http://127.0.0.1:")
    # the travel limit changes the loop: compare against a plain run with the same stage
    limited = load_graph(
        repo / "graphs/sim-closed-loop.yaml", {"stage.travel_um": 40.0}, duration_s=DURATION_S
    )
    run_graph(limited, out / "limited", quiet=True)
    a = (out / "limited" / "metrics.json").read_bytes()
    assert a == (out / "monitor" / "metrics.json").read_bytes()
    assert a != (out / "base" / "metrics.json").read_bytes()  # the fault did change the loop


def test_a_recording_gives_the_snapshot_of_any_time(runs):
    out, _ = runs
    run = RecordedRun(out / "monitor" / "recording.mcap")
    assert set(run.roles) == {
        "frame",
        "clean",
        "stars",
        "matches",
        "estimate",
        "state",
        "command",
        "stage",
        "assessment",
    }
    assert run.roles["frame"].topic == "batcher.frame"
    assert run.roles["clean"].topic == "median.out"
    source = RecordingSource(run)
    early = source.snapshot({"t_s": "1.0"})
    assert early["mode"] == "recording" and early["t_s"] == 1.0
    assert early["range_s"] == [run.start_us / 1e6, run.end_us / 1e6]
    assert early["health"]["tracker_state"] == "tracking"
    assert early["frame"]["key"] == 1_000_000 and len(early["frame"]["stars"]) >= 3
    assert early["banner"] == []
    late = source.snapshot({})  # the end: the stage has sat at its 40 um limit
    assert any("travel limit" in line["text"] for line in late["banner"])
    assert len(late["error"]["t_s"]) > len(early["error"]["t_s"]) > 0
    sx, sy = late["health"]["sigma_self_arcsec"]  # the loop's own estimate of its error
    assert 0 < sx < 100 and 0 < sy < 100 and late["health"]["self_span_s"] == 10.0
    png = source.frame_png({"key": str(early["frame"]["key"]), "t_s": "1.0"})
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_view_serves_a_recording_and_refuses_bad_input(runs, tmp_path):
    out, _ = runs
    rec = out / "monitor" / "recording.mcap"
    proc = subprocess.Popen(
        CLI + ["view", str(rec), "--port", "0"], stderr=subprocess.PIPE, text=True
    )
    try:
        line = proc.stderr.readline()
        url = re.search(r"at (http://127\.0\.0\.1:\d+/)", line).group(1)
        with urllib.request.urlopen(url + "snapshot.json?t_s=2.5", timeout=10) as r:
            snap = json.loads(r.read())
        assert snap["mode"] == "recording" and snap["t_s"] == 2.5
        with urllib.request.urlopen(url, timeout=10) as r:
            assert b'id="slider"' in r.read()
        port = url.rsplit(":", 1)[1].rstrip("/")
        busy = subprocess.run(
            CLI + ["view", str(rec), "--port", port], capture_output=True, text=True, timeout=60
        )
        assert busy.returncode == 2
        assert busy.stderr.strip().endswith("address already in use")
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    missing = subprocess.run(
        CLI + ["view", str(tmp_path / "none.mcap")], capture_output=True, text=True, timeout=60
    )
    corrupt = tmp_path / "bad.mcap"
    corrupt.write_bytes(b"\x89MCAP0\r\n" + b"\x05" + b"\xff" * 40)
    bad = subprocess.run(CLI + ["view", str(corrupt)], capture_output=True, text=True, timeout=60)
    empty = subprocess.run(
        CLI + ["view", str(out / "base" / "metrics.json")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    for result in (missing, bad, empty):
        assert result.returncode == 2, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
        assert "Traceback" not in result.stderr
    assert "cannot read" in missing.stderr
    assert "not an MCAP file" in empty.stderr
