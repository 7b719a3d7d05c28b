"""Structural checks on a graph: algebraic loops (feedback cycles without a delay)."""

from __future__ import annotations

from collections.abc import Iterable


def algebraic_loops(blocks: Iterable[str], edges: Iterable) -> list[list[str]]:
    """Return each cycle of blocks joined only by edges that neither delay nor hold.

    A cycle is reported as the blocks of one strongly connected component, in a
    deterministic order starting from the smallest name.
    """
    names = list(blocks)
    succ: dict[str, list[str]] = {n: [] for n in names}
    self_loops = set()
    for e in edges:
        if e.breaks_cycles:
            continue
        succ[e.src].append(e.dst)
        if e.src == e.dst:
            self_loops.add(e.src)
    loops = [sorted(c) for c in _strongly_connected(names, succ) if len(c) > 1]
    loops += [[n] for n in sorted(self_loops)]
    return sorted(_cycle_order(c, succ) for c in loops)


def _cycle_order(component: list[str], succ: dict[str, list[str]]) -> list[str]:
    """Order a component's blocks along a path from its smallest name, for readable errors."""
    members, order, node = set(component), [component[0]], component[0]
    while True:
        nxt = sorted(n for n in succ[node] if n in members and n not in order)
        if not nxt:
            break
        node = nxt[0]
        order.append(node)
    return order + sorted(members - set(order))


def _strongly_connected(names: list[str], succ: dict[str, list[str]]) -> list[list[str]]:
    """Tarjan's algorithm, iterative (graphs are small, but recursion limits are not ours)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in names:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            node, i = work.pop()
            if i == 0:
                index[node] = low[node] = counter
                counter += 1
                stack.append(node)
                on_stack.add(node)
            children = succ[node]
            if i < len(children):
                work.append((node, i + 1))
                child = children[i]
                if child not in index:
                    work.append((child, 0))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            for child in children:
                if child in on_stack:
                    low[node] = min(low[node], low[child])
            if low[node] == index[node]:
                component = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    component.append(top)
                    if top == node:
                        break
                out.append(component)
    return out
