"""Entry point of one child process of a multi-process run (started by the supervisor).

Protocol with the supervisor: the job comes as a JSON file named on the command line;
the child writes JSON lines to the status pipe (``listening`` once its zenoh session is open,
``ready``, ``progress``, ``done``) and
reads ``go <t0_ns> [<clock offset ns>]`` then, at any time, ``stop`` from its stdin. End
of stdin (the supervisor died) stops the run too, so no child outlives its supervisor.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from ultrafine.runtime.execution.engine import ProcessEngine
from ultrafine.runtime.hosts.keys import alive_key
from ultrafine.runtime.loading.loader import GraphError, load_graph
from ultrafine.runtime.transport import ZenohTransport


def _emit(fd: int, event: dict[str, Any]) -> None:
    data = (json.dumps(event) + "\n").encode()
    while data:
        data = data[os.write(fd, data) :]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    job = json.loads(Path(argv[0]).read_text())
    fd = job["status_fd"]
    try:
        graph = load_graph(
            job["graph_path"],
            job["overrides"],
            job["seed"],
            job["duration_s"],
            extra_expose=job.get("expose", []),
        )
    except GraphError as exc:
        _emit(fd, {"event": "error", "message": str(exc)})
        return 2
    transport = ZenohTransport(
        job["listen"], job["connect"], job.get("mode", "peer"), lease_ms=job.get("lease_ms")
    )
    _emit(fd, {"event": "listening"})  # the supervisor says so now, not before it is true
    engine = None
    try:
        engine = _build(graph, job, transport, fd)
        if engine is None:
            return 1
        for block in engine.specs.values():  # seen by the other hosts (docs/deployment.md)
            if block.host is not None:
                transport.announce(alive_key(graph, block.host, block.name))
        unmatched = transport.wait_matched(job.get("match_timeout_s", 20.0), job.get("match_keys"))
        _emit(fd, {"event": "ready", "unmatched": unmatched})
        line = sys.stdin.readline().split()
        if not line or line[0] != "go":
            return 0
        engine.clock.t0_ns = int(line[1])
        engine.clock_offset_ns = int(line[2]) if len(line) > 2 else 0
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda s, _f: engine.scheduler.request_stop(signal.Signals(s).name))
        threading.Thread(target=_watch_stdin, args=(engine,), daemon=True).start()
        beat_s = job.get("heartbeat_s", 0.5)
        threading.Thread(target=_progress, args=(engine, fd, beat_s), daemon=True).start()
        while time.monotonic_ns() < engine.clock.t0_ns:
            time.sleep(0.001)
        engine.run(job["duration_s"])
        _emit(fd, {"event": "done", "report": engine.report()})
        return 1 if engine.failures else 0
    finally:
        if engine is not None:
            engine.stop_blocks()
        transport.close()


def _build(graph: Any, job: dict, transport: ZenohTransport, fd: int) -> ProcessEngine | None:
    try:
        return ProcessEngine(
            graph,
            job["process"],
            Path(job["out_dir"]),
            transport=transport,
            handler_deadline_ms=job.get("handler_deadline_ms", 100.0),
        )
    except Exception as exc:  # a block constructor failed: already printed by the engine
        _emit(fd, {"event": "error", "message": str(exc)})
        return None


def _watch_stdin(engine: ProcessEngine) -> None:
    for line in sys.stdin:
        if line.strip() == "stop":
            break
    engine.scheduler.request_stop("stopped by the supervisor")


def _progress(engine: ProcessEngine, fd: int, period_s: float) -> None:
    """The heartbeat (runtime/processes/hang_watch.py): graph time, messages, the scheduler's
    progress count and the block handler running; a last one says it is stopping."""
    while engine.scheduler.stop_reason is None:
        time.sleep(period_s)
        _emit(fd, _heartbeat(engine))
    _emit(fd, {**_heartbeat(engine), "stopping": True})


def _heartbeat(engine: ProcessEngine) -> dict[str, Any]:
    current = engine.current
    if current is not None:
        current = [current[0], current[1], (time.perf_counter_ns() - current[2]) / 1e9]
    return {
        "event": "progress",
        "graph_time_s": engine.clock.now_s(),
        "messages": engine.messages_delivered(),
        "progress": engine.scheduler.cycles + engine.scheduler.executed,
        "current": current,
    }


if __name__ == "__main__":
    sys.exit(main())
