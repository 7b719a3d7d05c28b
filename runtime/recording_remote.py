"""Recording a multi-process graph: the supervisor subscribes to the recorded ports over zenoh.

The loader publishes every recorded port of a multi-process graph (as if exposed); the
supervisor's recorder listens on a loopback endpoint that every child connects to, so its
subscriptions are matched before the clocks start. A message is stamped with its own
``t_us`` (the publishing process's graph time is not on the wire).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from .engine import topic_key
from .recording import open_recorder
from .supervisor import free_loopback_endpoint
from .transport import ZenohTransport
from .wire import WireError


class RemoteRecorder:
    """A recorder fed by zenoh subscriptions; ``endpoints`` are for the children to connect."""

    def __init__(self, graph: Any, out_dir: Path) -> None:
        self.endpoints = [free_loopback_endpoint()]
        self.recorder = open_recorder(graph, out_dir)
        self.transport = ZenohTransport(self.endpoints, [])
        for block, port in graph.record.ports:
            topic = f"{block}.{port}"
            self.transport.subscribe(topic_key(graph, block, port), self._receiver(topic))

    def _receiver(self, topic: str):
        def receive(payload: bytes) -> None:  # on a zenoh thread; the recorder has a lock
            try:
                self.recorder.write_encoded(topic, payload, None)
            except (WireError, KeyError) as exc:
                print(
                    f"ultrafine: recorder dropped a bad message on {topic}: {exc}", file=sys.stderr
                )

        return receive

    def close(self) -> None:
        self.transport.close()  # no more callbacks, then the summary
        self.recorder.close()
