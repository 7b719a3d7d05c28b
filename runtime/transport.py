"""Zenoh transport for edges between processes (and, later, hosts). Only this file imports zenoh.

Each process opens one peer session. By default the supervisor gives every process a
listening endpoint on loopback and has it connect to all the others; multicast scouting
is off, so two runs on one machine never hear each other.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable

import zenoh


def session_config(listen: list[str], connect: list[str], mode: str = "peer") -> zenoh.Config:
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps(mode))
    cfg.insert_json5("listen/endpoints", json.dumps(listen))
    cfg.insert_json5("connect/endpoints", json.dumps(connect))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    return cfg


class ZenohTransport:
    """Publishes and subscribes raw encoded messages on zenoh key expressions."""

    def __init__(self, listen: list[str], connect: list[str], mode: str = "peer") -> None:
        self.session = zenoh.open(session_config(listen, connect, mode))
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._subscribers: list[zenoh.Subscriber] = []

    def publisher(self, key: str, lossless: bool) -> Callable[[bytes | bytearray], None]:
        """A put function for ``key``; lossless edges block on congestion, others drop."""
        congestion = zenoh.CongestionControl.BLOCK if lossless else zenoh.CongestionControl.DROP
        pub = self.session.declare_publisher(key, congestion_control=congestion, express=True)
        self._publishers[key] = pub
        return pub.put

    def subscribe(self, key: str, callback: Callable[[bytes], None]) -> None:
        """Call ``callback(payload)`` (on a zenoh thread) for each sample on ``key``."""
        sub = self.session.declare_subscriber(key, lambda s: callback(s.payload.to_bytes()))
        self._subscribers.append(sub)

    def wait_matched(self, timeout_s: float) -> list[str]:
        """Wait until every publisher has a subscriber; return the keys still unmatched."""
        deadline = time.monotonic() + timeout_s
        while True:
            unmatched = [k for k, p in self._publishers.items() if not p.matching_status.matching]
            if not unmatched or time.monotonic() > deadline:
                return unmatched
            time.sleep(0.01)

    def close(self) -> None:
        for sub in self._subscribers:
            sub.undeclare()
        for pub in self._publishers.values():
            pub.undeclare()
        self.session.close()
