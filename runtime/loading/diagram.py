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


def to_mermaid(graph: Graph, collapsed: bool = False) -> str:
    """Mermaid flowchart text; ``collapsed``: each part drawn as one node."""
    lines = ["flowchart LR"]
    budget = cross_host_budget(graph) if graph.hosts else {}
    nodes, edges = _nodes_and_edges(graph, collapsed)
    for host, processes in _groups(graph):
        pad = "  " if host is None else "    "
        if host is not None:
            lines.append(f'  subgraph host_{host}["host {host}"]')
        for process in processes:
            lines.append(f'{pad}subgraph {process}["process {process}"]')
            here = [n for n in nodes if n.process == process]
            for part in dict.fromkeys(n.part for n in here):
                inner = pad + ("  " if part is None else "    ")
                if part is not None:
                    path = graph.parts[part].path.name
                    lines.append(f'{pad}  subgraph part_{part}_{process}["part {part} ({path})"]')
                for node in (n for n in here if n.part == part):
                    name, kind = node.label.split("|")
                    lines.append(f'{inner}{node.id}["{name}<br/><i>{kind}</i>"]')
                if part is not None:
                    lines.append(f"{pad}  end")
            lines.append(f"{pad}end")
        if host is not None:
            lines.append("  end")
    for edge, src, dst, ports in edges:
        arrow = "==>" if edge.label in budget else ("-.->" if edge.breaks_cycles else "-->")
        lines.append(f'  {src} {arrow}|"{_edge_note(edge, budget, ports)}"| {dst}')
    return "\n".join(lines) + "\n"


def to_dot(graph: Graph, collapsed: bool = False) -> str:
    """Graphviz dot text; ``collapsed``: each part drawn as one node."""
    lines = [f'digraph "{graph.name}" {{', "  rankdir=LR;", "  node [shape=box];"]
    budget = cross_host_budget(graph) if graph.hosts else {}
    nodes, edges = _nodes_and_edges(graph, collapsed)
    for host, processes in _groups(graph):
        pad = "  " if host is None else "    "
        if host is not None:
            lines += [f'  subgraph "cluster_host_{host}" {{', f'    label="host {host}";']
        for process in processes:
            lines.append(f'{pad}subgraph "cluster_{process}" {{')
            lines.append(f'{pad}  label="process {process}";')
            here = [n for n in nodes if n.process == process]
            for part in dict.fromkeys(n.part for n in here):
                inner = pad + ("  " if part is None else "    ")
                if part is not None:
                    path = graph.parts[part].path.name
                    lines.append(f'{pad}  subgraph "cluster_part_{part}_{process}" {{')
                    lines.append(f'{pad}    label="part {part} ({path})"; style=dashed;')
                for node in (n for n in here if n.part == part):
                    name, kind = node.label.split("|")
                    shape = ", shape=box3d" if node.id in graph.parts else ""
                    lines.append(f'{inner}"{node.id}" [label="{name}\\n{kind}"{shape}];')
                if part is not None:
                    lines.append(f"{pad}  }}")
            lines.append(f"{pad}}}")
        if host is not None:
            lines.append("  }")
    for edge, src, dst, ports in edges:
        style = ", style=dashed" if edge.breaks_cycles else ""
        style += ", penwidth=3, color=red" if edge.label in budget else ""
        note = _edge_note(edge, budget, ports)
        lines.append(f'  "{src}" -> "{dst}" [label="{note}"{style}];')
    lines.append("}")
    return "\n".join(lines) + "\n"
