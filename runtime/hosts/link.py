"""One host's gateway to the others: its zenoh session, its liveliness, the start handshake.

The supervisor of ``ultrafine run GRAPH --host NAME`` opens this session with the host's
settings from ``hosts:`` plus a loopback endpoint, and its processes attach to it as zenoh
clients, so every process reaches the other hosts through one link (with ``mode:
client`` they attach to the router instead). The link announces the host with a
liveliness token, reports hosts and blocks that come and go, and answers the handshake
queryable with its state and its wall clock (docs/deployment.md):

* each host, once its processes are ready, proposes to start at its wall time + a margin;
* when every host it shares an edge with answers ``waiting``, all start at the latest
  proposal (each host computes the same maximum, on its own clock);
* a host that finds another already ``running`` joins at that one's start time, so
  either side may start first and either may restart while the other runs on.

Each answer carries the responder's wall time; the offset between the two clocks is the
NTP estimate (remote - midpoint of the query), kept from the query with the least round
trip.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from collections.abc import Callable

from ultrafine.runtime.graph import Graph
from ultrafine.runtime.hosts.keys import alive_all, alive_key, hello_key, parse_alive
from ultrafine.runtime.processes.supervisor import free_loopback_endpoint
from ultrafine.runtime.transport import ZenohTransport

START_MARGIN_NS = 500_000_000  # time for every host to hear the decision before t0
OFFSET_QUERIES = 8


class HostLinkTimeout(RuntimeError):
    """The other hosts did not answer within the wait; the message says which and where."""


class HostLink:
    """The gateway session of ``host``; ``child_mode``/``child_connect`` are for its processes."""

    def __init__(self, graph: Graph, host: str) -> None:
        self.graph, self.host = graph, host
        spec = graph.hosts[host]
        self.local = free_loopback_endpoint()
        router = [spec.router] if spec.router else []
        self.transport = ZenohTransport(
            spec.listen + [self.local],
            spec.connect + router,
            mode=spec.mode,
            lease_ms=spec.lease_ms,
            config_file=spec.zenoh_config,  # TLS, access control (graphs/zenoh/)
        )
        self.child_mode = "client"
        self.child_connect = router if spec.mode == "client" else [self.local]
        self.events: list[dict] = []
        self.offsets: dict[str, tuple[int, int]] = {}  # host -> (offset ns, round trip ns)
        self._lock = threading.Lock()
        self._state: dict = {"host": host, "state": "starting"}
        self.transport.serve(hello_key(graph, host), self._answer)
        self.transport.announce(alive_key(graph, host))
        self.transport.watch_alive(alive_all(graph), self._on_alive)

    def _answer(self) -> bytes:
        with self._lock:
            return json.dumps({**self._state, "wall_ns": time.time_ns()}).encode()

    def _on_alive(self, key: str, alive: bool) -> None:
        host, block = parse_alive(self.graph, key)
        if host == self.host:
            return
        what = f"host {host}" if block is None else f"block {block} on host {host}"
        event = {"wall_ns": time.time_ns(), "what": what, "alive": alive}
        self.events.append(event)
        print(f"ultrafine: {what} {'is up' if alive else 'is gone'}", file=sys.stderr, flush=True)

    def peers(self) -> list[str]:
        """The hosts this one shares an edge with (they must be there to start)."""
        out = set()
        for e in self.graph.cross_host_edges():
            ends = {self.graph.blocks[e.src].host, self.graph.blocks[e.dst].host}
            if self.host in ends:
                out |= ends - {self.host}
        return sorted(out)

    def _ask(self) -> dict[str, dict]:
        sent = time.time_ns()
        replies = self.transport.query(hello_key(self.graph), timeout_s=1.0)
        back = time.time_ns()
        out = {}
        for _key, payload in replies:
            info = json.loads(payload)
            if info["host"] == self.host:
                continue
            offset, rtt = info["wall_ns"] - (sent + back) // 2, back - sent
            best = self.offsets.get(info["host"])
            if best is None or rtt < best[1]:
                self.offsets[info["host"]] = (offset, rtt)
            out[info["host"]] = info
        return out

    def agree_start(self, timeout_s: float, stopped: Callable[[], bool]) -> tuple[int, int]:
        """Wait for the peers; return (t0 as this host's wall ns, clock offset ns)."""
        needed = self.peers()
        with self._lock:
            self._state = {"host": self.host, "state": "waiting"}
            self._state["proposal_ns"] = time.time_ns() + START_MARGIN_NS
        deadline = time.monotonic() + timeout_s
        while True:
            seen = self._ask()
            running = [h for h, info in seen.items() if info["state"] == "running"]
            waiting = {h: i for h, i in seen.items() if i["state"] in ("waiting", "running")}
            if running or all(h in waiting for h in needed):
                break
            if stopped():
                raise HostLinkTimeout(f"host {self.host}: stopped while waiting for the others")
            if time.monotonic() > deadline:
                raise HostLinkTimeout(self._timeout_message(needed, seen, timeout_s))
            time.sleep(0.1)
        for _ in range(OFFSET_QUERIES):  # the least round trip gives the best offset
            self._ask()
        if running:  # join: their start, on our clock
            t0 = seen[running[0]]["t0_wall_ns"] - self.offset_ns(running[0])
        else:
            mine = self._state["proposal_ns"]
            t0 = max([mine] + [waiting[h]["proposal_ns"] - self.offset_ns(h) for h in needed])
        with self._lock:
            self._state = {"host": self.host, "state": "running", "t0_wall_ns": t0}
        return t0, self.offset_ns(needed[0]) if needed else 0

    def offset_ns(self, host: str) -> int:
        """The other host's wall clock minus ours (0 until it answered)."""
        return self.offsets.get(host, (0, 0))[0]

    def _timeout_message(self, needed: list[str], seen: dict, timeout_s: float) -> str:
        missing = [h for h in needed if h not in seen]
        where = "; ".join(
            f"{h} listens on {', '.join(self.graph.hosts[h].listen) or '(nothing)'}"
            for h in missing
        )
        return (
            f"host {self.host}: no answer from host {', '.join(missing)} within {timeout_s:g} s "
            f"({where}; this host connects to "
            f"{', '.join(self.graph.hosts[self.host].connect) or '(nothing)'}): start it with "
            f"'ultrafine run GRAPH --host {missing[0]}' and check the link"
        )

    def close(self) -> None:
        self.transport.close()
