"""The graph's ``hosts:`` section: the machines of a distributed graph (docs/deployment.md).

    hosts:
      jetson:
        mode: peer                          # peer (default) | client (through a router)
        listen: ["tcp/10.77.0.1:7447"]      # where the other hosts reach this one
        connect: ["tcp/10.77.0.2:7447"]     # the other hosts (re-dialled when the link drops)
        router: null                        # a zenoh router endpoint (needed for mode: client)
        lease_ms: 3000                      # a silent link is dropped after this long
        record: false                       # this host writes the graph's record: ports
        zenoh_config: zenoh/jetson.json5    # TLS, access control (relative to the graph)
      desktop: {listen: ["tcp/10.77.0.2:7447"]}

With hosts, every block names its ``host:``; a block's process defaults to its host's
name, and one process never spans two hosts. Values may use ``${var}`` references, so
tests point the endpoints at their own addresses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ultrafine.runtime.graph import BlockSpec, HostSpec
from ultrafine.runtime.loading.context import LoadContext
from ultrafine.runtime.loading.problems import suggest
from ultrafine.runtime.loading.vars import substitute

HOST_KEYS = (
    "mode", "listen", "connect", "router", "lease_ms", "record", "zenoh_config", "doc"
)  # fmt: skip
MODES = ("peer", "client")


def load_hosts(
    ld: LoadContext, doc: Any, blocks: dict[str, BlockSpec], values: dict
) -> dict[str, HostSpec]:
    """Validate ``hosts:`` and every block's ``host:``; return the hosts by name."""
    node = doc.get("hosts")
    hosts: dict[str, HostSpec] = {}
    if node is None:
        for name, line in ld.host_lines.items():
            ld.error(
                line, f"block {name!r} names host {blocks[name].host!r} but the graph has no hosts:"
            )
        return hosts
    if not isinstance(node, dict) or not node:
        ld.error(doc.line("hosts"), "hosts must be a mapping of host name: zenoh settings")
        return hosts
    for name, spec in node.items():
        line = node.line(name)
        if not isinstance(name, str) or not name.isidentifier():
            ld.error(line, f"host name must be an identifier, got {name!r}")
            continue
        spec = spec if spec is not None else {}
        if not isinstance(spec, dict):
            ld.error(line, f"host {name!r}: expected a mapping of zenoh settings")
            continue
        ld.check_keys(spec, HOST_KEYS, f"host {name!r}")
        hosts[name] = _host(ld, name, substitute(ld, dict(spec), values, line), spec, line)
    _check_blocks(ld, hosts, blocks)
    return hosts


def _host(ld: LoadContext, name: str, spec: dict, raw: Any, line: int) -> HostSpec:
    host = HostSpec(name, line=line)
    where = raw.line if hasattr(raw, "line") else (lambda _k: line)
    mode = spec.get("mode", "peer")
    if mode not in MODES:
        ld.error(where("mode"), f"host {name!r}: mode must be peer or client, got {mode!r}")
    else:
        host.mode = mode
    for key in ("listen", "connect"):
        value = spec.get(key, [])
        if not isinstance(value, list) or not all(_is_endpoint(v) for v in value):
            ld.error(
                where(key),
                f"host {name!r}: {key} must be a list of endpoints like "
                f"tcp/10.0.0.2:7447, got {value!r}",
            )
        else:
            setattr(host, key, list(value))
    router = spec.get("router")
    if router is not None and not _is_endpoint(router):
        ld.error(where("router"), f"host {name!r}: router must be an endpoint, got {router!r}")
    else:
        host.router = router
    if host.mode == "client" and host.router is None:
        ld.error(where("mode"), f"host {name!r}: mode client needs router: ENDPOINT")
    lease = spec.get("lease_ms", host.lease_ms)
    if isinstance(lease, bool) or not isinstance(lease, int) or not 100 <= lease <= 600_000:
        ld.error(where("lease_ms"), f"host {name!r}: lease_ms must be an integer 100..600000")
    else:
        host.lease_ms = lease
    record = spec.get("record", False)
    if not isinstance(record, bool):
        ld.error(where("record"), f"host {name!r}: record must be true or false")
    else:
        host.record = record
    host.zenoh_config = _zenoh_config(ld, name, spec.get("zenoh_config"), where("zenoh_config"))
    return host


def _zenoh_config(ld: LoadContext, name: str, value: Any, line: int) -> str | None:
    """The absolute path of a host's zenoh json5 file (relative to the graph file)."""
    if value is None:
        return None
    if not isinstance(value, str) or not value:
        ld.error(line, f"host {name!r}: zenoh_config must be a path to a zenoh json5 file")
        return None
    path = Path(value)
    if not path.is_absolute():
        path = Path(ld.path).resolve().parent / path
    if not path.is_file():
        ld.error(line, f"host {name!r}: zenoh_config {value!r}: no such file ({path})")
        return None
    return str(path)


def _is_endpoint(value: Any) -> bool:
    return isinstance(value, str) and "/" in value and ":" in value.split("/", 1)[1]


def _check_blocks(
    ld: LoadContext, hosts: dict[str, HostSpec], blocks: dict[str, BlockSpec]
) -> None:
    first_host: dict[str, tuple[str, str]] = {}  # process -> (host, first block)
    for block in blocks.values():
        if block.host is None:
            listed = ", ".join(hosts)
            ld.error(ld.line_of(block), f"block {block.name!r} needs host: one of {listed}")
            continue
        if block.host not in hosts:
            ld.error(
                ld.host_lines.get(block.name, ld.line_of(block)),
                f"block {block.name!r}: unknown host {block.host!r}{suggest(block.host, hosts)}; "
                f"hosts: {', '.join(hosts)}",
            )
            continue
        seen = first_host.setdefault(block.process, (block.host, block.name))
        if seen[0] != block.host:
            ld.error(
                ld.line_of(block),
                f"block {block.name!r}: process {block.process!r} is on host {seen[0]!r} "
                f"(block {seen[1]!r}); a process runs on one host",
            )
    used = {b.host for b in blocks.values()}
    for name, host in hosts.items():
        if name not in used:
            ld.error(host.line, f"host {name!r} has no blocks")
