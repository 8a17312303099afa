"""Order of the components for Gauss–Seidel: along the signal graph, upstream first. Cycles
(feedback through co-simulation FMUs) are found as strongly connected components; inside one the
master keeps the declaration order and the connections that point backwards read the value of
the previous communication point — reported, since with direct feedthrough on the whole cycle it
is an algebraic loop that the step delay only approximates."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Sequence, Set, Tuple

from .system import ConnectionSpec


@dataclass
class Ordering:
    order: List[str]                         # components, upstream first
    loops: List[List[str]]                   # strongly connected components with more than one member (or a self loop)
    delayed: List[ConnectionSpec]            # connections whose source steps after their destination


def strongly_connected(nodes: Sequence[str], edges: Dict[str, Set[str]]) -> List[List[str]]:
    """Tarjan's algorithm (iterative), components in reverse topological order of the condensation."""
    index: Dict[str, int] = {}
    low: Dict[str, int] = {}
    on_stack: Set[str] = set()
    stack: List[str] = []
    result: List[List[str]] = []
    counter = 0
    for root in nodes:
        if root in index:
            continue
        work: List[Tuple[str, int]] = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack.add(v)
            succ = sorted(edges.get(v, ()), key=nodes.index)
            if i < len(succ):
                work.append((v, i + 1))
                w = succ[i]
                if w not in index:
                    work.append((w, 0))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                result.append(sorted(comp, key=nodes.index))
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
    return result


def gauss_seidel_order(components: Sequence[str], connections: Sequence[ConnectionSpec]) -> Ordering:
    edges: Dict[str, Set[str]] = {c: set() for c in components}
    for con in connections:
        edges[con.src_component].add(con.dst_component)
    sccs = strongly_connected(list(components), edges)
    order = [name for comp in reversed(sccs) for name in comp]
    position = {name: k for k, name in enumerate(order)}
    loops = [comp for comp in sccs if len(comp) > 1 or comp[0] in edges[comp[0]]]
    delayed = [c for c in connections if position[c.src_component] >= position[c.dst_component]]
    return Ordering(order, [sorted(l, key=position.get) for l in reversed(loops)], delayed)
