"""Run a validated graph: in this process when it has one process, else under the supervisor.

Either way the run ends by writing run.json and metrics.json into the run folder, also
after Ctrl-C, SIGTERM or a failure, so nothing measured is lost.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, TextIO

from ultrafine.runtime.execution.engine import BlockFailure, ProcessEngine
from ultrafine.runtime.execution.progress import ProgressLine
from ultrafine.runtime.execution.results import _write_json, write_run
from ultrafine.runtime.graph import Graph
from ultrafine.runtime.hosts.link_stats import merge_links
from ultrafine.runtime.processes.restart_policy import RestartPolicy
from ultrafine.runtime.processes.supervisor import plan_endpoints, run_processes
from ultrafine.runtime.transport import ZenohTransport


@dataclasses.dataclass
class RunOutcome:
    """What a run produced: exit status (0 ok, 1 failed), run.json content, the folder."""

    exit_code: int
    run: dict[str, Any]
    out_dir: Path


class _StopFlag:
    """Set by SIGINT/SIGTERM; a second Ctrl-C is left to Python's default (KeyboardInterrupt)."""

    def __init__(self, on_stop=None) -> None:
        self.reason: str | None = None
        self.on_stop = on_stop
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> _StopFlag:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, _frame: Any) -> None:
        name = signal.Signals(signum).name
        if self.reason is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.reason = f"stopped by {name}"
        if self.on_stop is not None:
            self.on_stop(self.reason)

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def run_graph(
    graph: Graph,
    out_dir: Path,
    *,
    quiet: bool = False,
    stream: TextIO | None = None,
    handler_deadline_ms: float = 100.0,
) -> RunOutcome:
    """Run ``graph`` to its end (duration, stop request, signal or failure); write the results."""
    stream = stream if stream is not None else sys.stderr
    started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    progress = ProgressLine(stream, enabled=not quiet and stream.isatty())
    wall0 = time.perf_counter()
    problems: list[str] = []
    restarts, refused = None, {}
    if len(graph.processes) == 1:
        reports, user_stop = _run_here(graph, out_dir, progress, problems, handler_deadline_ms)
    else:
        job = {**job_base(graph), "handler_deadline_ms": handler_deadline_ms}
        recorder = None
        if graph.record is not None:  # recorded over zenoh by this, the supervising process
            from ultrafine.runtime.recording.remote import RemoteRecorder

            recorder = RemoteRecorder(graph, out_dir)
        restarts = RestartPolicy(graph.processes)
        try:
            with _StopFlag() as flag:
                reports, problems = run_processes(
                    graph,
                    job,
                    out_dir,
                    lambda: flag.reason is not None,
                    progress.update,
                    extra_connect=recorder.endpoints if recorder else None,
                    restarts=restarts,
                )
        finally:
            if recorder is not None:
                refused = recorder.close()
        user_stop = flag.reason
    progress.close()
    wall_s = time.perf_counter() - wall0
    problems += [f for r in reports for f in r["failures"]]
    if problems:
        status = "failed"
    elif user_stop:
        status = "stopped"  # the user's Ctrl-C or SIGTERM: results are complete up to then
    else:
        status = "ok"
    run = write_run(out_dir, graph, reports, wall_s, status, problems, started_utc=started)
    links = merge_links(reports)
    if links:  # latency over zenoh per remote output (docs/deployment.md)
        run["links"] = links
    if restarts is not None and restarts.events:  # processes that died (fault row 12)
        run["restarts"] = restarts.events
    if refused:  # foreign messages on a recorded topic, by topic (docs/recording.md)
        run["recording_refused"] = refused
    if links or "restarts" in run or refused:
        _write_json(out_dir / "run.json", run)
    return RunOutcome(1 if status == "failed" else 0, run, out_dir)


def job_base(graph: Graph) -> dict[str, Any]:
    """What every child process of a run needs to load its share of ``graph``."""
    return {
        "graph_path": str(graph.path),
        "overrides": graph.overrides,
        "seed": graph.seed,
        "duration_s": graph.duration_s,
        "expose": [f"{b}.{p}" for b, p in graph.expose],
    }


def _run_here(
    graph: Graph,
    out_dir: Path,
    progress: ProgressLine,
    problems: list[str],
    handler_deadline_ms: float,
) -> tuple[list[dict[str, Any]], str | None]:
    out_dir.mkdir(parents=True, exist_ok=True)
    process = next(iter(graph.processes))
    transport = None
    if graph.needs_transport:  # exposed ports: outside subscribers connect to this endpoint
        listen, connect = plan_endpoints(graph)[process]
        transport = ZenohTransport(listen, connect)
        print(f"ultrafine: zenoh listening on {', '.join(listen)}", file=sys.stderr)
    try:
        engine = ProcessEngine(
            graph, process, out_dir, transport=transport, handler_deadline_ms=handler_deadline_ms
        )
    except BlockFailure as exc:
        problems.append(str(exc))
        if transport is not None:
            transport.close()
        return [], None
    ticker = threading.Thread(target=_tick, args=(engine, progress), daemon=True)
    with _StopFlag(on_stop=engine.scheduler.request_stop) as flag:
        ticker.start()
        try:
            engine.run(on_started=_say_running if graph.clock == "realtime" else None)
        except KeyboardInterrupt:
            engine.scheduler.stop_reason = flag.reason = "stopped by a second SIGINT"
        finally:
            if transport is not None:
                transport.close()
    return [engine.report()], flag.reason


def _say_running() -> None:
    """The line a multi-process run prints once its processes run: a real-time run has
    begun (scripts and tests wait for it rather than for a guessed time)."""
    print("ultrafine: 1 process running", file=sys.stderr, flush=True)


def _tick(engine: ProcessEngine, progress: ProgressLine) -> None:
    while engine.scheduler.stop_reason is None:
        progress.update(engine.clock.now_s(), engine.messages_delivered())
        time.sleep(0.25)
