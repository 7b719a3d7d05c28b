"""Two hosts on this machine: network namespaces joined by a veth pair (tests of issue 7).

``two_hosts()`` makes namespaces ``uf<pid><n>j`` (the "jetson", 10.77.0.1/24) and
``...d`` (the "desktop", 10.77.0.2/24) with loopback up and a veth pair between them; no
route leaves them, and zenoh scouting is off, so no traffic goes anywhere else. Where
namespaces cannot be made (not root, no ``ip``) it falls back to two processes on
loopback with distinct ports and says so; link faults then cannot be injected.
"""

from __future__ import annotations

import itertools
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from ultrafine.runtime.hosts.netns import ADDRESSES, VethPair
from ultrafine.runtime.recording.read import RecordingError, read_messages

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]
JETSON_IP, DESKTOP_IP = ADDRESSES
_count = itertools.count()

#: A sine source and a gain on the jetson (two processes), statistics on the desktop.
TWO_HOSTS_GRAPH = """\
name: two-hosts
clock: realtime
seed: 7
duration_s: "${duration_s}"
vars:
  duration_s: 2.0
  lease_ms: 1000
  jetson_ip: 127.0.0.1
  desktop_ip: 127.0.0.1
  jetson_port: 7447
  desktop_port: 7448
hosts:
  jetson:
    listen: ["tcp/${jetson_ip}:${jetson_port}"]
    connect: ["tcp/${desktop_ip}:${desktop_port}"]
    lease_ms: "${lease_ms}"
  desktop:
    listen: ["tcp/${desktop_ip}:${desktop_port}"]
    connect: ["tcp/${jetson_ip}:${jetson_port}"]
    lease_ms: "${lease_ms}"
    record: true
blocks:
  - {name: source, type: SineSource, host: jetson,
     params: {rate_hz: 200.0, freq_hz: 3.0, noise_std: 0.1}}
  - {name: gain, type: Gain, host: jetson, process: control, params: {k: 2.5}}
  - {name: stats, type: SignalStats, host: desktop, params: {prefix: out}}
connections:
  - {from: source.out, to: gain.inp}
  - {from: gain.out, to: stats.inp}
record: [gain.out]
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class TwoHosts:
    """The jetson and desktop hosts: how to start commands in them and break their link."""

    def __init__(self) -> None:
        self.pair = None
        self.real = False
        self.why_not = ""
        try:
            self.pair = VethPair(f"uf{os.getpid() % 100000}{next(_count)}")
            self.real = True
        except (OSError, subprocess.SubprocessError) as exc:
            self.why_not = (getattr(exc, "stderr", None) or str(exc)).strip()
        if self.real:
            self.ns = {"jetson": self.pair.ns[0], "desktop": self.pair.ns[1]}
            self.dev = {"jetson": self.pair.dev[0], "desktop": self.pair.dev[1]}
            self.ip = {"jetson": JETSON_IP, "desktop": DESKTOP_IP}
            self.port = {"jetson": 7447, "desktop": 7447}
        else:
            self.ip = {"jetson": "127.0.0.1", "desktop": "127.0.0.1"}
            self.port = {"jetson": _free_port(), "desktop": _free_port()}

    def sets(self) -> list[str]:
        """The --set arguments pointing a graph's endpoints at these hosts."""
        return [
            "--set", f"jetson_ip={self.ip['jetson']}",
            "--set", f"desktop_ip={self.ip['desktop']}",
            "--set", f"jetson_port={self.port['jetson']}",
            "--set", f"desktop_port={self.port['desktop']}",
        ]  # fmt: skip

    def prefix(self, host: str) -> list[str]:
        return ["ip", "netns", "exec", self.ns[host]] if self.real else []

    def start(self, host: str, args: list[str], log: Path) -> subprocess.Popen:
        """Start ``ultrafine ARGS`` in ``host``'s namespace, output to ``log``."""
        out = open(log, "w")  # noqa: SIM115 - closed with the process by the caller's wait
        return subprocess.Popen(
            self.prefix(host) + CLI + args,
            stdout=out,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )

    def link(self, up: bool) -> None:
        """Take the veth link down (both ends) or bring it back."""
        self.pair.link(up)

    def netem(self, spec: list[str]) -> str | None:
        """Apply ``tc qdisc ... netem SPEC`` on both ends; None if done, else why not."""
        for host in ("jetson", "desktop"):
            r = subprocess.run(
                ["ip", "netns", "exec", self.ns[host], "tc", "qdisc", "replace", "dev",
                 self.dev[host], "root", "netem", *spec],
                capture_output=True, text=True, timeout=10,
            )  # fmt: skip
            if r.returncode != 0:
                return (r.stderr or r.stdout).strip()
        return None

    def close(self) -> None:
        if self.pair is not None:
            self.pair.close()


def stop(proc: subprocess.Popen, sig: int = signal.SIGTERM, timeout: float = 15.0) -> int:
    """Signal ``proc``'s process group and wait for it (SIGKILL after ``timeout``)."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        return proc.wait(timeout=5)


def wait_for(log: Path, text: str, proc: subprocess.Popen, timeout_s: float) -> float:
    """Wait until ``text`` is in ``log``; return the wall time it was seen. Fails clearly."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if text in log.read_text():
            return time.time()
        if proc.poll() is not None:
            raise AssertionError(f"exited {proc.returncode} before {text!r}:\n{log.read_text()}")
        time.sleep(0.05)
    raise AssertionError(f"no {text!r} within {timeout_s} s:\n{log.read_text()}")


def graph_t0_ns(log: Path, proc: subprocess.Popen, timeout_s: float) -> int:
    """The wall time (ns) of the host's graph time 0, from its "starting" line."""
    wait_for(log, "graph time 0 at wall ", proc, timeout_s)
    line = next(x for x in log.read_text().splitlines() if "graph time 0 at wall " in x)
    return int(round(float(line.split("graph time 0 at wall ")[1].split()[0]) * 1e9))


def longest_gap_s(times_us: list[int], start_us: float, end_us: float) -> float:
    """The longest stretch of [start, end] (graph us) without a sample, in s."""
    inside = [start_us] + sorted(t for t in times_us if start_us < t < end_us) + [end_us]
    return max(b - a for a, b in zip(inside, inside[1:], strict=False)) / 1e6


def wait_recorded(
    path: Path,
    topics: set[str],
    until: Callable[[list], bool],
    proc: subprocess.Popen,
    timeout_s: float,
    what: str,
) -> list:
    """Poll the live recording ``path`` (its recorder flushes every second) until
    ``until(messages of topics)`` holds; return those messages. Waits for what the run did,
    not for a fixed time: a loaded machine only makes it take longer."""
    deadline = time.monotonic() + timeout_s
    got: list = []
    while time.monotonic() < deadline:
        if path.exists():
            try:
                got = list(read_messages(path, topics))
            except RecordingError:
                got = []  # caught mid-write before the first chunk: try again
            if until(got):
                return got
        if proc.poll() is not None:
            raise AssertionError(f"the run exited {proc.returncode} before {what}")
        time.sleep(0.2)
    raise AssertionError(f"not {what} within {timeout_s} s ({len(got)} messages recorded)")


def kill_host(hosts: TwoHosts, host: str, proc: subprocess.Popen) -> None:
    """SIGKILL every process of ``host`` at once (its namespace's, or ``proc``'s group)."""
    pids = []
    if hosts.real:
        out = subprocess.run(
            ["ip", "netns", "pids", hosts.ns[host]], capture_output=True, text=True, timeout=10
        ).stdout
        pids = [int(p) for p in out.split()]
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    stop(proc, signal.SIGKILL)
