"""The zenoh key expressions of a distributed graph's hosts (docs/deployment.md).

``ultrafine/<namespace>/@alive/<host>`` is a liveliness token held by each host's
supervisor, ``.../@alive/<host>/<block>`` one per block held by the block's process, and
``ultrafine/<namespace>/@hosts/<host>`` the queryable of the start handshake.
"""

from __future__ import annotations

from ultrafine.runtime.graph import Graph


def alive_key(graph: Graph, host: str, block: str | None = None) -> str:
    """The liveliness key of a host, or of one of its blocks."""
    base = f"ultrafine/{graph.namespace}/@alive/{host}"
    return base if block is None else f"{base}/{block}"


def alive_all(graph: Graph) -> str:
    """The key expression matching every host's and block's liveliness token."""
    return f"ultrafine/{graph.namespace}/@alive/**"


def hello_key(graph: Graph, host: str = "*") -> str:
    """The start-handshake queryable of ``host`` (``*``: every host's)."""
    return f"ultrafine/{graph.namespace}/@hosts/{host}"


def parse_alive(graph: Graph, key: str) -> tuple[str, str | None]:
    """(host, block or None) of a liveliness key."""
    rest = key[len(f"ultrafine/{graph.namespace}/@alive/") :].split("/")
    return rest[0], (rest[1] if len(rest) > 1 else None)
