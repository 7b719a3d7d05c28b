"""Graphs split over real processes talking over zenoh: same results, clean stops, crashes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

CLI = [sys.executable, "-m", "ultrafine.runtime.cli"]


def ultrafine(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=timeout)


def test_split_graph_gives_the_metrics_of_the_one_process_graph(tmp_path, repo):
    one = tmp_path / "one"
    r1 = ultrafine("run", str(repo / "graphs/demo-one-process.yaml"), "--out", str(one), "--quiet")
    assert r1.returncode == 0, r1.stderr
    m1 = json.loads((one / "metrics.json").read_text())
    assert m1["out_count"] == 400
    for attempt in range(3):  # a loaded machine may make the real-time source skip ticks
        two = tmp_path / f"two-{attempt}"
        r2 = ultrafine(
            "run", str(repo / "graphs/demo-two-process.yaml"), "--out", str(two), "--quiet"
        )
        assert r2.returncode == 0, r2.stderr
        m2 = json.loads((two / "metrics.json").read_text())
        run = json.loads((two / "run.json").read_text())
        assert {b["process"] for b in run["blocks"].values()} == {"ground", "payload"}
        ticks = run["blocks"]["source"]["calls"]
        delivered = run["edges"]["source.out -> gain.inp"]["delivered"]
        # whatever the load, nothing the source sent is lost between the processes
        assert delivered == ticks and m2["out_count"] == ticks
        if run["blocks"]["source"]["cycle_slips"] == 0:
            assert ticks == 400 and m1 == m2  # every tick on time: the very same numbers
            return
    pytest.fail(f"the real-time source slipped ticks in 3 runs (last: {ticks} of 400)")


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
    assert metrics["out_count"] >= 100  # 1 s at 200 Hz ran: stopped and flushed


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
        time.sleep(2.0)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=10)
    finally:
        proc.kill()
    assert proc.returncode == 0
    assert json.loads((out / "run.json").read_text())["status"] == "stopped"
    assert json.loads((out / "metrics.json").read_text())["out_count"] >= 20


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
