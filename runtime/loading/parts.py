"""Subgraphs: a graph file used as a block of another (docs/graphs.md, "Parts").

    # graphs/parts/perception.yaml            # in a graph:
    vars: {window_ms: 0.0}                     blocks:
    blocks: [...]                                - {name: perception, graph: parts/perception.yaml,
    connections: [...]                              params: {window_ms: "${window_ms}"}}
    inputs: {packets: batcher.packets}         connections:
    outputs: {estimate: tracker.estimate}        - {from: camera.events, to: perception.packets}

A part's vars are the include's params, its ``inputs``/``outputs`` the include's ports (an
input may feed several inner inputs). Its blocks join the graph under their own names (with
``prefix:`` prepended, to use one part twice), so metrics, ``--set block.param`` and
recordings name them as if written out; the include's ``process:``/``host:`` place them. A
part is loaded with a context of its own: its problems name its file and line and, after
them, the include's ``file:LINE``. Parts may use parts; a part that includes itself is an
error.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ultrafine.runtime.graph import DEFAULT_PROCESS, BlockSpec, EdgeSpec
from ultrafine.runtime.loading.context import LoadContext
from ultrafine.runtime.loading.edges import load_edges, resolve_ports
from ultrafine.runtime.loading.problems import Problem, suggest
from ultrafine.runtime.loading.vars import load_vars, substitute
from ultrafine.runtime.loading.yamlsrc import LineDict, LineList, YamlError, load

INCLUDE_KEYS = ("name", "graph", "params", "process", "host", "prefix", "doc")
PART_KEYS = ("name", "description", "vars", "blocks", "connections", "inputs", "outputs")


@dataclasses.dataclass
class PartSpec:
    """A subgraph used in a graph: its file, its blocks (graph names) and its ports."""

    name: str
    path: Path
    line: int  # of the include, in the including file
    blocks: list[str]
    inputs: dict[str, list[tuple[str, str]]]  # part port -> the inner inputs it feeds
    outputs: dict[str, tuple[str, str]]  # part port -> the inner output it is
    edges: list[EdgeSpec]  # inside the part (and its parts)
    parts: dict[str, PartSpec] = dataclasses.field(default_factory=dict)  # parts it uses
    broken_ports: set[str] = dataclasses.field(default_factory=set)  # on a block of a bad
    # type, already reported: edges to them are no errors of their own


def load_part(
    ld: LoadContext,
    item: LineDict,
    name: str,
    line: int,
    values: dict[str, Any],
    param_overrides: dict[str, dict[str, Any]],
    load_blocks: Callable[..., dict[str, BlockSpec]],
) -> dict[str, BlockSpec]:
    """The blocks of the part ``item`` includes as ``name``, as graph blocks; registers the
    part (``ld.parts``) and its inner edges. Problems go to ``ld``."""
    sub = _open(ld, item, name, line)
    if sub is None:
        return {}
    sub_ld, doc = sub
    prefix = item.get("prefix", "")
    if not isinstance(prefix, str) or (prefix and not prefix.isidentifier()):
        ld.error(item.line("prefix"), f"part {name!r}: prefix must be an identifier")
        prefix = ""
    params = _params(ld, item, name, doc, values, param_overrides)
    sub_values = load_vars(sub_ld, doc.get("vars"), params)
    # --set block.param for the part's blocks: they take theirs, the rest go back
    local = {k[len(prefix) :]: v for k, v in param_overrides.items() if k.startswith(prefix)}
    blocks = load_blocks(sub_ld, doc.get("blocks", LineList()), sub_values, local, False)
    for key in [k for k in param_overrides if k.startswith(prefix)]:
        if key[len(prefix) :] not in local:
            param_overrides.pop(key)  # taken inside
    edges = load_edges(sub_ld, doc.get("connections"), blocks, sub_values)
    edges += [e for p in sub_ld.parts.values() for e in p.edges]
    broken: set[str] = set()  # ports on blocks of a bad type
    inputs = _ports(sub_ld, doc, "inputs", blocks, broken)
    outputs = {p: refs[0] for p, refs in _ports(sub_ld, doc, "outputs", blocks, broken).items()}
    ld.problems += sub_ld.problems
    rename = {b: prefix + b for b in blocks}
    spec = PartSpec(
        name, sub_ld.path, line, list(rename.values()),
        {p: [(rename[b], q) for b, q in refs] for p, refs in inputs.items()},
        {p: (rename[b], q) for p, (b, q) in outputs.items()},
        [_renamed(e, rename) for e in edges], sub_ld.parts, broken,
    )  # fmt: skip
    ld.parts[name] = spec
    ld.broken |= {rename.get(b, prefix + b) for b in sub_ld.broken}
    ld.wired_inputs |= {(rename[b], p) for b, p in sub_ld.wired_inputs if b in rename}
    return {rename[b]: _placed(ld, item, rename[b], s, line) for b, s in blocks.items()}


def _open(ld: LoadContext, item: LineDict, name: str, line: int):
    """The part's own context and document, or None (the problem reported)."""
    ref = item.get("graph")
    if not isinstance(ref, str) or not ref:
        ld.error(item.line("graph"), f"part {name!r}: graph must be a file name, got {ref!r}")
        return None
    path = Path(os.path.normpath(ld.path.parent / ref))  # as the user named the graph
    chain = [*ld.stack, ld.path.resolve()]
    if path.resolve() in chain:
        loop = " -> ".join(p.name for p in [*chain, path])
        ld.error(item.line("graph"), f"part {name!r} includes itself: {loop}")
        return None
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        ld.error(item.line("graph"), f"part {name!r}: cannot read {ref!r}: {exc.strerror}")
        return None
    used_at = f"in part {name!r}, used at {ld.path}:{line}"
    sub = LoadContext(path, text, used_at + (f"; {ld.included_at}" if ld.included_at else ""),
                      tuple(chain), given_by=f"part {name!r}: params:")  # fmt: skip
    try:
        doc, duplicates = load(text)
    except YamlError as exc:
        ld.problems.append(Problem(str(path), exc.line, f"{exc} (column {exc.column}) "
                                                        f"({sub.included_at})"))  # fmt: skip
        return None
    for key, dup_line in duplicates:
        sub.error(dup_line, f"duplicate key {key!r}")
    if not isinstance(doc, dict):
        ld.error(item.line("graph"), f"part {name!r}: {ref} is not a YAML mapping")
        return None
    sub.check_keys(doc, PART_KEYS, "a part")
    return sub, doc


def _params(ld: LoadContext, item, name, doc, values, param_overrides) -> dict[str, Any]:
    """The include's params (the including graph's vars substituted) and its ``--set
    name.param`` overrides, each a var of the part."""
    raw = item.get("params") or LineDict()
    if not isinstance(raw, dict):
        ld.error(item.line("params"), f"part {name!r}: params must be a mapping")
        raw = LineDict()
    params = substitute(ld, dict(raw), values, item.line("params"))
    params.update(param_overrides.pop(name, {}))
    known = doc.get("vars") if isinstance(doc.get("vars"), dict) else {}
    for key in [k for k in params if k not in known]:
        where = raw.line(key) if isinstance(raw, LineDict) and key in raw else item.line("params")
        listed = ", ".join(known) or "none"
        ld.error(where, f"part {name!r} ({item['graph']}) has no param {key!r}"
                        f"{suggest(key, known)}; its params: {listed}")  # fmt: skip
        params.pop(key)
    return params


def _ports(
    ld: LoadContext, doc: LineDict, key: str, blocks: dict, broken: set[str]
) -> dict[str, list]:
    """The part's ``inputs:`` or ``outputs:`` (port: block.port, or a list for an input);
    the ports on a block of a bad type go to ``broken`` (no errors of their own later)."""
    node = doc.get(key)
    if node is None:
        return {}
    if not isinstance(node, dict):
        ld.error(doc.line(key), f"{key} must be a mapping of port: block.port")
        return {}
    kind = "INPUTS" if key == "inputs" else "OUTPUTS"
    out = {}
    for port, refs in node.items():
        if not isinstance(port, str) or not port.isidentifier():
            ld.error(node.line(port), f"{key}: port name must be an identifier, got {port!r}")
            continue
        many = refs if isinstance(refs, list) else [refs]
        if any(isinstance(r, str) and r.split(".")[0] in ld.broken for r in many):
            broken.add(port)
        if kind == "OUTPUTS" and len(many) != 1:
            ld.error(node.line(port), f"output {port!r} must be one block.port, got {refs!r}")
            continue
        found = [r for ref in many for r in resolve_ports(ld, ref, blocks, kind, node.line(port))]
        if found:  # an input is wired only by a connection to it in the including graph
            out[port] = found
    return out


def _placed(ld: LoadContext, item, name: str, spec: BlockSpec, line: int) -> BlockSpec:
    """The part's block as a graph block: its graph name; the include's host, and its
    process for the blocks that name none of their own (else the host's own process)."""
    host, process = item.get("host"), item.get("process")
    own_process = spec.process != DEFAULT_PROCESS
    spec = dataclasses.replace(spec, name=name)
    if spec.host is not None:  # its own host: errors about it are said at the include
        ld.host_lines[name] = line
    if host is not None:
        if not isinstance(host, str) or not host.isidentifier():
            ld.error(item.line("host"), f"part {item['name']!r}: host must be an identifier")
        else:
            spec.host = host
            ld.host_lines[name] = item.line("host")
            if not own_process:
                spec.process = host  # a host's own process, as for a block
    if process is not None:
        if not isinstance(process, str) or not process.isidentifier():
            ld.error(item.line("process"), f"part {item['name']!r}: process must be an identifier")
        elif not own_process:
            spec.process = process
    ld.block_lines[name] = line
    return spec


def _renamed(edge: EdgeSpec, rename: dict[str, str]) -> EdgeSpec:
    return dataclasses.replace(edge, src=rename.get(edge.src, edge.src),
                               dst=rename.get(edge.dst, edge.dst))  # fmt: skip
