"""Faults across the link between two hosts (network namespaces joined by a veth pair).

The desktop-jetson graph runs split; killing the desktop leaves the Jetson's loop running
(and recording locally), killing the Jetson's perception process makes the stage hold
within its stated deadline. Measured figures are printed (pytest -s shows them).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest
from netns import TwoHosts, kill_host, stop, wait_for

import ultrafine.blocks.messages.stage  # noqa: F401 - registers StageState for decode
from ultrafine.blocks.stage.models import STATUS_HOLD
from ultrafine.runtime.recording_read import read_messages
from ultrafine.runtime.wire import decode

GRAPH = "graphs/desktop-jetson.yaml"
DEADLINE_MS = 250.0  # the stage's command deadline in these runs: 2.5 loop periods
LOOP_MS, STATE_MS = 100.0, 10.0  # one loop period, one stage-state period
HOLD_WITHIN_MS = DEADLINE_MS + LOOP_MS + 2 * STATE_MS  # the stated deadline for holding

pytestmark = pytest.mark.slow


@pytest.fixture
def hosts():
    h = TwoHosts()
    if not h.real:
        pytest.skip(f"no network namespaces here ({h.why_not}): link faults need them")
    yield h
    h.close()


def _start(hosts, repo, tmp_path, host: str, duration: float, extra=()) -> subprocess.Popen:
    args = [
        "run", str(repo / GRAPH), "--host", host, "--out", str(tmp_path / host), "--quiet",
        "--set", f"duration_s={duration}", "--set", "can_interface=virtual",
        "--set", "simulate_drive=true", "--set", f"can_channel=uf-{os.getpid()}-{tmp_path.name}",
        "--set", f"command_deadline_ms={DEADLINE_MS}",
    ]  # fmt: skip
    return hosts.start(host, args + hosts.sets() + list(extra), tmp_path / f"{host}.log")


def _states(path) -> list:
    return [decode(m.data) for m in read_messages(path, {"stage.state"})]


def test_killing_the_desktop_leaves_the_jetson_loop_running(hosts, repo, tmp_path):
    record = ["--record", "stage.state", "--record", "pid.command"]
    jetson = _start(hosts, repo, tmp_path, "jetson", 8.0, record)
    desktop = _start(hosts, repo, tmp_path, "desktop", 8.0)
    try:
        t_run = wait_for(tmp_path / "jetson.log", "processes running", jetson, 60)
        time.sleep(max(0.0, t_run + 3.0 - time.time()))
        t_kill = time.time_ns()
        kill_host(hosts, "desktop", desktop)
        assert jetson.wait(timeout=60) == 0, (tmp_path / "jetson.log").read_text()
    finally:
        stop(jetson)
        stop(desktop)
    run = json.loads((tmp_path / "jetson" / "run.json").read_text())
    kill_us = (t_kill - run["t0_wall_ns"]) / 1e3
    assert run["status"] == "ok" and run["graph_time_s"] == pytest.approx(8.0, abs=0.05)
    assert {"what": "host desktop", "alive": False} in [
        {k: e[k] for k in ("what", "alive")} for e in run["link_events"]
    ]
    pid_calls = run["blocks"]["pid"]["calls"]
    assert pid_calls >= 0.8 * 8.0 * 1000 / LOOP_MS, pid_calls  # the loop ran to its end
    rec = tmp_path / "jetson" / "recording.mcap"  # recorded locally
    after = [s for s in _states(rec) if s.t_us > kill_us + 500_000]
    assert len(after) > 100, "the stage state stopped coming after the desktop went"
    cmds = [decode(m.data).t_us for m in read_messages(rec, {"pid.command"})]
    rate_before = sum(1 for t in cmds if t < kill_us) / (kill_us / 1e6)
    rate_after = sum(1 for t in cmds if t > kill_us) / (8.0 - kill_us / 1e6)
    print(f"\ndesktop killed at {kill_us / 1e6:.2f} s; jetson pid calls {pid_calls}, stage "
          f"commands {rate_before:.1f}/s before, {rate_after:.1f}/s after")  # fmt: skip
    assert rate_after >= 0.6 * rate_before > 0, "the loop slowed down without the desktop"


def _children(pid: int) -> dict[str, int]:
    """The worker processes below ``pid`` (``ip netns exec`` may fork once), by process."""
    out = subprocess.run(["ps", "-ww", "-eo", "pid=,ppid=,args="], capture_output=True, text=True)
    rows = [line.split(None, 2) for line in out.stdout.splitlines()]
    parent = {int(r[0]): int(r[1]) for r in rows}
    found = {}
    for child, _ppid, args in rows:
        p = int(child)
        while p > 1 and p != pid:
            p = parent.get(p, 1)
        if p == pid and ".job-" in args:
            found[args.rsplit(".job-", 1)[1].removesuffix(".json")] = int(child)
    return found


def test_killing_the_jetson_perception_makes_the_stage_hold_in_time(hosts, repo, tmp_path):
    jetson = _start(hosts, repo, tmp_path, "jetson", 7.0, ["--record", "stage.state"])
    desktop = _start(hosts, repo, tmp_path, "desktop", 7.0)
    try:
        t_run = wait_for(tmp_path / "jetson.log", "processes running", jetson, 60)
        time.sleep(max(0.0, t_run + 3.0 - time.time()))
        perception = _children(jetson.pid)["perception"]
        t_kill = time.time_ns()
        os.kill(perception, signal.SIGKILL)
        assert jetson.wait(timeout=60) == 1  # a process died: the run says so
        assert desktop.wait(timeout=60) == 0, (tmp_path / "desktop.log").read_text()
    finally:
        stop(jetson)
        stop(desktop)
    run = json.loads((tmp_path / "jetson" / "run.json").read_text())
    assert any("perception" in p and "signal 9" in p for p in run["problems"]), run["problems"]
    kill_us = (t_kill - run["t0_wall_ns"]) / 1e3
    states = _states(tmp_path / "jetson" / "recording.mcap")
    before = [s for s in states if kill_us - 1_500_000 < s.t_us < kill_us]
    assert any(not s.status & STATUS_HOLD for s in before), "the loop never ran before the kill"
    held = [s.t_us for s in states if s.t_us > kill_us and s.status & STATUS_HOLD]
    assert held, "the stage never held after its upstream died"
    hold_ms = (held[0] - kill_us) / 1e3
    print(f"\nperception killed at {kill_us / 1e6:.2f} s graph time; stage held after "
          f"{hold_ms:.0f} ms (stated deadline {HOLD_WITHIN_MS:.0f} ms)")  # fmt: skip
    assert hold_ms <= HOLD_WITHIN_MS
    last = [s for s in states if s.t_us > held[0]]
    assert all(s.status & STATUS_HOLD for s in last), "the stage left hold without commands"
