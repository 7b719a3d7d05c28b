"""Block diagrams of a graph as Mermaid or Graphviz dot text.

Processes are drawn as clusters, inside a cluster per host for a graph with ``hosts:``;
an edge that crosses hosts is drawn thick and labelled with its expected bandwidth
(:mod:`ultrafine.runtime.hosts.budget` says how it is estimated). A subgraph (a part) is
drawn expanded, as a cluster of its blocks, or collapsed, as one node whose edges are
labelled with the part's own port names.
"""

from __future__ import annotations

import dataclasses

from ultrafine.runtime.graph import EdgeSpec, Graph
from ultrafine.runtime.hosts.budget import cross_host_budget, human_rate


@dataclasses.dataclass
class _Node:
    id: str
    label: str  # name, then type (or the part's file)
    process: str
    part: str | None  # the part it is drawn in (expanded), None outside any


def _nodes_and_edges(graph: Graph, collapsed: bool) -> tuple[list[_Node], list]:
    """What to draw: nodes (a block, or a collapsed part) and edges (edge, src id, dst id,
    label) with a collapsed part's inner edges left out."""
    owner = {b: name for name, part in graph.parts.items() for b in part.blocks}
    nodes: dict[str, _Node] = {}
    for block in graph.blocks.values():
        part = owner.get(block.name)
        if collapsed and part is not None:
            spec = graph.parts[part]
            label = f"{part}|part {spec.path.name}"
            nodes.setdefault(part, _Node(part, label, block.process, None))
        else:
            label = f"{block.name}|{block.type}"
            nodes[block.name] = _Node(block.name, label, block.process, part)
    edges = []
    for edge in graph.edges:
        src, dst = edge.src, edge.dst
        if collapsed:
            src, dst = owner.get(src, src), owner.get(dst, dst)
            if src == dst and src in graph.parts:
                continue  # inside a collapsed part
        edges.append((edge, src, dst, _ports_label(graph, edge, src, dst)))
    return list(nodes.values()), edges


def _ports_label(graph: Graph, edge: EdgeSpec, src: str, dst: str) -> str:
    """``out -> in``, a collapsed part's port named as the part names it."""
    out, inp = edge.src_port, edge.dst_port
    if src in graph.parts:
        outs = graph.parts[src].outputs
        out = next((p for p, ref in outs.items() if ref == (edge.src, edge.src_port)),
                   f"{edge.src}.{edge.src_port}")  # fmt: skip
    if dst in graph.parts:
        ins = graph.parts[dst].inputs
        inp = next((p for p, refs in ins.items() if (edge.dst, edge.dst_port) in refs),
                   f"{edge.dst}.{edge.dst_port}")  # fmt: skip
    return f"{out} -> {inp}"


def _edge_note(edge, budget: dict, ports: str) -> str:
    notes = []
    if edge.policy == "latest":
        notes.append("latest" + (f" {edge.max_age_ms:g} ms" if edge.max_age_ms is not None else ""))
    if edge.delay_ms:
        notes.append(f"delay {edge.delay_ms:g} ms")
    if edge.hold:
        notes.append("hold")
    if edge.label in budget:
        rate, size, bytes_s = budget[edge.label]
        notes.append(f"crosses hosts ~{human_rate(bytes_s)} ({rate:g} Hz x {size:,.0f} B)")
    return ", ".join([ports] + notes)


def _groups(graph: Graph) -> list[tuple[str | None, list[str]]]:
    """(host or None, its processes) in drawing order."""
    if not graph.hosts:
        return [(None, list(graph.processes))]
    return [(h, graph.processes_on(h)) for h in graph.hosts]


def _clusters(graph: Graph, nodes: list[_Node], opening, closing, drawn) -> list[str]:
    """The nodes inside their clusters (host, process, part), as lines: ``opening(kind,
    name, label, pad)`` and ``closing(pad)`` give a cluster's first and last lines,
    ``drawn(node, pad)`` a node's line."""
    lines: list[str] = []
    for host, processes in _groups(graph):
        depth = 1 if host is None else 2
        if host is not None:
            lines += opening(f"host_{host}", f"host {host}", "  ")
        for process in processes:
            pad = "  " * depth
            lines += opening(process, f"process {process}", pad)
            here = [n for n in nodes if n.process == process]
            for part in dict.fromkeys(n.part for n in here):
                inner = pad + "  "
                if part is not None:
                    label = f"part {part} ({graph.parts[part].path.name})"
                    lines += opening(f"part_{part}_{process}", label, inner)
                lines += [drawn(n, inner + ("  " if part else "")) for n in here if n.part == part]
                if part is not None:
                    lines.append(closing(inner))
            lines.append(closing(pad))
        if host is not None:
            lines.append(closing("  "))
    return lines


def to_mermaid(graph: Graph, collapsed: bool = False) -> str:
    """Mermaid flowchart text; ``collapsed``: each part drawn as one node."""
    budget = cross_host_budget(graph) if graph.hosts else {}
    nodes, edges = _nodes_and_edges(graph, collapsed)

    def drawn(node: _Node, pad: str) -> str:
        name, kind = node.label.split("|")
        return f'{pad}{node.id}["{name}<br/><i>{kind}</i>"]'

    lines = ["flowchart LR"] + _clusters(
        graph, nodes, lambda id_, label, pad: [f'{pad}subgraph {id_}["{label}"]'],
        lambda pad: f"{pad}end", drawn,
    )  # fmt: skip
    for edge, src, dst, ports in edges:
        arrow = "==>" if edge.label in budget else ("-.->" if edge.breaks_cycles else "-->")
        lines.append(f'  {src} {arrow}|"{_edge_note(edge, budget, ports)}"| {dst}')
    return "\n".join(lines) + "\n"


def to_dot(graph: Graph, collapsed: bool = False) -> str:
    """Graphviz dot text; ``collapsed``: each part drawn as one node."""
    budget = cross_host_budget(graph) if graph.hosts else {}
    nodes, edges = _nodes_and_edges(graph, collapsed)

    def opening(id_: str, label: str, pad: str) -> list[str]:
        style = " style=dashed;" if id_.startswith("part_") else ""
        return [f'{pad}subgraph "cluster_{id_}" {{', f'{pad}  label="{label}";{style}']

    def drawn(node: _Node, pad: str) -> str:
        name, kind = node.label.split("|")
        shape = ", shape=box3d" if node.id in graph.parts else ""
        return f'{pad}"{node.id}" [label="{name}\\n{kind}"{shape}];'

    lines = [f'digraph "{graph.name}" {{', "  rankdir=LR;", "  node [shape=box];"]
    lines += _clusters(graph, nodes, opening, lambda pad: f"{pad}}}", drawn)
    for edge, src, dst, ports in edges:
        style = ", style=dashed" if edge.breaks_cycles else ""
        style += ", penwidth=3, color=red" if edge.label in budget else ""
        note = _edge_note(edge, budget, ports)
        lines.append(f'  "{src}" -> "{dst}" [label="{note}"{style}];')
    lines.append("}")
    return "\n".join(lines) + "\n"
