"""Zenoh transport for edges between processes and hosts. Only this file imports zenoh.

Each process opens one session. By default the supervisor gives every process a
listening endpoint on loopback and has it connect to all the others; multicast scouting
is off, so two runs on one machine never hear each other. Hosts of a distributed graph
(docs/deployment.md) use the same sessions with their own endpoints, a short lease (a
dead link is noticed and re-dialled) and three extras: liveliness tokens, a queryable
for the start handshake, and the sender's wall time attached to every sample (the
cross-host latency figures).
"""

from __future__ import annotations

import itertools
import json
import struct
import time
from collections.abc import Callable

import zenoh

_SENT = struct.Struct("<qQ")  # attachment: the publisher's time.time_ns() at put, seq
HOST_QUEUE_BATCHES = 16
RETRY = {"period_init_ms": 200, "period_max_ms": 1000, "period_increase_factor": 2}


def session_config(
    listen: list[str],
    connect: list[str],
    mode: str | None = "peer",
    lease_ms: int | None = None,
    base: zenoh.Config | None = None,
) -> zenoh.Config:
    """A zenoh config: explicit endpoints, no multicast scouting, optional short lease;
    on top of ``base`` (a config file's) where given, ``mode`` None keeping its mode."""
    cfg = base if base is not None else zenoh.Config()
    if mode is not None:
        cfg.insert_json5("mode", json.dumps(mode))
    if listen or base is None:
        cfg.insert_json5("listen/endpoints", json.dumps(listen))
    if connect or base is None:
        cfg.insert_json5("connect/endpoints", json.dumps(connect))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    if lease_ms is not None:
        cfg.insert_json5("transport/link/tx/lease", json.dumps(int(lease_ms)))
        cfg.insert_json5("transport/link/tx/keep_alive", "4")
        cfg.insert_json5("connect/retry", json.dumps(RETRY))
        # room for a burst (a stalled receiver, a slow link) before non-blocking puts drop
        cfg.insert_json5("transport/link/tx/queue/size/data", str(HOST_QUEUE_BATCHES))
    return cfg


def file_config(
    path: str,
    listen: list[str],
    connect: list[str],
    mode: str | None = None,
    lease_ms: int | None = None,
) -> zenoh.Config:
    """A zenoh JSON5 config file (TLS, access control: graphs/zenoh/) with these endpoints
    (where given), mode (where given), lease and multicast scouting off."""
    return session_config(listen, connect, mode, lease_ms, base=zenoh.Config.from_file(path))


class ZenohTransport:
    """Publishes and subscribes raw encoded messages on zenoh key expressions."""

    def __init__(
        self,
        listen: list[str],
        connect: list[str],
        mode: str | None = None,
        lease_ms: int | None = None,
        config_file: str | None = None,
    ) -> None:
        """``mode`` defaults to peer, or to the config file's mode where one is given."""
        self.session = zenoh.open(
            file_config(config_file, listen, connect, mode, lease_ms)
            if config_file
            else session_config(listen, connect, mode or "peer", lease_ms)
        )
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._declared: list = []  # subscribers, queryables, tokens: undeclared on close

    def publisher(
        self, key: str, lossless: bool, express: bool = True
    ) -> Callable[[bytes | bytearray], None]:
        """A put function for ``key``; lossless edges block on congestion, others drop;
        ``express: False`` lets zenoh batch samples (edges to other hosts). Every sample
        carries the sender's wall time and a sequence number as attachment."""
        congestion = zenoh.CongestionControl.BLOCK if lossless else zenoh.CongestionControl.DROP
        pub = self.session.declare_publisher(key, congestion_control=congestion, express=express)
        self._publishers[key] = pub
        put, pack, now, seq = pub.put, _SENT.pack, time.time_ns, itertools.count()
        return lambda payload: put(payload, attachment=pack(now(), next(seq)))

    def subscribe(self, key: str, callback: Callable[..., None], with_sent: bool = False) -> None:
        """Call ``callback(payload)`` (on a zenoh thread) for each sample on ``key``; with
        ``with_sent``, ``callback(payload, (sent_wall_ns, seq))``, or None without them."""
        if with_sent:

            def on_sample(s: zenoh.Sample) -> None:
                att = s.attachment
                raw = att.to_bytes() if att is not None else b""
                sent = _SENT.unpack(raw) if len(raw) == _SENT.size else None
                callback(s.payload.to_bytes(), sent)

        else:

            def on_sample(s: zenoh.Sample) -> None:
                callback(s.payload.to_bytes())

        self._declared.append(self.session.declare_subscriber(key, on_sample))

    def wait_matched(self, timeout_s: float, keys: list[str] | None = None) -> list[str]:
        """Wait until every publisher (of ``keys``, if given) has a subscriber; return the
        keys still unmatched."""
        deadline = time.monotonic() + timeout_s
        pubs = {k: p for k, p in self._publishers.items() if keys is None or k in keys}
        while True:
            unmatched = [k for k, p in pubs.items() if not p.matching_status.matching]
            if not unmatched or time.monotonic() > deadline:
                return unmatched
            time.sleep(0.01)

    # ---- liveliness and queries (the hosts' handshake: runtime/hosts/link.py) ----------
    def announce(self, key: str) -> None:
        """Declare a liveliness token on ``key`` for as long as this session lives."""
        self._declared.append(self.session.liveliness().declare_token(key))

    def watch_alive(self, key_expr: str, callback: Callable[[str, bool], None]) -> None:
        """``callback(key, alive)`` whenever a token matching ``key_expr`` appears or goes
        (tokens alive at the call are reported too)."""

        def on_sample(s: zenoh.Sample) -> None:
            callback(str(s.key_expr), s.kind == zenoh.SampleKind.PUT)

        sub = self.session.liveliness().declare_subscriber(key_expr, on_sample, history=True)
        self._declared.append(sub)

    def serve(self, key: str, answer: Callable[[], bytes]) -> None:
        """Answer every query on ``key`` with ``answer()``."""
        queryable = self.session.declare_queryable(key, lambda q: q.reply(key, answer()))
        self._declared.append(queryable)

    def query(self, key_expr: str, timeout_s: float) -> list[tuple[str, bytes]]:
        """(key, payload) of every reply to a query on ``key_expr`` within ``timeout_s``."""
        replies = self.session.get(key_expr, timeout=timeout_s)
        return [(str(r.ok.key_expr), r.ok.payload.to_bytes()) for r in replies if r.ok]

    def close(self) -> None:
        for item in self._declared:
            item.undeclare()
        for pub in self._publishers.values():
            pub.undeclare()
        self.session.close()
