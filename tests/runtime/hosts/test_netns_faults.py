"""Faults across the link between two hosts (network namespaces joined by a veth pair).

The desktop-jetson graph runs split; killing the desktop leaves the Jetson's loop running
(and recording locally), killing the Jetson's perception process makes the stage hold
within its stated deadline. Measured figures are printed (pytest -s shows them).

Each test waits for what the run shows in its live recording (the loop running, commands
after the kill, the stage holding) and then stops the run, instead of sleeping for fixed
times: on a loaded machine the same steps only take longer. Rates are compared with the
same run's own rate before the fault, never with a nominal figure.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest
from netns import TwoHosts, kill_host, stop, wait_for, wait_recorded

import ultrafine.blocks.messages.pointing  # noqa: F401 - registers PointingAssessment
import ultrafine.blocks.messages.stage  # noqa: F401 - registers StageState for decode
from ultrafine.drivers.stage_models import STATUS_HOLD
from ultrafine.runtime.recording.read import read_messages
from ultrafine.runtime.wire import decode

GRAPH = "graphs/desktop-jetson.yaml"
DEADLINE_MS = 250.0  # the stage's command deadline in these runs: 2.5 loop periods
LOOP_MS, STATE_MS = 100.0, 10.0  # one loop period, one stage-state period
HOLD_WITHIN_MS = DEADLINE_MS + LOOP_MS + 2 * STATE_MS  # the stated deadline for holding
LONG_S = 300.0  # graph time asked for: each run is stopped once it has shown what is tested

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
    record = ["--record", "stage.state", "--record", "pid.command",
              "--record", "self_assessment.assessment"]  # fmt: skip
    jetson = _start(hosts, repo, tmp_path, "jetson", LONG_S, record)
    desktop = _start(hosts, repo, tmp_path, "desktop", LONG_S)
    rec = tmp_path / "jetson" / "recording.mcap"
    try:
        wait_for(tmp_path / "jetson.log", "processes running", jetson, 120)
        # commands come at up to the 10 Hz loop rate, fewer where a window found no field:
        # a rate is measured over seconds (30 commands), before the kill as after it
        seen = wait_recorded(rec, {"pid.command"}, lambda m: len(m) >= 30, jetson, 120,
                             "30 stage commands recorded")  # fmt: skip
        t_kill = time.time_ns()
        kill_host(hosts, "desktop", desktop)
        # the recorder lags by up to a second: 40 more is at least 30 sent after the kill
        wait_recorded(rec, {"pid.command"}, lambda m: len(m) >= len(seen) + 40, jetson, 120,
                      "40 more stage commands after the desktop was killed")  # fmt: skip
        assert stop(jetson, signal.SIGINT, timeout=30) == 0, (tmp_path / "jetson.log").read_text()
    finally:
        stop(jetson)
        stop(desktop)
    run = json.loads((tmp_path / "jetson" / "run.json").read_text())
    kill_us = (t_kill - run["t0_wall_ns"]) / 1e3
    assert run["status"] == "stopped"  # by our SIGINT, not by a failure
    assert {"what": "host desktop", "alive": False} in [
        {k: e[k] for k in ("what", "alive")} for e in run["link_events"]
    ]
    cmds = [decode(m.data).t_us for m in read_messages(rec, {"pid.command"})]
    before = [t for t in cmds if t < kill_us]
    after = [t for t in cmds if t > kill_us]
    states = [s for s in _states(rec) if s.t_us > kill_us + 500_000]
    # rates from the run itself: the loop's own pace before the kill, on the same machine
    rate_before = (len(before) - 1) / ((before[-1] - before[0]) / 1e6)
    rate_after = len(after) / ((after[-1] - kill_us) / 1e6)
    print(f"\ndesktop killed at {kill_us / 1e6:.2f} s; stage commands {rate_before:.1f}/s "
          f"before ({len(before)}), {rate_after:.1f}/s after ({len(after)}); jetson pid calls "
          f"{run['blocks']['pid']['calls']}")  # fmt: skip
    assert len(after) >= 30, "the loop stopped when the desktop went"
    assert len(states) >= 20, "the stage state stopped coming after the desktop went"
    assert rate_after >= 0.6 * rate_before, "the loop slowed down without the desktop"
    # the loop's own estimate of its error is the Jetson's: it goes on without the desktop
    own = [decode(m.data) for m in read_messages(rec, {"self_assessment.assessment"})]
    late = [a for a in own if a.t_us > kill_us + 1_000_000]
    assert late and all(0 < a.sigma_x_self_arcsec < 100 for a in late)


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


def _running(states: list, n: int = 10) -> bool:
    """The last ``n`` recorded stage states follow commands (none holds): the loop runs."""
    last = [decode(m.data) for m in states[-n:]]
    return len(last) == n and not any(s.status & STATUS_HOLD for s in last)


def _held(states: list, n: int = 50) -> bool:
    """The last ``n`` recorded stage states (0.5 s at 100 Hz) all hold."""
    last = [decode(m.data) for m in states[-n:]]
    return len(last) == n and all(s.status & STATUS_HOLD for s in last)


def test_killing_the_jetson_perception_makes_the_stage_hold_in_time(hosts, repo, tmp_path):
    jetson = _start(hosts, repo, tmp_path, "jetson", LONG_S, ["--record", "stage.state"])
    desktop = _start(hosts, repo, tmp_path, "desktop", LONG_S)
    rec = tmp_path / "jetson" / "recording.mcap"
    try:
        wait_for(tmp_path / "jetson.log", "processes running", jetson, 120)
        wait_recorded(rec, {"stage.state"}, _running, jetson, 120, "the loop running")
        perception = _children(jetson.pid)["perception"]
        t_kill = time.time_ns()
        os.kill(perception, signal.SIGKILL)
        wait_recorded(rec, {"stage.state"}, _held, jetson, 120, "the stage holding")
        assert stop(jetson, signal.SIGINT, timeout=30) == 1  # a process died: the run says so
        assert stop(desktop, signal.SIGINT, timeout=30) == 0, (tmp_path / "desktop.log").read_text()
    finally:
        stop(jetson)
        stop(desktop)
    run = json.loads((tmp_path / "jetson" / "run.json").read_text())
    assert any("perception" in p and "signal 9" in p for p in run["problems"]), run["problems"]
    kill_us = (t_kill - run["t0_wall_ns"]) / 1e3
    states = _states(rec)
    ran = [s.t_us for s in states if s.t_us < kill_us and not s.status & STATUS_HOLD]
    assert ran, "the loop never ran before the kill"
    held = [s.t_us for s in states if s.t_us > kill_us and s.status & STATUS_HOLD]
    assert held, "the stage never held after its upstream died"
    hold_ms = (held[0] - kill_us) / 1e3
    print(f"\nperception killed at {kill_us / 1e6:.2f} s graph time (stage last followed a "
          f"command {(kill_us - ran[-1]) / 1e3:.0f} ms before); stage held after {hold_ms:.0f} ms "
          f"(stated deadline {HOLD_WITHIN_MS:.0f} ms)")  # fmt: skip
    assert hold_ms <= HOLD_WITHIN_MS
    last = [s for s in states if s.t_us > held[0]]
    assert all(s.status & STATUS_HOLD for s in last), "the stage left hold without commands"
