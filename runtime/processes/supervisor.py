"""Starts and supervises the processes of a multi-process graph.

Every process is a child (``python -m ultrafine.runtime.processes.worker``) in its own session, so a
Ctrl-C reaches the supervisor alone, which stops the children in order: ``stop`` on their
stdin, then SIGTERM, then SIGKILL after a grace period. A child that dies is reported by
name and ends the run with a failure, unless its process may be restarted
(``restarts:`` under ``processes:``, runtime/processes/restart_policy.py). A child that is alive
but makes no progress for its process's ``hang_timeout_s`` is hung
(runtime/processes/hang_watch.py): named with the block it is stuck in, killed, and restarted or
not under the same policy.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ultrafine.runtime.graph import Graph
from ultrafine.runtime.processes.hang_watch import Heartbeat, heartbeat_s
from ultrafine.runtime.processes.restart_policy import RestartPolicy

GRACE_S = 3.0


def free_loopback_endpoint() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def plan_endpoints(graph: Graph) -> dict[str, tuple[list[str], list[str]]]:
    """(listen, connect) per process: explicit settings win, else loopback, all to all."""
    listen = {p.name: p.listen or [free_loopback_endpoint()] for p in graph.processes.values()}
    plan = {}
    for p in graph.processes.values():
        connect = p.connect or [
            ep for other, eps in listen.items() if other != p.name for ep in eps
        ]
        plan[p.name] = (listen[p.name], connect)
    return plan


class Child:
    """One supervised process and what it has said on its status pipe."""

    def __init__(
        self, name: str, proc: subprocess.Popen, status_r: int, blocks: list[str], where: str
    ):
        self.name, self.proc, self.blocks = name, proc, blocks
        self.where = where  # its endpoints, said once its session is open
        self.ready = threading.Event()
        self.unmatched: list[str] = []  # publishers without a subscriber at the start
        self.report: dict[str, Any] | None = None
        self.error: str | None = None
        self.progress: dict[str, Any] = {}
        self.beat = Heartbeat()
        self.hung: str | None = None  # why it was killed as hung
        self._reader = threading.Thread(target=self._read, args=(status_r,), daemon=True)
        self._reader.start()

    def _read(self, fd: int) -> None:
        with os.fdopen(fd, "rb") as stream:
            for raw in stream:
                try:
                    event = json.loads(raw)
                except ValueError:
                    continue
                kind = event.get("event")
                if kind == "listening":  # its session is open: its endpoint takes connections
                    print(f"ultrafine: process {self.name} zenoh {self.where}", file=sys.stderr,
                          flush=True)  # fmt: skip
                elif kind == "ready":
                    self.unmatched = event.get("unmatched", [])
                    self.ready.set()
                elif kind == "progress":
                    self.progress = event
                    self.beat.beat(event, time.monotonic())
                elif kind == "done":
                    self.report = event["report"]
                elif kind == "error":
                    self.error = event["message"]
        self.ready.set()  # the pipe closed: the child is gone, stop waiting for it

    def send(self, line: str) -> None:
        try:
            self.proc.stdin.write(line + "\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError, ValueError):
            pass

    def go(self, t0_ns: int, offset_ns: int) -> None:
        """Start its clock: from now on its heartbeat must show progress."""
        self.beat.started(time.monotonic())
        self.send(f"go {t0_ns} {offset_ns}")

    def check_hung(self, timeout_s: float | None) -> bool:
        """Kill it when it has made no progress for ``timeout_s``; True when it was."""
        why = None if self.hung else self.beat.hung(time.monotonic(), timeout_s)
        if why is None or self.proc.poll() is not None:
            return False
        self.hung = f"process {self.name!r} (blocks: {', '.join(self.blocks)}) {why}"
        print(f"ultrafine: {self.hung}: killed", file=sys.stderr, flush=True)
        self.proc.kill()
        self.proc.wait()
        return True

    def describe_exit(self) -> str:
        if self.hung:
            return self.hung
        code = self.proc.returncode
        how = f"was killed by signal {-code}" if code is not None and code < 0 else f"exited {code}"
        return f"process {self.name!r} (blocks: {', '.join(self.blocks)}) {how}"

    def finish(self) -> None:
        self._reader.join(timeout=2.0)


def run_processes(
    graph: Graph,
    job_base: dict[str, Any],
    out_dir: Path,
    stop_requested: Callable[[], bool],
    on_progress: Callable[[float, int], None] | None = None,
    extra_connect: list[str] | None = None,
    *,
    plan: dict[str, tuple[list[str], list[str]]] | None = None,
    start: Callable[[list[Child]], tuple[int, int]] | None = None,
    keep_going: bool = False,
    ready_timeout_s: float = 60.0,
    restarts: RestartPolicy | None = None,
) -> tuple[list[dict[str, Any]], list[str]]:
    """Run every process of ``graph`` as a child; return (reports, problems).
    ``extra_connect``: endpoints every child also connects to (the supervisor's recorder).
    A host of a distributed graph (runtime/hosts/run.py) gives its own ``plan`` (its
    processes only), ``start`` (the handshake with the other hosts: returns t0 in this
    host's monotonic ns and the clock offset, or raises RuntimeError) and ``keep_going``
    (a child that dies is reported, the others run on). A child that dies is restarted
    as its process's ``restarts`` allow (``restarts``: the policy, whose ``events`` the
    caller reports)."""
    restarts = restarts if restarts is not None else RestartPolicy(graph.processes)
    plan = {
        name: (listen, connect + list(extra_connect or []))
        for name, (listen, connect) in (plan or plan_endpoints(graph)).items()
    }
    children: list[Child] = []
    problems: list[str] = []
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        for name, (listen, connect) in plan.items():
            children.append(_spawn(graph, name, listen, connect, job_base, out_dir))
        deadline = time.monotonic() + ready_timeout_s
        for child in children:
            while not child.ready.wait(0.05):
                if stop_requested() or time.monotonic() > deadline:
                    break
        for child in children:
            if child.error or child.proc.poll() is not None:
                problems.append(child.error or child.describe_exit() + " before the start")
        if problems or stop_requested():
            return [], problems or ["stopped before the start"]
        t0_ns, offset_ns = time.monotonic_ns() + 50_000_000, 0  # all start on the same tick
        if start is not None:
            try:
                t0_ns, offset_ns = start(children)
            except RuntimeError as exc:
                return [], [str(exc)]
        for child in children:
            child.go(t0_ns, offset_ns)
        print(f"ultrafine: {len(children)} processes running", file=sys.stderr, flush=True)
        gone: set[str] = set()
        while True:
            if stop_requested():
                break
            for child in children:
                if child.name not in gone:
                    child.check_hung(graph.processes[child.name].hang_timeout_s)
            dead = [c for c in children if c.proc.poll() is not None]
            for child in dead:
                if child.name in gone:
                    continue
                child.finish()
                failed = child.proc.returncode != 0 or child.report is None
                if failed and not stop_requested():
                    new = _restart(child, restarts, stop_requested, ready_timeout_s)
                    if new is not None:
                        args = (graph, child.name, *plan[child.name], job_base, out_dir)
                        children[children.index(child)] = fresh = _spawn(*args)
                        if _wait_ready(fresh, stop_requested, ready_timeout_s):
                            fresh.go(t0_ns, offset_ns)
                        elif fresh.proc.poll() is None:
                            fresh.proc.kill()  # never ready: dead, for the next look
                        continue
                gone.add(child.name)
                if failed:
                    problems.append(child.describe_exit())
                    if keep_going and len(gone) < len(children):
                        print(f"ultrafine: {problems[-1]}; the others run on", file=sys.stderr)
            if (problems and not keep_going) or len(gone) == len(children):
                break
            if on_progress is not None:
                times = [c.progress.get("graph_time_s", 0.0) for c in children]
                on_progress(min(times), sum(c.progress.get("messages", 0) for c in children))
            time.sleep(0.1)
    finally:
        _stop_all(children)
    for child in children:
        if child.report is None and child.proc.returncode not in (0, None):
            msg = child.describe_exit()
            if msg not in problems:
                problems.append(msg)
    return [c.report for c in children if c.report is not None], problems


def _restart(child: Child, policy: RestartPolicy, stop_requested, timeout_s: float):
    """Whether to restart a dead child: waits its backoff (stoppable); True or None."""
    why = child.describe_exit()
    failures = (child.report or {}).get("failures") or []
    if failures:
        why += f" ({failures[0]})"
    wait_s = policy.next_wait_s(child.name)
    reason = "hung" if child.hung else "died"
    line = policy.record(child.name, child.blocks, why, wait_s, reason=reason)
    print(f"ultrafine: {line}", file=sys.stderr)
    if wait_s is None:
        return None
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        if stop_requested():
            return None
        time.sleep(0.02)
    return True


def _wait_ready(child: Child, stop_requested, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not child.ready.wait(0.05):
        if stop_requested() or time.monotonic() > deadline:
            return False
    return child.error is None and child.proc.poll() is None


def _spawn(
    graph: Graph,
    name: str,
    listen: list[str],
    connect: list[str],
    job_base: dict[str, Any],
    out_dir: Path,
) -> Child:
    status_r, status_w = os.pipe()
    job = {
        **job_base,
        "process": name,
        "listen": listen,
        "connect": connect,
        "status_fd": status_w,
        "out_dir": str(out_dir),
        "heartbeat_s": heartbeat_s(graph.processes[name].hang_timeout_s),
    }
    job_path = out_dir / f".job-{name}.json"
    job_path.write_text(json.dumps(job))
    proc = subprocess.Popen(
        [sys.executable, "-m", "ultrafine.runtime.processes.worker", str(job_path)],
        stdin=subprocess.PIPE,
        text=True,
        pass_fds=(status_w,),
        start_new_session=True,
    )
    os.close(status_w)
    where = f"listening on {', '.join(listen)}" if listen else f"via {', '.join(connect)}"
    return Child(name, proc, status_r, [b.name for b in graph.blocks_in(name)], where)


def _stop_all(children: list[Child]) -> None:
    for child in children:
        child.send("stop")
    deadline = time.monotonic() + GRACE_S
    for child in children:
        try:
            child.proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            child.proc.terminate()
    for child in children:
        try:
            child.proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            child.proc.kill()
            child.proc.wait()
        if child.proc.stdin:
            try:
                child.proc.stdin.close()
            except OSError:
                pass
        child.finish()
        try:
            os.unlink(Path(child.proc.args[-1]))
        except OSError:
            pass
