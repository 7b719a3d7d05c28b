"""Fault row 12: a process of a multi-process graph hangs (alive, no progress: a handler
that never returns). The supervisor's watch on its heartbeat declares it hung after the
process's ``hang_timeout_s``, names the process and the block it is stuck in, kills it
and restarts it under its ``restarts`` policy; meanwhile the stage in the other process
holds still (and reports HOLD once the last command's time-to-live has run out); a hang
past the cap fails the run by name. Real processes over zenoh on loopback, real time;
the bounds allow for a loaded machine."""

from __future__ import annotations

import re

import numpy as np
import pytest

from ultrafine.drivers.stage_models import STATUS_HOLD
from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.runtime.loading.problems import GraphError
from ultrafine.runtime.processes.hang_watch import Heartbeat

HANG_TIMEOUT_S = 1.0

GRAPH = """\
clock: realtime
duration_s: 15
processes:
  control: {{restarts: 1, restart_backoff_s: 0.2, hang_timeout_s: {timeout}}}
  actuator: {{hang_timeout_s: 2.0}}
blocks:
  - {{name: est, type: 'fault_blocks:Estimates', process: control, params: {{rate_hz: 20}}}}
  - {{name: pid, type: PointingPid, process: control, params: {{kp: 0.2}}}}
  - {{name: hang, type: 'fault_blocks:Hang', process: control, params: {{hang_after_s: 1.0}}}}
  - {{name: stage, type: SimulatedStage, process: actuator, params: {{rate_hz: 100}}}}
  - {{name: log, type: 'fault_blocks:StageLog', process: actuator}}
connections:
  - {{from: est.out, to: [pid.estimate, hang.inp]}}
  - {{from: pid.command, to: stage.command}}
  - {{from: stage.state, to: log.inp}}
"""


def test_a_hung_process_is_named_killed_restarted_and_capped(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(GRAPH.format(timeout=HANG_TIMEOUT_S))
    run_json = run_graph(load_graph(path), tmp_path / "run", quiet=True).run
    # hung, restarted once; the restarted process hung too: past the cap, the run fails
    assert run_json["status"] == "failed"
    events = run_json["restarts"]
    assert [(e["process"], e["reason"], e["restarted"]) for e in events] == [
        ("control", "hung", True),
        ("control", "hung", False),
    ]
    for event in events:  # named: the process, its blocks, the block it is stuck in
        assert "process 'control' (blocks: est, pid, hang) hung" in event["why"]
        assert "block 'hang' stuck in check" in event["why"]
        stalled_s = float(re.search(r"no progress for ([0-9.]+) s", event["why"])[1])
        assert HANG_TIMEOUT_S <= stalled_s < HANG_TIMEOUT_S + 1.0  # detected in time
    assert any("'control'" in p and "hung" in p for p in run_json["problems"])
    assert not any("'actuator'" in p for p in run_json["problems"])  # busy, never hung

    hung_s = np.loadtxt(tmp_path / "run" / ".hung-hang", ndmin=1) / 1e6
    assert hung_s.size == 2  # each life hung once
    log = np.loadtxt(tmp_path / "run" / "stage.csv", delimiter=",")
    t_s, x, status = log[:, 0] / 1e6, log[:, 1], log[:, 2].astype(int)
    moving = t_s[1:][np.abs(np.diff(x)) > 1e-9]
    assert moving[moving < hung_s[0]].size  # it was commanded before the hang
    resumed_s = moving[moving > hung_s[0] + 0.1][0]  # the restarted controller's commands
    # not before the hang was declared and the backoff waited; a fresh process is quick
    assert hung_s[0] + HANG_TIMEOUT_S + 0.2 < resumed_s < hung_s[0] + HANG_TIMEOUT_S + 5.0
    outage = (t_s > hung_s[0] + 0.1) & (t_s < resumed_s - 0.02)
    assert np.ptp(x[outage]) < 1e-9  # not a nanometre while the controller hung
    # the last command's time-to-live (the PID's 1 s) ran out during the outage: HOLD
    expired = outage & (t_s > hung_s[0] + 1.05)
    assert expired.any() and np.all(status[expired] & STATUS_HOLD)
    assert not np.any(status[(t_s > 0.5) & (t_s < hung_s[0])] & STATUS_HOLD)


def test_the_heartbeat_rule_on_its_own():
    beat = Heartbeat()
    assert beat.hung(100.0, 1.0) is None  # not started: not watched
    beat.started(10.0)
    beat.beat({"progress": 5, "current": None}, 10.5)
    assert beat.hung(11.4, 1.0) is None
    assert "no block handler running" in beat.hung(11.5, 1.0)
    beat.beat({"progress": 5, "current": ["b", "on_x", 0.7]}, 11.6)  # no progress: still hung
    assert "block 'b' stuck in on_x (0.7 s" in beat.hung(11.6, 1.0)
    beat.beat({"progress": 6, "current": None}, 11.7)  # progress again
    assert beat.hung(12.6, 1.0) is None and beat.hung(12.7, None) is None
    beat.beat({"progress": 6, "stopping": True}, 11.8)  # its run ended: not watched
    assert beat.hung(99.0, 1.0) is None


def test_a_bad_hang_timeout_is_a_clear_error(tmp_path):
    (tmp_path / "g.yaml").write_text(GRAPH.format(timeout="'soon'"))
    with pytest.raises(GraphError) as err:
        load_graph(tmp_path / "g.yaml")
    assert "process 'control': hang_timeout_s must be a number of seconds in (0, 3600]" in str(
        err.value
    )
