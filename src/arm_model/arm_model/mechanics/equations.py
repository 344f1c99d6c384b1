"""Equations of motion of a linear graph by virtual work (thesis section 2.3.2, eq. 2.4-2.6).

With joint coordinates as branch coordinates of an open-loop tree, the virtual work of all
chords (bodies and force drivers) gives one equation per degree of freedom and no Lagrange
multipliers:

    [M(q)] {q''} = {F(q, q', u, t)}                                           (eq. 2.6)

A body (BE_R) contributes its inertial force -m a and torque -(I alpha + omega x I omega);
a joint driver (JD) its torque on the relative rotation; a point force (PD, gravity) its force
on the point's virtual displacement; a spring-damper-actuator (LSD, muscle) its tension on the
virtual change of its length. Joint reaction forces (section 4.2.1) follow from the balance of
the distal subtree and are expressed in the distal body frame.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..errors import GraphError
from ..graph.components import (ConditionalVia, Joint, JointDriver, PointForce, RevoluteJoint,
                                RigidBody, SpringDamperActuator, WeldJoint)
from . import dag, wrap_functions
from .kinematics import branch_transformations, joint_coordinates
from .wrap_functions import WrapGrad, WrapLength

#: a surface wraps a segment where its path is longer than the straight line by this much (m)
WRAP_MARGIN = 1e-12


@dataclass
class Muscle:
    """A spring-damper-actuator edge with its length, lengthening rate, tension and moment
    arms (r = -dl/dq, so that tension T contributes T r to the generalised forces).

    ``symbol`` stands for the tension in the ``*_by_tension`` forms of the equations, and
    ``gradient`` holds dT/dq, dT/dq', dT/du (rows) by the chain rule through the muscle
    law's partial derivatives in its scalar arguments l and l' (see
    :meth:`EquationsOfMotion.jacobian`): the law's expression is never differentiated as a
    function of q, which keeps the derivation of models with long muscle paths and
    published curves fast."""

    name: str
    edge: int
    length: sp.Expr
    velocity: sp.Expr
    tension: sp.Expr
    moment_arms: list
    symbol: sp.Symbol = None
    gradient: dict = field(default_factory=dict)


@dataclass
class JointReaction:
    """Reaction force that the proximal side of a joint exerts on its distal side, in the
    distal (joint end) frame, as a function of q, q', q'' and u (``force_by_tension``: the
    same with the muscle tensions as symbols)."""

    name: str
    edge: int
    force: sp.Matrix
    force_by_tension: sp.Matrix = None


@dataclass
class EquationsOfMotion:
    coordinates: list
    controls: list            # sympy symbols of the inputs u, in order
    mass_matrix: sp.Matrix    # n x n
    forcing: sp.Matrix        # n x 1
    muscles: list = field(default_factory=list)
    reactions: list = field(default_factory=list)
    node_positions: dict = field(default_factory=dict)   # node -> 3x1 in q
    node_rotations: dict = field(default_factory=dict)
    forcing_by_tension: sp.Matrix = None   # F with the muscle tensions as symbols
    _by_tension_memo: dict = field(default_factory=dict, repr=False)

    def tensions(self):
        """Muscle tension symbol -> its expression in q, q', u."""
        return {m.symbol: m.tension for m in self.muscles}

    def with_tensions(self, matrix):
        """``matrix`` with the tension symbols replaced by their expressions (a DAG walk with
        one memo for every call: arm_model.mechanics.dag)."""
        return dag.xreplace_matrix(matrix, self.tensions(), self._by_tension_memo)

    def jacobian(self, expr_by_tension, kind):
        """d(expr)/d(q | qd | qdd | u) of a matrix given with the tensions as symbols, by the
        chain rule: the partial derivative at fixed tensions plus sum_i d(expr)/dT_i dT_i/d."""
        var = {"q": self.q, "qd": self.qd, "qdd": self.qdd, "u": self.controls}[kind]
        E = sp.Matrix(expr_by_tension)
        if not var:
            return sp.zeros(E.rows, 0)
        pulling = [m for m in self.muscles if kind in m.gradient]
        # every partial derivative in one walk of the DAG (dag.jacobian), not one tree walk
        # per variable and tension
        D = dag.jacobian(list(E), list(var) + [m.symbol for m in pulling])
        n = len(var)
        J = D[:, :n]
        for i, m in enumerate(pulling):
            dE = D[:, n + i]
            if dE.is_zero_matrix:
                continue
            J += dE * m.gradient[kind]
        return self.with_tensions(J)

    @property
    def q(self):
        return [c.q for c in self.coordinates]

    @property
    def qd(self):
        return [c.qd for c in self.coordinates]

    @property
    def qdd(self):
        return [c.qdd for c in self.coordinates]

    def parameters(self):
        """Free symbols that are neither states nor controls, sorted by name."""
        exprs = [self.mass_matrix, self.forcing]
        exprs += [m.tension for m in self.muscles]
        exprs += [r.force for r in self.reactions]
        exprs += list(self.node_positions.values())
        known = set(self.q) | set(self.qd) | set(self.qdd) | set(self.controls)
        flat = [x for e in exprs for x in (e if isinstance(e, sp.MatrixBase) else [e])]
        return sorted(dag.free_symbols(flat) - known, key=lambda s: s.name)


def _skew(v):
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _rate(expr, q, qd):
    """Time derivative of expr(q, q') at fixed q'' : sum_i d(expr)/dq_i q'_i."""
    return sum((sp.diff(expr, qi) * qdi for qi, qdi in zip(q, qd)), sp.zeros(*expr.shape))


def _tidy(expr):
    """Collapse sin^2 + cos^2 and similar products of rotation matrices."""
    return sp.trigsimp(sp.expand(expr))


def _wrapped_segment(frames, a, b, wraps, straight):
    """The length of the path segment from node ``a`` to node ``b`` over its wrapping
    surfaces, and the unit pulls of the tension on the nodes.

    Each surface's length is WrapLength(k, p, s) of the end points in its frame
    (arm_model.mechanics.wrap_functions; the straight length where the surface does not
    wrap); with several, the first that wraps applies (its length exceeds the straight one).
    The pulls: a and b along -dL/dx (for a cylinder's geodesic, the tangents), the surface's
    node the balance dL/dx_a + dL/dx_b (the length does not change when everything
    translates), each only where that surface is the one wrapping."""
    pieces = []
    for w in wraps:
        k = wrap_functions.register(w)
        frame = frames[w.node]
        Rw, tw = w.placement()
        centre = frame.position + frame.rotation * tw
        Rs = frame.rotation * Rw
        x = list(Rs.T * (frames[a].position - centre)) + \
            list(Rs.T * (frames[b].position - centre))
        L = WrapLength(sp.Integer(k), *x)
        g = [WrapGrad(sp.Integer(k), sp.Integer(i), *x) for i in range(6)]
        pull_a = -Rs * sp.Matrix(g[:3])
        pull_b = -Rs * sp.Matrix(g[3:])
        pieces.append((L, L > straight + WRAP_MARGIN, pull_a, pull_b, w.node))
    if len(pieces) == 1:
        L, _, pa, pb, node = pieces[0]
        return L, [(a, pa), (b, pb), (node, -(pa + pb))]
    d = frames[b].position - frames[a].position
    ua = d / straight

    def choose(values, otherwise):
        return sp.Piecewise(*[(v, c) for v, (_, c, *_) in zip(values, pieces)],
                            (otherwise, True))

    length = choose([pc[0] for pc in pieces], straight)
    pull_a = sp.Matrix([choose([pc[2][i] for pc in pieces], ua[i]) for i in range(3)])
    pull_b = sp.Matrix([choose([pc[3][i] for pc in pieces], -ua[i]) for i in range(3)])
    pull = [(a, pull_a), (b, pull_b)]
    for n_, (L, cond, pa, pb, node) in enumerate(pieces):
        # this surface takes the balance where it is the first that wraps
        first = sp.And(cond, *[sp.Not(c) for (_, c, *_) in pieces[:n_]])
        pull.append((node, sp.Matrix([sp.Piecewise((-(pa[i] + pb[i]), first), (0, True))
                                      for i in range(3)])))
    return length, pull


def _conditional_path(e, comp, coords, frames, jv, tidy):
    """Length, dl/dq and pulls of a straight-segment path with conditional via points
    (:class:`ConditionalVia`, OpenSim's ConditionalPathPoint).

    With I_k the indicator of point k being on the path (1 for fixed points, 1 over its
    coordinate's closed range for a conditional one), the length is

        l = sum over i < j of I_i I_j prod_{i<k<j} (1 - I_k) |p_j - p_i|,

    the segment from each point on the path to the next one on it. It is piecewise: where a
    point switches, l is continuous only if the point lies on the straight line then, and its
    derivatives are taken piecewise (the indicators' jumps have no derivative: dl/dq is the
    active segments' sum, as OpenSim's moment arms)."""
    if comp.wraps:
        raise GraphError("conditional via points and wrapping surfaces on one path are not "
                         "supported", edge=e.number)
    by_name = {c.name: c.q for c in coords}
    points = [(e.start, sp.Integer(1))]
    for v in comp.via:
        if isinstance(v, ConditionalVia):
            if v.coordinate not in by_name:
                raise GraphError(f"conditional via point {v.node}: unknown coordinate "
                                 f"{v.coordinate!r} (coordinates: {', '.join(by_name)})",
                                 edge=e.number)
            q = by_name[v.coordinate]
            lo, hi = (sp.Float(x) for x in v.range)
            points.append((v.node, sp.Piecewise((1, sp.And(q >= lo, q <= hi)), (0, True))))
        else:
            points.append((v, sp.Integer(1)))
    points.append((e.end, sp.Integer(1)))
    n = len(coords)
    length, dl_dq, pulls = sp.Integer(0), sp.zeros(1, n), []
    for i, (a, on_a) in enumerate(points[:-1]):
        skipped = sp.Integer(1)
        for b, on_b in points[i + 1:]:
            weight = on_a * on_b * skipped
            d = frames[b].position - frames[a].position
            seg = sp.sqrt(tidy((d.T * d)[0, 0]))
            length += weight * seg
            dl_dq += weight * (d.T * (jv[b] - jv[a])).applyfunc(tidy) / seg
            pulls.append([(a, weight * d / seg), (b, -weight * d / seg)])
            if on_b == 1:       # a fixed point ends every segment that reaches it
                break
            skipped = skipped * (1 - on_b)
    return length, dl_dq, pulls


def derive(graph, tree=None, coordinate_names=None, controls=(), muscle_names=None,
           simplify="auto"):
    """Equations of motion of ``graph`` (a :class:`LinearGraph`) by virtual work.

    ``controls`` lists the names of the input symbols (the time functions of the graph and
    the activations of muscle laws), in the order the controls vector u takes them.
    ``muscle_names`` maps LSD edge numbers to names (default ``lsd<edge>``).
    """
    tree = tree or graph.spanning_tree()
    if simplify == "auto":
        # auto: trigsimp pays off for the thesis's planar graphs (revolutes about z: sums of
        # angles collapse) but is very slow on spatial rotations and float axes, where the
        # generated code's common-subexpression elimination does better
        planar = all(isinstance(e.component, (RevoluteJoint, WeldJoint))
                     and (not isinstance(e.component, RevoluteJoint)
                          or list(e.component.axis) == [0, 0, 1])
                     for e in tree.branches if isinstance(e.component, Joint))
        simplify = planar
    coords = joint_coordinates(tree, coordinate_names)
    names = [c.name for c in coords]
    for e in tree.branches:         # moving arm elements: functions of existing coordinates
        moving = getattr(e.component, "moving", ())
        for name in (e.component.moving_coordinates() if moving else []):
            if name not in names:
                raise GraphError(f"moving arm element: unknown coordinate {name!r} "
                                 f"(coordinates: {', '.join(names)})", edge=e.number)
    q = [c.q for c in coords]
    qd = [c.qd for c in coords]
    qdd = [c.qdd for c in coords]
    n = len(coords)
    frames = branch_transformations(graph, tree, coords, simplify=simplify)
    tidy = _tidy if simplify else (lambda e: e)
    qd_vec, qdd_vec = sp.Matrix(qd), sp.Matrix(qdd)

    jv = {node: f.position.jacobian(q) if n else sp.zeros(3, 0) for node, f in frames.items()}

    def velocity(node):
        return jv[node] * qd_vec

    def acceleration(node):
        return jv[node] * qdd_vec + _rate(velocity(node), q, qd)

    M = sp.zeros(n, n)
    F = sp.zeros(n, 1)          # inertial and applied terms, simplified below
    F_muscle = sp.zeros(n, 1)   # muscle terms: tension times simplified moment arms
    muscles, reactions = [], []
    applied = []   # (node, global force expression) for the reaction balance
    body_of = {}
    for e in tree.chords:
        comp = e.component
        if isinstance(comp, RigidBody):
            node = e.end if e.start == graph.datum else e.start
            frame = frames[node]
            body_of[node] = comp
            Jv, Jw = jv[node], frame.omega_jacobian
            inertia = frame.rotation * comp.inertia * frame.rotation.T
            omega = Jw * qd_vec
            alpha_bias = _rate(omega, q, qd)
            a_bias = _rate(velocity(node), q, qd)
            M += comp.mass * Jv.T * Jv + Jw.T * inertia * Jw
            F -= comp.mass * Jv.T * a_bias
            F -= Jw.T * (inertia * alpha_bias + _skew(omega) * inertia * omega)
        elif isinstance(comp, JointDriver):
            a, b = frames[e.start], frames[e.end]
            torque = a.rotation * comp.torque
            F += (b.omega_jacobian - a.omega_jacobian).T * torque
        elif isinstance(comp, PointForce):
            b = frames[e.end]
            force = comp.force if comp.frame == "global" else b.rotation * comp.force
            F += (jv[e.end] - jv[e.start]).T * force
            applied += [(e.end, force), (e.start, -force)]
        elif isinstance(comp, SpringDamperActuator):
            # the path start -> via nodes -> end: straight segments (Figure 6.1, "3 pt")
            if any(isinstance(v, ConditionalVia) for v in comp.via):
                length, dl_dq, pulls = _conditional_path(e, comp, coords, frames, jv, tidy)
                points = []
            else:
                points = [e.start, *comp.via, e.end]
                length, dl_dq, pulls = sp.Integer(0), sp.zeros(1, n), []
            for k, (a, b) in enumerate(zip(points[:-1], points[1:]), start=1):
                d = frames[b].position - frames[a].position
                seg = sp.sqrt(tidy((d.T * d)[0, 0]))
                wraps = [w for w in comp.wraps if w.applies_to(k)]
                if not wraps:
                    length += seg
                    dl_dq += (d.T * (jv[b] - jv[a])).applyfunc(tidy) / seg
                    # the tension pulls a toward b and b toward a
                    pulls.append([(a, d / seg), (b, -d / seg)])
                    continue
                wrapped, pull = _wrapped_segment(frames, a, b, wraps, seg)
                length += wrapped
                dl_dq += sp.Matrix([wrapped]).jacobian(q) if n else sp.zeros(1, 0)
                pulls.append(pull)
            velocity_l = (dl_dq * qd_vec)[0, 0]
            tension = comp.tension(length, velocity_l)
            symbol = sp.Symbol(f"_tension{e.number}", real=True)
            # the law's partial derivatives in its scalar arguments, then the chain rule
            L, V = sp.Symbol("_L", real=True), sp.Symbol("_V", real=True)
            law = comp.tension(L, V)
            at = {L: length, V: velocity_l}
            law_l, law_v = sp.diff(law, L).xreplace(at), sp.diff(law, V).xreplace(at)
            dv_dq = sp.Matrix([velocity_l]).jacobian(q) if n else sp.zeros(1, 0)
            gradient = {"q": law_l * dl_dq + law_v * dv_dq, "qd": law_v * dl_dq,
                        "qdd": sp.zeros(1, n), "u": law}
            F_muscle -= symbol * dl_dq.T
            arms = [-x for x in dl_dq]
            name = (muscle_names or {}).get(e.number, f"lsd{e.number}")
            muscles.append(Muscle(name, e.number, length, velocity_l, tension, arms, symbol,
                                  gradient))
            tension = symbol
            # each path point is pulled along its segments toward its neighbours (over a
            # wrap: along the tangent), a wrapping surface's body by the rest (eq. 2.4's
            # virtual work of the tension, -T dl, split over the points it moves)
            for pull in pulls:
                for node, direction in pull:
                    applied.append((node, tension * direction))
    M = M.applyfunc(tidy)
    F = F.applyfunc(tidy) + F_muscle

    for e in tree.branches:
        if not isinstance(e.component, Joint):
            continue
        distal_nodes, distal = tree.subtree_nodes(e)
        force = sp.zeros(3, 1)
        for node in distal_nodes:
            if node in body_of:
                force += body_of[node].mass * acceleration(node)
        for node, f in applied:
            if node in distal_nodes:
                force -= f
        local = frames[distal].rotation.T * force
        reactions.append(JointReaction(f"joint{e.number}", e.number, None, local))

    control_symbols = [sp.Symbol(c, real=True) for c in controls]
    # dT/du: the law (stored under 'u' above) differentiated in each control
    for m in muscles:
        law = m.gradient["u"]
        at = {sp.Symbol("_L", real=True): m.length, sp.Symbol("_V", real=True): m.velocity}
        m.gradient["u"] = (sp.Matrix([law]).jacobian(control_symbols).xreplace(at)
                           if control_symbols else sp.zeros(1, 0))
    eom = EquationsOfMotion(
        coordinates=coords, controls=control_symbols, mass_matrix=M,
        forcing=None, muscles=muscles, reactions=reactions,
        node_positions={k: f.position for k, f in frames.items()},
        node_rotations={k: f.rotation for k, f in frames.items()},
        forcing_by_tension=F)
    eom.forcing = eom.with_tensions(F)
    for r in reactions:
        r.force = eom.with_tensions(r.force_by_tension)
    return eom


def apply_actuator_laws(graph, laws):
    """Replace the actuator time function of LSD edges by muscle laws.

    ``laws`` maps the actuator symbol name (e.g. ``f20``) to a law record of
    :mod:`arm_model.graph.muscle_laws`.
    """
    for e in graph.edges:
        comp = e.component
        if isinstance(comp, SpringDamperActuator) and isinstance(comp.actuator, sp.Symbol):
            law = laws.get(comp.actuator.name)
            if law is not None:
                comp.actuator = law
    return graph
