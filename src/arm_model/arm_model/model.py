"""A numeric model: graph + model file (parameters, muscle laws, names) -> derived equations ->
generated vectorised functions.

    model = load_builtin("bio_arm")
    xdot = model.state_derivative(x, u)            # x: (B, 2n), u: (B, m)   (eq. 2.10)
    f, dfdx, dfdu = model.jacobians(x, u)          # exact, from symbolic derivatives

Parameters are resolved from their definitions (numbers or expressions of other parameters,
e.g. ``m3: 0.4 + eff_load``); any of them may be overridden per call with ``params={...}``.
"""
from __future__ import annotations

import hashlib
import os
import pickle
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sympy as sp

from arm_records.values import ValueProblem, count, number

from . import codegen
from .errors import GraphError, ModelError
from .graph.muscle_laws import muscle_law, with_law
from .graph.dynaflex import parse_dynaflex
from .graph.expressions import to_sympy
from .graph.wrapping import surface_from_dict
from .graph.yaml_format import _strip_lines, load_yaml_document, parse_yaml_graph
from .mechanics import dag, wrap_functions
from .mechanics.activation import ActivationDynamics
from .mechanics.equations import apply_actuator_laws, derive

MODELS_DIR = Path(__file__).parent / "models"
CACHE_VERSION = 7


def detect_format(text):
    """'osim', 'yaml' or 'dynaflex' from the text of a graph or model."""
    head = text.lstrip()[:2000]
    if head.startswith("<") and ("<OpenSimDocument" in head or "<Model" in head):
        return "osim"
    return "dynaflex" if (":=" in text and "edge" in text.lower()) else "yaml"


def parse_graph(text, fmt="", name="graph", source=None):
    """Parse graph text in either format: ``(graph, controls, model_section)``."""
    fmt = fmt or detect_format(text)
    if fmt == "dynaflex":
        graph, controls = parse_dynaflex(text, name=name, source=source)
        return graph, controls, {}
    if fmt == "yaml":
        return parse_yaml_graph(text, name=name, source=source)
    raise GraphError(f"unknown graph format {fmt!r} (use 'dynaflex', 'yaml' or 'osim')",
                     source=source)


PLANAR_POINTS = ("shoulder", "elbow", "hand")


def _planar_points(d, source):
    """``planar_points`` of a model file: {shoulder: node, elbow: node[, hand: node]}."""
    if d is None:
        return {}
    if isinstance(d, dict):
        d = {k: v for k, v in d.items() if k != "__line__"}
    if not isinstance(d, dict) or not {"shoulder", "elbow"} <= set(d) \
            or not set(d) <= set(PLANAR_POINTS):
        raise GraphError(f"planar_points must map shoulder, elbow (and optionally hand) to "
                         f"graph nodes, got {d!r}", source=source)
    out = {}
    for k, v in d.items():
        if isinstance(v, bool) or not isinstance(v, int):
            raise GraphError(f"planar_points.{k} must be a node number, got {v!r}",
                             source=source)
        out[str(k)] = int(v)
    return out


def _emg_muscles(d, source):
    """``emg_muscles`` of a model file: {actuator: muscle name}."""
    if d is None:
        return {}
    if not isinstance(d, dict) or not all(isinstance(v, str) and v for k, v in d.items()
                                          if k != "__line__"):
        raise GraphError(f"emg_muscles must map actuators to muscle names, got {d!r}",
                         source=source)
    return {str(k): v for k, v in d.items() if k != "__line__"}


class _SectionChecks:
    """The model section's values checked by arm_records.values (ValueProblem naming the
    key): what :meth:`ModelSpec.from_dict` keeps of a mapping ``d``."""

    def __init__(self, d):
        self.d = d

    def _get(self, key, kind, what):
        v = self.d.get(key)
        if v is not None and not isinstance(v, kind):
            raise ValueProblem(f"{key} must be {what}, got {v!r:.60}")
        return v

    def names(self, key):
        """None or a list of distinct names."""
        v = self._get(key, list, "a list of names")
        if v is None:
            return None
        if not all(isinstance(x, str) and x for x in v) or len(set(v)) != len(v):
            raise ValueProblem(f"{key} must be a list of distinct names, got {v!r:.60}")
        return list(v)

    def mapping(self, key):
        v = self._get(key, dict, "a mapping")
        return {str(k): x for k, x in (v or {}).items() if k != "__line__"}

    def parameters(self):
        """name -> a finite number or an expression (text)."""
        out = {}
        for k, v in self.mapping("parameters").items():
            out[k] = v if isinstance(v, str) else number(v, f"parameters.{k}")
        return out

    def muscles(self):
        """edge number -> muscle name."""
        out = {}
        for k, v in (self._get("muscles", dict, "a mapping of edges to names") or {}).items():
            if k == "__line__":
                continue
            edge = count(k, f"muscles key {k!r:.30}", lo=1, limit="nodes")
            if not isinstance(v, str) or not v:
                raise ValueProblem(f"muscles.{edge} must be a name, got {v!r:.60}")
            out[edge] = v
        return out

    def ranges(self, key):
        """name -> [lower, upper], finite numbers, lower <= upper."""
        out = {}
        for k, v in self.mapping(key).items():
            if not isinstance(v, (list, tuple)) or len(v) != 2:
                raise ValueProblem(f"{key}.{k} must be [lower, upper], got {v!r:.60}")
            lo, hi = (number(x, f"{key}.{k}") for x in v)
            if lo > hi:
                raise ValueProblem(f"{key}.{k}: lower {lo} is above upper {hi}")
            out[k] = [lo, hi]
        return out

    def node(self, key):
        v = self.d.get(key)
        return None if v is None else count(v, key, lo=0, limit="nodes")

    def simplify(self):
        v = self.d.get("simplify", "auto")
        if v not in (True, False, "auto") or not isinstance(v, (bool, str)):
            raise ValueProblem(f"simplify must be true, false or auto, got {v!r:.60}")
        return v


@dataclass
class ModelSpec:
    """What the model file adds to a graph (see arm_model/models/*.yaml)."""

    name: str
    description: str = ""
    coordinates: list | None = None
    controls: list | None = None
    parameters: dict = field(default_factory=dict)   # name -> number or expression text
    actuators: dict = field(default_factory=dict)    # LSD actuator symbol -> law dict
    muscles: dict = field(default_factory=dict)      # LSD edge number -> name
    control_bounds: dict = field(default_factory=dict)
    end_effector: int | None = None
    coordinate_ranges: dict = field(default_factory=dict)   # coordinate -> [lower, upper]
    simplify: object = "auto"   # trigsimp the derived terms: True, False, or "auto" (planar)
    activation_dynamics: object = None   # None/False, True or a mapping (mechanics.activation)
    # the graph nodes at the shoulder and elbow joint centres and the hand, for a model whose
    # coordinates are not the thesis's planar q1, q2 (arm_compare.planar measures those from
    # the nodes' positions, as arm_mocap measures the trials'); hand defaults to end_effector
    planar_points: dict = field(default_factory=dict)
    # actuator -> the muscle it is, by the names EMG channels use (biceps, triceps): for a
    # model whose muscles are not named in ``muscles`` (an imported .osim); arm_compare.emg
    # matches the trials' channels by these names
    emg_muscles: dict = field(default_factory=dict)

    @classmethod
    def from_dict(cls, d, name="model", source=None):
        known = {"name", "description", "graph", "extends", "coordinates", "controls", "parameters",
                 "actuators", "muscles", "control_bounds", "end_effector",
                 "coordinate_ranges", "osim", "osim_options", "simplify",
                 "activation_dynamics", "planar_points", "emg_muscles"}
        if not isinstance(d, dict):
            raise GraphError(f"a model section is a mapping, got {d!r:.60}", source=source)
        unknown = set(d) - known - {"__line__"}
        if unknown:
            raise GraphError(f"unknown model keys {sorted(unknown, key=str)}", source=source)
        try:
            c = _SectionChecks(d)
            return cls(name=str(d.get("name", name)),
                       description=str(d.get("description", "")),
                       coordinates=c.names("coordinates"), controls=c.names("controls"),
                       parameters=c.parameters(), actuators=c.mapping("actuators"),
                       muscles=c.muscles(), control_bounds=c.ranges("control_bounds"),
                       end_effector=c.node("end_effector"),
                       coordinate_ranges=c.ranges("coordinate_ranges"),
                       simplify=c.simplify(),
                       activation_dynamics=d.get("activation_dynamics") or None,
                       planar_points=_planar_points(d.get("planar_points"), source),
                       emg_muscles=_emg_muscles(d.get("emg_muscles"), source))
        except ValueProblem as exc:
            raise GraphError(f"model section: {exc}", source=source) from None

    def muscle_laws(self, source=None):
        """The law records of ``actuators`` (muscle_laws.muscle_law), errors naming
        ``actuators.KEY``."""
        return {k: muscle_law(v, source, where=f"actuators.{k}")
                for k, v in self.actuators.items()}

    def muscle_activations(self):
        """Names of the activation symbols of the muscle laws (``actuators``)."""
        return [str(v["activation"]) for v in self.actuators.values()
                if isinstance(v, dict) and "activation" in v]


def build_equations(graph, graph_controls, spec, simplify=None, muscle_law_name=None):
    """Apply the spec's muscle laws to the graph and derive the equations of motion.

    ``muscle_law_name`` ('hill' or 'hill_smooth') turns every eq. 2.1 muscle into that law.
    """
    source = graph.source
    laws = spec.muscle_laws(source)
    if muscle_law_name:
        laws = {k: with_law(v, muscle_law_name) for k, v in laws.items()}
    apply_actuator_laws(graph, laws)
    controls = list(spec.controls) if spec.controls else (
        [c for c in graph_controls if c not in laws]
        + [str(law.activation) for law in laws.values()])
    return derive(graph, coordinate_names=spec.coordinates, controls=controls,
                  muscle_names=spec.muscles,
                  simplify=spec.simplify if simplify is None else simplify)


class ArmModel:
    """Numeric model generated from derived equations (see module docstring).

    Construct with :func:`load_builtin`, :func:`load_graph_text` or :func:`load_graph_file`.
    """

    def __init__(self, spec, artefacts):
        self.spec = spec
        self.name = spec.name
        self.description = spec.description
        self._art = artefacts
        self.coordinates = artefacts["coordinates"]
        self.controls = artefacts["controls"]
        self.muscles = artefacts["muscles"]
        self.joints = artefacts["joints"]
        self.nodes = artefacts["nodes"]
        self.parameter_names = list(artefacts["parameters"])
        self.n_q = len(self.coordinates)
        self.n_u = len(self.controls)
        self.derivation_time = artefacts.get("derivation_time", 0.0)
        self.coordinate_ranges = dict(spec.coordinate_ranges)
        # the wrapping surfaces its expressions name (for the CasADi backend's expansion)
        for d in artefacts.get("wraps", []):
            wrap_functions.register(surface_from_dict(d))
        self._functions = {}
        self._definitions = {k: v for k, v in spec.parameters.items()}
        self._default = None
        # first-order activation dynamics (arm_model.mechanics.activation): the muscle
        # activations become states x = [q, q', a] and their controls become excitations
        self.activation_states = []
        self._act_cols = np.zeros(0, dtype=int)
        self._sources = dict(artefacts["sources"])
        if spec.activation_dynamics:
            present = [c for c in spec.muscle_activations() if c in self.controls]
            dyn = ActivationDynamics.from_spec(spec.activation_dynamics, present,
                                               where=f"model {self.name}: activation_dynamics")
            self._act_cols = np.array([self.controls.index(c) for c in dyn.controls], int)
            self.activation_states = [f"{c}_activation" for c in dyn.controls]
            for name, value in dyn.definitions.items():
                self._definitions.setdefault(name, value)
                if name not in self.parameter_names:
                    self.parameter_names.append(name)
            t0 = time.perf_counter()
            self._sources["activation_dynamics"] = dyn.source(self.parameter_names)
            self.activation_derivation_time = time.perf_counter() - t0
        self.n_a = len(self.activation_states)
        self.n_x = 2 * self.n_q + self.n_a

    # ---- construction helpers -------------------------------------------------------
    def __getstate__(self):
        state = {"spec": self.spec, "artefacts": self._art}
        if getattr(self, "_casadi", None) is not None:     # casadi_backend.casadi_model
            state["casadi"] = self._casadi
        return state

    def __setstate__(self, state):
        self.__init__(state["spec"], state["artefacts"])
        if state.get("casadi") is not None:
            self._casadi = state["casadi"]

    def _fn(self, key):
        if key not in self._functions:
            self._functions[key] = codegen.compile_source(self._sources[key], key)
        return self._functions[key]

    # ---- parameters -------------------------------------------------------------------
    def parameter_values(self, overrides=None):
        """All parameter values (dict) from the model file's definitions with ``overrides``.

        Raises :class:`ModelError` for unknown names or parameters left without a value.
        """
        if not overrides and self._default is not None:
            return dict(self._default)
        defs = dict(self._definitions)
        for k, v in (overrides or {}).items():
            if k not in defs and k not in self.parameter_names:
                raise ModelError(f"unknown parameter {k!r} for model {self.name}; known: "
                                 f"{', '.join(sorted(set(defs) | set(self.parameter_names)))}")
            try:
                defs[k] = float(v)
            except (TypeError, ValueError):
                raise ModelError(f"parameter {k!r} must be a number, got {v!r}") from None
        key = tuple(sorted((k, v) for k, v in defs.items() if k in (overrides or {})))
        memo = self.__dict__.setdefault("_by_overrides", {})
        if key in memo:         # the definitions are sympy text: parsing them takes ms
            return dict(memo[key])
        values, pending = {}, dict(defs)
        while pending:
            progressed = False
            for k, text in list(pending.items()):
                expr = to_sympy(text) if not isinstance(text, (int, float)) else sp.Float(text)
                needs = {s.name for s in expr.free_symbols}
                if needs <= set(values):
                    values[k] = float(expr.subs({sp.Symbol(n, real=True): values[n]
                                                 for n in needs}))
                    del pending[k]
                    progressed = True
                elif needs - set(defs):
                    raise ModelError(f"parameter {k} = {text} uses undefined "
                                     f"{sorted(needs - set(defs))}")
            if not progressed:
                raise ModelError(f"parameter definitions are circular: {sorted(pending)}")
        missing = [p for p in self.parameter_names if p not in values]
        if missing:
            raise ModelError(f"model {self.name} needs values for parameters {missing}")
        if not overrides:
            self._default = dict(values)
        elif len(memo) < 256:
            memo[key] = dict(values)
        return values

    def _pvec(self, params):
        values = self.parameter_values(params)
        return np.array([values[p] for p in self.parameter_names], dtype=float)

    # ---- input checks -----------------------------------------------------------------
    def _batch(self, name, a, width):
        a = np.asarray(a, dtype=float)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != width:
            raise ModelError(f"{name} must have {width} columns per row for model "
                             f"{self.name}, got shape {np.shape(a)}")
        return a

    def _controls(self, u, rows, against):
        """``u`` as (rows, m), one row broadcast to all; ``against`` names the state input."""
        u = self._batch("u", u, self.n_u) if self.n_u else np.zeros((rows, 0))
        if u.shape[0] != rows:
            if u.shape[0] != 1:
                raise ModelError(f"{against} has {rows} rows but u has {u.shape[0]}")
            u = np.broadcast_to(u, (rows, self.n_u))
        return u

    def _xu(self, x, u):
        x = self._batch("x", x, self.n_x)
        return x, self._controls(u, x.shape[0], "x")

    def _mechanical(self, x, u):
        """q, q' and the inputs of the equations of motion: the controls, with the muscle
        activations taken from the activation states when the model has them."""
        n = self.n_q
        if not self.n_a:
            return x[:, :n], x[:, n:], u
        um = np.array(u, dtype=float)
        um[:, self._act_cols] = x[:, 2 * n:]
        return x[:, :n], x[:, n:2 * n], um

    def _activation_rates(self, x, u, p):
        """da/dt and its diagonal partials d/da, d/de (B, k) each."""
        return self._fn("activation_dynamics")(x[:, 2 * self.n_q:], u[:, self._act_cols], p)

    # ---- numerics ---------------------------------------------------------------------
    def mass_matrix(self, q, params=None):
        q = self._batch("q", q, self.n_q)
        z = np.zeros_like(q)
        M, _ = self._fn("mass_forcing")(q, z, np.zeros((q.shape[0], self.n_u)),
                                        self._pvec(params))
        return M

    def forcing(self, q, qd, u, params=None):
        """F(q, q', u) of eq. 2.6; ``u`` are the equations' inputs (with activation dynamics:
        the activations, not the excitations)."""
        q, qd = self._batch("q", q, self.n_q), self._batch("qd", qd, self.n_q)
        if qd.shape[0] != q.shape[0]:
            raise ModelError(f"q has {q.shape[0]} rows but qd has {qd.shape[0]}")
        u = self._controls(u, q.shape[0], "q")
        _, F = self._fn("mass_forcing")(q, qd, u, self._pvec(params))
        return F

    def accelerations(self, x, u, params=None, _p=None):
        x, u = self._xu(x, u)
        p = self._pvec(params) if _p is None else _p
        M, F = self._fn("mass_forcing")(*self._mechanical(x, u), p)
        return _solve(M, F), M

    def state_derivative(self, x, u, params=None, _p=None):
        """xdot = [q'; M^-1 F] at a batch of states (eq. 2.10), with the activations' rates
        appended when the model has activation dynamics. Shapes (B, n_x), (B, m)."""
        x, u = self._xu(x, u)
        p = self._pvec(params) if _p is None else _p
        qdd, _ = self.accelerations(x, u, _p=p)
        parts = [x[:, self.n_q:2 * self.n_q], qdd]
        if self.n_a:
            parts.append(self._activation_rates(x, u, p)[0])
        return np.hstack(parts)

    def jacobians(self, x, u, params=None):
        """State derivative and its exact Jacobians df/dx (B, 2n, 2n) and df/du (B, 2n, m).

        With q'' = M^-1 F:  dq''/dq = M^-1 (dF/dq - d(M w)/dq |_{w = q''}),
        dq''/dq' = M^-1 dF/dq',  dq''/du = M^-1 dF/du, every derivative symbolic.
        """
        x, u = self._xu(x, u)
        p = self._pvec(params)
        n, nx = self.n_q, self.n_x
        q, qd, um = self._mechanical(x, u)
        qdd, M = self.accelerations(x, u, _p=p)
        dFdq, dFdqd, dFdu, dMw = self._fn("jacobian_terms")(q, qd, um, qdd, p)
        B = x.shape[0]
        rhs = np.concatenate([dFdq - dMw, dFdqd, dFdu], axis=2)
        sol = _solve(M, rhs)
        dfdx = np.zeros((B, nx, nx))
        dfdx[:, :n, n:2 * n] = np.eye(n)
        dfdx[:, n:2 * n, :2 * n] = sol[:, :, :2 * n]
        dfdu = np.zeros((B, nx, self.n_u))
        dqdd_du = sol[:, :, 2 * n:]
        parts = [qd, qdd]
        if self.n_a:
            # q'' depends on the activation states, not on their excitations
            dfdx[:, n:2 * n, 2 * n:] = dqdd_du[:, :, self._act_cols]
            dqdd_du = dqdd_du.copy()
            dqdd_du[:, :, self._act_cols] = 0.0
            rate, d_a, d_e = self._activation_rates(x, u, p)
            rows = 2 * n + np.arange(self.n_a)
            dfdx[:, rows, rows] = d_a
            dfdu[:, rows, self._act_cols] = d_e
            parts.append(rate)
        dfdu[:, n:2 * n, :] = dqdd_du
        return np.hstack(parts), dfdx, dfdu

    def muscle_state(self, x, u, params=None):
        """Muscle lengths, lengthening velocities, tensions (B, k) and moment arms (B, k, n)."""
        x, u = self._xu(x, u)
        L, V, T, R = self._fn("muscles")(*self._mechanical(x, u), self._pvec(params))
        return {"lengths": L, "velocities": V, "forces": T, "moment_arms": R}

    def joint_reactions(self, x, u, params=None, qdd=None):
        """Reaction forces (B, joints, 3) that each joint's proximal side exerts on its distal
        side, in the distal body frame (section 4.2.1). ``qdd`` defaults to M^-1 F."""
        x, u = self._xu(x, u)
        p = self._pvec(params)
        if qdd is None:
            qdd, _ = self.accelerations(x, u, _p=p)
        q, qd, um = self._mechanical(x, u)
        (R,) = self._fn("reactions")(q, qd, qdd, um, p)
        return R

    def node_positions(self, q, params=None):
        """Global positions (B, nodes, 3) of all graph nodes, in ``self.nodes`` order."""
        q = self._batch("q", q, self.n_q)
        (P,) = self._fn("nodes")(q, self._pvec(params))
        return P

    def joint_reaction_jacobians(self, x, u, params=None):
        """Joint reactions R (B, joints, 3) and their exact derivatives dR/dx (B, joints, 3, 2n)
        and dR/du (B, joints, 3, m), through q'' = M^-1 F (section 4.2.1, for the gradient of
        the joint-reaction cost)."""
        x, u = self._xu(x, u)
        n = self.n_q
        xdot, dfdx, dfdu = self.jacobians(x, u, params)
        qdd = xdot[:, n:2 * n]
        q, qd, um = self._mechanical(x, u)
        R, dq, dqd, dqdd, du = self._fn("reaction_jacobians")(q, qd, qdd, um,
                                                              self._pvec(params))
        direct = [dq, dqd]
        if self.n_a:      # the activations enter the reactions through the states
            direct.append(du[..., self._act_cols])
            du = du.copy()
            du[..., self._act_cols] = 0.0
        dRdx = np.concatenate(direct, axis=3) + np.einsum("bjcn,bnx->bjcx", dqdd,
                                                          dfdx[:, n:2 * n, :])
        dRdu = du + np.einsum("bjcn,bnm->bjcm", dqdd, dfdu[:, n:2 * n, :])
        return R, dRdx, dRdu

    def end_effector_state(self, x, params=None):
        """End-effector position and velocity (B, 3) each, with their derivatives with respect
        to the state, (B, 3, 2n) each: the kinematic terminal conditions phi (eq. 4.6)."""
        x = self._batch("x", x, self.n_x)
        if "end_effector" not in self._sources:
            raise ModelError(f"model {self.name} names no end_effector node")
        n = self.n_q
        pos, vel, dpos, dvel_dq = self._fn("end_effector")(x[:, :n], x[:, n:2 * n],
                                                           self._pvec(params))
        none = np.zeros(dpos.shape[:2] + (self.n_a,))
        dpos_dx = np.concatenate([dpos, np.zeros_like(dpos), none], axis=2)
        dvel_dx = np.concatenate([dvel_dq, dpos, none], axis=2)
        return pos, vel, dpos_dx, dvel_dx

    def end_effector(self, q, params=None):
        """Position (B, 3) of the end-effector node named in the model file."""
        node = self.spec.end_effector
        if node is None:
            raise ModelError(f"model {self.name} names no end_effector node")
        return self.node_positions(q, params)[:, self.nodes.index(int(node)), :]

    def describe(self):
        """Names, parameters and the equations as sympy-parsable text."""
        try:
            values = self.parameter_values()
        except ModelError:   # a bare graph: values come with each request
            values = {}
        return {
            "name": self.name, "description": self.description,
            "coordinates": self.coordinates, "controls": self.controls,
            "muscles": self.muscles, "joints": self.joints,
            "parameters": {p: values[p] for p in self.parameter_names if p in values},
            "parameter_definitions": {k: str(v) for k, v in self._definitions.items()},
            "mass_matrix": self._art["mass_matrix_text"],
            "forcing": self._art["forcing_text"],
            "control_bounds": self.spec.control_bounds,
            "activation_states": list(self.activation_states),
        }


def _solve(M, rhs):
    """Batched solve of M X = rhs; explicit inverse for 1x1 and 2x2 (faster in numpy)."""
    n = M.shape[-1]
    vector = rhs.ndim == 2
    R = rhs[..., None] if vector else rhs
    if n == 1:
        X = R / M
    elif n == 2:
        a, b, c, d = M[:, 0, 0], M[:, 0, 1], M[:, 1, 0], M[:, 1, 1]
        det = a * d - b * c
        X = np.empty(R.shape)
        X[:, 0] = (d[:, None] * R[:, 0] - b[:, None] * R[:, 1]) / det[:, None]
        X[:, 1] = (a[:, None] * R[:, 1] - c[:, None] * R[:, 0]) / det[:, None]
    else:
        X = np.linalg.solve(M, R)
    return X[..., 0] if vector else X


def generate_artefacts(eom, graph, end_effector=None):
    """Generated sources and metadata of a model (everything picklable)."""
    q, qd, qdd, u = eom.q, eom.qd, eom.qdd, eom.controls
    params = eom.parameters()
    n, m = len(q), len(u)
    M, F = eom.mass_matrix, eom.forcing
    w = [sp.Symbol(f"w{i}", real=True) for i in range(n)]
    Mw = M * sp.Matrix(w)
    Ft = eom.forcing_by_tension
    dFdq = eom.jacobian(Ft, "q") if n else sp.zeros(0, 0)
    dFdqd = eom.jacobian(Ft, "qd")
    dFdu = eom.jacobian(Ft, "u") if m else sp.zeros(n, 0)
    dMw = Mw.jacobian(q)
    sig4 = [("q", q), ("qd", qd), ("u", u), ("p", params)]
    sources = {
        "mass_forcing": codegen.generate("mass_forcing", sig4,
                                         [((n, n), list(M)), ((n,), list(F))]),
        "jacobian_terms": codegen.generate(
            "jacobian_terms", [("q", q), ("qd", qd), ("u", u), ("w", w), ("p", params)],
            [((n, n), list(dFdq)), ((n, n), list(dFdqd)), ((n, m), list(dFdu)),
             ((n, n), list(dMw))]),
        "muscles": codegen.generate(
            "muscles", sig4,
            [((len(eom.muscles),), [mu.length for mu in eom.muscles]),
             ((len(eom.muscles),), [mu.velocity for mu in eom.muscles]),
             ((len(eom.muscles),), [mu.tension for mu in eom.muscles]),
             ((len(eom.muscles), n), [a for mu in eom.muscles for a in mu.moment_arms])]),
        "reactions": codegen.generate(
            "reactions", [("q", q), ("qd", qd), ("qdd", qdd), ("u", u), ("p", params)],
            [((len(eom.reactions), 3), [c for r in eom.reactions for c in r.force])]),
        "nodes": codegen.generate(
            "nodes", [("q", q), ("p", params)],
            [((graph.n_nodes, 3), [c for k in sorted(eom.node_positions)
                                   for c in eom.node_positions[k]])]),
    }
    reactions = sp.Matrix([c for r in eom.reactions for c in r.force])
    reactions_t = sp.Matrix([c for r in eom.reactions for c in r.force_by_tension])
    nj = len(eom.reactions)
    sources["reaction_jacobians"] = codegen.generate(
        "reaction_jacobians", [("q", q), ("qd", qd), ("qdd", qdd), ("u", u), ("p", params)],
        [((nj, 3), list(reactions))]
        + [((nj, 3, len(v)), list(eom.jacobian(reactions_t, kind)) if v else [])
           for kind, v in (("q", q), ("qd", qd), ("qdd", qdd), ("u", u))])
    if end_effector is not None:
        pos = eom.node_positions[int(end_effector)]
        dpos = pos.jacobian(q)
        vel = dpos * sp.Matrix(qd)
        sources["end_effector"] = codegen.generate(
            "end_effector", [("q", q), ("qd", qd), ("p", params)],
            [((3,), list(pos)), ((3,), list(vel)), ((3, n), list(dpos)),
             ((3, n), list(vel.jacobian(q)))])
    # the expressions themselves, for other backends (e.g. CasADi: arm_model.casadi_backend),
    # as a common-subexpression form of sympy's srepr text (arm_model.mechanics.dag: the
    # trees of arm26's reactions print to gigabytes); q'' in the reactions is "qdd"
    groups = {"mass_matrix": list(M), "forcing": list(F), "reactions": list(reactions)}
    if end_effector is not None:
        groups["end_effector"] = list(eom.node_positions[int(end_effector)])
    expressions = {
        "q": [sp.srepr(s) for s in q], "qd": [sp.srepr(s) for s in qd],
        "qdd": [sp.srepr(s) for s in qdd], "u": [sp.srepr(s) for s in u],
        "p": [sp.srepr(s) for s in params], "packed": dag.pack(groups),
    }
    used = wrap_functions.used_surfaces(list(M) + list(F) + list(reactions))
    return {
        "wraps": [wrap_functions.registered(k).to_dict() for k in used],
        "expressions": expressions,
        "coordinates": [c.name for c in eom.coordinates],
        "controls": [s.name for s in u],
        "muscles": [mu.name for mu in eom.muscles],
        "joints": [r.name for r in eom.reactions],
        "nodes": sorted(eom.node_positions),
        "parameters": [p.name for p in params],
        "mass_matrix_text": [[str(M[i, j]) for j in range(n)] for i in range(n)],
        "forcing_text": [str(F[i]) for i in range(n)],
        "sources": sources,
    }


def _cache_dir():
    root = os.environ.get("ARM_MODEL_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "arm_model")
    return Path(root)


def build_model(graph_text, spec_dict=None, fmt="", name="graph", source=None, cache=True,
                muscle_law_name=None):
    """Parse, derive and generate a model. Generated artefacts are cached on disk by the hash
    of the inputs (set ARM_MODEL_CACHE=off to disable). ``muscle_law_name``: see
    :func:`build_equations`."""
    if muscle_law_name is not None and muscle_law_name not in ("hill", "hill_smooth"):
        raise ModelError(f"muscle_law must be 'hill' (eq. 2.1) or 'hill_smooth', not "
                         f"{muscle_law_name!r}")
    # activation dynamics is generated over the derived mechanics at load time (cheap): the
    # same cache entry serves the model with and without it; planar_points and emg_muscles
    # are read by the comparison, not the derivation (the spec is the file's, never the
    # cache's)
    mechanics_spec = {k: v for k, v in (spec_dict or {}).items()
                      if k not in ("activation_dynamics", "planar_points", "emg_muscles")}
    key = hashlib.sha256(repr((CACHE_VERSION, graph_text, sorted(mechanics_spec.items(),
                                                                  key=str), fmt,
                               muscle_law_name)).encode()
                         ).hexdigest()[:24]
    use_cache = cache and os.environ.get("ARM_MODEL_CACHE", "") != "off"
    path = _cache_dir() / f"{key}.pickle"
    graph, controls, section = parse_graph(graph_text, fmt, name=name, source=source)
    spec_d = dict(section)
    spec_d.update(spec_dict or {})
    # parameters merge key by key (as a model file's ``extends``): a model file that names no
    # parameter keeps the graph's own (an imported .osim model's eff_load)
    if isinstance(section.get("parameters"), dict) and isinstance(
            (spec_dict or {}).get("parameters"), dict):
        spec_d["parameters"] = {**section["parameters"], **spec_dict["parameters"]}
    spec_d.setdefault("name", name)
    spec = ModelSpec.from_dict(spec_d, name=name, source=source)
    if muscle_law_name:
        spec.name = f"{spec.name}[{muscle_law_name}]" if muscle_law_name != "hill" else spec.name
    if spec.activation_dynamics:    # a bad mapping is named before any derivation
        ActivationDynamics.from_spec(spec.activation_dynamics, spec.muscle_activations(),
                                     where=f"model {spec.name}: activation_dynamics")
    art = None
    if use_cache and path.exists():
        try:
            with open(path, "rb") as fh:
                art = pickle.load(fh)
        except Exception:  # a stale or damaged cache entry is rebuilt
            art = None
    if art is not None:
        return ArmModel(spec, art)
    t0 = time.perf_counter()
    graph.spanning_tree()  # validates the tree before any symbolic work
    eom = build_equations(graph, controls, spec, muscle_law_name=muscle_law_name)
    art = generate_artefacts(eom, graph, spec.end_effector)
    art["derivation_time"] = time.perf_counter() - t0
    if use_cache:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            with open(tmp, "wb") as fh:
                pickle.dump(art, fh)
            os.replace(tmp, path)
        except OSError:
            pass
    return ArmModel(spec, art)


BUILTIN = ("planar_manipulator", "bio_arm", "bio_arm_spatial", "bio_arm_3pt", "arm26",
           "arm26_wrapped")


def builtin_names():
    return list(BUILTIN)


def read_model_file(name):
    """The model file of a built-in model as a plain dict; ``extends: OTHER`` takes OTHER's
    file first (its parameters merged key by key, everything else replaced)."""
    spec_path = MODELS_DIR / f"{name}.yaml"
    spec = _strip_lines(load_yaml_document(spec_path.read_text(), source=str(spec_path)))
    base_name = spec.pop("extends", None)
    if base_name is None:
        return spec
    base = read_model_file(str(base_name))
    params = dict(base.get("parameters") or {})
    params.update(spec.get("parameters") or {})
    base.update(spec)
    base["parameters"] = params
    return base


def load_builtin(name, cache=True, muscle_law=None, activation_dynamics=None):
    """One of the built-in models (:data:`BUILTIN`).

    ``muscle_law``: 'hill' (eq. 2.1, as the model file says for bio_arm) or 'hill_smooth'
    (its C-infinity form, :mod:`arm_model.graph.muscle_laws`) for every eq. 2.1 muscle.
    ``activation_dynamics``: True (or a mapping of activation_time, deactivation_time,
    smoothing) makes the muscle activations states driven by excitations
    (:mod:`arm_model.mechanics.activation`); False leaves them controls.
    """
    if name not in BUILTIN:
        raise ModelError(f"unknown model {name!r}; built-in models: {', '.join(BUILTIN)}")
    spec = read_model_file(name)
    spec["name"] = name
    if activation_dynamics is not None:
        spec["activation_dynamics"] = activation_dynamics
    if "osim" in spec:
        return load_osim_file(MODELS_DIR / spec.pop("osim"), spec, cache=cache,
                              options=spec.pop("osim_options", None))
    graph_path = MODELS_DIR / spec["graph"]
    fmt = "dynaflex" if graph_path.suffix == ".graph" else "yaml"
    return build_model(graph_path.read_text(), spec, fmt=fmt, name=name,
                       source=str(graph_path.name), cache=cache, muscle_law_name=muscle_law)


def load_osim_file(path, spec=None, cache=True, options=None):
    """A model from an OpenSim .osim file (arm_model.graph.opensim_import); ``spec`` adds to
    or overrides the imported model section, ``options`` go to the importer (``wrap``,
    ``other_forces``, ``end_effector: [body, [x, y, z]]``)."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise GraphError(f"cannot read OpenSim model: {exc}", source=str(path)) from None
    doc_name, yaml_text = osim_yaml_text(text, path.name, options)
    spec = {k: v for k, v in (spec or {}).items() if k not in ("osim", "osim_options")}
    name = spec.get("name", doc_name)
    return build_model(yaml_text, spec or None, fmt="yaml", name=name, source=path.name,
                       cache=cache)


def osim_yaml_text(text, source, options=None):
    """(model name, YAML graph text) of an OpenSim model's XML text; ``options`` as in a model
    file's ``osim_options`` (wrap, other_forces, end_effector: [body, [x, y, z]])."""
    from .graph.opensim_import import document_to_yaml, osim_to_document

    options = dict(options or {})
    if options.get("end_effector") is not None:
        try:
            body, location = options["end_effector"]
            options["end_effector"] = (str(body), [float(v) for v in location])
        except (TypeError, ValueError):
            raise GraphError("osim_options.end_effector must be [body, [x, y, z]]",
                             source=source) from None
    unknown = set(options) - {"wrap", "other_forces", "end_effector", "name"}
    if unknown:
        raise GraphError(f"unknown osim_options {sorted(unknown)}", source=source)
    doc = osim_to_document(text, source=source, **options)
    return doc["name"], document_to_yaml(doc)


def load_graph_text(text, name="graph", fmt="", source=None, cache=True):
    """A model from graph text (DynaFlex or YAML, with an optional YAML model section) or
    from an OpenSim model's XML text (format 'osim'; wrapping surfaces are refused)."""
    if (fmt or detect_format(text)) == "osim":
        _, yaml_text = osim_yaml_text(text, source or f"{name}.osim", {"name": name})
        return build_model(yaml_text, None, fmt="yaml", name=name, source=source, cache=cache)
    return build_model(text, None, fmt=fmt, name=name, source=source, cache=cache)


def load_graph_file(path, cache=True):
    path = Path(path)
    if path.suffix.lower() == ".osim":
        return load_osim_file(path, cache=cache)
    return load_graph_text(read_graph_text(path), name=path.stem, source=path.name,
                           cache=cache)


def read_graph_text(path):
    """The text of a graph or model file (UTF-8); a GraphError naming the file if it cannot
    be read or is not UTF-8 text."""
    path = Path(path)
    try:
        return path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise GraphError(f"cannot read graph file: {exc.strerror}", source=str(path)) from None
    except UnicodeDecodeError as exc:
        raise GraphError(f"not UTF-8 text (byte {exc.start}: {exc.reason})",
                         source=str(path)) from None


def load(name_or_path, cache=True):
    """A built-in model by name, or a model from a graph file path."""
    if name_or_path in BUILTIN:
        return load_builtin(name_or_path, cache=cache)
    if os.path.exists(name_or_path):
        return load_graph_file(name_or_path, cache=cache)
    raise ModelError(f"unknown model {name_or_path!r}: neither a built-in model "
                     f"({', '.join(BUILTIN)}) nor a graph file")
