"""A model scaled to a subject: segment lengths from the reconstruction, masses, centres of mass
and inertias from the subject's body mass by de Leva's table, muscle points scaled with their
segments (thesis section 4.2: "The height and mass of a test subject together with
experimental measures of link lengths were used to estimate the masses and moments of
inertia of the segments as well as the muscle origin and insertion locations").

Table: de Leva P. (1996) Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters.
J Biomech 29(9):1223-1230, Table 4: per segment, the mass as a fraction of body mass, the
centre of mass as a fraction of the segment's length from its proximal joint centre
(upper arm: shoulder to elbow joint centre; forearm: elbow to wrist joint centre; hand:
wrist joint centre to the third metacarpale) and radii of gyration as fractions of that
length. The planar models rotate their segments in the sagittal plane, about the
mediolateral (transverse) axis: their inertia about the centre of mass is
m (r_transverse L)^2.

Rule per body of the model (found from its graph: a body edge's node, its arm elements to
the proximal and distal joint nodes and to the muscle points):

- the segment's length L' from the subject (the joint centres' distance) replaces the
  model's L = |distal - proximal|; the centre of mass moves to de Leva's fraction of L';
- every point fixed in the segment (its joint points, muscle origins, insertions and via
  points) is scaled by s = L'/L from the proximal joint centre (OpenSim's scale tool's rule
  for a body's points, with one factor per body), then expressed from the new centre of mass;
- mass m = fraction * body mass; inertia J = m (r L')^2;
- every muscle's rest (optimal fibre) length is scaled by the ratio of its path length in the
  scaled and the original model at the reference posture (OpenSim's scale tool keeps each
  muscle's fibre and tendon lengths in proportion to its musculotendon length);
- muscle strength (``strength="mass"``): maximum forces scaled by body mass / the reference
  body mass of the table (73.0 kg male, 61.9 kg female); by default left as they are.

The hand: its mass is de Leva's; the models carry it as a point at the wrist (J3 as the
model file states it), so no hand length is needed.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ModelError


@dataclass(frozen=True)
class SegmentRow:
    """One row of de Leva (1996) Table 4 (fractions)."""
    mass: float             # of body mass
    com: float              # of the length, from the proximal joint centre
    r_sagittal: float       # radii of gyration, of the length
    r_transverse: float
    r_longitudinal: float


DE_LEVA_1996 = {
    "male": {
        "upper_arm": SegmentRow(0.0271, 0.5772, 0.285, 0.269, 0.158),
        "forearm": SegmentRow(0.0162, 0.4574, 0.276, 0.265, 0.121),
        "hand": SegmentRow(0.0061, 0.7900, 0.628, 0.513, 0.401),
    },
    "female": {
        "upper_arm": SegmentRow(0.0255, 0.5754, 0.278, 0.260, 0.148),
        "forearm": SegmentRow(0.0138, 0.4559, 0.261, 0.257, 0.094),
        "hand": SegmentRow(0.0056, 0.7474, 0.531, 0.454, 0.335),
    },
}
#: the table's reference subjects (body mass, kg; stature, m)
DE_LEVA_REFERENCE = {"male": (73.0, 1.741), "female": (61.9, 1.735)}

#: body node of each segment in the built-in planar arm models (their graphs: humerus body
#: node 3, forearm 6, hand 8), and the session's segment-length names
MODEL_SEGMENTS = {
    "bio_arm": {"upper_arm": 3, "forearm": 6, "hand": 8},
    "bio_arm_3pt": {"upper_arm": 3, "forearm": 6, "hand": 8},
}
SESSION_LENGTHS = {"upper_arm": "humerus", "forearm": "forearm"}
#: the posture (rad) at which muscle path lengths are compared (arm hanging, elbow at 90 deg)
REFERENCE_POSTURE = (-np.pi / 2, np.pi / 2)


@dataclass
class Body:
    """A subject's body: mass (kg), height (m, recorded), sex (the table's column) and the
    segment lengths (m) of the upper arm and forearm (joint centre to joint centre)."""
    mass: float
    height: float | None
    sex: str
    lengths: dict = field(default_factory=dict)

    def __post_init__(self):
        if not (isinstance(self.mass, (int, float)) and np.isfinite(self.mass)
                and 20.0 <= self.mass <= 250.0):
            raise ModelError(f"body mass must be a number of kg from 20 to 250, got "
                             f"{self.mass!r}")
        if self.height is not None and not (np.isfinite(self.height)
                                            and 1.0 <= self.height <= 2.5):
            raise ModelError(f"height must be from 1.0 to 2.5 m, got {self.height!r}")
        if self.sex not in DE_LEVA_1996:
            raise ModelError(f"sex must be one of {', '.join(DE_LEVA_1996)} (the table's "
                             f"columns), got {self.sex!r}")
        for seg in ("upper_arm", "forearm"):
            v = self.lengths.get(seg)
            if v is None or not (np.isfinite(v) and 0.1 <= v <= 0.6):
                raise ModelError(f"the {seg} length must be from 0.1 to 0.6 m, got {v!r}")

    @classmethod
    def from_session(cls, segment_lengths, mass, height=None, sex="male"):
        """From a session summary's ``segment_lengths`` (m; humerus, forearm)."""
        lengths = {}
        for seg, key in SESSION_LENGTHS.items():
            if key not in (segment_lengths or {}):
                raise ModelError(f"the session has no {key} length (segment_lengths: "
                                 f"{sorted(segment_lengths or {})})")
            lengths[seg] = float(segment_lengths[key])
        return cls(mass=float(mass), height=None if height is None else float(height),
                   sex=sex, lengths=lengths)

    def segment(self, name, table=DE_LEVA_1996):
        """(mass kg, centre of mass from the proximal joint m, inertia kg m^2 about the
        centre of mass for rotation in the sagittal plane) of a segment with a length."""
        row = table[self.sex][name]
        L = self.lengths[name]
        m = row.mass * self.mass
        return m, row.com * L, m * (row.r_transverse * L) ** 2


def model_graph(name):
    """The linear graph of a built-in model (from its model file's graph file)."""
    from .model import MODELS_DIR, parse_graph, read_model_file

    spec = read_model_file(name)
    if "graph" not in spec:
        raise ModelError(f"model {name} has no graph file to scale")
    path = MODELS_DIR / spec["graph"]
    return parse_graph(path.read_text(), name=name, source=str(path))[0]


def _name(v):
    """A graph coordinate's parameter name (a sympy symbol), else None (a number)."""
    return str(v) if getattr(v, "is_Symbol", False) else None


def _arms_of(graph, node):
    """{to_node: (x, y)} of the arm elements from body node ``node`` (parameter names)."""
    out = {}
    for e in graph.edges:
        if e.kind == "arm" and e.start == node:
            c = e.component.coords
            out[e.end] = (_name(c[0]), _name(c[1]), float(c[1]) if _name(c[1]) is None
                          else None)
    return out


def _joint_edges(graph, kind):
    return [e for e in graph.edges if type(e.component).__name__ == kind]


def body_parameters(model, body, strength=None, params=None):
    """Parameter overrides that scale the built-in ``model`` (an ArmModel of bio_arm or
    bio_arm_3pt) to ``body`` (module docstring); ``params``: the model's other overrides
    (eff_load, say) at which muscle lengths are compared."""
    segments = MODEL_SEGMENTS.get(model.name)
    if segments is None:
        raise ModelError(f"scaling is defined for {', '.join(MODEL_SEGMENTS)}, not "
                         f"{model.name} (its segments are not mapped to the table)")
    graph = model_graph(model.name)
    values = model.parameter_values(params)
    revolute = _joint_edges(graph, "RevoluteJoint")
    welds = _joint_edges(graph, "WeldJoint")
    out = {}

    def point(arm):
        x, y, y_value = arm
        return np.array([values[x], values[y] if y is not None else y_value])

    for seg in ("upper_arm", "forearm"):
        node = segments[seg]
        arms = _arms_of(graph, node)
        # the proximal joint point: an arm's node that is a revolute's distal node; the
        # distal: a revolute's proximal node, or for the last body the weld's
        prox = [n for n in arms if any(j.end == n for j in revolute)]
        dist = [n for n in arms if any(j.start == n for j in revolute)] or \
            [n for n in arms if any(j.start == n for j in welds)]
        if len(prox) != 1 or len(dist) != 1:
            raise ModelError(f"{model.name}: body node {node} ({seg}) has no single proximal "
                             f"and distal joint point")
        P, D = point(arms[prox[0]]), point(arms[dist[0]])
        L = float(np.linalg.norm(D - P))
        m, com, J = body.segment(seg)
        s = body.lengths[seg] / L
        new_com = (D - P) / L * com           # from the proximal joint, along the segment
        for to, arm in arms.items():
            nv = s * (point(arm) - P) - new_com   # scaled from the joint, from the new CoM
            out[arm[0]] = float(nv[0])
            if arm[1] is not None:
                out[arm[1]] = float(nv[1])
        mass_name, inertia_name = _body_edge(graph, node)
        out[mass_name] = m
        out[inertia_name] = J
    hand_mass, _ = _body_edge(graph, segments["hand"])
    hand_m = DE_LEVA_1996[body.sex]["hand"].mass * body.mass
    if "m_hand" in values:
        out["m_hand"] = hand_m
    else:
        out[hand_mass] = hand_m
    # the weights W = m g follow the masses (expressions of them in the model files)
    lengths = _rest_length_ratios(model, {**(params or {}), **out}, params)
    for muscle, (rest, ratio) in lengths.items():
        out[rest] = float(values[rest] * ratio)
    if strength == "mass":
        ref = DE_LEVA_REFERENCE[body.sex][0]
        for spec in model.spec.actuators.values():
            fm = spec.get("max_force") if isinstance(spec, dict) else None
            if isinstance(fm, str) and fm in values:
                out[fm] = float(values[fm] * body.mass / ref)
    elif strength not in (None, "none"):
        raise ModelError(f"strength must be 'mass' or none, got {strength!r}")
    return out


def _body_edge(graph, node):
    """(mass parameter, inertia parameter about the plane's normal) of the body at node."""
    for e in graph.edges:
        if e.kind == "body" and e.end == node:
            return _name(e.component.mass), _name(e.component.inertia[2, 2])
    raise ModelError(f"no body edge at node {node}")


def _rest_length_ratios(model, scaled, original):
    """{muscle: (rest-length parameter, scaled / original path length at the reference
    posture)} of every muscle whose law names a rest length."""
    n = model.n_q
    x = np.zeros((1, model.n_x))
    x[0, :2] = REFERENCE_POSTURE[:n]
    u = np.zeros((1, len(model.controls)))
    L0 = np.asarray(model.muscle_state(x, u, original)["lengths"]).ravel()
    L1 = np.asarray(model.muscle_state(x, u, scaled)["lengths"]).ravel()
    out = {}
    for k, (name, spec) in enumerate(model.spec.actuators.items()):
        spec = spec if isinstance(spec, dict) else {}
        for key in ("rest_length", "optimal_fiber_length", "tendon_slack_length"):
            rest = spec.get(key)
            if isinstance(rest, str) and k < L0.size:
                out[f"{name}.{key}"] = (rest, float(L1[k] / L0[k]))
    return out


def scaled_model_text(name, overrides, new_name, body=None):
    """A model file (a YAML graph with its model section, as ``arm-model derive FILE`` and
    ``arm_model.model.load_graph_file`` read it) of the built-in ``name`` with the parameter
    ``overrides``, named ``new_name``; ``body`` is recorded in a comment."""
    import yaml

    from .graph.yaml_format import graph_to_yaml
    from .model import MODELS_DIR, parse_graph, read_model_file

    spec = read_model_file(name)
    path = MODELS_DIR / spec["graph"]
    graph, controls, _ = parse_graph(path.read_text(), name=new_name, source=str(path))
    model = {k: v for k, v in spec.items() if k not in ("graph", "name")}
    params = dict(model.get("parameters") or {})
    params.update({k: float(v) for k, v in overrides.items()})
    model["parameters"] = params
    model["description"] = f"{spec.get('description', name)}; scaled to a subject"
    head = [f"# {name} scaled to a subject by arm_model.scaling (de Leva 1996, Table 4)"]
    if body is not None:
        head.append(f"# body: mass {body.mass} kg, height {body.height} m, {body.sex}, "
                    f"segment lengths {body.lengths} m")
    text = graph_to_yaml(graph, controls)
    return "\n".join(head) + "\n" + text + yaml.safe_dump({"model": model}, sort_keys=False,
                                                         width=100)
