"""A readable YAML form of the same linear graph as the DynaFlex input format.

Example (the planar manipulator of section 2.3.3, abridged)::

    name: planar_manipulator
    nodes: 7
    datum: 7
    edges:
      - {number: 1, from: 1, to: 2, tree: true, type: arm, coords: [r1, 0, 0]}
      - {number: 4, from: 7, to: 1, tree: true, type: revolute}
      - {number: 6, from: 5, to: 6, tree: true, type: weld}
      - {number: 7, from: 7, to: 1, type: body, mass: m1,
         inertia: [[0, 0, 0], [0, 0, 0], [0, 0, J1]]}
      - {number: 10, from: 7, to: 1, type: joint_driver, torque: [0, 0, "T1(t)"]}
      - {number: 20, from: 16, to: 12, type: spring_damper_actuator,
         stiffness: k20, damping: d20, actuator: "f20(t)", via: [9]}
      - {number: 25, from: 1, to: 3, type: point_force, force: [0, W1, 0], frame: global}

``via`` (optional) lists the nodes the muscle path runs through between its two end nodes,
each a node number or ``{node: N, coordinate: NAME, range: [LO, HI]}`` (a conditional via
point, on the path only while the coordinate is in the closed range);
``wraps`` (optional) the surfaces its segments wrap over (arm_model.graph.wrapping), e.g.
``{name: TRI, surface: cylinder, node: 5, radius: 0.016, translation: [..], rotation: [..],
quadrant: all, segments: [2]}``.
An arm element with ``moving: {x: F, y: F, z: F}`` instead of ``coords`` places a moving
via point (OpenSim's MovingPathPoint), F a function of a coordinate, e.g. ``{function:
simm_spline, coordinate: q2, x: [..], y: [..]}`` (arm_model.graph.coordinate_functions).
``tree`` may be omitted (chosen automatically, joints first). Time functions ``name(t)`` are
the controls, as in DynaFlex; a ``controls:`` list may name them instead. A ``model:`` section
(parameters, actuator laws, names) may follow, in the form of the model files in
``arm_model/models``.
"""
from __future__ import annotations

import math

import sympy as sp
import yaml

from ..errors import GraphError
from .components import (ArmElement, ConditionalVia, JointDriver, PointForce, RevoluteJoint,
                         RigidBody, SphericalJoint, SpringDamperActuator, UniversalJoint,
                         WeldJoint)
from .coordinate_functions import CoordinateFunction
from .expressions import to_sympy
from .linear_graph import Edge, LinearGraph
from .wrapping import surface_from_dict

TYPES = {"arm": "AE_R", "revolute": "RV", "universal": "UJ", "spherical": "SPH",
         "weld": "WELD", "body": "BE_R",
         "joint_driver": "JD", "spring_damper_actuator": "LSD", "point_force": "PD"}


class _LineLoader(yaml.SafeLoader):
    """SafeLoader that records the line of every mapping (as key '__line__')."""


def _construct_mapping(loader, node, deep=False):
    mapping = loader.construct_mapping(node, deep=deep)
    mapping["__line__"] = node.start_mark.line + 1
    return mapping


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _strip_lines(obj):
    if isinstance(obj, dict):
        return {k: _strip_lines(v) for k, v in obj.items() if k != "__line__"}
    if isinstance(obj, list):
        return [_strip_lines(v) for v in obj]
    return obj


def load_yaml_document(text, source=None):
    """YAML text to Python objects (mappings carry '__line__'), with errors as GraphError."""
    try:
        doc = yaml.load(text, Loader=_LineLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise GraphError(f"not valid YAML: {getattr(exc, 'problem', exc)}",
                         line=mark.line + 1 if mark else None, source=source) from None
    if not isinstance(doc, dict):
        raise GraphError("a YAML graph must be a mapping with nodes, datum and edges",
                         source=source)
    return doc


def parse_yaml_graph(text, name=None, source=None):
    """Parse a YAML graph. Returns ``(graph, controls, model_section)``."""
    doc = load_yaml_document(text, source)
    line = doc.get("__line__")
    for key in ("nodes", "edges"):
        if key not in doc:
            raise GraphError(f"YAML graph has no '{key}'", line=line, source=source)
    if "datum" not in doc:
        raise GraphError("no datum (ground node) given", line=line, source=source)
    controls = set()
    order = []
    edges = []
    if not isinstance(doc["edges"], list):
        raise GraphError("'edges' must be a list", line=line, source=source)
    for raw in doc["edges"]:
        if not isinstance(raw, dict):
            raise GraphError(f"edge entry {raw!r} is not a mapping", line=line, source=source)
        ln = raw.get("__line__")
        number = raw.get("number")
        if not isinstance(number, int):
            raise GraphError("edge has no integer 'number'", line=ln, source=source)
        before = set(controls)
        comp = _component(raw, number, ln, controls, source)
        order += sorted(controls - before)
        for key in ("from", "to"):
            if not isinstance(raw.get(key), int):
                raise GraphError(f"edge needs an integer '{key}' node", edge=number, line=ln,
                                 source=source)
        tree = raw.get("tree")
        if tree not in (True, False, None):
            raise GraphError(f"tree must be true, false or omitted, not {tree!r}", edge=number,
                             line=ln, source=source)
        edges.append(Edge(number, raw["from"], raw["to"], comp, tree, ln))
    for c in doc.get("controls", []) or []:
        if c not in order:
            order.append(str(c))
    try:
        n_nodes, datum = int(doc["nodes"]), int(doc["datum"])
    except (TypeError, ValueError, OverflowError):
        raise GraphError("'nodes' and 'datum' must be integers", line=line,
                         source=source) from None
    graph = LinearGraph(n_nodes=n_nodes, datum=datum, edges=edges,
                        name=name or str(doc.get("name", "graph")), source=source)
    graph.validate()
    model = doc.get("model") or {}
    if not isinstance(model, dict):
        raise GraphError(f"model: a mapping of the model's keys (coordinates, parameters, "
                         f"actuators, ...), got {model!r:.60}", line=line, source=source)
    return graph, order, _strip_lines(model)


def _moving(raw, number, line, source):
    """``moving: {x: F, y: F, z: F}`` of a moving arm element, each F a coordinate function
    (arm_model.graph.coordinate_functions)."""
    if not isinstance(raw, dict):
        raise GraphError(f"moving must be a mapping of x, y and z functions, not {raw!r}",
                         edge=number, line=line, source=source)
    raw = {k: v for k, v in raw.items() if k != "__line__"}
    if set(raw) != {"x", "y", "z"}:
        raise GraphError(f"moving needs the functions x, y and z, got {sorted(map(str, raw))}",
                         edge=number, line=line, source=source)
    try:
        return tuple(CoordinateFunction.from_dict(raw[a], f"moving.{a}") for a in "xyz")
    except ValueError as exc:
        raise GraphError(str(exc), edge=number, line=line, source=source) from None


def _via_list(via, number, line, source):
    if not isinstance(via, list):
        raise GraphError(f"via must be a list of node numbers or conditional via points, not "
                         f"{via!r}", edge=number, line=line, source=source)
    return via


def _via(v, number, line, source):
    """A via entry: a node number, or ``{node: N, coordinate: NAME, range: [LO, HI]}`` (on
    the path only while the coordinate is in the range, OpenSim's ConditionalPathPoint)."""
    if isinstance(v, int) and not isinstance(v, bool):
        return v
    if isinstance(v, dict):
        v = {k: x for k, x in v.items() if k != "__line__"}
        if set(v) != {"node", "coordinate", "range"}:
            raise GraphError(f"a conditional via point takes node, coordinate and range, got "
                             f"{sorted(map(str, v))}", edge=number, line=line, source=source)
        node, coord, rng = v["node"], v["coordinate"], v["range"]
        if not isinstance(node, int) or isinstance(node, bool):
            raise GraphError(f"conditional via point: node must be a node number, not "
                             f"{node!r}", edge=number, line=line, source=source)
        if not isinstance(coord, str) or not coord:
            raise GraphError(f"conditional via point {node}: coordinate must be a name, not "
                             f"{coord!r}", edge=number, line=line, source=source)
        try:
            bounds = (tuple(float(x) for x in rng)
                      if isinstance(rng, list) and len(rng) == 2
                      and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                              for x in rng) else None)
        except OverflowError:       # an integer too large for a float
            bounds = None
        if bounds is None or not all(math.isfinite(x) for x in bounds):
            raise GraphError(f"conditional via point {node}: range must be two finite numbers, "
                             f"not {rng!r}", edge=number, line=line, source=source)
        try:
            return ConditionalVia(node, coord, bounds)
        except ValueError as exc:
            raise GraphError(str(exc), edge=number, line=line, source=source) from None
    raise GraphError(f"via entries are node numbers or conditional via points, not {v!r}",
                     edge=number, line=line, source=source)


def _expr(value, number, line, controls, source, what):
    try:
        return to_sympy(value, controls)
    except ValueError as exc:
        raise GraphError(f"{what}: {exc}", edge=number, line=line, source=source) from None


def _vector(value, number, line, controls, source, what):
    if not isinstance(value, list) or len(value) != 3:
        raise GraphError(f"{what} must be a list of 3 expressions", edge=number, line=line,
                         source=source)
    return sp.Matrix([_expr(v, number, line, controls, source, what) for v in value])


def _axis(value, number, line, controls, source, what):
    v = _vector(value, number, line, controls, source, what)
    if all(c.is_number for c in v) and all(c == 0 for c in v):
        raise GraphError(f"{what} must not be the zero vector", edge=number, line=line,
                         source=source)
    return v


def _component(raw, number, line, controls, source):
    kind = raw.get("type")
    if not isinstance(kind, (str, type(None))):
        raise GraphError(f"component type must be a name ({', '.join(TYPES)}), got a "
                         f"{'mapping' if isinstance(kind, dict) else type(kind).__name__}",
                         edge=number, line=line, source=source)
    if kind not in TYPES:
        raise GraphError(f"unknown component type {kind!r} (known: {', '.join(TYPES)})",
                         edge=number, line=line, source=source)
    if kind == "arm":
        if "moving" in raw:
            return ArmElement(moving=_moving(raw["moving"], number, line, source))
        return ArmElement(coords=_vector(raw.get("coords"), number, line, controls, source,
                                         "coords"))
    if kind == "revolute":
        if "axis" not in raw:
            return RevoluteJoint()
        return RevoluteJoint(axis=_axis(raw["axis"], number, line, controls, source, "axis"))
    if kind == "universal":
        axes = raw.get("axes", [[1, 0, 0], [0, 0, 1]])
        if not isinstance(axes, list) or len(axes) != 2:
            raise GraphError("a universal joint's axes must be a list of 2 vectors",
                             edge=number, line=line, source=source)
        return UniversalJoint(axes_=tuple(_axis(a, number, line, controls, source, "axes")
                                          for a in axes))
    if kind == "spherical":
        return SphericalJoint()
    if kind == "weld":
        return WeldJoint()
    if kind == "body":
        inertia = raw.get("inertia", [[0, 0, 0], [0, 0, 0], [0, 0, 0]])
        if not isinstance(inertia, list) or len(inertia) != 3:
            raise GraphError("inertia must be a 3x3 list", edge=number, line=line,
                             source=source)
        rows = [list(_vector(r, number, line, controls, source, "inertia row"))
                for r in inertia]
        if "mass" not in raw:
            raise GraphError("body needs a mass", edge=number, line=line, source=source)
        return RigidBody(mass=_expr(raw["mass"], number, line, controls, source, "mass"),
                         inertia=sp.Matrix(rows))
    if kind == "joint_driver":
        return JointDriver(torque=_vector(raw.get("torque"), number, line, controls, source,
                                          "torque"))
    if kind == "spring_damper_actuator":
        via = [_via(v, number, line, source) for v in _via_list(raw.get("via", []), number,
                                                                  line, source)]
        raw_wraps = raw.get("wraps", [])
        if not isinstance(raw_wraps, list):
            raise GraphError(f"wraps must be a list of wrap surfaces, not {raw_wraps!r}",
                             edge=number, line=line, source=source)
        try:
            wraps = tuple(surface_from_dict(w, f"wraps[{i}]")
                          for i, w in enumerate(raw_wraps))
        except GraphError as exc:
            raise GraphError(exc.reason, edge=number, line=line, source=source) from None
        return SpringDamperActuator(
            via=tuple(via), wraps=wraps,
            stiffness=_expr(raw.get("stiffness", 0), number, line, controls, source,
                            "stiffness"),
            damping=_expr(raw.get("damping", 0), number, line, controls, source, "damping"),
            actuator=_expr(raw.get("actuator", 0), number, line, controls, source,
                           "actuator"))
    frame = raw.get("frame", "global")
    if frame not in ("global", "local"):
        raise GraphError(f"frame must be global or local, not {frame!r}", edge=number,
                         line=line, source=source)
    return PointForce(force=_vector(raw.get("force"), number, line, controls, source, "force"),
                      frame=frame)


def _text(expr, controls):
    s = str(expr)
    return f"{s}(t)" if s in controls else s


def graph_to_yaml(graph, controls=()):
    """The YAML form of ``graph`` (inverse of :func:`parse_yaml_graph`)."""
    controls = set(controls)
    edges = []
    for e in graph.edges:
        c = e.component
        d = {"number": e.number, "from": e.start, "to": e.end}
        if e.in_tree is not None:
            d["tree"] = bool(e.in_tree)
        if isinstance(c, ArmElement):
            if c.moving:
                d.update(type="arm", moving={axis: f.to_dict()
                                             for axis, f in zip("xyz", c.moving)})
            else:
                d.update(type="arm", coords=[_text(x, controls) for x in c.coords])
        elif isinstance(c, RevoluteJoint):
            d["type"] = "revolute"
            if list(c.axis) != [0, 0, 1]:
                d["axis"] = [str(x) for x in c.axis]
        elif isinstance(c, UniversalJoint):
            d.update(type="universal", axes=[[str(x) for x in a] for a in c.axes_])
        elif isinstance(c, SphericalJoint):
            d["type"] = "spherical"
        elif isinstance(c, WeldJoint):
            d["type"] = "weld"
        elif isinstance(c, RigidBody):
            d.update(type="body", mass=str(c.mass),
                     inertia=[[str(x) for x in c.inertia.row(i)] for i in range(3)])
        elif isinstance(c, JointDriver):
            d.update(type="joint_driver", torque=[_text(x, controls) for x in c.torque])
        elif isinstance(c, SpringDamperActuator):
            d.update(type="spring_damper_actuator", stiffness=str(c.stiffness),
                     damping=str(c.damping), actuator=_text(c.actuator, controls))
            if c.via:
                d["via"] = [v.to_dict() if isinstance(v, ConditionalVia) else v
                            for v in c.via]
            if c.wraps:
                d["wraps"] = [w.to_dict() for w in c.wraps]
        elif isinstance(c, PointForce):
            d.update(type="point_force", force=[str(x) for x in c.force], frame=c.frame)
        edges.append(d)
    head = yaml.safe_dump({"name": graph.name, "nodes": graph.n_nodes, "datum": graph.datum},
                          sort_keys=False)
    lines = [head.rstrip(), "edges:"]
    for d in edges:
        lines.append("  - " + yaml.safe_dump(_numbers(d), default_flow_style=True,
                                             sort_keys=False, width=1000).strip())
    return "\n".join(lines) + "\n"


def _numbers(obj):
    """'0' -> 0 so that the YAML shows numbers as numbers."""
    if isinstance(obj, dict):
        return {k: _numbers(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_numbers(v) for v in obj]
    if isinstance(obj, str):
        try:
            return int(obj)
        except ValueError:
            try:
                return float(obj)
            except ValueError:
                return obj
    return obj
