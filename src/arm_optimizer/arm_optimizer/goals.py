"""The goals of an optimal control problem, each written once, as CasADi expressions.

A goal (OpenSim Moco's MocoGoal) is a term of the objective, in cost mode with a weight:

    J = sum_g  w_g * ( E_g(T, x(1)) + T * int_0^1 L_g(x, u, du/dt, tau) dtau )    (eq. 3.26)

with T the final time, tau = t / T the normalised time, E_g the goal's endpoint part and L_g
its integrand (per second of motion: the integral over t is T times the one over tau). A goal
states E_g, L_g or both in the symbols of :class:`GoalInputs` (states, controls, the controls'
slope, final time, normalised time and the model's outputs: joint reactions, the hand's
position and velocity, the actuators' generalised forces, rates along the motion). Every
user of the objective takes it from here:

- the direct transcriptions (transcription.py) put the expressions into their NLP, with the
  quadrature of their scheme, and CasADi differentiates them;
- the single-shooting problem (problem.py), the GA's fitness and the thesis's costate method
  evaluate the very same CasADi functions on numpy batches, with their exact gradients
  (:class:`ObjectiveFunctions`: ``running(x, u, du, tau) -> L, dL/dx, dL/du, dL/d(du)``
  over a batch);
- reports list each goal's weighted value (``ObjectiveFunctions.terms``).

Constraints (terminal conditions, path constraints, bounds) are not goals here: they are the
problem's (problem.py), stated once and transcribed as constraints or, in single shooting,
as its penalty (eq. 4.9-4.11, 4.22).

Goals (each formula below is what the code writes; ``weight`` multiplies it):

- :class:`FinalTime`: E = T^k (k = 1: int_0^T dt, eq. 4.20; k = 2: p^2, eq. 4.11).
- :class:`JointReaction`: L = sum_j mu_j1 (|A_j1| - A_j1)^2 + mu_j2 A_j2^2 (``listing``, the
  Appendix A.2.2 form) or sum_j mu_j1 (|A_j1| - A_j1) / 2 + mu_j2 |A_j2| (``linear``,
  eq. 4.26 with the shear in magnitude), A_j1 the axial and A_j2 the shear component of joint
  j's reaction in its distal frame (N).
- :class:`Effort`: L = sum_i |u_i|^e over the named controls (all by default; activations,
  or excitations with activation dynamics), e >= 2 (Moco's MocoControlGoal, exponent e).
- :class:`AngleJerk`, :class:`HandJerk`, :class:`TorqueChange`, :class:`MechanicalWork`,
  :class:`CostOfTime`, :class:`StateTracking`, :class:`MarkerTracking`: see each class
  (and docs/problem_file.md, which lists every goal with its formula and scale).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .errors import ProblemError


class GoalInputs:
    """The symbols goals are written in, for one model and parameter vector: ``x`` (n_x,),
    ``u`` (n_u,), ``du`` (du/dt), ``T`` (the final time), ``tau`` (normalised time), and the
    model's outputs as expressions of them (:meth:`reactions`, :meth:`hand`,
    :meth:`torques`, ``xdot``, ``qdd``, :meth:`rate`)."""

    def __init__(self, model, p):
        from arm_model.casadi_backend import casadi_model

        self.model = model
        self.cm = casadi_model(model)
        self.p = ca.DM(np.asarray(p, dtype=float))
        self.x = ca.SX.sym("x", model.n_x)
        self.u = ca.SX.sym("u", model.n_u)
        self.du = ca.SX.sym("du", model.n_u)      # du/dt: the controls' slope (eq. 3.25)
        self.T = ca.SX.sym("T")
        self.tau = ca.SX.sym("tau")
        self._reactions = None
        n = model.n_q
        self.n_q = n
        self.xdot = self.cm.dynamics(self.x, self.u, self.p)
        self.qdd = self.xdot[n:2 * n]

    def rate(self, expr):
        """d/dt of an expression of (x, u) along the motion: its derivative along x' = f(x, u)
        and the controls' slope du/dt."""
        return ca.jtimes(expr, self.x, self.xdot) + ca.jtimes(expr, self.u, self.du)

    def torques(self):
        """The generalised forces of the actuators, F(x, u) - F(x, 0) of M q'' = F (eq. 2.6):
        the joint torques of a torque-driven model, the muscles' active moments of a
        muscle model (with activation dynamics, of the activation states)."""
        n, x = self.n_q, self.x
        idle = ca.vertcat(x[:2 * n], ca.SX.zeros(self.model.n_x - 2 * n))
        return (self.cm.forcing(x, self.u, self.p)
                - self.cm.forcing(idle, ca.SX.zeros(self.model.n_u), self.p))

    def reactions(self):
        """Joint reactions (joints, 3) in each joint's distal frame (section 4.2.1)."""
        if self._reactions is None:
            R = self.cm.reactions(self.x, self.u, self.p)
            self._reactions = ca.reshape(R, 3, self.cm.n_reactions).T
        return self._reactions

    def hand(self):
        """The end effector's position and velocity (phi of eq. 4.6)."""
        if self.cm.end_effector is None:
            raise ProblemError(f"model {self.model.name} has no end effector")
        return self.cm.end_effector(self.x, self.p)


@dataclass
class Goal:
    """A term of the objective (module docstring): ``name`` (its key in the problem file and
    in reports), ``weight`` (w_g)."""

    weight: float = 1.0
    name: str = field(default="goal", init=False)

    def check(self, model):
        """Raise ProblemError if the goal cannot be posed on ``model``."""

    def integrand(self, g: GoalInputs):
        """L_g (per second), or None."""
        return None

    def endpoint(self, g: GoalInputs):
        """E_g (a function of T and the final state g.x), or None."""
        return None

    def spec(self):
        """The goal as a problem file's ``objective`` entry (weight and settings)."""
        return {"weight": float(self.weight)}

    def _names(self, names, known, what):
        unknown = [c for c in (names or []) if c not in known]
        if unknown:
            raise ProblemError(f"{self.name}: unknown {what} {unknown}; the model's: {known}")


@dataclass
class FinalTime(Goal):
    power: int = 1

    def __post_init__(self):
        self.name = "final_time"
        if int(self.power) != self.power or not 1 <= self.power <= 8:
            raise ProblemError(f"final_time power must be a whole number 1-8, got "
                               f"{self.power}")

    def endpoint(self, g):
        return g.T ** int(self.power)

    def spec(self):
        return {"weight": float(self.weight), "power": int(self.power)}


@dataclass
class JointReaction(Goal):
    joints: list = field(default_factory=list)
    weights: list = field(default_factory=list)     # per joint (tension mu1, shear mu2)
    form: str = "listing"

    FORMS = ("listing", "linear")

    def __post_init__(self):
        self.name = "joint_reaction"
        if self.form not in self.FORMS:
            raise ProblemError("joint_reaction form must be listing or linear")
        if len(self.weights) != len(self.joints):
            raise ProblemError(f"joint_reaction: {len(self.weights)} weight pairs for "
                               f"{len(self.joints)} joints")

    def check(self, model):
        missing = [j for j in self.joints if j not in model.joints]
        if missing:
            raise ProblemError(f"unknown joints {missing} for the reaction cost; model "
                               f"joints: {model.joints}")

    def spec(self):
        return {"weight": float(self.weight), "form": self.form, "joints": list(self.joints),
                "weights": [[float(a), float(b)] for a, b in self.weights]}

    def integrand(self, g):
        R = g.reactions()
        L = 0
        for joint, (w_t, w_s) in zip(self.joints, self.weights):
            j = g.model.joints.index(joint)
            axial, shear = R[j, 0], R[j, 1]
            if self.form == "listing":
                t = ca.fabs(axial) - axial
                L += w_t * t * t + w_s * shear * shear
            else:
                L += w_t * 0.5 * (ca.fabs(axial) - axial) + w_s * ca.fabs(shear)
        return L


@dataclass
class Effort(Goal):
    exponent: float = 2.0
    controls: list | None = None         # control names; None: every control

    def __post_init__(self):
        self.name = "effort"
        if not (np.isfinite(self.exponent) and self.exponent >= 2):
            raise ProblemError(f"effort exponent must be at least 2 (a smooth cost), got "
                               f"{self.exponent}")

    def check(self, model):
        unknown = [c for c in (self.controls or []) if c not in model.controls]
        if unknown:
            raise ProblemError(f"effort: unknown controls {unknown}; model controls: "
                               f"{model.controls}")

    def spec(self):
        out = {"weight": float(self.weight), "exponent": float(self.exponent)}
        if self.controls:
            out["controls"] = list(self.controls)
        return out

    def integrand(self, g):
        names = self.controls or g.model.controls
        L = 0
        for name in names:
            v = g.u[g.model.controls.index(name)]
            e = float(self.exponent)
            L += v ** int(e) if e == int(e) and int(e) % 2 == 0 else (v * v) ** (e / 2)
        return L


@dataclass
class AngleJerk(Goal):
    """L = sum_i (q_i''')^2 over the named coordinates (all by default), q''' the rate of
    q'' along the motion (GoalInputs.rate). Scale rad^2 / s^5."""

    coordinates: list | None = None

    def __post_init__(self):
        self.name = "angle_jerk"

    def spec(self):
        out = {"weight": float(self.weight)}
        if self.coordinates:
            out["coordinates"] = list(self.coordinates)
        return out

    def check(self, model):
        self._names(self.coordinates, model.coordinates, "coordinates")

    def integrand(self, g):
        jerk = g.rate(g.qdd)
        names = self.coordinates or g.model.coordinates
        return sum(jerk[g.model.coordinates.index(c)] ** 2 for c in names)


@dataclass
class HandJerk(Goal):
    """L = |p'''|^2 of the end effector's position p (Flash and Hogan 1985's minimum jerk):
    the hand's acceleration is the rate of its velocity, its jerk the rate of that.
    Scale m^2 / s^5."""

    def __post_init__(self):
        self.name = "hand_jerk"

    def integrand(self, g):
        _, vel = g.hand()
        acc = ca.jtimes(vel, g.x, g.xdot)
        return ca.sumsqr(g.rate(acc))


@dataclass
class TorqueChange(Goal):
    """L = sum_j (tau_j')^2 of the actuators' generalised forces tau (GoalInputs.torques;
    Uno, Kawato and Suzuki 1989's minimum torque change). Scale (N m)^2 / s^2."""

    def __post_init__(self):
        self.name = "torque_change"

    def integrand(self, g):
        return ca.sumsqr(g.rate(g.torques()))


@dataclass
class MechanicalWork(Goal):
    """Absolute mechanical work of the actuators, smoothed: L = sum_j sqrt((tau_j q_j')^2 +
    eps^2) - eps (Berret et al. 2011's absolute work; ``smoothing`` eps, in W, keeps it
    differentiable where a joint's power changes sign; default 0.1 W: 1e-3 W was too sharp
    for IPOPT on the planar arm's 25 N m torques). Scale W (J over the motion)."""

    smoothing: float = 0.1

    def __post_init__(self):
        self.name = "mechanical_work"
        if not (np.isfinite(self.smoothing) and self.smoothing > 0):
            raise ProblemError(f"mechanical_work smoothing must be positive, got "
                               f"{self.smoothing}")

    def spec(self):
        return {"weight": float(self.weight), "smoothing": float(self.smoothing)}

    def integrand(self, g):
        n = g.n_q
        power = g.torques() * g.x[n:2 * n]
        eps = float(self.smoothing)
        return ca.sum1(ca.sqrt(power * power + eps * eps) - eps)


@dataclass
class CostOfTime(Goal):
    """E = T / (T + t_half): a cost of time that grows hyperbolically and saturates (Shadmehr
    et al. 2010's temporal discounting; half its limit at ``half_time`` s). Dimensionless."""

    half_time: float = 1.0

    def __post_init__(self):
        self.name = "cost_of_time"
        if not (np.isfinite(self.half_time) and self.half_time > 0):
            raise ProblemError(f"cost_of_time half_time must be positive, got "
                               f"{self.half_time}")

    def spec(self):
        return {"weight": float(self.weight), "half_time": float(self.half_time)}

    def endpoint(self, g):
        return g.T / (g.T + float(self.half_time))


def _reference(name, tau, values):
    """Linear interpolants (CasADi, one per column of ``values``) in normalised time."""
    tau = np.asarray(tau, dtype=float)
    values = np.asarray(values, dtype=float)
    if tau.ndim != 1 or tau.size < 2 or np.any(np.diff(tau) <= 0) or tau[0] != 0 \
            or tau[-1] != 1:
        raise ProblemError(f"{name}: reference tau must increase strictly from 0 to 1")
    if values.ndim != 2 or values.shape[0] != tau.size or not np.all(np.isfinite(values)):
        raise ProblemError(f"{name}: the reference needs one finite row per tau "
                           f"({tau.size} rows)")
    return [ca.interpolant(f"{name}_{j}", "linear", [tau], values[:, j])
            for j in range(values.shape[1])]


@dataclass
class StateTracking(Goal):
    """L = sum_i (q_i - r_i(tau))^2 over the named coordinates (Moco's
    MocoStateTrackingGoal): r_i linear in normalised time tau between the reference's values
    at ``tau`` (from 0 to 1; e.g. the mean of a subject's trials). Scale rad^2."""

    tau: list = field(default_factory=list)
    coordinates: dict = field(default_factory=dict)     # name -> values at tau

    def __post_init__(self):
        self.name = "state_tracking"
        if not self.coordinates:
            raise ProblemError("state_tracking needs the reference of one coordinate or more")
        self._references()          # checks the table now, not when the NLP is built

    def _references(self):
        return _reference(self.name, self.tau, np.column_stack(
            [np.asarray(v, dtype=float) for v in self.coordinates.values()]))

    def spec(self):
        return {"weight": float(self.weight), "tau": [float(t) for t in self.tau],
                "coordinates": {k: [float(v) for v in vs]
                                for k, vs in self.coordinates.items()}}

    def check(self, model):
        self._names(list(self.coordinates), model.coordinates, "coordinates")

    def integrand(self, g):
        L = 0
        for name, ref in zip(self.coordinates, self._references()):
            d = g.x[g.model.coordinates.index(name)] - ref(g.tau)
            L += d * d
        return L


@dataclass
class MarkerTracking(Goal):
    """L = |p - r(tau)|^2 of the end effector's position p against reference positions r (m,
    a row of 2 or 3 per tau, linear between them; Moco's MocoMarkerTrackingGoal for the
    hand). Scale m^2."""

    tau: list = field(default_factory=list)
    positions: list = field(default_factory=list)

    def __post_init__(self):
        self.name = "marker_tracking"
        pos = np.asarray(self.positions, dtype=float)
        if pos.ndim != 2 or pos.shape[1] not in (2, 3):
            raise ProblemError("marker_tracking positions need 2 or 3 coordinates per row")
        _reference(self.name, self.tau, pos)       # checks the table now

    def spec(self):
        return {"weight": float(self.weight), "tau": [float(t) for t in self.tau],
                "positions": [[float(v) for v in row] for row in self.positions]}

    def integrand(self, g):
        pos, _ = g.hand()
        L = 0
        for j, ref in enumerate(_reference(self.name, self.tau, self.positions)):
            d = pos[j] - ref(g.tau)
            L += d * d
        return L


GOALS = {"final_time": FinalTime, "joint_reaction": JointReaction, "effort": Effort,
         "angle_jerk": AngleJerk, "hand_jerk": HandJerk, "torque_change": TorqueChange,
         "mechanical_work": MechanicalWork, "cost_of_time": CostOfTime,
         "state_tracking": StateTracking, "marker_tracking": MarkerTracking}


class Objective:
    """The list of goals of a problem (module docstring). Evaluated through
    :meth:`functions` (per model and parameter vector, built once)."""

    def __init__(self, goals=()):
        self.goals = list(goals)
        names = [g.name for g in self.goals]
        if len(set(names)) != len(names):
            raise ProblemError(f"a goal may appear once, got {names}")
        self._functions = {}

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_functions"] = {}         # CasADi functions are rebuilt in each process
        return state

    def spec(self):
        """The problem file's ``objective`` section that builds this objective."""
        return {g.name: g.spec() for g in self.goals}

    def goal(self, name):
        return next((g for g in self.goals if g.name == name), None)

    def check(self, model):
        for g in self.goals:
            g.check(model)

    def functions(self, model, p):
        key = (id(model), np.asarray(p, dtype=float).tobytes(),
               tuple((g.name, g.weight) for g in self.goals))
        if key not in self._functions:
            self._functions = {key: ObjectiveFunctions(self, model, p)}
        return self._functions[key]


class ObjectiveFunctions:
    """The objective's CasADi functions for one model and parameter vector:

    - ``running_function``: (x, u, du, tau) -> L = sum_g w_g L_g, with du = du/dt the
      controls' slope and tau the normalised time;
    - ``running_terms``: the same inputs -> (L_g, ...) unweighted, one row per goal;
    - ``endpoint_function``: (T, x) -> E = sum_g w_g E_g; ``endpoint_terms`` likewise;

    and their numpy forms over batches (:meth:`running`, :meth:`endpoint`), with the exact
    gradients from CasADi's differentiation of the same expressions. ``uses_rates``: some
    goal reads du (the jerks, the torque change)."""

    def __init__(self, objective, model, p):
        g = GoalInputs(model, p)
        self.inputs = g
        goals = objective.goals
        self.names = [q.name for q in goals]
        self.weights = np.array([float(q.weight) for q in goals])
        zero = ca.SX(0)
        L_terms = [q.integrand(g) if q.weight else None for q in goals]
        E_terms = [q.endpoint(g) if q.weight else None for q in goals]
        self.has_running = any(t is not None for t in L_terms)
        L_terms = [zero if t is None else ca.SX(t) for t in L_terms]
        E_terms = [zero if t is None else ca.SX(t) for t in E_terms]
        Lv = ca.vertcat(*L_terms) if L_terms else ca.SX.zeros(0, 1)
        Ev = ca.vertcat(*E_terms) if E_terms else ca.SX.zeros(0, 1)
        w = ca.DM(self.weights)
        L = ca.dot(w, Lv) if L_terms else zero
        E = ca.dot(w, Ev) if E_terms else zero
        x, u, du, tau, T = g.x, g.u, g.du, g.tau, g.T
        self.uses_rates = bool(ca.depends_on(L, du)) if self.has_running else False
        args = [x, u, du, tau]
        names = ["x", "u", "du", "tau"]
        self.running_function = ca.Function("running", args, [L], names, ["L"])
        self.running_terms = ca.Function("running_terms", args, [Lv])
        self.endpoint_function = ca.Function("endpoint", [T, x], [E], ["T", "x"], ["E"])
        self.endpoint_terms = ca.Function("endpoint_terms", [T, x], [Ev])
        self._running_grad = ca.Function("running_grad", args,
                                         [L, ca.gradient(L, x), ca.gradient(L, u),
                                          ca.gradient(L, du)])
        self._endpoint_grad = ca.Function("endpoint_grad", [T, x],
                                          [E, ca.gradient(E, T), ca.gradient(E, x)])

    @staticmethod
    def _inputs(x, u, du, tau):
        x, u = np.atleast_2d(x), np.atleast_2d(u)
        B = x.shape[0]
        du = np.zeros_like(u) if du is None else np.atleast_2d(du)
        tau = np.zeros(B) if tau is None else np.broadcast_to(np.asarray(tau, float), (B,))
        return B, x.T, u.T, du.T, tau[None]

    def running(self, x, u, du=None, tau=None, gradient=False):
        """L (B,) at the rows of x (B, n_x), u (B, n_u), du (B, n_u; the controls' slope,
        default 0) and tau (B,; default 0); with ``gradient`` also dL/dx (B, n_x), dL/du
        (B, n_u) and dL/d(du) (B, n_u)."""
        B, *args = self._inputs(x, u, du, tau)
        if not self.has_running:
            z = np.zeros(B)
            if not gradient:
                return z
            return z, np.zeros((B, args[0].shape[0])), np.zeros((B, args[1].shape[0])), \
                np.zeros((B, args[1].shape[0]))
        if not gradient:
            return np.asarray(self.running_function(*args)).reshape(B)
        L, Lx, Lu, Ld = self._running_grad(*args)
        return np.asarray(L).reshape(B), np.asarray(Lx).T, np.asarray(Lu).T, np.asarray(Ld).T

    def endpoint(self, T, x, gradient=False):
        """E (B,) at final times T (B,) and final states x (B, n_x); with ``gradient`` also
        dE/dT (B,) and dE/dx (B, n_x)."""
        T = np.atleast_1d(np.asarray(T, dtype=float))
        x = np.atleast_2d(x)
        B = T.shape[0]
        if not gradient:
            return np.asarray(self.endpoint_function(T[None], x.T)).reshape(B)
        E, ET, Ex = self._endpoint_grad(T[None], x.T)
        return np.asarray(E).reshape(B), np.asarray(ET).reshape(B), np.asarray(Ex).T

    def terms(self, T, x, u, du, tau, quadrature):
        """Each goal's weighted value {name: w_g (E_g + T sum_k quadrature_k L_g)} on a
        trajectory x (K, n_x), u, du (K, n_u) at normalised times tau (K,), with the
        quadrature weights (K,) of its grid."""
        _, *args = self._inputs(x, u, du, tau)
        L = np.asarray(self.running_terms(*args)).reshape(len(self.names), -1)
        E = np.asarray(self.endpoint_terms(float(T), np.asarray(x)[-1])).ravel()
        values = self.weights * (E + float(T) * (L @ np.asarray(quadrature)))
        return {name: float(v) for name, v in zip(self.names, values)}


def control_slopes(nodes, tau):
    """D (nodes, len(tau)) with (U^T D)[:, k] = dU/dtau at tau_k for node controls U linear
    between nodes (eq. 3.25): the slope of the interval tau_k lies in, the mean of the two
    at an interior node."""
    tau = np.asarray(tau, dtype=float)
    n = nodes - 1
    D = np.zeros((nodes, tau.size))
    s = np.clip(tau, 0.0, 1.0) * n
    k = np.clip(np.floor(s + 1e-9).astype(int), 0, n - 1)
    at_node = np.abs(s - np.round(s)) < 1e-9
    cols = np.arange(tau.size)
    inner = at_node & (np.round(s) > 0) & (np.round(s) < n)
    right = np.where(inner, 0.5, 1.0)
    D[k, cols] -= n * right
    D[k + 1, cols] += n * right
    j = np.round(s).astype(int)[inner]
    D[j - 1, cols[inner]] -= 0.5 * n
    D[j, cols[inner]] += 0.5 * n
    return D
