"""Recording a multi-process graph: the supervisor subscribes to the recorded ports over zenoh.

The loader publishes every recorded port of a multi-process graph (as if exposed). In a
one-host run the supervisor's recorder listens on a loopback endpoint that every child
connects to, so its subscriptions are matched before the clocks start. On a host of a
graph with ``hosts:`` it attaches to the host's gateway as a zenoh client instead, like
the host's processes: the gateway routes every sample to its clients, so the recording
goes on after the link to another host drops and returns (as a peer of its own, it got
the other host's samples over a connection learnt by gossip, which was not re-dialled
after a long outage). A message is stamped with its own ``t_us`` (the publishing
process's graph time is not on the wire).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from ultrafine.runtime.execution.engine import topic_key
from ultrafine.runtime.processes.supervisor import free_loopback_endpoint
from ultrafine.runtime.recording.writer import open_recorder
from ultrafine.runtime.transport import ZenohTransport
from ultrafine.runtime.wire import WireError


class RemoteRecorder:
    """A recorder fed by zenoh subscriptions. Without ``attach_to`` it listens on
    ``endpoints`` for the children to connect; with it, it is a client of those endpoints
    (a host's gateway) and ``endpoints`` is empty."""

    def __init__(self, graph: Any, out_dir: Path, attach_to: list[str] | None = None) -> None:
        self.endpoints = [] if attach_to else [free_loopback_endpoint()]
        self.recorder = open_recorder(graph, out_dir)
        if attach_to:
            self.transport = ZenohTransport([], list(attach_to), mode="client")
        else:
            self.transport = ZenohTransport(self.endpoints, [])
        for block, port in graph.record.ports:
            topic = f"{block}.{port}"
            self.transport.subscribe(topic_key(graph, block, port), self._receiver(topic))

    def _receiver(self, topic: str):
        def receive(payload: bytes) -> None:  # on a zenoh thread; the recorder has a lock
            try:
                written = self.recorder.write_encoded(topic, payload, None)
                if not written and self.recorder.refused.get(topic) == 1:
                    print(
                        f"ultrafine: recorder refuses messages on {topic} of a type or version "
                        "not its own (counted in run.json's recording_refused)",
                        file=sys.stderr,
                    )
            except WireError as exc:
                print(
                    f"ultrafine: recorder dropped a bad message on {topic}: {exc}", file=sys.stderr
                )

        return receive

    def close(self) -> dict[str, int]:
        """Stop and write the summary; the messages refused, by topic."""
        self.transport.close()  # no more callbacks, then the summary
        self.recorder.close()
        return dict(self.recorder.refused)
