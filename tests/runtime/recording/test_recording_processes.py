"""Recording a graph split over two real processes: the supervisor records over zenoh."""

from __future__ import annotations

import json
import subprocess
import sys

from ultrafine.runtime.recording.read import read_messages
from ultrafine.runtime.wire import decode

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]


def test_a_two_process_run_records_ports_of_both_processes(tmp_path, repo):
    out = tmp_path / "run"
    r = subprocess.run(
        CLI
        + ["run", str(repo / "graphs/demo-two-process.yaml"), "--out", str(out), "--quiet"]
        + ["--record", "source.out", "--record", "gain.out"],  # in process ground, payload
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    got: dict[str, dict[int, float]] = {"source.out": {}, "gain.out": {}}
    for m in read_messages(out / "recording.mcap"):
        msg = decode(m.data)
        assert m.log_time_us == msg.t_us  # stamped with the message's own graph time
        got[m.topic][msg.t_us] = msg.value
    run = json.loads((out / "run.json").read_text())
    # 2 s at 200 Hz; a loaded machine may make the real-time source skip (and count) ticks
    ticks = run["blocks"]["source"]["calls"]
    assert ticks + run["blocks"]["source"]["cycle_slips"] >= 400 and ticks > 0
    assert len(got["source.out"]) == len(got["gain.out"]) == ticks  # none lost on the way
    assert all(got["gain.out"][t] == 2.5 * v for t, v in got["source.out"].items())
    assert run["graph"]["record"]["ports"] == ["source.out", "gain.out"]
    assert run["edges"]["source.out -> gain.inp"]["delivered"] == ticks
