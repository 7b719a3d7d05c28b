"""Runs the blocks of one process of a graph: builds them, wires edges, runs the loop, reports.

Edges between two blocks of this process stay in memory (the message object is handed
over, never serialised). Edges from or to another process go through a transport
(:mod:`ultrafine.runtime.transport`), which the engine is given; blocks never see it.
"""

from __future__ import annotations

import os
import sys
import threading
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from ultrafine.runtime.block import Block
from ultrafine.runtime.execution.edges import Inbox
from ultrafine.runtime.execution.scheduler import RealtimeClock, Scheduler, VirtualClock
from ultrafine.runtime.execution.seeding import block_rng
from ultrafine.runtime.execution.stats import DurationHistogram
from ultrafine.runtime.graph import Graph
from ultrafine.runtime.hosts.link_stats import LinkStats
from ultrafine.runtime.wire import WireError, decode, encode

#: set (to anything) to see the traceback of bad-input failures too, not just their message
TRACEBACK_ENV = "ULTRAFINE_TRACEBACK"


def topic_key(graph: Graph, block: str, port: str) -> str:
    """The zenoh key expression of an output port: ``ultrafine/<namespace>/<block>/<port>``."""
    return f"ultrafine/{graph.namespace}/{block}/{port}"


class RunContext:
    """The services a block gets from the runtime (``Block._context``)."""

    def __init__(self, engine: ProcessEngine) -> None:
        self._engine = engine
        self.clock = engine.clock
        self.out_dir = engine.out_dir

    def rng_for(self, block_name: str) -> np.random.Generator:
        return block_rng(self._engine.graph.seed, block_name)

    def metric(self, name: str, value: float) -> None:
        self._engine.metrics[name] = float(value)

    def request_stop(self, reason: str) -> None:
        self._engine.scheduler.request_stop(reason)

    def call_at(self, block_name: str, t_us: int, fn: Any) -> None:
        """Run ``fn(t_us)`` at graph time ``t_us`` as work of block ``block_name`` (timed,
        failures reported like a handler's): for sources that emit at recorded times."""
        engine = self._engine
        engine.scheduler.call_at(t_us, engine._timed(block_name, "scheduled", fn), t_us)

    def warn(self, message: str) -> None:
        print(f"ultrafine: warning: {message}", file=sys.stderr)
        self._engine.warnings.append(message)

    def runtime_stats(self) -> dict[str, Any]:
        """This process's handler times, cycle slips and link latency (runtime_view)."""
        from ultrafine.runtime.execution.runtime_view import runtime_view

        return runtime_view(self._engine)


class BlockFailure(RuntimeError):
    """A block's handler or hook raised; the run stops and reports it by name."""


class ProcessEngine:
    """One OS process's share of a graph."""

    def __init__(
        self,
        graph: Graph,
        process: str,
        out_dir: Path,
        *,
        transport: Any = None,
        t0_ns: int | None = None,
        handler_deadline_ms: float = 100.0,
    ) -> None:
        self.graph, self.process, self.out_dir = graph, process, Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)  # blocks may write files there
        self.clock = RealtimeClock(t0_ns) if graph.clock == "realtime" else VirtualClock()
        self.scheduler = Scheduler(self.clock)
        self.transport = transport
        self.metrics: dict[str, float] = {}
        self.failures: list[str] = []
        self.warnings: list[str] = []
        self.handler_deadline_ns = int(handler_deadline_ms * 1e6)
        self.current: tuple[str, str, int] | None = None  # block, handler, start ns
        self.blocked: dict[str, int] = {}
        self.slips: dict[str, int] = {}
        self.context = RunContext(self)
        self.specs = {b.name: b for b in graph.blocks_in(process)}
        self.stats = {name: DurationHistogram() for name in self.specs}
        self.blocks: dict[str, Block] = {}
        self.inboxes: list[Inbox] = []
        self.wall_s = 0.0
        self.end_graph_s: float | None = None
        self.links: dict[str, LinkStats] = {}  # latency and losses per remote output
        self._failed_start: str | None = None  # the block whose start() raised
        self.clock_offset_ns = 0  # remote wall clock minus ours (hosts_link's estimate)
        for name, spec in self.specs.items():
            self.blocks[name] = self._guard(
                name, "constructor", lambda s=spec: s.cls(s.name, s.params, context=self.context)
            )
        if self.failures:
            raise BlockFailure(self.failures[0])
        self._wire()
        self.recorder = None
        if graph.record is not None and len(graph.processes) == 1:  # else: the supervisor's
            from ultrafine.runtime.recording.writer import (
                attach_recorder,  # mcap is loaded only for recorded runs
            )

            self.recorder = attach_recorder(graph, self.blocks, self.clock, self.out_dir)

    # ---- wiring -------------------------------------------------------------------------
    def _wire(self) -> None:
        here = {b.host for b in self.specs.values()}
        self._same_host = {b.name for b in self.graph.blocks.values() if b.host in here}
        remote_outputs: dict[tuple[str, str], bool] = {}  # (block, port) -> needs lossless
        remote_inputs: dict[tuple[str, str], list[Inbox]] = {}
        for edge in self.graph.edges:
            src_here, dst_here = edge.src in self.blocks, edge.dst in self.blocks
            inbox = None
            if dst_here:
                block = self.blocks[edge.dst]
                method = block.HANDLERS.get(edge.dst_port)
                handler = None
                if method is not None:
                    handler = self._timed(edge.dst, method, getattr(block, method))
                inbox = Inbox(edge, self.scheduler, block._inputs[edge.dst_port], handler)
                self.inboxes.append(inbox)
            if src_here and dst_here:
                self.blocks[edge.src]._outputs[edge.src_port].connect(inbox.push)
            elif src_here:
                key = (edge.src, edge.src_port)  # another host must never stall this one
                lossless = edge.policy == "queue" and edge.dst in self._same_host
                remote_outputs[key] = remote_outputs.get(key, False) or lossless
            elif dst_here:
                remote_inputs.setdefault((edge.src, edge.src_port), []).append(inbox)
        for block, port in self.graph.expose:
            if block in self.blocks:  # a tap for outside subscribers: never blocks the graph
                remote_outputs.setdefault((block, port), False)
        if (remote_outputs or remote_inputs) and self.transport is None:
            raise RuntimeError(
                f"process {self.process!r} has edges to other processes but no transport"
            )
        remote_hosts = {  # outputs read on another host: batched, never blocking
            (e.src, e.src_port) for e in self.graph.edges if e.dst not in self._same_host
        }
        for (block, port), lossless in remote_outputs.items():
            put = self.transport.publisher(
                topic_key(self.graph, block, port),
                lossless=lossless,
                express=(block, port) not in remote_hosts,
            )
            self.blocks[block]._outputs[port].connect(lambda msg, put=put: put(encode(msg)))
        for (block, port), inboxes in remote_inputs.items():
            self.transport.subscribe(
                topic_key(self.graph, block, port),
                self._receiver(f"{block}.{port}", inboxes),
                with_sent=True,
            )

    def _receiver(self, label: str, inboxes: list[Inbox]):
        post = self.scheduler.post
        stats = self.links[label] = LinkStats()
        wall = time.time_ns

        def receive(payload: bytes, sent: tuple[int, int] | None = None) -> None:  # zenoh thread
            if sent is not None:  # the sender's wall time, put on our clock by the offset
                post(stats.add, (wall() - sent[0] + self.clock_offset_ns, sent[1]))
            try:
                msg = decode(payload)
            except WireError as exc:
                print(f"ultrafine: dropped a bad message on {label}: {exc}", file=sys.stderr)
                return
            for inbox in inboxes:
                post(inbox.arrive, msg)

        return receive

    # ---- calling block code ---------------------------------------------------------------
    def _timed(self, block: str, label: str, fn: Any, with_arg: bool = True):
        hist, perf = self.stats[block], time.perf_counter_ns

        def call(arg: Any = None) -> None:
            t0 = perf()
            self.current = (block, label, t0)
            try:
                fn(arg) if with_arg else fn()
            except Exception:
                self._fail(block, label)
            finally:
                self.current = None
                hist.add(perf() - t0)

        return call

    def _guard(self, block: str, label: str, fn: Any) -> Any:
        self.current = (block, label, time.perf_counter_ns())  # for the hang watch too
        try:
            return fn()
        except Exception:
            self._fail(block, label)
            return None
        finally:
            self.current = None

    def _fail(self, block: str, label: str) -> None:
        exc = sys.exc_info()[1]
        message = f"block {block!r} failed in {label}: {type(exc).__name__}: {exc}"
        # bad input (a file that cannot be read, a value out of range) says what is wrong in
        # its message: one line; anything else is a bug, shown with its traceback
        expected = isinstance(exc, (OSError, ValueError)) and not os.environ.get(TRACEBACK_ENV)
        trace = "" if expected else traceback.format_exc()
        print(f"ultrafine: {message}\n{trace}", file=sys.stderr, end="")
        self.failures.append(message)
        self.scheduler.request_stop(message)

    def _schedule_timer(self, block: Block, method: str) -> None:
        period_us = 1e6 / block.timer_rate_hz(method)
        call = self._timed(block.name, method, getattr(block, method))
        sched, clock, name = self.scheduler, self.clock, block.name
        # a host that joins a running graph starts at the first tick from now, not at 0
        late = clock.now_us() >= period_us and clock.realtime  # a whole period late
        k0 = int(-(-clock.now_us() // period_us)) if late else 0
        state = {"k": k0}

        def tick(t_us: int) -> None:
            call(t_us)
            k = state["k"] + 1
            due = int(round(k * period_us))
            if clock.realtime:
                now = clock.now_us()
                if now >= due + period_us:  # a whole period late: skip, do not burst
                    missed = int((now - due) // period_us)
                    self.slips[name] = self.slips.get(name, 0) + missed
                    k += missed
                    due = int(round(k * period_us))
            state["k"] = k
            sched.call_at(due, tick, due)

        first = int(round(k0 * period_us))
        sched.call_at(first, tick, first)

    # ---- running -------------------------------------------------------------------------
    def run(self, duration_s: float | None = None, on_started: Any = None) -> None:
        """Start every block, run the loop until the end, stop every block (always).
        ``on_started()`` is called once every block has started."""
        duration_s = duration_s if duration_s is not None else self.graph.duration_s
        end_us = None if duration_s is None else int(round(duration_s * 1e6))
        wall0 = time.perf_counter()
        try:
            if not self.begin():
                return
            if on_started is not None:
                on_started()
            self.scheduler.run(end_us)
            if not self.failures:
                self.scheduler.flush_ready()  # sent before the stop: delivered
            self.end_graph_s = (
                self.clock.now_s() if end_us is None else min(self.clock.now_s(), end_us / 1e6)
            )
            if self.transport is not None and self.clock.realtime and not self.failures:
                self.scheduler.drain()  # messages other processes sent before their end
        finally:
            self.wall_s = time.perf_counter() - wall0
            self.stop_blocks()

    def begin(self) -> bool:
        """Start every block and its timers (and, in real time, the handler watchdog):
        the first part of ``run``. False when a block's start failed."""
        for name, block in self.blocks.items():
            self._guard(name, "start", block.start)
            if self.failures:
                self._failed_start = name
                return False
        for block in self.blocks.values():
            for method in block.running_timers():
                self._schedule_timer(block, method)
        if self.clock.realtime:
            threading.Thread(target=self._watch, daemon=True, name="watchdog").start()
        return True

    def advance(self, end_us: int) -> bool:
        """After ``begin``: run the loop on up to graph time ``end_us`` (a long run in
        segments, e.g. tools/soak.py). False when the run stopped for another reason (a
        failure, a stop request, nothing left to do)."""
        if self.scheduler.stop_reason == "duration reached":
            self.scheduler.stop_reason = None
        self.scheduler.run(end_us)
        self.end_graph_s = min(self.clock.now_s(), end_us / 1e6)
        return self.scheduler.stop_reason == "duration reached"

    def stop_blocks(self) -> None:
        if getattr(self, "_stopped", False):
            return
        self._stopped = True
        self.scheduler.stop_reason = self.scheduler.stop_reason or "stopped"
        for name, block in self.blocks.items():  # those never started do nothing (Block)
            if name == self._failed_start:  # reported by its start; it cleans up what it can
                try:
                    block.stop()
                except Exception:  # noqa: BLE001 - a half-started block's stop may not work
                    pass
            else:
                self._guard(name, "stop", block.stop)
        if getattr(self, "recorder", None) is not None:
            self.recorder.close()  # after stop: what blocks publish while stopping is kept

    def _watch(self) -> None:
        reported = None  # between the segments of advance() too: until stop_blocks
        while not getattr(self, "_stopped", False):
            time.sleep(0.01)
            current = self.current
            if current is None or current == reported:
                continue
            block, label, t0 = current
            running_ns = time.perf_counter_ns() - t0
            if running_ns > self.handler_deadline_ns:
                reported = current
                self.blocked[block] = self.blocked.get(block, 0) + 1
                print(
                    f"ultrafine: block {block!r} handler {label} has been running for "
                    f"{running_ns / 1e6:.0f} ms (deadline {self.handler_deadline_ns / 1e6:.0f} ms)",
                    file=sys.stderr,
                )

    # ---- reporting -----------------------------------------------------------------------
    def messages_delivered(self) -> int:
        return sum(i.counters.delivered for i in self.inboxes)

    def report(self) -> dict[str, Any]:
        """Everything run.json needs from this process (JSON-able)."""
        return {
            "process": self.process,
            "graph_time_s": self.end_graph_s if self.end_graph_s is not None else 0.0,
            "wall_s": self.wall_s,
            "stop_reason": self.scheduler.stop_reason,
            "failures": self.failures,
            "warnings": self.warnings,
            "metrics": self.metrics,
            "messages": self.messages_delivered(),
            "histograms": {name: h.to_json() for name, h in self.stats.items()},
            "cycle_slips": self.slips,
            "blocked": self.blocked,
            "edges": {i.edge.label: i.counters.to_json() for i in self.inboxes},
            "links": {k: s.to_json() for k, s in self.links.items() if s.received},
        }
