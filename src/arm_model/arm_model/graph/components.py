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
    with the same orientation."""

    coords: sp.Matrix = field(default_factory=lambda: sp.zeros(3, 1))
    kind = "arm"
    code = "AE_R"

    def describe(self):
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


@dataclass
class RevoluteJoint(Joint):
    """Revolute joint RV: one coordinate, rotation about the local z-axis."""

    dof = 1
    code = "RV"

    def rotation(self, q):
        return rot_z(q[0])

    def axes(self, q):
        return sp.Matrix([0, 0, 1])

    def describe(self):
        return "JE RV (revolute about local z)"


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


@dataclass
class HillLaw:
    """Hill-type contractile force of eq. 2.1,

        f_m = F_max * A * [1 - (|l - l0| / l0)^alpha] * ((v_max - v) / v_max)^beta,

    with v the contraction (shortening) velocity, v = -dl/dt. As in the Appendix A.2.2 listing
    the velocity factor is taken in absolute value so that it stays real for v > v_max.
    """

    activation: sp.Symbol
    max_force: sp.Expr
    rest_length: sp.Expr
    max_velocity: sp.Expr
    alpha: sp.Expr
    beta: sp.Expr

    def force(self, length, lengthening_velocity):
        """Contractile tension for muscle length ``length`` and lengthening rate (eq. 2.1)."""
        shortening = -lengthening_velocity
        return (self.max_force * self.activation
                * (1 - (sp.Abs(length - self.rest_length) / self.rest_length) ** self.alpha)
                * (sp.Abs(self.max_velocity - shortening) / self.max_velocity) ** self.beta)


@dataclass
class SpringDamperActuator(Component):
    """Linear spring-damper-actuator FDE LSD between two points (the muscle, Figure 2.2/2.3).

    Its tension (positive pulls the two ends together) is
        k (l - s0) + d dl/dt + f_a,
    with f_a a control (a time function of the graph, e.g. ``f20(t)``) or a :class:`HillLaw`
    of the length and contraction velocity taken from the kinematics. Virtual work: -T dl.
    """

    stiffness: sp.Expr = sp.Integer(0)
    damping: sp.Expr = sp.Integer(0)
    actuator: object = sp.Integer(0)  # sympy expression (control) or HillLaw
    slack_length: sp.Expr = sp.Integer(0)
    kind = "force"
    code = "LSD"

    def tension(self, length, lengthening_velocity):
        act = self.actuator
        f_a = act.force(length, lengthening_velocity) if isinstance(act, HillLaw) else act
        return (self.stiffness * (length - self.slack_length)
                + self.damping * lengthening_velocity + f_a)

    def describe(self):
        return f"FDE LSD k={self.stiffness} d={self.damping} actuator={self.actuator}"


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
