"""The validated, resolved form of a graph: what the runtime executes.

:mod:`ultrafine.runtime.loading.loader` builds it from YAML and reports every problem with its
line; nothing here parses text.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ultrafine.runtime.block import Block

if TYPE_CHECKING:
    from ultrafine.runtime.loading.record import RecordSpec

DEFAULT_PROCESS = "main"
DEFAULT_QUEUE_CAPACITY = 10_000


@dataclasses.dataclass
class BlockSpec:
    """One block of the graph: its class, resolved parameter values and placement."""

    name: str
    type: str
    cls: type[Block]
    params: dict[str, Any]
    process: str = DEFAULT_PROCESS
    line: int = 0
    host: str | None = None  # the graph's host that runs it (``hosts:``); None without hosts


@dataclasses.dataclass
class EdgeSpec:
    """One connection from an output port to an input port, with its delivery policy.

    ``policy`` is ``queue`` (lossless up to ``capacity`` pending messages, then drops are
    counted) or ``latest`` (only the newest pending message is delivered; with
    ``max_age_ms``, messages older than that on delivery are dropped as stale).
    ``delay_ms`` > 0 delivers each message that much later in graph time; ``hold`` makes the
    edge sample-and-hold (arrivals update the input's ``latest`` without calling its handler).
    Either of the two breaks a feedback cycle.
    """

    src: str
    src_port: str
    dst: str
    dst_port: str
    policy: str = "queue"
    capacity: int = DEFAULT_QUEUE_CAPACITY
    max_age_ms: float | None = None
    delay_ms: float = 0.0
    hold: bool = False
    line: int = 0

    @property
    def breaks_cycles(self) -> bool:
        return self.hold or self.delay_ms > 0

    @property
    def label(self) -> str:
        return f"{self.src}.{self.src_port} -> {self.dst}.{self.dst_port}"


@dataclasses.dataclass
class ProcessSpec:
    """Zenoh settings of one OS process of the graph (endpoints chosen automatically if empty)."""

    name: str
    listen: list[str] = dataclasses.field(default_factory=list)
    connect: list[str] = dataclasses.field(default_factory=list)
    restarts: int = 0  # times the supervisor restarts it after it dies (fault row 12)
    restart_backoff_s: float = 0.5  # before the first restart; doubled for each next one
    hang_timeout_s: float | None = None  # no progress this long: hung, killed (row 12)


@dataclasses.dataclass
class HostSpec:
    """One machine of a distributed graph and the zenoh settings of its gateway session.

    ``mode`` is ``peer`` (the gateway listens and connects directly) or ``client`` (it and
    the host's processes attach to the zenoh ``router``). ``lease_ms`` bounds how long a
    silent link is kept before the session is dropped and re-dialled.
    """

    name: str
    mode: str = "peer"
    listen: list[str] = dataclasses.field(default_factory=list)
    connect: list[str] = dataclasses.field(default_factory=list)
    router: str | None = None
    lease_ms: int = 3000
    record: bool = False
    zenoh_config: str | None = None  # a zenoh json5 file (TLS, access control), absolute
    line: int = 0

    def to_json(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "listen": self.listen,
            "connect": self.connect,
            "router": self.router,
            "lease_ms": self.lease_ms,
            "record": self.record,
            "zenoh_config": self.zenoh_config,
        }


@dataclasses.dataclass
class Graph:
    """A validated graph with vars substituted and overrides applied."""

    name: str
    path: Path | None
    clock: str
    seed: int
    duration_s: float | None
    vars: dict[str, Any]
    blocks: dict[str, BlockSpec]
    edges: list[EdgeSpec]
    processes: dict[str, ProcessSpec]
    namespace: str
    overrides: dict[str, Any] = dataclasses.field(default_factory=dict)
    expose: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    record: RecordSpec | None = None  # output ports written to an MCAP recording
    hosts: dict[str, HostSpec] = dataclasses.field(default_factory=dict)
    derived: dict[str, Any] = dataclasses.field(default_factory=dict)  # vars a rule filled in
    warnings: list[str] = dataclasses.field(default_factory=list)  # values that may not work
    parts: dict[str, Any] = dataclasses.field(default_factory=dict)  # subgraphs used: PartSpec

    @property
    def needs_transport(self) -> bool:
        return len(self.processes) > 1 or bool(self.expose)

    def blocks_in(self, process: str) -> list[BlockSpec]:
        return [b for b in self.blocks.values() if b.process == process]

    def processes_on(self, host: str) -> list[str]:
        """The processes whose blocks run on ``host`` (every process without hosts)."""
        return [p for p in self.processes if any(b.host == host for b in self.blocks_in(p))]

    def cross_host_edges(self) -> list[EdgeSpec]:
        """The edges whose two ends run on different hosts."""
        return [e for e in self.edges if self.blocks[e.src].host != self.blocks[e.dst].host]

    def resolved(self) -> dict[str, Any]:
        """A JSON-able description of the graph as it runs (for run.json)."""
        return {
            "name": self.name,
            "path": str(self.path) if self.path else None,
            "clock": self.clock,
            "seed": self.seed,
            "duration_s": self.duration_s,
            "vars": self.vars,
            "derived": self.derived,
            "warnings": self.warnings,
            "overrides": self.overrides,
            "namespace": self.namespace,
            "expose": [f"{b}.{p}" for b, p in self.expose],
            "record": self.record.to_json() if self.record else None,
            "blocks": [
                {
                    "name": b.name,
                    "type": b.type,
                    "process": b.process,
                    "params": b.params,
                    **({"host": b.host} if b.host else {}),
                }
                for b in self.blocks.values()
            ],
            "connections": [
                {
                    "from": f"{e.src}.{e.src_port}",
                    "to": f"{e.dst}.{e.dst_port}",
                    "policy": e.policy,
                    **({"capacity": e.capacity} if e.policy == "queue" else {}),
                    **({"max_age_ms": e.max_age_ms} if e.max_age_ms is not None else {}),
                    **({"delay_ms": e.delay_ms} if e.delay_ms else {}),
                    **({"hold": True} if e.hold else {}),
                }
                for e in self.edges
            ],
            "processes": {
                p.name: {"listen": p.listen, "connect": p.connect} for p in self.processes.values()
            },
            **({"hosts": {h.name: h.to_json() for h in self.hosts.values()}} if self.hosts else {}),
        }
