"""Delivery of messages along one edge, with the edge's policy (queue or latest), delay and hold."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from ultrafine.runtime.block import BoundInput
from ultrafine.runtime.execution.scheduler import Scheduler
from ultrafine.runtime.graph import EdgeSpec
from ultrafine.runtime.messages import Message


class EdgeCounters:
    """What happened on an edge: delivered, dropped (queue full), superseded, stale."""

    __slots__ = ("delivered", "dropped", "superseded", "stale", "max_pending")

    def __init__(self) -> None:
        self.delivered = self.dropped = self.superseded = self.stale = self.max_pending = 0

    def to_json(self) -> dict[str, int]:
        return {k: getattr(self, k) for k in self.__slots__}


class Inbox:
    """The receiving end of one edge in the process of its destination block.

    ``push`` is called by the publisher (or by the transport, for edges from another
    process); the destination's handler runs later from the scheduler, never inside the
    publisher's call, so handlers cannot recurse into each other.
    """

    def __init__(
        self,
        edge: EdgeSpec,
        scheduler: Scheduler,
        port: BoundInput,
        handler: Callable[[Message], None] | None,
    ) -> None:
        self.edge = edge
        self.scheduler = scheduler
        self.port = port
        self.handler = None if edge.hold else handler
        self.pending: deque[Message] = deque()
        self.scheduled = False
        self.counters = EdgeCounters()
        self.delay_us = int(round(edge.delay_ms * 1000))
        self.max_age_us = None if edge.max_age_ms is None else int(round(edge.max_age_ms * 1000))
        self.latest_only = edge.policy == "latest"
        self.capacity = edge.capacity

    def push(self, msg: Message) -> None:
        if self.delay_us:
            self.scheduler.call_at(self.scheduler.now_us() + self.delay_us, self.arrive, msg)
        else:
            self.arrive(msg)

    def arrive(self, msg: Message) -> None:
        pending = self.pending
        if self.latest_only:
            if pending:
                pending[0] = msg
                self.counters.superseded += 1
            else:
                pending.append(msg)
        elif len(pending) >= self.capacity:
            self.counters.dropped += 1
            return
        else:
            pending.append(msg)
            if len(pending) > self.counters.max_pending:
                self.counters.max_pending = len(pending)
        if not self.scheduled:
            self.scheduled = True
            self.scheduler.call_soon(self.deliver)

    def deliver(self, _: object = None) -> None:
        msg = self.pending.popleft()
        if self.pending:
            self.scheduler.call_soon(self.deliver)  # one at a time, fair to other edges
        else:
            self.scheduled = False
        now = self.scheduler.now_us()
        if self.max_age_us is not None and now - msg.t_us > self.max_age_us:
            self.counters.stale += 1
            return
        self.port.accept(msg, now)
        self.counters.delivered += 1
        if self.handler is not None:
            self.handler(msg)
