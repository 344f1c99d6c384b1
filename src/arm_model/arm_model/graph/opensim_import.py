"""OpenSim models (.osim, XML) as linear graphs in the YAML form (arm_model.graph.yaml_format).

    doc = osim_to_document(text, source="arm26.osim")    # {name, nodes, datum, edges, model}
    text = document_to_yaml(doc)                          # `arm-model convert MODEL.osim`

What becomes what (section 2.3.1's components):

* ``ground`` is the datum, node 1; every body frame, joint frame, centre of mass and path
  point is a node. Fixed offsets (PhysicalOffsetFrame translations, mass centres, path-point
  locations) are rigid arm elements AE_R from the frame they are expressed in.
* Joints: ``WeldJoint`` -> WELD; ``PinJoint`` -> RV about the joint frame's z-axis;
  ``CustomJoint`` -> one RV per rotational TransformAxis that is a coordinate
  (LinearFunction with coefficients 1 0, or a bare coordinate), about that axis, in order,
  with intermediate nodes; TransformAxes that are Constant 0 are dropped (they do nothing).
  The coordinate keeps its OpenSim name and its range (``coordinate_ranges`` in the model
  section).
* Bodies: BE_R at the mass-centre node with the inertia about the mass centre in the body
  frame (OpenSim's Ixx Iyy Izz Ixy Ixz Iyz); massless bodies carry no body edge.
* Gravity: a point force PD (m g, global components) at every mass centre.
* Muscles (``Thelen2003Muscle``, ``Millard2012EquilibriumMuscle``,
  ``DeGrooteFregly2016Muscle``): an LSD edge from the first path point to the last, through
  the others (``via``), with the pull-only rigid-tendon law ``degroote2016``
  (arm_model.graph.muscle_laws) and the muscle's max isometric force, optimal fibre length,
  tendon slack length, pennation at optimal fibre length and max contraction velocity. The
  activation control has the muscle's name. The curves are De Groote et al. (2016)'s, not
  Thelen's (their parameters of curve shape, e.g. KshapeActive, are not used; say so in the
  note of a cross-check).

* Wrapping: ``WrapCylinder``, ``WrapEllipsoid`` and ``WrapSphere`` (an ellipsoid with equal
  semi-axes) become wrap surfaces (arm_model.graph.wrapping) on the LSD edge of every path
  that names them in its PathWrapSet, on the body's node with the object's translation,
  xyz_body_rotation, size, quadrant and (cylinders) length; a PathWrap's ``range`` i j
  limits it to the segments between path points i and j. ``wrap='ignore'`` imports the paths
  without them (recorded in the model description). OpenSim's ``method`` (hybrid,
  midpoint, axial) is not used: the ellipsoid path is the module's own.

MovingPathPoints become via points on moving arm elements (components.ArmElement
``moving``: the x, y, z location functions of a coordinate, arm_model.graph.
coordinate_functions). ConditionalPathPoints become conditional via points
(components.ConditionalVia: on the path while their coordinate is in their range widened by
1e-5 each side, as OpenSim's isActive), except on a path with wrapping surfaces.

Refused, with the element named, never dropped silently: joints of other types, translational
or non-unit-slope transform axes, offset frames with an orientation, a conditional or moving
first or last path point, a MovingPathPoint function other than SimmSpline,
PiecewiseLinearFunction, LinearFunction or Constant, wrap objects of other types (WrapTorus)
on a muscle's path, a PathWrap naming a wrap object that does not exist or a range outside
the path, unknown bodies, non-finite numbers, forces of other types (unless
``other_forces='ignore'``).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import yaml

from ..errors import GraphError
from .wrapping import QUADRANTS

MUSCLE_TYPES = ("Thelen2003Muscle", "Millard2012EquilibriumMuscle",
                "DeGrooteFregly2016Muscle", "Millard2012AccelerationMuscle")


#: OpenSim's ConditionalPathPoint is active over its range widened by this (rad) each side
CONDITION_TOLERANCE = 1e-5


class _Builder:
    def __init__(self, source):
        self.source = source
        self.n_nodes = 1          # node 1 = ground = datum
        self.edges = []
        self.frames = {"ground": 1}   # frame path/name -> node
        self.notes = []

    def error(self, message):
        return GraphError(message, source=self.source)

    def node(self):
        self.n_nodes += 1
        return self.n_nodes

    def edge(self, **fields):
        fields = {"number": len(self.edges) + 1, **fields}
        self.edges.append(fields)
        return fields["number"]

    def offset(self, parent_node, translation):
        """A new node at ``translation`` in the frame of ``parent_node`` (an AE_R)."""
        if all(abs(v) == 0.0 for v in translation):
            return parent_node
        child = self.node()
        self.edge(**{"from": parent_node, "to": child, "tree": True, "type": "arm",
                     "coords": [float(v) for v in translation]})
        return child


def _numbers(text, n, what, b):
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        raise b.error(f"{what}: {text!r} is not a list of numbers") from None
    if len(values) != n:
        raise b.error(f"{what}: needs {n} numbers, got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise b.error(f"{what}: {text.strip()!r} has a non-finite number")
    return values


def _number(el, tag, what, b, default=None):
    child = el.find(tag)
    if child is None or not (child.text or "").strip():
        if default is not None:
            return default
        raise b.error(f"{what}: no <{tag}>")
    return _numbers(child.text, 1, f"{what} <{tag}>", b)[0]


def _moving_location(point, where, coordinates, b, ranges):
    """The x, y, z functions of a MovingPathPoint as coordinate functions
    (arm_model.graph.coordinate_functions): SimmSpline, PiecewiseLinearFunction,
    LinearFunction or Constant of one of the model's coordinates."""
    out = {}
    for axis in "xyz":
        el = point.find(f"{axis}_location")
        funcs = list(el) if el is not None else []
        if len(funcs) != 1:
            raise b.error(f"{where}: {axis}_location needs one function")
        f = funcs[0]
        fwhere = f"{where} {axis}_location {f.tag}"
        coord = _frame_name(point.findtext(f"socket_{axis}_coordinate")
                            or point.findtext(f"{axis}_coordinate"))
        if f.tag == "Constant":
            out[axis] = {"function": "constant",
                         "value": _numbers(f.findtext("value"), 1, fwhere, b)[0]}
            continue
        if coord not in coordinates:
            raise b.error(f"{where}: {axis} coordinate {coord!r} does not exist")
        clamp = {"clamp": list(ranges[coord])} if coord in ranges else {}
        if f.tag == "LinearFunction":
            slope, intercept = _numbers(f.findtext("coefficients"), 2, fwhere, b)
            out[axis] = {"function": "linear", "coordinate": coord, "slope": slope,
                         "intercept": intercept, **clamp}
        elif f.tag in ("SimmSpline", "PiecewiseLinearFunction"):
            xs = (f.findtext("x") or "").split()
            ys = (f.findtext("y") or "").split()
            if len(xs) != len(ys) or len(xs) < 2:
                raise b.error(f"{fwhere}: x and y need the same number of values, at least 2")
            out[axis] = {"function": "simm_spline" if f.tag == "SimmSpline"
                         else "piecewise_linear", "coordinate": coord,
                         "x": _numbers(" ".join(xs), len(xs), f"{fwhere} x", b),
                         "y": _numbers(" ".join(ys), len(ys), f"{fwhere} y", b)}
            out[axis].update(clamp)
            if any(v <= u for u, v in zip(out[axis]["x"], out[axis]["x"][1:])):
                raise b.error(f"{fwhere}: x values must increase strictly")
        else:
            raise b.error(f"{fwhere}: function type not supported (SimmSpline, "
                          "PiecewiseLinearFunction, LinearFunction, Constant)")
    return out


def _frame_name(path):
    """'/bodyset/r_humerus' or 'r_humerus' or '/ground' -> 'r_humerus' / 'ground'."""
    return (path or "").strip().rstrip("/").split("/")[-1]


def osim_to_document(text, source="model.osim", name=None, wrap="import",
                     other_forces="refuse", end_effector=None):
    """The YAML graph document (a dict) of an OpenSim model's XML text.

    ``end_effector``: ``(body name, [x, y, z])``, a point fixed on that body that becomes the
    model's end-effector node; it also carries a load, a point mass ``eff_load`` (parameter,
    default 0 kg) under gravity, as bio_arm's hand does.
    """
    b = _Builder(source)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise b.error(f"not valid XML: {exc}") from None
    model = root.find("Model") if root.tag == "OpenSimDocument" else root
    if model is None or model.tag != "Model":
        raise b.error("no <Model> element (not an OpenSim model file)")
    model_name = name or model.get("name") or "osim_model"
    gravity = _numbers((model.findtext("gravity") or "0 -9.80665 0"), 3, "Model gravity", b)

    bodies = {}
    for body in model.iterfind("./BodySet/objects/Body"):
        bname = body.get("name")
        if not bname:
            raise b.error("a Body has no name")
        where = f"Body {bname}"
        mass = _number(body, "mass", where, b)
        if mass < 0:
            raise b.error(f"{where}: negative mass {mass}")
        com = _numbers(body.findtext("mass_center") or "0 0 0", 3, f"{where} mass_center", b)
        inertia = _numbers(body.findtext("inertia") or "0 0 0 0 0 0", 6, f"{where} inertia", b)
        wraps = [_wrap_object(w, bname, b) for w in body.iterfind("./WrapObjectSet/objects/*")]
        bodies[bname] = {"mass": mass, "com": com, "inertia": inertia, "wraps": wraps}
    ground = model.find("Ground")
    ground_wraps = [] if ground is None else [
        _wrap_object(w, "ground", b) for w in ground.iterfind("./WrapObjectSet/objects/*")]
    wrap_objects = {w["name"]: w for d in bodies.values() for w in d["wraps"]}
    wrap_objects.update({w["name"]: w for w in ground_wraps})

    coordinate_ranges, coordinates = {}, []
    joints = list(model.iterfind("./JointSet/objects/*"))
    pending = {j.get("name"): j for j in joints}
    placed = {"ground"}
    # joints in tree order: a joint whose parent body is placed can be built
    while pending:
        progressed = False
        for jname, joint in list(pending.items()):
            frames = {f.get("name"): f for f in joint.iterfind("./frames/PhysicalOffsetFrame")}
            parent_frame = _frame_name(joint.findtext("socket_parent_frame"))
            child_frame = _frame_name(joint.findtext("socket_child_frame"))
            parent_body = _frame_name(frames[parent_frame].findtext("socket_parent")) \
                if parent_frame in frames else parent_frame
            child_body = _frame_name(frames[child_frame].findtext("socket_parent")) \
                if child_frame in frames else child_frame
            for body in (parent_body, child_body):
                if body != "ground" and body not in bodies:
                    raise b.error(f"{joint.tag} {jname}: body {body!r} does not exist")
            if parent_body not in placed:
                continue
            _joint(b, joint, jname, frames, parent_frame, child_frame, parent_body,
                   child_body, coordinates, coordinate_ranges)
            placed.add(child_body)
            del pending[jname]
            progressed = True
        if not progressed:
            raise b.error(f"joints {sorted(pending)} do not connect to ground (a parent body "
                          "is never a joint's child)")
    unplaced = sorted(set(bodies) - placed)
    if unplaced:
        raise b.error(f"bodies {unplaced} are not connected to ground by any joint")

    for bname, d in bodies.items():
        if d["mass"] == 0:
            if any(d["inertia"]):
                raise b.error(f"Body {bname}: inertia without mass")
            continue
        com_node = b.offset(b.frames[bname], d["com"])
        if com_node == b.frames[bname] and d["com"] != [0.0, 0.0, 0.0]:
            raise b.error(f"Body {bname}: mass centre node")
        ixx, iyy, izz, ixy, ixz, iyz = d["inertia"]
        b.edge(**{"from": 1, "to": com_node, "tree": False, "type": "body",
                  "mass": d["mass"], "inertia": [[ixx, ixy, ixz], [ixy, iyy, iyz],
                                                 [ixz, iyz, izz]]})
        b.edge(**{"from": 1, "to": com_node, "tree": False, "type": "point_force",
                  "force": [d["mass"] * g for g in gravity], "frame": "global"})

    actuators, muscles, controls = {}, {}, []
    ignored_wraps = []
    for force in model.iterfind("./ForceSet/objects/*"):
        fname = force.get("name")
        if force.tag not in MUSCLE_TYPES:
            if other_forces == "ignore":
                b.notes.append(f"{force.tag} {fname} not imported")
                continue
            raise b.error(f"{force.tag} {fname}: force type not supported (muscles: "
                          f"{', '.join(MUSCLE_TYPES)})")
        where = f"{force.tag} {fname}"
        if (force.findtext("appliesForce") or "true").strip() == "false":
            b.notes.append(f"{where} is disabled (appliesForce false) and not imported")
            continue
        path = force.find("GeometryPath")
        if path is None:
            raise b.error(f"{where}: no GeometryPath")
        nodes, conditions = [], []
        points = list(path.iterfind("./PathPointSet/objects/*"))
        for index, point in enumerate(points):
            pwhere = f"{where} {point.tag} {point.get('name')}"
            if point.tag not in ("PathPoint", "ConditionalPathPoint", "MovingPathPoint"):
                raise b.error(f"{pwhere}: only PathPoint, ConditionalPathPoint and "
                              "MovingPathPoint are supported")
            condition = None
            if point.tag == "ConditionalPathPoint":
                if index in (0, len(points) - 1):
                    raise b.error(f"{pwhere}: a conditional point must lie between the "
                                  "path's first and last points")
                coord = (point.findtext("socket_coordinate") or point.findtext("coordinate")
                         or "").strip().rstrip("/").split("/")[-1]
                if coord not in coordinates:
                    raise b.error(f"{pwhere}: coordinate {coord!r} does not exist")
                lo, hi = _numbers(point.findtext("range"), 2, f"{pwhere} range", b)
                if not lo <= hi:
                    raise b.error(f"{pwhere}: range {lo} {hi} has its lower end above its "
                                  "upper")
                # OpenSim's ConditionalPathPoint::isActive takes the range widened by
                # 1e-5 on each side; the via point's closed range is that one
                condition = (coord, [lo - CONDITION_TOLERANCE, hi + CONDITION_TOLERANCE])
            body = _frame_name(point.findtext("socket_parent_frame") or point.findtext("body"))
            if body not in b.frames:
                raise b.error(f"{pwhere}: body {body!r} does not exist")
            node = b.node()
            if point.tag == "MovingPathPoint":
                if index in (0, len(points) - 1):
                    raise b.error(f"{pwhere}: a moving point must lie between the path's "
                                  "first and last points")
                b.edge(**{"from": b.frames[body], "to": node, "tree": True, "type": "arm",
                          "moving": _moving_location(point, pwhere, coordinates, b,
                                                     coordinate_ranges)})
            else:
                loc = _numbers(point.findtext("location"), 3, f"{pwhere} location", b)
                b.edge(**{"from": b.frames[body], "to": node, "tree": True, "type": "arm",
                          "coords": loc})
            nodes.append(node)
            conditions.append(condition)
        if len(nodes) < 2:
            raise b.error(f"{where}: a path needs at least 2 path points, got {len(nodes)}")
        surfaces = []
        for pw in path.iterfind("./PathWrapSet/objects/*"):
            w = pw.findtext("wrap_object")
            pwhere = f"{where} {pw.tag} {pw.get('name')}"
            if w not in wrap_objects:
                raise b.error(f"{pwhere}: wrap object {w!r} does not exist")
            obj = wrap_objects[w]
            if wrap == "refuse":
                raise b.error(f"{where}: wraps over {w} (wrap='import' imports its wrapping "
                              "surfaces, wrap='ignore' the path without them)")
            if wrap == "ignore":
                ignored_wraps.append(f"{fname}/{w}")
                continue
            if obj.get("refused"):
                raise b.error(f"{pwhere}: {obj['refused']} (osim_options wrap: ignore, or "
                              "arm-model convert --wrap ignore, imports the path without "
                              "its wrapping surfaces)")
            if not obj["active"]:
                b.notes.append(f"{fname}/{w}: inactive in the model, not imported")
                continue
            first, last = (int(v) for v in _numbers(pw.findtext("range") or "-1 -1", 2,
                                                    f"{pwhere} range", b))
            segments = []
            if (first, last) != (-1, -1):
                first = 1 if first == -1 else first
                last = len(nodes) if last == -1 else last
                if not 1 <= first < last <= len(nodes):
                    raise b.error(f"{pwhere}: range {first} {last} is not a span of the "
                                  f"path's {len(nodes)} points")
                segments = list(range(first, last))
            fields = {k: v for k, v in obj.items() if k not in ("active", "refused", "body")}
            fields["node"] = b.frames[obj["body"]]
            if segments:
                fields["segments"] = segments
            surfaces.append(fields)
        symbol = f"f{fname}"
        fields = {"from": nodes[0], "to": nodes[-1], "tree": False,
                  "type": "spring_damper_actuator", "stiffness": 0, "damping": 0,
                  "actuator": f"{symbol}(t)",
                  "via": [node if c is None else {"node": node, "coordinate": c[0],
                                                  "range": c[1]}
                          for node, c in zip(nodes[1:-1], conditions[1:-1])]}
        if surfaces:
            fields["wraps"] = surfaces
        number = b.edge(**fields)
        law = {"law": "degroote2016", "activation": fname}
        for key, tag in (("max_force", "max_isometric_force"),
                         ("optimal_fiber_length", "optimal_fiber_length"),
                         ("tendon_slack_length", "tendon_slack_length"),
                         ("pennation", "pennation_angle_at_optimal"),
                         ("max_velocity", "max_contraction_velocity")):
            value = _number(force, tag, where, b, default=10.0 if tag.startswith("max_c")
                            else (0.0 if tag.startswith("penn") else None))
            if key != "pennation" and value <= 0:
                raise b.error(f"{where}: {tag} must be positive, got {value}")
            law[key] = value
        actuators[symbol] = law
        muscles[number] = fname
        controls.append(fname)

    parameters = {}
    end_node = None
    if end_effector is not None:
        body, location = end_effector
        if body not in b.frames:
            raise b.error(f"end effector: body {body!r} does not exist")
        end_node = b.node()
        b.edge(**{"from": b.frames[body], "to": end_node, "tree": True, "type": "arm",
                  "coords": [float(v) for v in location]})
        b.edge(**{"from": 1, "to": end_node, "tree": False, "type": "body",
                  "mass": "eff_load", "inertia": [[0, 0, 0], [0, 0, 0], [0, 0, 0]]})
        b.edge(**{"from": 1, "to": end_node, "tree": False, "type": "point_force",
                  "force": [f"eff_load*{g!r}" for g in gravity], "frame": "global"})
        parameters["eff_load"] = 0.0

    description = f"{model_name} imported from {source} (arm_model.graph.opensim_import)"
    if ignored_wraps:
        description += f"; wrapping ignored: {', '.join(ignored_wraps)}"
    if b.notes:
        description += "; " + "; ".join(b.notes)
    section = {
        "name": model_name, "description": description, "coordinates": coordinates,
        "controls": controls, "actuators": actuators, "muscles": muscles,
        "control_bounds": {c: [0.0, 1.0] for c in controls},
        "coordinate_ranges": coordinate_ranges, "parameters": parameters,
        # numeric tilted axes: trigsimp is slow on them and leaves float round-off terms;
        # common-subexpression elimination in the generated code does the work instead
        # (sympy.expand of them instead was slower still, measured on arm26)
        "simplify": False,
    }
    if end_node is not None:
        section["end_effector"] = end_node
    return {"name": model_name, "nodes": b.n_nodes, "datum": 1, "edges": b.edges,
            "model": section}


WRAP_TYPES = {"WrapCylinder": "cylinder", "WrapEllipsoid": "ellipsoid",
              "WrapSphere": "ellipsoid"}


def _wrap_object(el, body, b):
    """A WrapObject of a body as the fields of a wrap surface (arm_model.graph.wrapping) on
    the body's node; types the importer cannot represent are kept with the reason, refused
    only if a path uses them."""
    name = el.get("name") or "?"
    where = f"{el.tag} {name} on {body}"
    out = {"name": name, "body": body,
           "active": (el.findtext("active") or "true").strip().lower() != "false"}
    if el.tag not in WRAP_TYPES:
        out["refused"] = (f"{where}: wrap type {el.tag} is not supported (WrapCylinder, "
                          "WrapEllipsoid, WrapSphere)")
        return out
    out["surface"] = WRAP_TYPES[el.tag]
    out["translation"] = _numbers(el.findtext("translation") or "0 0 0", 3,
                                  f"{where} translation", b)
    out["rotation"] = _numbers(el.findtext("xyz_body_rotation") or "0 0 0", 3,
                               f"{where} xyz_body_rotation", b)
    if el.tag == "WrapCylinder":
        out["radius"] = _number(el, "radius", where, b)
        out["length"] = _number(el, "length", where, b, default=0.0)
        size = [out["radius"]]
    elif el.tag == "WrapSphere":
        r = _number(el, "radius", where, b)
        out["radii"] = size = [r, r, r]
    else:
        out["radii"] = size = _numbers(el.findtext("dimensions"), 3, f"{where} dimensions", b)
    if any(v <= 0 for v in size):
        raise b.error(f"{where}: its size must be positive, got {size}")
    quadrant = (el.findtext("quadrant") or "all").strip().lower().lstrip("+")
    if quadrant not in QUADRANTS:
        raise b.error(f"{where}: quadrant {quadrant!r} ({', '.join(QUADRANTS)})")
    out["quadrant"] = quadrant
    return out


def _joint(b, joint, jname, frames, parent_frame, child_frame, parent_body, child_body,
           coordinates, coordinate_ranges):
    where = f"{joint.tag} {jname}"
    if child_body in b.frames:
        raise b.error(f"{where}: body {child_body} is already the child of another joint")
    for fname, frame in frames.items():
        orient = _numbers(frame.findtext("orientation") or "0 0 0", 3,
                          f"{where} frame {fname} orientation", b)
        if any(orient):
            raise b.error(f"{where}: offset frame {fname} has an orientation {orient}; only "
                          "translated offset frames are supported")

    def translation(frame):
        if frame not in frames:
            return [0.0, 0.0, 0.0]
        return _numbers(frames[frame].findtext("translation") or "0 0 0", 3,
                        f"{where} frame {frame} translation", b)

    start = b.offset(b.frames[parent_body], translation(parent_frame))
    coords = {}
    for c in joint.iterfind("./coordinates/Coordinate"):
        cname = c.get("name")
        rng = _numbers(c.findtext("range") or "-3.141592653589793 3.141592653589793", 2,
                       f"{where} coordinate {cname} range", b)
        coords[cname] = rng
    steps = []   # (kind, axis, coordinate)
    if joint.tag == "WeldJoint":
        pass
    elif joint.tag == "PinJoint":
        if len(coords) != 1:
            raise b.error(f"{where}: a PinJoint needs one coordinate")
        steps.append(("revolute", [0.0, 0.0, 1.0], next(iter(coords))))
    elif joint.tag == "CustomJoint":
        for axis_el in joint.iterfind("./SpatialTransform/TransformAxis"):
            aname = axis_el.get("name", "")
            awhere = f"{where} TransformAxis {aname}"
            axis = _numbers(axis_el.findtext("axis"), 3, f"{awhere} axis", b)
            cnames = (axis_el.findtext("coordinates") or "").split()
            funcs = [e for e in axis_el if e.tag not in ("coordinates", "axis")]
            func = funcs[0] if funcs else None
            if not cnames:
                value = 0.0
                if func is not None and func.tag == "Constant":
                    value = _number(func, "value", awhere, b, default=0.0)
                elif func is not None:
                    raise b.error(f"{awhere}: {func.tag} without a coordinate is not "
                                  "supported")
                if value != 0.0:
                    raise b.error(f"{awhere}: a constant {value} offset is not supported")
                continue
            if len(cnames) != 1 or cnames[0] not in coords:
                raise b.error(f"{awhere}: coordinates {cnames} are not one of the joint's "
                              f"coordinates {sorted(coords)}")
            if func is not None and func.tag == "LinearFunction":
                coef = _numbers(func.findtext("coefficients"), 2, f"{awhere} coefficients", b)
                if coef != [1.0, 0.0]:
                    raise b.error(f"{awhere}: LinearFunction {coef} (only slope 1, intercept "
                                  "0 is supported)")
            elif func is not None:
                raise b.error(f"{awhere}: {func.tag} of a coordinate is not supported "
                              "(LinearFunction 1 0 only)")
            if aname.startswith("translation"):
                raise b.error(f"{awhere}: translational coordinates are not supported")
            if not any(axis):
                raise b.error(f"{awhere}: zero axis")
            steps.append(("revolute", axis, cnames[0]))
    else:
        raise b.error(f"{where}: joint type {joint.tag} is not supported (WeldJoint, PinJoint, "
                      "CustomJoint)")
    used = [c for _, _, c in steps]
    if sorted(used) != sorted(coords):
        raise b.error(f"{where}: coordinates {sorted(set(coords) - set(used))} drive nothing")
    node = start
    if not steps:
        end = b.node()
        b.edge(**{"from": node, "to": end, "tree": True, "type": "weld"})
        node = end
    for kind, axis, cname in steps:
        end = b.node()
        b.edge(**{"from": node, "to": end, "tree": True, "type": kind, "axis": axis})
        coordinates.append(cname)
        coordinate_ranges[cname] = coords[cname]
        node = end
    b.frames[child_body] = b.offset(node, [-v for v in translation(child_frame)])


def document_to_yaml(doc):
    """YAML text of a graph document (one edge per line, as graph_to_yaml writes them)."""
    head = {k: doc[k] for k in ("name", "nodes", "datum")}
    lines = [yaml.safe_dump(head, sort_keys=False).rstrip(), "edges:"]
    for e in doc["edges"]:
        lines.append("  - " + yaml.safe_dump(e, default_flow_style=True, sort_keys=False,
                                             width=10000).strip())
    lines.append(yaml.safe_dump({"model": doc["model"]}, sort_keys=False, width=100,
                                default_flow_style=None).rstrip())
    return "\n".join(lines) + "\n"
