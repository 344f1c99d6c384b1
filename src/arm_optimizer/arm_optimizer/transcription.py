"""Direct multiple shooting of an :class:`OptimalControlProblem` as a CasADi NLP.

The same discretisation as the single-shooting problem of section 3.3 (problem.py): controls
at N nodes evenly spaced in normalised time, linearly interpolated (eq. 3.25), the final time
p as a variable (eq. 4.12), ``steps_per_interval`` classical RK4 steps per control interval
in tau = t / p. Multiple shooting adds the states at every grid point x_j (j = 0..K-1, K =
(N - 1) * steps + 1) as variables, one RK4 step per shooting interval, so the NLP is

    min_w   w_t p^k + p int_0^1 w_r zeta(x, u) dtau                 (eq. 4.20, 4.26)
    s.t.    x_0 = x0,  x_{j+1} = RK4(x_j, u(tau_j), u(tau_j + h/2), u(tau_{j+1}), p)
            S(x_{K-1}) = 0                                           (eq. 4.6-4.7, 4.27)
            lower_i <= q_i(tau_j) <= upper_i at every grid point     (eq. 4.22)
            u_lower <= U <= u_upper,  p_lower <= p <= p_upper        (eq. 4.5, 4.25)

with w = (X, U, p). The terminal conditions and the path constraints are constraints, not
penalties (the single-shooting problem's rho S^T S and its path penalty are not part of it).
Objective, constraints and their exact first and second derivatives come from CasADi's
automatic differentiation of the model's own derived expressions (arm_model.casadi_backend).
The integral is the trapezoidal rule on the K-point grid, exactly as in problem.py, so the
objective of a design is the same number in both transcriptions once the defects are zero.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from arm_model.casadi_backend import casadi_model

from .problem import ProblemError
from .problem_schema import THROUGH_NEEDS_INTERPOLATE, through_error


@dataclass
class NLPBounds:
    lbw: np.ndarray
    ubw: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray


class MultipleShooting:
    """The NLP of ``problem`` by direct multiple shooting (see module docstring).

    ``steps_per_interval`` overrides the problem's (the refinement of solver.py raises it
    when the re-simulated solution drifts from the grid's)."""

    def __init__(self, problem, steps_per_interval=None):
        self.problem = problem
        self.spi = int(steps_per_interval or problem.steps_per_interval)
        if self.spi < 1:
            raise ProblemError(f"steps_per_interval must be at least 1, got {self.spi}")
        cm = casadi_model(problem.model)
        self.n_x, self.n_u, self.n_q = problem.n_x, problem.n_u, problem.n_q
        self.N = problem.nodes
        self._p = ca.DM(problem._p)
        self._build(cm)

    # ---- layout of w ----------------------------------------------------------------------
    @property
    def n_w(self):
        return self.n_x * self.K + self.n_u * self.N + 1

    def split(self, w):
        """w -> states at the grid points (K, 2n), controls at the nodes (N, m), final time."""
        w = np.asarray(w, dtype=float).ravel()
        nX, nU = self.n_x * self.K, self.n_u * self.N
        X = w[:nX].reshape(self.K, self.n_x)
        U = w[nX:nX + nU].reshape(self.N, self.n_u)
        return X, U, float(w[-1])

    def join(self, X, U, p):
        return np.concatenate([np.ravel(X), np.ravel(U), [float(p)]])

    # ---- the NLP --------------------------------------------------------------------------
    def _running_cost(self, cm, x, u):
        """L(x, u) of problem.py's _running without the path penalty (a constraint here)."""
        prob = self.problem
        obj = prob.objective
        L = 0
        if obj.reaction is not None and obj.reaction_weight:
            R = ca.reshape(cm.reactions(x, u, self._p), 3, cm.n_reactions).T   # (joints, 3)
            for j, (w_t, w_s) in zip(prob._reaction_index, obj.reaction.weights):
                axial, shear = R[j, 0], R[j, 1]
                if obj.reaction.form == "listing":
                    t = ca.fabs(axial) - axial
                    L += obj.reaction_weight * (w_t * t * t + w_s * shear * shear)
                else:
                    L += obj.reaction_weight * (w_t * 0.5 * (ca.fabs(axial) - axial)
                                                + w_s * ca.fabs(shear))
        return L

    def terminal_expression(self, cm, xN):
        """S(x_N): the terminal conditions of problem._terminal as a CasADi expression."""
        t = self.problem.terminal
        n = self.n_q
        if t.kind == "end_effector":
            d = t.target.size
            pos, vel = cm.end_effector(xN, self._p)
            rest = xN[n:2 * n] if t.rest == "joints" else vel[:d]
            return ca.vertcat(pos[:d] - ca.DM(t.target), rest)
        mask = np.nonzero(~np.isnan(t.target))[0]
        return ca.vertcat(*[xN[i] - float(t.target[i]) for i in mask])

    def _build(self, cm):
        prob = self.problem
        n_x, n_u, N, spi = self.n_x, self.n_u, self.N, self.spi
        K = (N - 1) * spi + 1
        self.K = K
        h = 1.0 / (K - 1)
        # one RK4 step (controls at its start, middle and end given) and the running cost,
        # each one SX function, mapped over the grid: small graphs, cheap exact Hessians
        xs, u0, um, u1, T = (ca.SX.sym("x", n_x), ca.SX.sym("u0", n_u), ca.SX.sym("um", n_u),
                             ca.SX.sym("u1", n_u), ca.SX.sym("T"))
        f = cm.dynamics
        k1 = f(xs, u0, self._p)
        k2 = f(xs + 0.5 * h * T * k1, um, self._p)
        k3 = f(xs + 0.5 * h * T * k2, um, self._p)
        k4 = f(xs + h * T * k3, u1, self._p)
        self.step = ca.Function("rk4_step", [xs, u0, um, u1, T],
                                [xs + (h * T / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)])
        self.running = ca.Function("running", [xs, u0], [self._running_cost(cm, xs, u0)])
        # linear interpolation of the node controls at the grid and mid-step points (eq. 3.25)
        tau = np.linspace(0.0, 1.0, K)
        Wg = _interpolation_matrix(N, tau)                      # (N, K)
        Wm = _interpolation_matrix(N, tau[:-1] + 0.5 * h)       # (N, K - 1)
        Xv = ca.MX.sym("X", n_x, K)
        Uv = ca.MX.sym("U", n_u, N)
        Tv = ca.MX.sym("T")
        Ug = ca.mtimes(Uv, ca.sparsify(ca.DM(Wg)))
        Um = ca.mtimes(Uv, ca.sparsify(ca.DM(Wm)))
        x_next = self.step.map(K - 1)(Xv[:, :-1], Ug[:, :-1], Um, Ug[:, 1:],
                                      ca.repmat(Tv, 1, K - 1))
        defects = ca.vec(Xv[:, 1:] - x_next)
        L = self.running.map(K)(Xv, Ug)                        # (1, K)
        trapezoid = np.full(K, h)
        trapezoid[[0, -1]] *= 0.5
        obj = prob.objective
        J = obj.final_time_weight * Tv ** obj.final_time_power + Tv * ca.mtimes(
            L, ca.DM(trapezoid))
        S = self.terminal_expression(cm, Xv[:, -1])
        g = ca.vertcat(defects, S)
        self.n_defects, self.n_terminal, self.n_path = defects.shape[0], S.shape[0], 0
        # w = (X by grid point, U by node, T)
        w = ca.vertcat(ca.vec(Xv), ca.vec(Uv), Tv)
        self.nlp = {"x": w, "f": J, "g": g}
        self.objective_function = ca.Function("J", [w], [J])
        self.terminal_function = ca.Function("S", [w], [S])
        self.constraint_function = ca.Function("g", [w], [g])
        # the path constraints (eq. 4.22) are bounds on the states at every grid point
        lbw_X = np.full((K, n_x), -np.inf)
        ubw_X = np.full((K, n_x), np.inf)
        for c in prob.path_constraints:
            lbw_X[:, c.index] = np.maximum(lbw_X[:, c.index], c.lower)
            ubw_X[:, c.index] = np.minimum(ubw_X[:, c.index], c.upper)
        lbw_X[0] = ubw_X[0] = prob.x0
        zeros = np.zeros(g.shape[0])
        self.bounds = NLPBounds(
            lbw=self.join(lbw_X, np.tile(prob.control_lower, (N, 1)), prob.time_bounds[0]),
            ubw=self.join(ubw_X, np.tile(prob.control_upper, (N, 1)), prob.time_bounds[1]),
            lbg=zeros, ubg=zeros.copy())

    # ---- designs ---------------------------------------------------------------------------
    def final_state_guess(self):
        """The state the terminal conditions ask for, where the problem states one: a target
        state (free entries from x0) or a target posture at rest; else None."""
        t = self.problem.terminal
        if t.kind == "state":
            return np.where(np.isnan(t.target), self.problem.x0, t.target)
        if t.posture is not None:
            return np.concatenate([t.posture, np.zeros(self.n_q),
                                   self.problem.x0[2 * self.n_q:]])
        return None

    def from_designs(self, Y, states="simulate"):
        """Initial guesses w (P, n_w) from single-shooting designs y = (U, p) (P, n_vars).

        ``states`` (a word or an :class:`InitialStates`): 'simulate': the states on the
        grid from simulating the controls (the problem's batched RK4, interpolated onto
        this grid if it is finer), non-finite or runaway states replaced by the last good
        ones. 'interpolate': the positions linear in time from x0 to the terminal state the
        problem states (final_state_guess; the usual start of a multiple-shooting or
        collocation NLP), the rates their constant slope; with ``through`` postures, the
        positions piecewise linear from x0 through them to that state, the rates the
        slopes. The design's controls and final time either way."""
        prob = self.problem
        U, p = prob.unpack(Y)
        states = InitialStates.of(states)
        if states.kind == "interpolate" and states.postures:
            return self._through(U, p, states)
        if states.kind == "interpolate":
            xT = self._interpolation_end()
            tau = np.linspace(0.0, 1.0, self.K)[:, None]
            n = self.n_q
            out = []
            for Ui, pi in zip(U, p):
                X = (1 - tau) * prob.x0 + tau * xT
                X[1:-1, n:2 * n] = (xT[:n] - prob.x0[:n]) / pi
                out.append(self.join(X, Ui, pi))
            return np.array(out)
        xs, _, _, _ = prob._forward(U, p)
        if xs.shape[1] != self.K:
            tau = np.linspace(0.0, 1.0, self.K)
            xs = np.stack([np.stack([np.interp(tau, prob.tau, xs[i, :, j])
                                     for j in range(self.n_x)], axis=1)
                           for i in range(len(p))])
        X = xs.copy()
        bad = ~np.all(np.isfinite(X) & (np.abs(X) < 1e3), axis=2)
        X[:, 0] = prob.x0
        for k in range(1, self.K):
            X[:, k] = np.where(bad[:, k, None], X[:, k - 1], X[:, k])
        return np.array([self.join(X[i], U[i], p[i]) for i in range(len(p))])

    def _interpolation_end(self):
        xT = self.final_state_guess()
        if xT is None:
            raise ProblemError("initial_states 'interpolate' needs a terminal state or "
                               "a target posture")
        return xT

    def _through(self, U, p, states):
        """Starts whose positions run piecewise linearly in tau from x0 through
        ``states.postures`` (at ``states.at``) to the terminal state, rates the slopes of
        the pieces (their mean at a posture) over each design's final time."""
        prob, n = self.problem, self.n_q
        xT = self._interpolation_end()
        for i, q in enumerate(states.postures):
            if len(q) != n:
                raise ProblemError(f"sqp.through.postures[{i}]: a posture needs {n} joint "
                                   f"positions (the model's {n} coordinates), got {len(q)}")
        P = np.asarray(states.postures, dtype=float)
        knots = np.concatenate([[0.0], states.at, [1.0]])
        Q = np.vstack([prob.x0[:n], P, xT[:n]])
        tau = np.linspace(0.0, 1.0, self.K)
        pos = np.stack([np.interp(tau, knots, Q[:, j]) for j in range(n)], axis=1)
        slope = np.gradient(pos, tau, axis=0)
        out = []
        for Ui, pi in zip(U, p):
            X = np.tile(xT, (self.K, 1))
            X[:, :n] = pos
            X[:, n:2 * n] = slope / pi
            X[:, 2 * n:] = prob.x0[2 * n:]
            X[0], X[-1] = prob.x0, xT
            out.append(self.join(X, Ui, pi))
        return np.array(out)

    def from_coarser(self, other, w):
        """A start on this grid from a solution ``w`` of another transcription ``other``
        of the same problem (states interpolated linearly in tau, same node controls)."""
        X, U, p = other.split(w)
        tau_old, tau = np.linspace(0, 1, other.K), np.linspace(0, 1, self.K)
        Xn = np.stack([np.interp(tau, tau_old, X[:, j]) for j in range(self.n_x)], axis=1)
        return self.join(Xn, U, p)

    def trajectory(self, w):
        """tau (K,), states (K, 2n) and interpolated controls (K, m) of w on this grid."""
        X, U, p = self.split(w)
        tau = np.linspace(0.0, 1.0, self.K)
        u = (_interpolation_matrix(self.N, tau).T @ U)
        return tau, X, u

    def objective_terms(self, w):
        """The objective's terms at w: final-time term and the running-cost integral."""
        X, U, p = self.split(w)
        obj = self.problem.objective
        time_term = obj.final_time_weight * p ** obj.final_time_power
        return {"final_time": float(time_term),
                "joint_reaction": float(self.objective_function(w)) - float(time_term)}

    def to_design(self, w):
        """The single-shooting design y = (U, p) of a multiple-shooting point."""
        _, U, p = self.split(w)
        return np.concatenate([U.ravel(), [p]])

    def violations(self, w):
        """Largest |defect|, ||S|| and largest path-constraint excess of w on the grid."""
        g = np.asarray(self.constraint_function(w)).ravel()
        d = g[:self.n_defects]
        S = g[self.n_defects:self.n_defects + self.n_terminal]
        X, _, _ = self.split(w)
        return {"defect": float(np.max(np.abs(d))) if d.size else 0.0,
                "terminal": float(np.linalg.norm(S)), "path": self.problem.path_excess(X)}


@dataclass(frozen=True)
class InitialStates:
    """How the states of a multiple-shooting start are guessed (``sqp.initial_states`` and
    ``sqp.through`` of a problem file; :meth:`MultipleShooting.from_designs`): ``kind``
    'simulate' or 'interpolate'; ``postures`` (joint positions, one tuple per posture) the
    interpolation passes through at the normalised times ``at`` (0 < at < 1, increasing):
    a swing-first guess for a motion that has to wind back before it can rise (arm26_lift)."""

    kind: str = "simulate"
    postures: tuple = ()
    at: tuple = ()

    KINDS = ("simulate", "interpolate")

    def __post_init__(self):
        if self.kind not in self.KINDS:
            raise ProblemError(f"initial_states must be one of {', '.join(self.KINDS)}, "
                               f"got {self.kind!r}")
        problem = through_error(self.postures, self.at)
        if problem:
            raise ProblemError(f"sqp.through: {problem}")
        if self.postures and self.kind != "interpolate":
            raise ProblemError(f"sqp: {THROUGH_NEEDS_INTERPOLATE}")

    @classmethod
    def of(cls, value):
        """An InitialStates from itself or a word ('simulate', 'interpolate')."""
        return value if isinstance(value, cls) else cls(str(value))

    @classmethod
    def from_sqp(cls, sqp):
        """From a definition's ``sqp`` mapping (``initial_states``, ``through``)."""
        through = sqp.get("through") or {}
        return cls(str(sqp.get("initial_states", "simulate")),
                   tuple(tuple(float(v) for v in q) for q in through.get("postures", ())),
                   tuple(float(t) for t in through.get("at", ())))


def _interpolation_matrix(nodes, tau):
    """W (nodes, len(tau)) with U @ W the linear interpolation of node values (eq. 3.25)."""
    s = np.clip(tau, 0.0, 1.0) * (nodes - 1)
    k = np.minimum(np.floor(s).astype(int), nodes - 2)
    frac = s - k
    W = np.zeros((nodes, len(tau)))
    W[k, np.arange(len(tau))] = 1 - frac
    W[k + 1, np.arange(len(tau))] += frac
    return W
