"""Graphs split over real processes talking over zenoh: same results, clean stops, crashes."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

import ultrafine.runtime.messages  # noqa: F401 - registers Scalar for decode
from ultrafine.runtime.recording.read import read_messages
from ultrafine.runtime.wire import decode

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]


def ultrafine(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=timeout)


def stats_of(values: list[float]) -> dict[str, float]:
    """What SignalStats (prefix out) reports for ``values``."""
    n = len(values)
    return {
        "out_count": n,
        "out_mean": sum(values) / n,
        "out_min": min(values),
        "out_max": max(values),
        "out_rms": math.sqrt(sum(v * v for v in values) / n),
    }


def test_split_graph_gives_the_metrics_of_the_one_process_graph(tmp_path, repo):
    one = tmp_path / "one"
    r1 = ultrafine("run", str(repo / "graphs/demo-one-process.yaml"), "--out", str(one), "--quiet")
    assert r1.returncode == 0, r1.stderr
    m1 = json.loads((one / "metrics.json").read_text())
    assert m1["out_count"] == 400
    two = tmp_path / "two"
    r2 = ultrafine("run", str(repo / "graphs/demo-two-process.yaml"), "--out", str(two), "--quiet",
                   "--record", "source.out", "--record", "gain.out")  # fmt: skip
    assert r2.returncode == 0, r2.stderr
    m2 = json.loads((two / "metrics.json").read_text())
    run = json.loads((two / "run.json").read_text())
    assert {b["process"] for b in run["blocks"].values()} == {"ground", "payload"}
    ticks, slips = run["blocks"]["source"]["calls"], run["blocks"]["source"]["cycle_slips"]
    delivered = run["edges"]["source.out -> gain.inp"]["delivered"]
    # whatever the load, nothing the source sent is lost between the processes
    assert delivered == ticks and m2["out_count"] == ticks
    got = {"source.out": {}, "gain.out": {}}
    for m in read_messages(two / "recording.mcap"):
        got[m.topic][m.log_time_us] = decode(m.data).value
    assert got["gain.out"].keys() == got["source.out"].keys() and len(got["gain.out"]) == ticks
    assert all(got["gain.out"][t] == 2.5 * v for t, v in got["source.out"].items())
    # the statistics process computed exactly what its input held
    want = stats_of([got["gain.out"][t] for t in sorted(got["gain.out"])])
    assert {k: m2[k] for k in want} == pytest.approx(want, rel=1e-12)
    print(f"\ntwo processes: {ticks} ticks, {slips} skipped on this machine")
    if slips == 0:  # every tick on time (an idle machine): the very same numbers
        assert ticks == 400 and m1 == m2


def _start(args: list[str], tmp_path) -> subprocess.Popen:
    return subprocess.Popen(CLI + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _children_of(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_every_process_and_keeps_results(tmp_path, repo, sig):
    out = tmp_path / "run"
    proc = _start(
        [
            "run",
            str(repo / "graphs/demo-two-process.yaml"),
            "--set",
            "duration_s=60",
            "--out",
            str(out),
            "--quiet",
        ],
        tmp_path,
    )
    try:
        _wait_for_line(proc, "processes running", timeout_s=60)
        children = _children_of(proc.pid)
        assert len(children) == 2
        time.sleep(1.0)
        t0 = time.monotonic()
        proc.send_signal(sig)
        proc.wait(timeout=10)
        assert time.monotonic() - t0 < 5.0
    finally:
        proc.kill()
    assert proc.returncode == 0
    for pid in children:
        assert not os.path.exists(f"/proc/{pid}") or _is_zombie(pid)
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "stopped"
    metrics = json.loads((out / "metrics.json").read_text())
    ticks = run["blocks"]["source"]["calls"]
    assert ticks > 0 and metrics["out_count"] == ticks  # what ran was kept and flushed


def _wait_for_line(proc: subprocess.Popen, text: str, timeout_s: float) -> None:
    """Read the process's stderr until a line contains ``text`` (the run has started)."""
    found = threading.Event()

    def read() -> None:
        for line in proc.stderr:
            if text in line:
                found.set()
                return

    threading.Thread(target=read, daemon=True).start()
    assert found.wait(timeout_s), f"no {text!r} on stderr within {timeout_s} s"


def _is_zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] == "Z"
    except OSError:
        return True


def test_single_process_realtime_run_stops_on_sigint(tmp_path, repo):
    out = tmp_path / "run"
    graph = tmp_path / "rt.yaml"
    graph.write_text(
        (repo / "graphs/demo-one-process.yaml")
        .read_text()
        .replace("clock: virtual", "clock: realtime")
    )
    proc = _start(
        ["run", str(graph), "--set", "duration_s=60", "--out", str(out), "--quiet"], tmp_path
    )
    try:
        _wait_for_line(proc, "1 process running", timeout_s=60)  # started, however loaded
        time.sleep(0.5)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        stop_s = time.monotonic() - t0
    finally:
        proc.kill()
    assert proc.returncode == 0
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "stopped" and 0 < run["graph_time_s"] < 60
    print(f"\nstopped {stop_s:.2f} s after SIGINT, at graph time {run['graph_time_s']:.2f} s")
    ticks = run["blocks"]["source"]["calls"]
    # what ran until the signal was kept: every tick the source made reached the statistics
    assert ticks > 0 and json.loads((out / "metrics.json").read_text())["out_count"] == ticks


def test_a_child_that_dies_is_reported_by_name(tmp_path):
    graph = tmp_path / "crash.yaml"
    graph.write_text(
        "clock: realtime\nduration_s: 30\nblocks:\n"
        "  - {name: src, type: SineSource, process: a}\n"
        "  - {name: victim, type: 'tests_blocks:Fail', process: b,"
        " params: {at_s: 0.5, how: sigkill}}\n"
        "  - {name: stats, type: SignalStats, process: a}\n"
        "connections:\n  - {from: src.out, to: [victim.inp, stats.inp]}\n"
    )
    out = tmp_path / "run"
    t0 = time.monotonic()
    result = ultrafine("run", str(graph), "--out", str(out), "--quiet", timeout=60)
    assert time.monotonic() - t0 < 20
    assert result.returncode == 1
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "failed"
    assert "process 'b' (blocks: victim) was killed by signal 9" in run["problems"]
    assert json.loads((out / "metrics.json").read_text())["signal_count"] > 10


def test_the_listening_line_comes_when_the_endpoint_takes_connections(tmp_path, repo):
    """The supervisor prints a child's endpoint once the child's session is open (the child
    says so): a script that connects on seeing the line is never refused. Before, the line
    came before the child had started, about 3 s early."""
    log = tmp_path / "stderr.log"
    args = CLI + ["run", str(repo / "graphs/demo-two-process.yaml"), "--set", "duration_s=1.5",
                  "--out", str(tmp_path / "run"), "--quiet"]  # fmt: skip
    with open(log, "w") as err:
        proc = subprocess.Popen(args, stderr=err, stdout=subprocess.DEVNULL)
    try:
        seen: dict[str, int] = {}
        deadline = time.monotonic() + 120
        while len(seen) < 2 and time.monotonic() < deadline and proc.poll() is None:
            for name, port in re.findall(
                r"process (\w+) zenoh listening on tcp/127\.0\.0\.1:(\d+)", log.read_text()
            ):
                if name not in seen:  # at once, as a script would
                    with socket.create_connection(("127.0.0.1", int(port)), timeout=5):
                        seen[name] = int(port)
            time.sleep(0.01)
        assert set(seen) == {"ground", "payload"}, log.read_text()
        assert proc.wait(timeout=120) == 0, log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
