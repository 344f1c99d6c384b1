"""Components of a multibody linear graph and their terminal equations (thesis section 2.3.1).

Each edge of the graph carries one component. The kinematic components (rigid arm elements and
joints) may be branches of the spanning tree; they define the branch transformations from the
frame at an edge's start node to the frame at its end node. Bodies and force drivers are chords:
their terminal equations enter the equations of motion through their virtual work (section 2.3.2).

All component data are sympy expressions in the graph's symbols, so the derivation is symbolic.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

#: DynaFlex component codes and the names used by the YAML form of a graph.
KINEMATIC = ("arm", "joint")


def rot_z(angle):
    """Rotation matrix of a frame turned by ``angle`` about its local z-axis."""
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass
class Component:
    """Base of all components; ``kind`` is one of 'arm', 'joint', 'body', 'force'."""

    kind = "component"

    def describe(self) -> str:  # pragma: no cover - overridden
        return self.kind


@dataclass
class ArmElement(Component):
    """Rigid arm element AE_R: the end-node frame sits at ``coords`` in the start-node frame,
    with the same orientation.

    A moving arm element (``moving``: three :class:`.coordinate_functions.CoordinateFunction`,
    x, y, z) places a moving via point (OpenSim's MovingPathPoint): its ``coords`` are those
    functions of joint coordinates, so the kinematics differentiate them like any other
    dependence on q."""

    coords: sp.Matrix = field(default_factory=lambda: sp.zeros(3, 1))
    moving: tuple = ()
    kind = "arm"
    code = "AE_R"

    def __post_init__(self):
        if self.moving:
            self.coords = sp.Matrix([f.expression() for f in self.moving])

    def moving_coordinates(self):
        """Names of the coordinates a moving element's location depends on."""
        return sorted({f.coordinate for f in self.moving if f.coordinate})

    def describe(self):
        if self.moving:
            return f"AE_R moving={[f.to_dict() for f in self.moving]}"
        return f"AE_R coords={list(self.coords)}"


@dataclass
class Joint(Component):
    """Joint element JE. Subclasses give the relative rotation of the end frame in the start
    frame, ``rotation(q)``, and the relative angular velocity Jacobian ``axes(q)`` (3 x dof,
    start-frame components), so that omega_end - omega_start = R_start axes(q) q'.

    Spherical and universal joints fit by returning 3 or 2 coordinates here.
    """

    kind = "joint"
    dof = 0

    def rotation(self, q):
        raise NotImplementedError

    def axes(self, q):
        raise NotImplementedError


def unit_axis(axis):
    """``axis`` (3 expressions) as a unit vector: numeric axes are normalised, symbolic ones
    are taken as given (the graph's author states they are unit vectors)."""
    axis = sp.Matrix(axis)
    if all(c.is_number for c in axis):
        norm = sp.sqrt(sum(c ** 2 for c in axis))
        if norm == 0:
            raise ValueError("a joint axis must not be the zero vector")
        axis = axis / norm
    return axis


def rot_axis(axis, angle):
    """Rotation by ``angle`` about the unit vector ``axis`` (Rodrigues' formula); the three
    frame axes give the plain elementary rotations."""
    axis = sp.Matrix(axis)
    if list(axis) == [0, 0, 1]:
        return rot_z(angle)
    c, s = sp.cos(angle), sp.sin(angle)
    if list(axis) == [1, 0, 0]:
        return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])
    if list(axis) == [0, 1, 0]:
        return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    k = sp.Matrix([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return sp.eye(3) + s * k + (1 - c) * k * k


@dataclass
class RevoluteJoint(Joint):
    """Revolute joint RV: one coordinate, rotation about ``axis`` (start-frame components,
    default the local z-axis as in the thesis's planar graphs)."""

    axis: sp.Matrix = field(default_factory=lambda: sp.Matrix([0, 0, 1]))
    dof = 1
    code = "RV"

    def __post_init__(self):
        self.axis = unit_axis(self.axis)

    def rotation(self, q):
        return rot_axis(self.axis, q[0])

    def axes(self, q):
        return sp.Matrix(self.axis)

    def describe(self):
        return f"JE RV (revolute about {list(self.axis)})"


@dataclass
class UniversalJoint(Joint):
    """Universal joint UJ: two coordinates, body-fixed rotations about ``axes[0]`` then about
    ``axes[1]`` (as seen in the frame turned by the first). Singular (the two axes aligned)
    only if the axes are parallel; with perpendicular axes it has no singularity."""

    axes_: tuple = ((1, 0, 0), (0, 0, 1))
    dof = 2
    code = "UJ"

    def __post_init__(self):
        self.axes_ = tuple(unit_axis(a) for a in self.axes_)

    def rotation(self, q):
        return rot_axis(self.axes_[0], q[0]) * rot_axis(self.axes_[1], q[1])

    def axes(self, q):
        # omega = a1 q1' + R1(q1) a2 q2' (start-frame components)
        return sp.Matrix.hstack(self.axes_[0], rot_axis(self.axes_[0], q[0]) * self.axes_[1])

    def describe(self):
        return f"JE UJ (universal about {[list(a) for a in self.axes_]})"


@dataclass
class SphericalJoint(Joint):
    """Spherical (ball) joint SPH: three coordinates, body-fixed X-Y-Z (Cardan) angles,
    R = Rx(q1) Ry(q2) Rz(q3).

    Documented limit: the representation is singular at q2 = +-pi/2 (gimbal lock: the first
    and third axes align and the mass matrix loses rank); keep |q2| < pi/2, e.g. by a path
    constraint. Zero angles give the identity, so the joint's neutral posture is the
    graph's reference configuration.
    """

    dof = 3
    code = "SPH"

    def rotation(self, q):
        return (rot_axis([1, 0, 0], q[0]) * rot_axis([0, 1, 0], q[1])
                * rot_axis([0, 0, 1], q[2]))

    def axes(self, q):
        rx = rot_axis([1, 0, 0], q[0])
        ry = rot_axis([0, 1, 0], q[1])
        return sp.Matrix.hstack(sp.Matrix([1, 0, 0]), rx * sp.Matrix([0, 1, 0]),
                                rx * ry * sp.Matrix([0, 0, 1]))

    def describe(self):
        return "JE SPH (spherical, X-Y-Z Cardan angles, singular at q2 = +-pi/2)"


@dataclass
class WeldJoint(Joint):
    """Weld joint WELD: the two frames are fixed relative to one another."""

    dof = 0
    code = "WELD"

    def rotation(self, q):
        return sp.eye(3)

    def axes(self, q):
        return sp.zeros(3, 0)

    def describe(self):
        return "JE WELD"


@dataclass
class RigidBody(Component):
    """Rigid body BE_R: ``mass`` at its edge's end node, ``inertia`` (3x3) about that node in the
    node frame. Its terminal equations are the inertial force -m a and torque
    -(I alpha + omega x I omega) (section 2.3.1)."""

    mass: sp.Expr = sp.Integer(0)
    inertia: sp.Matrix = field(default_factory=lambda: sp.zeros(3, 3))
    kind = "body"
    code = "BE_R"

    def describe(self):
        return f"BE_R mass={self.mass} inertia={self.inertia.tolist()}"


@dataclass
class JointDriver(Component):
    """Joint torque driver FDE JD: a torque ``torque`` (start-frame components) acting on the end
    node frame and its reaction on the start node frame."""

    torque: sp.Matrix = field(default_factory=lambda: sp.zeros(3, 1))
    kind = "force"
    code = "JD"

    def describe(self):
        return f"FDE JD torque={list(self.torque)}"


@dataclass(frozen=True)
class ConditionalVia:
    """A via point that is on the path only while ``coordinate`` lies in ``range`` (closed,
    rad), as OpenSim's ConditionalPathPoint: outside it the path runs straight past it."""

    node: int
    coordinate: str
    range: tuple

    def __post_init__(self):
        lo, hi = self.range
        if not lo <= hi:
            raise ValueError(f"range {list(self.range)} of via node {self.node}: lower above "
                             "upper")

    def to_dict(self):
        return {"node": self.node, "coordinate": self.coordinate,
                "range": [float(v) for v in self.range]}


def via_node(via):
    """The node of a ``via`` entry: a node number or a :class:`ConditionalVia`."""
    return via.node if isinstance(via, ConditionalVia) else via


@dataclass
class SpringDamperActuator(Component):
    """Linear spring-damper-actuator FDE LSD between two points (the muscle, Figure 2.2/2.3).

    Its tension (positive pulls the two ends together) is
        k (l - s0) + d dl/dt + f_a,
    with f_a a control (a time function of the graph, e.g. ``f20(t)``) or a muscle law of the
    length and lengthening rate taken from the kinematics (any record with ``force(l, l')``,
    see :mod:`.muscle_laws`). Virtual work: -T dl.

    The path runs from the start node through the ``via`` nodes (in order) to the end node;
    its length is the sum of the straight segments between them (the thesis's Figure 6.1
    "3 pt" geometry with one via node). A via node is any node of the graph, so a via point
    fixed on a body is a node placed on it by an arm element; a :class:`ConditionalVia` is on
    the path only over a coordinate's range. ``wraps`` are the surfaces
    (:class:`.wrapping.WrapSurface`) a straight segment of the path runs around when it
    would cut through them.
    """

    stiffness: sp.Expr = sp.Integer(0)
    damping: sp.Expr = sp.Integer(0)
    actuator: object = sp.Integer(0)  # sympy expression (control) or a muscle law
    slack_length: sp.Expr = sp.Integer(0)
    via: tuple = ()
    wraps: tuple = ()
    kind = "force"
    code = "LSD"

    def tension(self, length, lengthening_velocity):
        act = self.actuator
        f_a = act.force(length, lengthening_velocity) if hasattr(act, "force") else act
        return (self.stiffness * (length - self.slack_length)
                + self.damping * lengthening_velocity + f_a)

    def describe(self):
        via = (f" via={[v if isinstance(v, int) else v.to_dict() for v in self.via]}"
               if self.via else "")
        wraps = f" wraps={[w.name for w in self.wraps]}" if self.wraps else ""
        return (f"FDE LSD k={self.stiffness} d={self.damping} actuator={self.actuator}{via}"
                f"{wraps}")


@dataclass
class PointForce(Component):
    """Point force driver FDE PD: ``force`` applied at the end node (and its reaction at the start
    node), components in the global frame (``frame='global'``, DynaFlex ``force=gl``) or in the
    end-node frame (``frame='local'``). Gravity is a PD with force (0, m g, 0)."""

    force: sp.Matrix = field(default_factory=lambda: sp.zeros(3, 1))
    frame: str = "global"
    kind = "force"
    code = "PD"

    def describe(self):
        return f"FDE PD force={list(self.force)} frame={self.frame}"
