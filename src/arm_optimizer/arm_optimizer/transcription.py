"""Direct transcriptions of an :class:`OptimalControlProblem` as CasADi NLPs (plug-ins).

Every scheme discretises the same problem the same way on the control side: controls at N
nodes evenly spaced in normalised time tau = t / T, linearly interpolated (eq. 3.25), the
final time T as a variable (eq. 4.12). The states at the scheme's points x_j are variables
too; the NLP is

    min_w   sum_g w_g (E_g(T, x_end) + T int_0^1 L_g(x, u) dtau)      (goals.py; eq. 4.20, 4.26)
    s.t.    x_0 = x0,  the scheme's defects = 0                     (dynamics, eq. 2.10)
            S(x_end) = 0                                             (eq. 4.6-4.7, 4.27)
            lower_i <= q_i(tau_j) <= upper_i at every state point    (eq. 4.22)
            u_lower <= U <= u_upper,  T_lower <= T <= T_upper        (eq. 4.5, 4.25)

with w = (X, U, T). The goals and the terminal conditions come from their one definition
(goals.py, problem.Terminal.expression); each scheme adds only its defects and its
quadrature. Schemes (``transcription`` of a problem file; ``steps_per_interval`` divides each
control interval into that many steps or mesh intervals, over which the controls stay
linear):

- ``multiple_shooting`` (:class:`MultipleShooting`): one classical RK4 step per shooting
  interval, x_{j+1} = RK4(x_j, u(tau_j), u(tau_j + h/2), u(tau_{j+1}), T); trapezoidal rule
  (the single-shooting problem's, problem.py, so a design has the same objective in both).
- ``trapezoidal`` (:class:`Collocation`): x_{j+1} - x_j = h T (f_j + f_{j+1}) / 2;
  trapezoidal rule.
- ``hermite_simpson`` (:class:`Collocation`, separated form as OpenSim Moco's): states also at
  the mesh midpoints, x_m = (x_j + x_{j+1}) / 2 + h T (f_j - f_{j+1}) / 8 and
  x_{j+1} - x_j = h T (f_j + 4 f_m + f_{j+1}) / 6; Simpson's rule. The midpoint controls are
  the linear interpolation of the nodes' (Moco's interpolated control midpoints).

Objective, constraints and their exact first and second derivatives come from CasADi's
automatic differentiation of the model's own derived expressions (arm_model.casadi_backend).
The RK4 step of multiple shooting is arm_model.simulate.rk4_step, the one the simulations
and the single-shooting problem take.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from arm_model.casadi_backend import casadi_model
from arm_model.simulate import rk4_step

from .errors import ProblemError
from .goals import control_slopes
from .problem import TRANSCRIPTIONS as SCHEMES
from .problem_schema import THROUGH_NEEDS_INTERPOLATE, through_error



@dataclass
class NLPBounds:
    lbw: np.ndarray
    ubw: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray


def transcribe(problem, steps_per_interval=None, scheme=None, weights_as_parameters=False):
    """The transcription of ``problem`` by ``scheme`` (default: the problem's own);
    ``weights_as_parameters``: the goals' weights are the NLP's parameters (Transcription)."""
    scheme = scheme or getattr(problem, "transcription", "multiple_shooting")
    if scheme == "multiple_shooting":
        return MultipleShooting(problem, steps_per_interval, weights_as_parameters)
    if scheme in ("trapezoidal", "hermite_simpson"):
        return Collocation(problem, steps_per_interval, scheme, weights_as_parameters)
    raise ProblemError(f"unknown transcription {scheme!r} (known: {', '.join(SCHEMES)})")


class Transcription:
    """What every scheme shares (module docstring): the layout of w, the bounds, the
    objective and terminal conditions, the starts and the reporting. A scheme sets
    ``scheme``, ``tau`` (the normalised times of its state points), ``quadrature`` (their
    weights for int_0^1 dtau) and writes :meth:`_defects`.

    ``steps_per_interval`` overrides the problem's (the refinement of solver.py raises it
    when the re-simulated solution drifts from the grid's)."""

    scheme = "?"

    def __init__(self, problem, steps_per_interval=None, weights_as_parameters=False):
        self.problem = problem
        # the goals' weights as the NLP's parameters theta (nlp["p"] = [theta; target], one
        # weight per goal in the problem's order, then the terminal target's values):
        # J = sum_g theta_g (E_g + T int L_g), solved for any theta and any task by one NLP
        # (one compiled library), as inverse optimal control needs (identification.py)
        self.weights_as_parameters = bool(weights_as_parameters)
        self.spi = int(steps_per_interval or problem.steps_per_interval)
        if self.spi < 1:
            raise ProblemError(f"steps_per_interval must be at least 1, got {self.spi}")
        cm = casadi_model(problem.model)
        self.n_x, self.n_u, self.n_q = problem.n_x, problem.n_u, problem.n_q
        self.N = problem.nodes
        self._p = ca.DM(problem._p)
        self.mesh = (self.N - 1) * self.spi       # steps (mesh intervals) in all
        self._grid()
        self.K = len(self.tau)
        self._build(cm)

    def _grid(self):
        raise NotImplementedError

    def _defects(self, cm, X, U, Ux, T):
        """The scheme's dynamics defects (CasADi, a column) of the states X (n_x, K) under
        the node controls U (n_u, N), Ux (n_u, K) their values at the state points, final
        time T."""
        raise NotImplementedError

    # ---- layout of w ----------------------------------------------------------------------
    @property
    def n_w(self):
        return self.n_x * self.K + self.n_u * self.N + 1

    def split(self, w):
        """w -> states at the state points (K, n_x), controls at the nodes (N, m), T."""
        w = np.asarray(w, dtype=float).ravel()
        nX, nU = self.n_x * self.K, self.n_u * self.N
        X = w[:nX].reshape(self.K, self.n_x)
        U = w[nX:nX + nU].reshape(self.N, self.n_u)
        return X, U, float(w[-1])

    def join(self, X, U, p):
        return np.concatenate([np.ravel(X), np.ravel(U), [float(p)]])

    # ---- the NLP --------------------------------------------------------------------------
    def _build(self, cm):
        prob = self.problem
        n_x, n_u, N, K = self.n_x, self.n_u, self.N, self.K
        Xv = ca.MX.sym("X", n_x, K)
        Uv = ca.MX.sym("U", n_u, N)
        Tv = ca.MX.sym("T")
        self.W = _interpolation_matrix(N, self.tau)                 # (N, K)
        self.D = control_slopes(N, self.tau)       # (N, K): dU/dtau at the state points
        Ux = ca.mtimes(Uv, ca.sparsify(ca.DM(self.W)))
        defects = self._defects(cm, Xv, Uv, Ux, Tv)
        fns = prob.goals
        theta = ca.MX.sym("theta", len(fns.names)) if self.weights_as_parameters else None
        if theta is None:
            J = fns.endpoint_function(Tv, Xv[:, -1])
        else:
            J = ca.dot(theta, fns.endpoint_terms(Tv, Xv[:, -1]))
        if fns.has_running:
            # the controls' slope du/dt at the state points (goals that read it), tau
            dUx = (ca.mtimes(Uv, ca.sparsify(ca.DM(self.D))) / Tv if fns.uses_rates
                   else ca.DM.zeros(n_u, K))
            tau_row = ca.DM(self.tau).T
            if theta is None:
                L = fns.running_function.map(K)(Xv, Ux, dUx, tau_row)          # (1, K)
                J = J + Tv * ca.mtimes(L, ca.DM(self.quadrature))
            else:
                Lg = fns.running_terms.map(K)(Xv, Ux, dUx, tau_row)           # (goals, K)
                J = J + Tv * ca.dot(theta, ca.mtimes(Lg, ca.DM(self.quadrature)))
        xs = ca.SX.sym("x", n_x)
        terminal = prob.terminal
        if theta is not None:
            # the terminal target a parameter too (after theta): S's first rows are
            # "value - target" for both kinds; written with a zero target (the same
            # constants for every task), then S - parameter there. The NLP's expressions
            # then hold nothing of the task (x0 is a bound): one compiled library serves
            # every start and target of the model
            from dataclasses import replace

            t_full = np.asarray(prob.terminal.target, dtype=float)
            terminal = replace(prob.terminal, target=np.where(np.isnan(t_full), np.nan, 0.0))
        S_fn = ca.Function("S", [xs], [terminal.expression(cm, xs, self._p, self.n_q)])
        S = S_fn(Xv[:, -1])
        target = None
        if theta is not None:
            t_const = t_full[~np.isnan(t_full)]
            target = ca.MX.sym("target", t_const.size)
            S = S - ca.vertcat(target, ca.DM.zeros(S.shape[0] - t_const.size))
            self.target_values = t_const
        g = ca.vertcat(defects, S)
        self.n_defects, self.n_terminal, self.n_path = defects.shape[0], S.shape[0], 0
        w = ca.vertcat(ca.vec(Xv), ca.vec(Uv), Tv)
        self.nlp = {"x": w, "f": J, "g": g}
        if theta is None:
            self.objective_function = ca.Function("J", [w], [J])
        else:
            self.nlp["p"] = ca.vertcat(theta, target)
            self.objective_function = ca.Function("J", [w, theta], [J])
        if target is None:
            self.terminal_function = ca.Function("S", [w], [S])
            self.constraint_function = ca.Function("g", [w], [g])
        else:       # of w at the problem's own target
            tv = ca.DM(self.target_values)
            self.terminal_function = ca.Function(
                "S", [w], [ca.substitute([S], [target], [tv])[0]])
            self.constraint_function = ca.Function(
                "g", [w], [ca.substitute([g], [target], [tv])[0]])
        # the path constraints (eq. 4.22) are bounds on the states at every state point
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
        if states.kind == "bounds":
            return np.array([self.join(self._bounds_states(), Ui, pi) for Ui, pi in zip(U, p)])
        if states.kind == "interpolate" and states.postures:
            return self._through(U, p, states)
        if states.kind == "interpolate":
            xT = self._interpolation_end()
            tau = self.tau[:, None]
            n = self.n_q
            out = []
            for Ui, pi in zip(U, p):
                X = (1 - tau) * prob.x0 + tau * xT
                X[1:-1, n:2 * n] = (xT[:n] - prob.x0[:n]) / pi
                out.append(self.join(X, Ui, pi))
            return np.array(out)
        xs, _, _, _ = prob._forward(U, p)
        if xs.shape[1] != self.K:
            xs = np.stack([np.stack([np.interp(self.tau, prob.tau, xs[i, :, j])
                                     for j in range(self.n_x)], axis=1)
                           for i in range(len(p))])
        X = xs.copy()
        bad = ~np.all(np.isfinite(X) & (np.abs(X) < 1e3), axis=2)
        X[:, 0] = prob.x0
        for k in range(1, self.K):
            X[:, k] = np.where(bad[:, k, None], X[:, k - 1], X[:, k])
        return np.array([self.join(X[i], U[i], p[i]) for i in range(len(p))])

    def _bounds_states(self):
        """Every state at the middle of its bounds (OpenSim Moco's default guess): positions
        at the middle of their path constraints where both bounds are finite, else x0's;
        rates zero; activations x0's; the first point x0, the last the terminal state the
        problem states (if it states one)."""
        prob, n = self.problem, self.n_q
        lo, hi = (b[:self.n_x * self.K].reshape(self.K, self.n_x)[1]
                  for b in (self.bounds.lbw, self.bounds.ubw))
        finite = np.isfinite(lo) & np.isfinite(hi)
        mid = np.where(finite, 0.5 * (np.where(finite, lo, 0) + np.where(finite, hi, 0)),
                       prob.x0)
        mid[n:2 * n] = 0.0
        X = np.tile(mid, (self.K, 1))
        X[0] = prob.x0
        xT = self.final_state_guess()
        if xT is not None:
            X[-1] = xT
        return X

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
        tau = self.tau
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
        tau_old, tau = other.tau, self.tau
        Xn = np.stack([np.interp(tau, tau_old, X[:, j]) for j in range(self.n_x)], axis=1)
        return self.join(Xn, U, p)

    def trajectory(self, w):
        """tau (K,), states (K, 2n) and interpolated controls (K, m) of w on this grid."""
        X, U, p = self.split(w)
        return self.tau.copy(), X, self.W.T @ U

    def objective_terms(self, w):
        """Each goal's weighted value at w (goals.ObjectiveFunctions.terms), with this
        scheme's quadrature."""
        tau, X, u = self.trajectory(w)
        _, U, T = self.split(w)
        du = (self.D.T @ U) / T
        return self.problem.goals.terms(T, X, u, du, tau, self.quadrature)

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


class MultipleShooting(Transcription):
    """Direct multiple shooting: one RK4 step per shooting interval (module docstring)."""

    scheme = "multiple_shooting"

    def _grid(self):
        self.tau = np.linspace(0.0, 1.0, self.mesh + 1)
        h = 1.0 / self.mesh
        self.quadrature = np.full(self.mesh + 1, h)
        self.quadrature[[0, -1]] *= 0.5

    def _defects(self, cm, Xv, Uv, Ux, Tv):
        n_x, n_u, K = self.n_x, self.n_u, self.K
        h = 1.0 / (K - 1)
        # one RK4 step (controls at its start, middle and end given), one SX function mapped
        # over the grid: small graphs, cheap exact Hessians
        xs, u0, um, u1, T = (ca.SX.sym("x", n_x), ca.SX.sym("u0", n_u), ca.SX.sym("um", n_u),
                             ca.SX.sym("u1", n_u), ca.SX.sym("T"))
        x_next, _, _ = rk4_step(lambda x, u: cm.dynamics(x, u, self._p), xs, u0, um, u1,
                                h * T)
        self.step = ca.Function("rk4_step", [xs, u0, um, u1, T], [x_next])
        Wm = _interpolation_matrix(self.N, self.tau[:-1] + 0.5 * h)     # (N, K - 1)
        Um = ca.mtimes(Uv, ca.sparsify(ca.DM(Wm)))
        x_next = self.step.map(K - 1)(Xv[:, :-1], Ux[:, :-1], Um, Ux[:, 1:],
                                      ca.repmat(Tv, 1, K - 1))
        return ca.vec(Xv[:, 1:] - x_next)

class Collocation(Transcription):
    """Direct collocation, ``trapezoidal`` or ``hermite_simpson`` (module docstring)."""

    def __init__(self, problem, steps_per_interval=None, scheme="hermite_simpson",
                 weights_as_parameters=False):
        if scheme not in ("trapezoidal", "hermite_simpson"):
            raise ProblemError(f"unknown collocation scheme {scheme!r} (trapezoidal or "
                               "hermite_simpson)")
        self.scheme = scheme
        super().__init__(problem, steps_per_interval, weights_as_parameters)

    def _grid(self):
        M = self.mesh
        h = 1.0 / M
        if self.scheme == "trapezoidal":
            self.tau = np.linspace(0.0, 1.0, M + 1)
            self.quadrature = np.full(M + 1, h)
            self.quadrature[[0, -1]] *= 0.5
        else:
            self.tau = np.linspace(0.0, 1.0, 2 * M + 1)       # mesh points and midpoints
            self.quadrature = np.zeros(2 * M + 1)
            self.quadrature[0:-1:2] += h / 6
            self.quadrature[2::2] += h / 6
            self.quadrature[1::2] = 4 * h / 6

    def _defects(self, cm, Xv, Uv, Ux, Tv):
        K = self.K
        F = cm.dynamics.map(K)(Xv, Ux, ca.repmat(self._p, 1, K))      # (n_x, K)
        h = 1.0 / self.mesh
        if self.scheme == "trapezoidal":
            d = Xv[:, 1:] - Xv[:, :-1] - (0.5 * h) * Tv * (F[:, 1:] + F[:, :-1])
            return ca.vec(d)
        x0, xm, x1 = Xv[:, 0:-1:2], Xv[:, 1::2], Xv[:, 2::2]
        f0, fm, f1 = F[:, 0:-1:2], F[:, 1::2], F[:, 2::2]
        interpolation = xm - 0.5 * (x0 + x1) - (h / 8.0) * Tv * (f0 - f1)
        simpson = x1 - x0 - (h / 6.0) * Tv * (f0 + 4 * fm + f1)
        return ca.vertcat(ca.vec(simpson), ca.vec(interpolation))


@dataclass(frozen=True)
class InitialStates:
    """How the states of a direct start are guessed (``sqp.initial_states`` and
    ``sqp.through`` of a problem file; :meth:`Transcription.from_designs`): ``kind``
    'simulate', 'interpolate' or 'bounds' (the middle of the states' bounds, Moco's default
    guess); ``postures`` (joint positions, one tuple per posture) the
    interpolation passes through at the normalised times ``at`` (0 < at < 1, increasing):
    a swing-first guess for a motion that has to wind back before it can rise (arm26_lift)."""

    kind: str = "simulate"
    postures: tuple = ()
    at: tuple = ()

    KINDS = ("simulate", "interpolate", "bounds")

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
