"""The event loop of one process: a FIFO of work due now and a heap of work due later.

In virtual time the loop jumps from one scheduled time to the next, as fast as the CPU
allows; order is fully determined by (time, order of scheduling), so a run is
reproducible bit for bit. In real time the same loop sleeps until the next deadline
or until another thread (a zenoh subscriber) posts work.
"""

from __future__ import annotations

import heapq
import itertools
import queue
import time
from collections import deque
from collections.abc import Callable
from typing import Any

Work = Callable[[Any], None]


class VirtualClock:
    """Graph time that advances only when the scheduler moves to the next event."""

    realtime = False

    def __init__(self) -> None:
        self._now_us = 0

    def now_us(self) -> int:
        return self._now_us

    def now_s(self) -> float:
        return self._now_us / 1e6


class RealtimeClock:
    """Graph time = host monotonic time since ``t0_ns`` (shared by all processes of a run)."""

    realtime = True

    def __init__(self, t0_ns: int | None = None) -> None:
        self.t0_ns = time.monotonic_ns() if t0_ns is None else t0_ns

    def now_us(self) -> int:
        return (time.monotonic_ns() - self.t0_ns) // 1000

    def now_s(self) -> float:
        return (time.monotonic_ns() - self.t0_ns) / 1e9


class Scheduler:
    """Runs work items ``fn(arg)``: now (FIFO), at a graph time (heap), or posted from threads."""

    def __init__(self, clock: VirtualClock | RealtimeClock) -> None:
        self.clock = clock
        self._ready: deque[tuple[Work, Any]] = deque()
        self._timed: list[tuple[int, int, Work, Any]] = []
        self._seq = itertools.count()
        self._posted: queue.SimpleQueue = queue.SimpleQueue()
        self.stop_reason: str | None = None
        self.executed = 0
        self.cycles = 0  # passes of the real-time loop: the heartbeat's progress (row 12)

    def now_us(self) -> int:
        return self.clock.now_us()

    def call_soon(self, fn: Work, arg: Any = None) -> None:
        self._ready.append((fn, arg))

    def call_at(self, t_us: int, fn: Work, arg: Any = None) -> None:
        heapq.heappush(self._timed, (t_us, next(self._seq), fn, arg))

    def post(self, fn: Work, arg: Any = None) -> None:
        """Thread-safe: run ``fn(arg)`` on the loop's thread as soon as it can."""
        self._posted.put((fn, arg))

    def request_stop(self, reason: str) -> None:
        if self.stop_reason is None:
            self.stop_reason = reason
        self._posted.put((_noop, None))  # wake a sleeping real-time loop

    def run(self, end_us: int | None) -> None:
        if self.clock.realtime:
            self._run_realtime(end_us)
        else:
            self._run_virtual(end_us)

    def _run_virtual(self, end_us: int | None) -> None:
        ready, timed, clock = self._ready, self._timed, self.clock
        while self.stop_reason is None:
            while ready and self.stop_reason is None:
                fn, arg = ready.popleft()
                fn(arg)
                self.executed += 1
            if self.stop_reason is not None:
                break
            self._drain_posted()
            if ready:
                continue
            if not timed:
                self.stop_reason = "nothing left to do"
                break
            t_us = timed[0][0]
            if end_us is not None and t_us >= end_us:
                clock._now_us = end_us
                self.stop_reason = "duration reached"
                break
            _, _, fn, arg = heapq.heappop(timed)
            clock._now_us = t_us
            fn(arg)
            self.executed += 1

    def drain(self, quiet_s: float = 0.2, limit_s: float = 2.0) -> None:
        """Real time, after the end: deliver messages still arriving from other processes
        (no timers run) until none came for ``quiet_s``, or for at most ``limit_s``."""
        deadline = time.monotonic() + limit_s
        while time.monotonic() < deadline:
            self.flush_ready()
            try:
                self._ready.append(self._posted.get(timeout=quiet_s))
            except queue.Empty:
                return

    def flush_ready(self, most: int = 100_000) -> None:
        """After a stop: deliver what was already sent (the messages a timer or handler
        published before the stop, and what they deliver in turn), but run no timer, so
        that what ran until the stop is kept whole (a SIGINT between a source's tick and
        its delivery lost that tick). At most ``most`` calls: blocks feeding each other
        in a ring end too."""
        for _ in range(most):
            if not self._ready:
                return
            fn, arg = self._ready.popleft()
            fn(arg)
            self.executed += 1

    def _drain_posted(self) -> None:
        while True:
            try:
                self._ready.append(self._posted.get_nowait())
            except queue.Empty:
                return

    def _run_realtime(self, end_us: int | None) -> None:
        ready, timed, clock = self._ready, self._timed, self.clock
        while self.stop_reason is None:
            self.cycles += 1
            self._drain_posted()
            while ready and self.stop_reason is None:
                fn, arg = ready.popleft()
                fn(arg)
                self.executed += 1
            now = clock.now_us()
            while (
                timed
                and timed[0][0] <= now
                and self.stop_reason is None
                and (end_us is None or timed[0][0] < end_us)
            ):
                _, _, fn, arg = heapq.heappop(timed)
                fn(arg)
                self.executed += 1
                if ready:
                    break  # let messages produced by the timer flow before the next one
            if self.stop_reason is not None:
                break
            now = clock.now_us()
            if end_us is not None and now >= end_us:
                self.stop_reason = "duration reached"
                break
            if ready:
                continue
            wake = timed[0][0] if timed else now + 50_000
            if end_us is not None:
                wake = min(wake, end_us)
            timeout_s = min(max(wake - now, 0), 50_000) / 1e6
            if timeout_s <= 0:
                continue
            try:
                self._ready.append(self._posted.get(timeout=timeout_s))
            except queue.Empty:
                pass


def _noop(_: Any) -> None:
    pass
