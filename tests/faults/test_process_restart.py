"""Fault row 12: a process of a multi-process graph dies (SIGKILL, or a block raises).
The supervisor reports it by process and block names and restarts it under the
process's policy (``restarts``, a doubling backoff), at most that many times; meanwhile
the stage in the other process holds its last absolute target. Real processes over
zenoh on loopback, real time; the bounds allow for a loaded machine."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.runtime.loading.problems import GraphError

GRAPH = """\
clock: realtime
duration_s: {duration}
processes:
  control: {{restarts: {restarts}, restart_backoff_s: 0.2}}
blocks:
  - {{name: est, type: 'fault_blocks:Estimates', process: control, params: {{rate_hz: 20}}}}
  - {{name: pid, type: PointingPid, process: control, params: {{kp: 0.2}}}}
  - {{name: crash, type: 'fault_blocks:{crash}', process: control, params: {{at_s: 1.0}}}}
  - {{name: stage, type: SimulatedStage, process: actuator, params: {{rate_hz: 100}}}}
  - {{name: log, type: 'fault_blocks:StageLog', process: actuator}}
connections:
  - {{from: est.out, to: [pid.estimate, crash.inp]}}
  - {{from: pid.command, to: stage.command}}
  - {{from: stage.state, to: log.inp}}
"""


def run(tmp_path, crash: str, restarts: int, duration: float = 6.0):
    path = tmp_path / "g.yaml"
    path.write_text(GRAPH.format(duration=duration, restarts=restarts, crash=crash))
    return run_graph(load_graph(path), tmp_path / "run", quiet=True).run


def test_a_killed_process_is_named_restarted_and_the_stage_holds_meanwhile(tmp_path):
    run_json = run(tmp_path, "CrashOnce", restarts=2)
    assert run_json["status"] == "ok", run_json["problems"]
    (event,) = run_json["restarts"]
    assert event["process"] == "control" and event["restarted"]
    assert set(event["blocks"]) == {"est", "pid", "crash"} and "signal 9" in event["why"]
    log = np.loadtxt(tmp_path / "run" / "stage.csv", delimiter=",")
    t_s, x = log[:, 0] / 1e6, log[:, 1]
    crashed_s = int((tmp_path / "run" / ".crashed-crash").read_text()) / 1e6
    moving = np.flatnonzero(np.abs(np.diff(x)) > 1e-9)
    before = t_s[moving[moving < np.searchsorted(t_s, crashed_s + 0.05)]]
    after = t_s[moving[t_s[moving] > crashed_s + 0.3]]
    # the stage moved until the crash, held still through the outage, moved again
    assert before.size and after.size
    outage_s = after[0] - crashed_s
    assert 0.3 < outage_s < 4.0  # backoff 0.2 s, a fresh process, zenoh matching
    held = (t_s > crashed_s + 0.15) & (t_s < after[0] - 0.02)
    assert np.ptp(x[held]) < 1e-9  # not a nanometre while nobody commanded it


def test_restarts_are_capped_then_the_run_fails_by_name(tmp_path):
    # Fail raises every time after at_s: one restart, the second death ends the run
    run_json = run(tmp_path, "CrashEvery", restarts=1, duration=5.0)
    assert run_json["status"] == "failed"
    events = run_json["restarts"]
    assert [e["restarted"] for e in events] == [True, False]
    assert "block 'crash' failed in check: RuntimeError: injected crash" in events[0]["why"]
    assert any("process 'control'" in p and "exited 1" in p for p in run_json["problems"])
    assert json.loads((tmp_path / "run" / "run.json").read_text())["restarts"] == events


def test_a_bad_restart_policy_is_a_clear_error(tmp_path):
    text = GRAPH.format(duration=1, restarts=-1, crash="CrashOnce").replace("0.2}", "'x'}")
    (tmp_path / "g.yaml").write_text(text)
    with pytest.raises(GraphError) as err:
        load_graph(tmp_path / "g.yaml")
    assert "process 'control': restarts must be 0 .. 100" in str(err.value)
    assert "process 'control': restart_backoff_s must be a number of seconds" in str(err.value)
