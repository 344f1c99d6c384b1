"""The linear graph of a multibody system: nodes (frames), edges (components), the incidence
matrix and the spanning tree (thesis section 2.3).

Nodes are numbered 1..n as in DynaFlex; the datum is the ground (inertial) node. An edge runs
from its start node to its end node. The incidence matrix has +1 where an edge leaves a node and
-1 where it enters. Tree edges (branches) must be kinematic components (arm elements and joints):
the system equations then come out in joint coordinates, one per degree of freedom, with no
Lagrange multipliers for open-loop systems (eq. 2.4-2.6).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..errors import GraphError
from .components import Component, Joint, via_node


@dataclass
class Edge:
    """One edge of the graph: ``number`` as in the input, start and end node, its component,
    the tree flag as given (True, False or None for "choose automatically") and the input line."""

    number: int
    start: int
    end: int
    component: Component
    in_tree: bool | None = None
    line: int | None = None

    @property
    def kind(self):
        return self.component.kind


@dataclass
class SpanningTree:
    """A spanning tree of the graph rooted at the datum.

    ``parent_edge[node]`` is the branch through which ``node`` is reached from the datum and
    ``order`` lists the nodes datum first, each after its parent, so that branch
    transformations can be composed outward (the path from the datum to any node is unique).
    """

    branches: list
    chords: list
    parent_edge: dict
    order: list

    def path_edges(self, node):
        """Branches on the unique path from the datum to ``node``, datum side first."""
        path = []
        while node in self.parent_edge:
            edge = self.parent_edge[node]
            path.append(edge)
            node = edge.start if edge.end == node else edge.end
        return path[::-1]

    def subtree_nodes(self, edge):
        """Nodes on the far side of branch ``edge`` from the datum (the distal side)."""
        distal = edge.end if self.parent_edge.get(edge.end) is edge else edge.start
        nodes = {distal}
        for node in self.order:
            if node in nodes:
                continue
            e = self.parent_edge.get(node)
            if e is not None:
                parent = e.start if e.end == node else e.end
                if parent in nodes:
                    nodes.add(node)
        return nodes, distal


@dataclass
class LinearGraph:
    """Topology plus components of a multibody system."""

    n_nodes: int
    datum: int
    edges: list = field(default_factory=list)
    name: str = "graph"
    source: str | None = None

    def edge(self, number):
        for e in self.edges:
            if e.number == number:
                return e
        raise KeyError(number)

    def incidence_matrix(self):
        """n_nodes x n_edges matrix, +1 where an edge starts and -1 where it ends (edges in
        the order given)."""
        a = np.zeros((self.n_nodes, len(self.edges)), dtype=int)
        for k, e in enumerate(self.edges):
            a[e.start - 1, k] += 1
            a[e.end - 1, k] -= 1
        return a

    def _error(self, message, edge=None):
        return GraphError(message, edge=edge.number if edge else None,
                          line=edge.line if edge else None, source=self.source)

    def validate(self):
        """Check counts, node ranges, datum and edge numbering; raise :class:`GraphError`."""
        if self.n_nodes < 1:
            raise GraphError(f"number of nodes must be positive, got {self.n_nodes}",
                             source=self.source)
        if self.datum is None:
            raise GraphError("no datum (ground node) given", source=self.source)
        if not 1 <= self.datum <= self.n_nodes:
            raise GraphError(f"datum {self.datum} is not a node (nodes are 1..{self.n_nodes})",
                             source=self.source)
        if not self.edges:
            raise GraphError("graph has no edges", source=self.source)
        if self.n_nodes > len(self.edges) + 1:       # checked before anything is allocated
            raise GraphError(f"{self.n_nodes} nodes but {len(self.edges)} edges: a connected "
                             f"graph of {self.n_nodes} nodes needs at least "
                             f"{self.n_nodes - 1} edges", source=self.source)
        seen = {}
        for e in self.edges:
            if e.number in seen:
                raise self._error(f"edge number {e.number} defined twice (first on line "
                                  f"{seen[e.number].line})", e)
            seen[e.number] = e
            for node in (e.start, e.end):
                if not 1 <= node <= self.n_nodes:
                    raise self._error(f"node {node} out of range 1..{self.n_nodes}", e)
            if e.start == e.end:
                raise self._error(f"edge starts and ends at the same node {e.start}", e)
            for node in map(via_node, getattr(e.component, "via", ())):
                if not 1 <= node <= self.n_nodes:
                    raise self._error(f"via node {node} out of range 1..{self.n_nodes}", e)
            n_segments = len(getattr(e.component, "via", ())) + 1
            for w in getattr(e.component, "wraps", ()):
                if not 1 <= w.node <= self.n_nodes:
                    raise self._error(f"wrap surface {w.name!r}: node {w.node} out of range "
                                      f"1..{self.n_nodes}", e)
                for k in w.segments:
                    if k > n_segments:
                        raise self._error(f"wrap surface {w.name!r}: segment {k}, but the "
                                          f"path has {n_segments}", e)
            if e.kind == "body" and self.datum not in (e.start, e.end):
                raise self._error("a body (mass) edge must connect the datum to the body's "
                                  "node", e)
        connected = self._reachable(self.edges)
        missing = sorted(set(range(1, self.n_nodes + 1)) - connected)
        if missing:
            raise GraphError(f"graph is disconnected: node(s) {missing} not connected to the "
                             f"datum {self.datum}", source=self.source)

    def _reachable(self, edges):
        adjacent = {}
        for e in edges:
            adjacent.setdefault(e.start, []).append(e.end)
            adjacent.setdefault(e.end, []).append(e.start)
        seen, todo = {self.datum}, deque([self.datum])
        while todo:
            for m in adjacent.get(todo.popleft(), ()):
                if m not in seen:
                    seen.add(m)
                    todo.append(m)
        return seen

    def spanning_tree(self):
        """The spanning tree from the tree flags; edges without a flag are chosen
        automatically (joints first, then arm elements). Bodies and force drivers are chords.

        Raises :class:`GraphError` for a tree with a cycle, a tree that does not span the
        graph, a body or force driver flagged into the tree, or a kinematic chord (closed
        kinematic loops are not supported yet).
        """
        self.validate()
        parent = list(range(self.n_nodes + 1))

        def find(n):
            while parent[n] != n:
                parent[n] = parent[parent[n]]
                n = parent[n]
            return n

        branches = []
        for e in self.edges:
            if e.in_tree and e.kind not in ("arm", "joint"):
                raise self._error(f"{e.component.code} edge flagged into the tree: only arm "
                                  "elements and joints can be branches (joint coordinates)", e)
        flagged = [e for e in self.edges if e.in_tree]
        auto = sorted((e for e in self.edges if e.in_tree is None and e.kind in ("arm", "joint")),
                      key=lambda e: (0 if isinstance(e.component, Joint) else 1, e.number))
        for e in flagged:
            a, b = find(e.start), find(e.end)
            if a == b:
                path = self._tree_path(branches, e.start, e.end)
                raise self._error(f"tree has a cycle: edge {e.number} closes a loop through "
                                  f"nodes {path}", e)
            parent[a] = b
            branches.append(e)
        for e in auto:
            a, b = find(e.start), find(e.end)
            if a != b:
                parent[a] = b
                branches.append(e)
        if len(branches) != self.n_nodes - 1:
            covered = self._reachable(branches)
            missing = sorted(set(range(1, self.n_nodes + 1)) - covered)
            raise GraphError(f"tree does not span the graph: node(s) {missing} not reached "
                             f"from the datum through tree edges", source=self.source)
        chords = [e for e in self.edges if e not in branches]
        for e in chords:
            if e.kind in ("arm", "joint"):
                raise self._error(f"{e.component.code} edge is a chord: it closes a kinematic "
                                  "loop, and closed loops are not supported", e)
        parent_edge, order = {}, [self.datum]
        adjacent = {}
        for e in branches:
            adjacent.setdefault(e.start, []).append(e)
            adjacent.setdefault(e.end, []).append(e)
        todo = deque([self.datum])
        while todo:
            node = todo.popleft()
            for e in sorted(adjacent.get(node, ()), key=lambda e: e.number):
                other = e.end if e.start == node else e.start
                if other != self.datum and other not in parent_edge:
                    parent_edge[other] = e
                    order.append(other)
                    todo.append(other)
        return SpanningTree(branches=branches, chords=chords, parent_edge=parent_edge,
                            order=order)

    @staticmethod
    def _tree_path(branches, a, b):
        adjacent = {}
        for e in branches:
            adjacent.setdefault(e.start, []).append(e.end)
            adjacent.setdefault(e.end, []).append(e.start)
        prev, todo = {a: None}, deque([a])
        while todo:
            n = todo.popleft()
            if n == b:
                break
            for m in adjacent.get(n, ()):
                if m not in prev:
                    prev[m] = n
                    todo.append(m)
        path, n = [], b
        while n is not None and n in prev:
            path.append(n)
            n = prev[n]
        return path[::-1]
