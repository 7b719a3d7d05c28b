"""``ultrafine run GRAPH --host NAME``: run one host's share of a distributed graph.

The host's processes run as children of this supervisor (as in any multi-process run),
attached to its gateway (:mod:`ultrafine.runtime.hosts.link`). Before the clocks start,
every child waits until its cross-host publishers have subscribers and the gateway
agrees the start time with the other hosts; both waits end after ``wait_s`` with a
message naming what is missing. After the start the host depends on no other: a child
that dies is reported and the others run on (a stage then holds on its command
deadline); a peer that goes and comes back is re-dialled by zenoh.
"""

from __future__ import annotations

import datetime as dt
import sys
import time
from pathlib import Path

from ultrafine.runtime.execution.engine import topic_key
from ultrafine.runtime.execution.results import _write_json, write_run
from ultrafine.runtime.execution.runner import RunOutcome, _StopFlag, job_base
from ultrafine.runtime.graph import Graph
from ultrafine.runtime.hosts.link import HostLink, HostLinkTimeout
from ultrafine.runtime.hosts.link_stats import merge_links
from ultrafine.runtime.processes.supervisor import Child, run_processes


def cross_host_keys(graph: Graph, host: str) -> list[str]:
    """The topics this host publishes to other hosts (the start waits for their matching)."""
    return sorted(
        {
            topic_key(graph, e.src, e.src_port)
            for e in graph.cross_host_edges()
            if graph.blocks[e.src].host == host
        }
    )


def run_host(
    graph: Graph, host: str, out_dir: Path, *, wait_s: float = 30.0, record: bool = False
) -> RunOutcome:
    """Run the blocks of ``host``; write run.json and metrics.json for this host."""
    started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    wall0 = time.perf_counter()
    recorder, refused = None, {}
    link = HostLink(graph, host)
    if graph.record is not None and (record or graph.hosts[host].record):
        from ultrafine.runtime.recording.remote import RemoteRecorder

        recorder = RemoteRecorder(graph, out_dir, attach_to=link.child_connect)
    keys = cross_host_keys(graph, host)
    job = {
        **job_base(graph),
        "mode": link.child_mode,
        "match_timeout_s": wait_s,
        "match_keys": keys,
        "lease_ms": graph.hosts[host].lease_ms,
    }
    plan = {p: ([], link.child_connect) for p in graph.processes_on(host)}
    listen = ", ".join(graph.hosts[host].listen) or "(no listen endpoint)"
    print(f"ultrafine: host {host} on {listen}, peers {link.peers()}", file=sys.stderr)
    state: dict = {}

    def start(children: list[Child]) -> tuple[int, int]:
        unmatched = sorted({k for c in children for k in c.unmatched})
        if unmatched:
            raise RuntimeError(
                f"host {host}: after {wait_s:g} s no other host subscribes to "
                f"{', '.join(unmatched)}: are the other hosts running and reachable?"
            )
        t0_wall, offset = link.agree_start(wait_s, lambda: flag.reason is not None)
        state.update(t0_wall_ns=t0_wall, clock_offset_ns=offset)
        late_ms = (time.time_ns() - t0_wall) / 1e6
        how = f"joined at graph time {late_ms / 1e3:.3f} s" if late_ms > 0 else "starting"
        print(
            f"ultrafine: host {host}: {how}, clock offset {offset / 1e6:.3f} ms, graph time 0 at "
            f"wall {t0_wall / 1e9:.6f} s (UNIX time)",  # to line up logs with graph times
            file=sys.stderr,
            flush=True,
        )
        return time.monotonic_ns() + (t0_wall - time.time_ns()), offset

    try:
        with _StopFlag() as flag:
            try:
                reports, problems = run_processes(
                    graph,
                    job,
                    out_dir,
                    lambda: flag.reason is not None,
                    plan=plan,
                    start=start,
                    keep_going=True,
                    ready_timeout_s=wait_s + 30.0,
                )
            except HostLinkTimeout as exc:
                reports, problems = [], [str(exc)]
    finally:
        link.close()
        if recorder is not None:
            refused = recorder.close()
    problems += [f for r in reports for f in r["failures"]]
    status = "failed" if problems else ("stopped" if flag.reason else "ok")
    wall_s = time.perf_counter() - wall0
    run = write_run(out_dir, graph, reports, wall_s, status, problems, started_utc=started)
    run.update(
        graph_host=host,
        links=merge_links(reports),
        link_events=link.events,
        clock_offset_ms=state.get("clock_offset_ns", 0) / 1e6,
        t0_wall_ns=state.get("t0_wall_ns"),
    )
    if refused:  # foreign messages on a recorded topic, by topic (docs/recording.md)
        run["recording_refused"] = refused
    _write_json(out_dir / "run.json", run)
    return RunOutcome(1 if status == "failed" else 0, run, out_dir)
