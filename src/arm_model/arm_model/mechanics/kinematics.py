"""Branch transformations: every node frame of the graph in terms of the joint coordinates.

Following the graph-theoretic method (section 2.3), the across variables of the tree branches
(arm-element translations, joint rotations) are composed outward from the datum along the
unique tree path to each node. A chord's across variables (the relative position and
orientation of its end nodes) then follow from the branch coordinates alone.

Each node gets its rotation matrix R (node frame -> global), its position p and its angular
velocity Jacobian Jw (omega = Jw q'). The translational Jacobian is dp/dq.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..errors import GraphError
from ..graph.components import ArmElement, Joint
from ..graph.expressions import symbol


@dataclass
class NodeFrame:
    rotation: sp.Matrix   # 3x3, node frame to global
    position: sp.Matrix   # 3x1, global
    omega_jacobian: sp.Matrix  # 3 x n, omega = Jw q'


@dataclass
class Coordinate:
    """A generalised (branch) coordinate contributed by a joint edge."""

    name: str
    edge: int
    q: sp.Symbol      # angle
    qd: sp.Symbol     # rate
    qdd: sp.Symbol    # acceleration


def joint_coordinates(tree, names=None):
    """One coordinate per degree of freedom of the tree's joints, in order of edge number.

    Default names are q1, q2, ...; ``names`` (a list) renames them in the same order.
    """
    joints = sorted((e for e in tree.branches if isinstance(e.component, Joint)
                     and e.component.dof > 0), key=lambda e: e.number)
    coords = []
    for e in joints:
        for k in range(e.component.dof):
            coords.append(e)
    if names is not None and len(names) != len(coords):
        raise GraphError(f"{len(names)} coordinate names given for {len(coords)} joint "
                         "coordinates")
    out = []
    for i, e in enumerate(coords):
        name = names[i] if names is not None else f"q{i + 1}"
        out.append(Coordinate(name, e.number, symbol(name), symbol(name + "_d"),
                              symbol(name + "_dd")))
    return out


def branch_transformations(graph, tree, coordinates, simplify=True):
    """Frames of all nodes (dict node -> :class:`NodeFrame`) by composing the branch
    transformations outward from the datum (``simplify``: trigsimp each rotation)."""
    n = len(coordinates)
    by_edge = {}
    for i, c in enumerate(coordinates):
        by_edge.setdefault(c.edge, []).append(i)
    frames = {graph.datum: NodeFrame(sp.eye(3), sp.zeros(3, 1), sp.zeros(3, n))}
    for node in tree.order[1:]:
        edge = tree.parent_edge[node]
        forward = edge.end == node
        parent = frames[edge.start if forward else edge.end]
        comp = edge.component
        if isinstance(comp, ArmElement):
            offset = parent.rotation * comp.coords
            position = parent.position + offset if forward else parent.position - offset
            frames[node] = NodeFrame(parent.rotation, position, parent.omega_jacobian)
        elif isinstance(comp, Joint):
            idx = by_edge.get(edge.number, [])
            qj = [coordinates[i].q for i in idx]
            rel = comp.rotation(qj)
            rotation = parent.rotation * rel if forward else parent.rotation * rel.T
            # c1 c2 - s1 s2 -> cos(q1 + q2): keeps every later expression compact
            if simplify:
                rotation = rotation.applyfunc(sp.trigsimp)
            axes = comp.axes(qj)
            jw = sp.Matrix(parent.omega_jacobian)
            # omega_end - omega_start = R_start * axes * q'_joint
            start_rotation = parent.rotation if forward else rotation
            sign = 1 if forward else -1
            for k, i in enumerate(idx):
                jw[:, i] += sign * start_rotation * axes[:, k]
            frames[node] = NodeFrame(rotation, parent.position, jw)
        else:  # pragma: no cover - spanning_tree() admits only arm elements and joints
            raise GraphError("only arm elements and joints can be branches", edge=edge.number)
    return frames
