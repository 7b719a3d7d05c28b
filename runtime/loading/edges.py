"""Graph connections: ``from``/``to`` ports, their types, and each edge's delivery policy."""

from __future__ import annotations

from typing import Any

from ultrafine.runtime.graph import BlockSpec, EdgeSpec
from ultrafine.runtime.loading.context import LoadContext
from ultrafine.runtime.loading.problems import suggest
from ultrafine.runtime.loading.vars import substitute
from ultrafine.runtime.loading.yamlsrc import LineDict

EDGE_KEYS = ("from", "to", "policy", "capacity", "max_age_ms", "delay_ms", "hold")


# ---- connections ------------------------------------------------------------------
def load_edges(
    ld: LoadContext, node: Any, blocks: dict[str, BlockSpec], values: dict[str, Any] | None = None
) -> list[EdgeSpec]:
    """The connections; policy values may be ``${var}`` references (resolved from ``values``)."""
    edges: list[EdgeSpec] = []
    if node is None:
        return edges
    if not isinstance(node, list):
        ld.error(getattr(node, "start_line", 1), "connections must be a list")
        return edges
    for i, item in enumerate(node):
        line = node.line(i)
        if not isinstance(item, dict) or "from" not in item or "to" not in item:
            ld.error(line, "each connection needs from: block.port and to: block.port")
            continue
        ld.check_keys(item, EDGE_KEYS, "a connection")
        sources = resolve_ports(ld, item["from"], blocks, "OUTPUTS", item.line("from"))
        src = sources[0] if sources else None
        targets = item["to"] if isinstance(item["to"], list) else [item["to"]]
        policy = edge_policy(ld, item, values or {})
        to_line = item.line("to")
        inputs = [d for t in targets for d in resolve_ports(ld, t, blocks, "INPUTS", to_line)]
        for dst in inputs:
            ld.wired_inputs.add(dst)  # even if the edge is bad: no second error
            if src is None or policy is None:
                continue
            out_t = output_type(ld, blocks[src[0]], src[1])
            if out_t is None:
                continue
            in_t = blocks[dst[0]].cls.INPUTS[dst[1]].type
            if not issubclass(out_t, in_t):
                ld.error(
                    line,
                    f"type mismatch: {src[0]}.{src[1]} carries {out_t.__name__} "
                    f"but {dst[0]}.{dst[1]} expects {in_t.__name__}",
                )
                continue
            edges.append(EdgeSpec(src[0], src[1], dst[0], dst[1], line=line, **policy))
    return edges


def output_type(ld: LoadContext, block: BlockSpec, port: str) -> type | None:
    """The message type of an output; a block whose output type depends on its parameters
    (a recording's replay) says so with a classmethod ``output_type(params, port)``."""
    hook = getattr(block.cls, "output_type", None)
    if hook is None:
        return block.cls.OUTPUTS[port].type
    try:
        return hook(block.params, port)
    except ValueError as exc:  # ParamError, or a file that cannot tell
        ld.error(ld.line_of(block), f"block {block.name!r}: {exc}")
        return None


def resolve_ports(
    ld: LoadContext, ref: Any, blocks: dict[str, BlockSpec], kind: str, line: int
) -> list[tuple[str, str]]:
    """``block.port``, or a part's ``part.port`` (an input may stand for several inner
    inputs), as graph (block, port) pairs; [] with the problem reported."""
    if isinstance(ref, str) and ref.count(".") == 1 and ref.split(".")[0] in ld.parts:
        part_name, port = ref.split(".")
        part = ld.parts[part_name]
        ports = part.inputs if kind == "INPUTS" else part.outputs
        what = "input" if kind == "INPUTS" else "output"
        if port in part.broken_ports:
            return []  # its block's type is unknown: reported in the part already
        if port not in ports:
            listed = ", ".join(ports) or "none"
            ld.error(line, f"part {part_name!r} ({part.path.name}) has no {what} {port!r}"
                           f"{suggest(port, ports)}; its {what}s: {listed}")  # fmt: skip
            return []
        return list(ports[port]) if kind == "INPUTS" else [ports[port]]
    found = resolve_port(ld, ref, blocks, kind, line)
    return [] if found is None else [found]


def resolve_port(ld: LoadContext, ref: Any, blocks: dict[str, BlockSpec], kind: str, line: int):
    if not isinstance(ref, str) or ref.count(".") != 1:
        ld.error(line, f"expected block.port, got {ref!r}")
        return None
    block, port = ref.split(".")
    if block in ld.broken:
        return None
    if block not in blocks:
        known = [*blocks, *ld.parts]
        ld.error(line, f"unknown block {block!r} in {ref!r}{suggest(block, known)}")
        return None
    ports = getattr(blocks[block].cls, kind)
    if port not in ports:
        what = "output" if kind == "OUTPUTS" else "input"
        ld.error(
            line,
            f"block {block!r} ({blocks[block].type}) has no {what} {port!r}"
            f"{suggest(port, ports)}; its {what}s: {', '.join(ports) or 'none'}",
        )
        return None
    return block, port


def resolve_outputs(
    ld: LoadContext, refs: list[Any], blocks: dict[str, BlockSpec], line: int
) -> list[tuple[str, str]]:
    """Output ports named ``block.port`` (``all``: every output of every block), each once,
    in the order given; bad names are reported at ``line``."""
    out: list[tuple[str, str]] = []
    for ref in refs:
        if ref == "all":
            out += [(b.name, p) for b in blocks.values() for p in b.cls.OUTPUTS]
            continue
        out += resolve_ports(ld, ref, blocks, "OUTPUTS", line)
    return list(dict.fromkeys(out))


def edge_policy(ld: LoadContext, item: LineDict, values: dict[str, Any]) -> dict[str, Any] | None:
    out: dict[str, Any] = {}
    ok = True
    item = _substituted(ld, item, values)
    policy = item.get("policy", "queue")
    if policy not in ("queue", "latest"):
        ld.error(item.line("policy"), f"policy must be queue or latest, got {policy!r}")
        ok = False
    out["policy"] = policy
    for key, kind in (
        ("capacity", int),
        ("max_age_ms", float),
        ("delay_ms", float),
        ("hold", bool),
    ):
        if key not in item:
            continue
        value = item[key]
        good = (
            isinstance(value, bool)
            if kind is bool
            else (
                isinstance(value, (int, float))
                and not isinstance(value, bool)
                and (kind is float or isinstance(value, int))
            )
        )
        if not good or (kind is not bool and value < 0) or (key == "capacity" and value < 1):
            ld.error(
                item.line(key),
                f"{key} must be a {'positive ' if kind is not bool else ''}"
                f"{kind.__name__}, got {value!r}",
            )
            ok = False
            continue
        out[key] = kind(value)
    if "max_age_ms" in out and policy != "latest":
        ld.error(item.line("max_age_ms"), "max_age_ms applies to policy: latest only")
        ok = False
    if "capacity" in out and policy != "queue":
        ld.error(item.line("capacity"), "capacity applies to policy: queue only")
        ok = False
    return out if ok else None


def _substituted(ld: LoadContext, item: LineDict, values: dict[str, Any]) -> LineDict:
    """The edge's settings with ``${var}`` references replaced, lines kept."""
    out = LineDict()
    for key, value in item.items():
        out[key] = substitute(ld, value, values, item.line(key)) if values else value
    out.lines = dict(getattr(item, "lines", {}))
    out.start_line = getattr(item, "start_line", 0)
    return out
