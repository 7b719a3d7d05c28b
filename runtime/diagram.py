"""Block diagrams of a graph as Mermaid or Graphviz dot text, processes drawn as clusters."""

from __future__ import annotations

from .graph import Graph


def _edge_note(edge) -> str:
    notes = []
    if edge.policy == "latest":
        notes.append("latest" + (f" {edge.max_age_ms:g} ms" if edge.max_age_ms is not None else ""))
    if edge.delay_ms:
        notes.append(f"delay {edge.delay_ms:g} ms")
    if edge.hold:
        notes.append("hold")
    return ", ".join([f"{edge.src_port} -> {edge.dst_port}"] + notes)


def to_mermaid(graph: Graph) -> str:
    lines = ["flowchart LR"]
    for process in graph.processes:
        lines.append(f'  subgraph {process}["process {process}"]')
        for block in graph.blocks_in(process):
            lines.append(f'    {block.name}["{block.name}<br/><i>{block.type}</i>"]')
        lines.append("  end")
    for edge in graph.edges:
        arrow = "-.->" if edge.breaks_cycles else "-->"
        lines.append(f'  {edge.src} {arrow}|"{_edge_note(edge)}"| {edge.dst}')
    return "\n".join(lines) + "\n"


def to_dot(graph: Graph) -> str:
    lines = [f'digraph "{graph.name}" {{', "  rankdir=LR;", "  node [shape=box];"]
    for process in graph.processes:
        lines.append(f'  subgraph "cluster_{process}" {{')
        lines.append(f'    label="process {process}";')
        for block in graph.blocks_in(process):
            lines.append(f'    "{block.name}" [label="{block.name}\\n{block.type}"];')
        lines.append("  }")
    for edge in graph.edges:
        style = ", style=dashed" if edge.breaks_cycles else ""
        lines.append(f'  "{edge.src}" -> "{edge.dst}" [label="{_edge_note(edge)}"{style}];')
    lines.append("}")
    return "\n".join(lines) + "\n"
