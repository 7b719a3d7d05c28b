"""Block diagrams of a graph as Mermaid or Graphviz dot text.

Processes are drawn as clusters, inside a cluster per host for a graph with ``hosts:``;
an edge that crosses hosts is drawn thick and labelled with its expected bandwidth
(:mod:`ultrafine.runtime.link_budget` says how it is estimated).
"""

from __future__ import annotations

from .graph import Graph
from .link_budget import cross_host_budget, human_rate


def _edge_note(edge, budget: dict) -> str:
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
    return ", ".join([f"{edge.src_port} -> {edge.dst_port}"] + notes)


def _groups(graph: Graph) -> list[tuple[str | None, list[str]]]:
    """(host or None, its processes) in drawing order."""
    if not graph.hosts:
        return [(None, list(graph.processes))]
    return [(h, graph.processes_on(h)) for h in graph.hosts]


def to_mermaid(graph: Graph) -> str:
    lines = ["flowchart LR"]
    budget = cross_host_budget(graph) if graph.hosts else {}
    for host, processes in _groups(graph):
        pad = "  " if host is None else "    "
        if host is not None:
            lines.append(f'  subgraph host_{host}["host {host}"]')
        for process in processes:
            lines.append(f'{pad}subgraph {process}["process {process}"]')
            for block in graph.blocks_in(process):
                lines.append(f'{pad}  {block.name}["{block.name}<br/><i>{block.type}</i>"]')
            lines.append(f"{pad}end")
        if host is not None:
            lines.append("  end")
    for edge in graph.edges:
        arrow = "==>" if edge.label in budget else ("-.->" if edge.breaks_cycles else "-->")
        lines.append(f'  {edge.src} {arrow}|"{_edge_note(edge, budget)}"| {edge.dst}')
    return "\n".join(lines) + "\n"


def to_dot(graph: Graph) -> str:
    lines = [f'digraph "{graph.name}" {{', "  rankdir=LR;", "  node [shape=box];"]
    budget = cross_host_budget(graph) if graph.hosts else {}
    for host, processes in _groups(graph):
        pad = "  " if host is None else "    "
        if host is not None:
            lines += [f'  subgraph "cluster_host_{host}" {{', f'    label="host {host}";']
        for process in processes:
            lines.append(f'{pad}subgraph "cluster_{process}" {{')
            lines.append(f'{pad}  label="process {process}";')
            for block in graph.blocks_in(process):
                lines.append(f'{pad}  "{block.name}" [label="{block.name}\\n{block.type}"];')
            lines.append(f"{pad}}}")
        if host is not None:
            lines.append("  }")
    for edge in graph.edges:
        style = ", style=dashed" if edge.breaks_cycles else ""
        style += ", penwidth=3, color=red" if edge.label in budget else ""
        note = _edge_note(edge, budget)
        lines.append(f'  "{edge.src}" -> "{edge.dst}" [label="{note}"{style}];')
    lines.append("}")
    return "\n".join(lines) + "\n"
