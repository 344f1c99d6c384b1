"""The optimal control problem (thesis sections 3.2, 3.5, 4.1.1, 4.2.1), and its single
shooting.

The problem: a model, the initial state, terminal conditions (:class:`Terminal`, one CasADi
expression), path constraints, control and final-time bounds, and the objective, a list of
goals (goals.py, each written once). The direct transcriptions (transcription.py) take all
of it from here. Single shooting, the thesis's own method, is this module's:

Design variables y = {u(tau_0), ..., u(tau_{N-1}), p}: the controls at N nodes evenly spaced
in normalised time tau = t / p, linearly interpolated between nodes (eq. 3.25), and the final
time p (eq. 4.12). The state equations are integrated in tau, dx/dtau = p f(x, u), by the
classical fourth-order Runge-Kutta method (arm_model.simulate.rk4_step) on a fixed grid of K
points (a fixed number of steps per control interval), for a whole population at once.

The terminal conditions are freed into a penalty (eq. 3.26, 4.9-4.11),

    J = sum_g w_g (E_g(p, x(1)) + p int_0^1 L_g dtau)  +  rho S^T S
        + p int_0^1 rho_c sum max(0, g)^2 dtau

with the goals' endpoint parts E_g and integrands L_g (e.g. p^k and the joint-reaction
stress of eq. 4.26 or the listing's squared form), S the terminal violation (end-effector
position and velocity phi (eq. 4.6) minus the target, or the state minus a target state) and
g the path inequality constraints such as the elbow limit (x2 - pi) x2 <= 0 (eq. 4.22),
integrated by the trapezoidal rule on the grid.

Gradients dJ/du at the nodes and dJ/dp come from the costate method (eq. 3.27-3.32, 4.14-4.19,
4.30-4.33) in its discrete form: one forward and one backward pass through the very RK4 steps
used to evaluate J, with the model's exact symbolic Jacobians, so the gradient is exact for the
discretised problem.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from arm_model.simulate import rk4_step

from .errors import ProblemError
from .goals import FinalTime, Objective, control_slopes


#: the direct transcriptions of the problem (transcription.py), by scheme name
TRANSCRIPTIONS = ("multiple_shooting", "trapezoidal", "hermite_simpson")


@dataclass
class Terminal:
    """Terminal conditions S(x(1)) = 0: ``kind`` 'end_effector' (target position ``target``
    (2 or 3) and zero end-effector velocity, eq. 4.6-4.7) or 'state' (target state, 2n
    values; NaN entries are free). Written once, as a CasADi expression (:meth:`expression`):
    the transcriptions constrain it, the single-shooting problem penalises it (eq. 4.9)."""

    kind: str
    target: np.ndarray
    weight: float = 1000.0   # rho of eq. 4.9
    rest: str = "end_effector"   # 'end_effector': phi's velocity rows (eq. 4.6); 'joints': q' = 0
    posture: np.ndarray | None = None   # a posture that meets the target (end_effector), if known

    def expression(self, cm, x, p, n_q):
        """S(x) for the final state ``x`` (CasADi), ``cm`` the model's CasadiModel."""
        if self.kind == "end_effector":
            d = self.target.size
            pos, vel = cm.end_effector(x, p)
            rest = x[n_q:2 * n_q] if self.rest == "joints" else vel[:d]
            return ca.vertcat(pos[:d] - ca.DM(self.target), rest)
        mask = np.nonzero(~np.isnan(self.target))[0]
        return ca.vertcat(*[x[i] - float(self.target[i]) for i in mask])


@dataclass
class PathConstraint:
    """g(x) = (x_i - lower)(x_i - upper) <= 0 keeps coordinate i within [lower, upper]
    (the elbow limit of eq. 4.22 is i = 1, lower = 0, upper = pi)."""

    index: int
    lower: float
    upper: float
    name: str = ""


@dataclass
class Evaluation:
    """Everything about one design: cost and its parts, and the trajectory on the grid."""

    cost: float
    final_time: float
    terminal_violation: float
    path_violation: float
    tau: np.ndarray
    x: np.ndarray
    u: np.ndarray
    terms: dict = field(default_factory=dict)   # each goal's weighted value (goals.py)


def _per_control(name, value, default, model):
    """A control bound: one number for every control or one per control (model order)."""
    a = np.asarray(default if value is None else value, dtype=float)
    if a.ndim > 1 or (a.ndim == 1 and a.size not in (1, model.n_u)):
        raise ProblemError(f"controls.{name} must be one number or {model.n_u} (one per "
                           f"control: {', '.join(model.controls)}), got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ProblemError(f"controls.{name} must be finite, got {a.tolist()}")
    return np.broadcast_to(a, (model.n_u,)).astype(float)


class OptimalControlProblem:
    """Direct-method optimal control of an :class:`arm_model.model.ArmModel`.

    Implements the problem protocol of the optimisers (arm_optimizer.hybrid): ``n_vars``,
    ``lower``, ``upper``, ``resolution``, ``penalised_cost(Y)`` (vectorised), and
    ``cost_and_gradient(y)`` / ``inequality(y)`` for the SQP.
    """

    def __init__(self, model, x0, terminal, nodes=51, control_lower=None, control_upper=None,
                 time_bounds=(0.1, 3.0), objective=None, path_constraints=(),
                 path_weight=1000.0, params=None, steps_per_interval=4,
                 control_resolution=0.1, time_resolution=0.01, name="problem",
                 transcription="multiple_shooting"):
        self.model = model
        self.name = name
        if transcription not in TRANSCRIPTIONS:
            raise ProblemError(f"transcription must be one of {', '.join(TRANSCRIPTIONS)}, "
                               f"got {transcription!r}")
        self.transcription = transcription
        self.params = dict(params or {})
        self._p = model._pvec(self.params)
        self.n_q, self.n_x, self.n_u = model.n_q, model.n_x, model.n_u
        self.x0 = np.asarray(x0, dtype=float).ravel()
        if self.x0.shape != (self.n_x,):
            raise ProblemError(f"x0 needs {self.n_x} values, got {self.x0.size}")
        nodes = int(nodes)
        if nodes < 2:
            raise ProblemError(f"nodes must be at least 2, got {nodes}")
        self.nodes = nodes
        lo = _per_control("lower", control_lower, -1.0, model)
        hi = _per_control("upper", control_upper, 1.0, model)
        if np.any(lo >= hi):
            bad = [model.controls[i] for i in np.nonzero(lo >= hi)[0]]
            raise ProblemError(f"control bounds reversed or empty for {bad}: lower {lo} "
                               f"upper {hi}")
        t_lo, t_hi = (float(v) for v in time_bounds)
        if not 0 < t_lo < t_hi:
            raise ProblemError(f"final-time bounds must satisfy 0 < lower < upper, got "
                               f"{time_bounds}")
        self.control_lower, self.control_upper = lo, hi
        self.time_bounds = (t_lo, t_hi)
        self.n_vars = nodes * self.n_u + 1
        self.lower = np.concatenate([np.tile(lo, nodes), [t_lo]])
        self.upper = np.concatenate([np.tile(hi, nodes), [t_hi]])
        self.resolution = np.concatenate([np.full(nodes * self.n_u, control_resolution),
                                          [time_resolution]])
        self._check_encoding(control_resolution, time_resolution)
        self.terminal = terminal
        self._check_terminal()
        self.objective = objective or Objective([FinalTime()])
        self.objective.check(model)
        self.path_constraints = list(path_constraints)
        self.path_weight = float(path_weight)
        self.steps_per_interval = int(steps_per_interval)
        K = (nodes - 1) * self.steps_per_interval + 1
        self.K = K
        self.tau = np.linspace(0.0, 1.0, K)
        self.h = 1.0 / (K - 1)
        self.trapezoid = np.full(K, self.h)
        self.trapezoid[[0, -1]] *= 0.5
        self._interp_grid = _interpolation(nodes, self.tau)
        self._interp_mid = _interpolation(nodes, self.tau[:-1] + self.h / 2)
        self._slopes = control_slopes(nodes, self.tau)      # (N, K): dU/dtau on the grid
        self.counters = {"cost": 0, "gradient": 0}

    def _check_encoding(self, control_resolution, time_resolution):
        """The GA's binary encoding of every design variable (eq. 3.46's chromosome; at most
        ga.encoding.MAX_BITS_PER_VARIABLE bits each) checked when the problem is built, not
        when a solve starts: a range too wide for its resolution names its field."""
        from .ga.encoding import MAX_BITS_PER_VARIABLE, bits_for_resolution

        for what, lo, hi, res in (("controls", self.control_lower, self.control_upper,
                                   control_resolution),
                                  ("final_time", *self.time_bounds, time_resolution)):
            try:
                bits_for_resolution(lo, hi, res)
            except ValueError as exc:
                raise ProblemError(
                    f"{what}: range [{np.min(lo):.6g}, {np.max(hi):.6g}] at resolution "
                    f"{res:.6g} cannot be encoded ({str(exc).replace('encoding: ', '')}; "
                    f"at most {MAX_BITS_PER_VARIABLE} bits per variable)") from None

    def __getstate__(self):
        """Pickled without the per-process caches (transcriptions and their compiled NLPs,
        direct_hybrid.transcription_for): a worker builds its own."""
        state = dict(self.__dict__)
        state.pop("_transcriptions", None)
        state.pop("_terminal_fn", None)
        return state

    @property
    def goals(self):
        """The objective's CasADi functions for this model and parameters (goals.py)."""
        return self.objective.functions(self.model, self._p)

    def terminal_function(self):
        """S(x) and dS/dx as one CasADi function of the final state (Terminal.expression)."""
        fn = self.__dict__.get("_terminal_fn")
        if fn is None:
            from arm_model.casadi_backend import casadi_model

            x = ca.SX.sym("x", self.n_x)
            S = self.terminal.expression(casadi_model(self.model), x, ca.DM(self._p),
                                         self.n_q)
            fn = ca.Function("terminal", [x], [S, ca.jacobian(S, x)])
            self._terminal_fn = fn
        return fn

    # ---- helpers --------------------------------------------------------------------------
    def _check_terminal(self):
        t = self.terminal
        t.target = np.asarray(t.target, dtype=float)
        if t.kind == "end_effector":
            if t.target.size not in (2, 3):
                raise ProblemError("end-effector target needs 2 or 3 coordinates")
            self.model.end_effector_state(self.x0[None], self.params)  # names an end effector
            if t.rest not in ("end_effector", "joints"):
                raise ProblemError(f"terminal rest must be 'end_effector' or 'joints', got "
                                   f"{t.rest!r}")
        elif t.kind == "state":
            if t.target.size != self.n_x:
                raise ProblemError(f"terminal state needs {self.n_x} values (NaN = free)")
        else:
            raise ProblemError(f"unknown terminal condition kind {t.kind!r} "
                               "(end_effector or state)")

    def unpack(self, Y):
        """Design variables (P, n_vars) -> node controls (P, N, m) and final times (P,)."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        if Y.shape[1] != self.n_vars:
            raise ProblemError(f"design vector needs {self.n_vars} values, got {Y.shape[1]}")
        return Y[:, :-1].reshape(-1, self.nodes, self.n_u), Y[:, -1]

    def pack(self, U, p):
        U = np.asarray(U, dtype=float)
        return np.concatenate([U.reshape(U.shape[0], -1), np.asarray(p, float)[:, None]], 1)

    def _control_rates(self, U, p):
        """du/dt on the grid (P, K, m) of node controls U (P, N, m) over final times p (P,):
        the slope of their linear interpolation (eq. 3.25; goals.control_slopes)."""
        return np.einsum("pnm,nk->pkm", U, self._slopes) / p[:, None, None]

    def _f(self, x, u):
        return self.model.state_derivative(x, u, _p=self._p)

    # ---- forward pass ---------------------------------------------------------------------
    def _forward(self, U, p, keep_stages=False):
        with np.errstate(all="ignore"):   # a diverging trial trajectory costs 1e12
            return self._forward_steps(U, p, keep_stages)

    def _forward_steps(self, U, p, keep_stages):
        P = U.shape[0]
        h, K = self.h, self.K
        ug = _apply(self._interp_grid, U)        # (P, K, m)
        um = _apply(self._interp_mid, U)         # (P, K-1, m)
        xs = np.empty((P, K, self.n_x))
        x = np.broadcast_to(self.x0, (P, self.n_x)).copy()
        stages = [] if keep_stages else None
        sp = (h * p)[:, None]
        for k in range(K - 1):
            xs[:, k] = x
            x_next, points, slopes = rk4_step(self._f, x, ug[:, k], um[:, k], ug[:, k + 1], sp)
            if keep_stages:
                stages.append((x.copy(), *points, *slopes))
            x = x_next
        xs[:, -1] = x
        return xs, ug, um, stages

    def _terminal(self, xK):
        """Violation S (P, k) and dS/dx (P, k, 2n) at the final states xK (P, 2n), from the
        terminal conditions' one expression (Terminal.expression)."""
        xK = np.atleast_2d(xK)
        P = xK.shape[0]
        S, dS = self.terminal_function()(xK.T)
        S = np.asarray(S).T                                   # (P, k)
        k = S.shape[1]
        dS = np.asarray(dS).reshape(k, P, self.n_x).transpose(1, 0, 2)
        return S, dS

    def _running(self, x, u, U=None, p=None, with_gradient=False, include_path=True):
        """Running cost L per grid point of the designs (P, K) from their states x (P, K, 2n)
        and controls u (P, K, m) on the grid, optionally with dL/dx (P, K, 2n), dL/du
        (P, K, m) and dL/d(du) (P, K, m): the goals' integrands (goals.py; their control
        slopes du/dt from the node controls U (P, N, m) and final times p, where a goal reads
        them) plus, unless ``include_path`` is False, the path constraints' penalty
        rho_c max(0, g)^2 (eq. 4.22)."""
        P, K = x.shape[:2]
        fns = self.goals
        du = None
        if fns.uses_rates:
            du = self._control_rates(U, p).reshape(P * K, self.n_u)
        xf, uf = x.reshape(P * K, self.n_x), u.reshape(P * K, self.n_u)
        tau = np.tile(self.tau, P)
        if with_gradient:
            L, Lx, Lu, Ld = (a.copy() for a in fns.running(xf, uf, du, tau, gradient=True))
        else:
            L, Lx, Lu, Ld = fns.running(xf, uf, du, tau).copy(), None, None, None
        for c in (self.path_constraints if include_path else ()):
            xi = xf[:, c.index]
            g = (xi - c.lower) * (xi - c.upper)
            viol = np.maximum(g, 0.0)
            L += self.path_weight * viol * viol
            if with_gradient:
                Lx[:, c.index] += self.path_weight * 2 * viol * (2 * xi - c.lower - c.upper)
        L = L.reshape(P, K)
        if not with_gradient:
            return L, None, None, None
        return (L, Lx.reshape(P, K, self.n_x), Lu.reshape(P, K, self.n_u),
                Ld.reshape(P, K, self.n_u))

    def _cost_parts(self, U, p, xs, ug):
        S, _ = self._terminal(xs[:, -1])
        L = self._running(xs, ug, U, p)[0]
        return self._assemble(p, S, L, xs[:, -1]), S, L

    def _assemble(self, p, S, L, xK, terminal_weight=None):
        """J from the final times p, terminal violations S, running costs L on the grid and
        final states xK: the goals' endpoint parts, the integral (trapezoidal rule) and the
        terminal penalty (eq. 4.9)."""
        if terminal_weight is None:
            terminal_weight = self.terminal.weight
        E = self.goals.endpoint(p, xK)
        return E + p * (L @ self.trapezoid) + terminal_weight * np.sum(S * S, axis=1)

    # ---- the problem protocol -------------------------------------------------------------
    def penalised_cost(self, Y):
        """J (eq. 4.8-4.11, 4.28) for a population (P, n_vars) at once; non-finite -> 1e12."""
        U, p = self.unpack(Y)
        xs, ug, _, _ = self._forward(U, p)
        with np.errstate(all="ignore"):
            J, _, _ = self._cost_parts(U, p, xs, ug)
        self.counters["cost"] += U.shape[0]
        return np.where(np.isfinite(J), J, 1e12)

    def cost(self, y):
        return float(self.penalised_cost(np.asarray(y)[None])[0])

    def cost_and_gradient(self, y):
        J, g = self.cost_and_gradient_batch(np.asarray(y, dtype=float)[None])
        return float(J[0]), g[0]

    def cost_and_gradient_batch(self, Y):
        """J and dJ/dy (P, n_vars) by the discrete costate (adjoint) method: the backward
        sweep through the RK4 steps (eq. 3.27-3.32 in discrete form)."""
        J, grad, _, _ = self._sweeps(Y, terminal_jacobian=False)
        return J, grad

    def objective_terminal_gradients(self, Y, posture=None):
        """For the constrained SQP, with the terminal conditions S = 0 explicit: the objective
        without the terminal penalty f (P,), df/dy (P, n_vars), S (P, k) and dS/dy
        (P, k, n_vars), from one forward pass and its costate sweeps (one for f, one per
        component of S, eq. 4.14-4.19)."""
        return self._sweeps(Y, terminal_jacobian=True, posture=posture)

    def objective_and_terminal(self, Y, posture=None):
        """f (the objective without the terminal penalty) and S for a population at once
        (with ``posture`` (P, n): S in the joint-space form at rest, see final_postures)."""
        U, p = self.unpack(Y)
        xs, ug, _, _ = self._forward(U, p)
        with np.errstate(all="ignore"):
            S, _ = (self._terminal(xs[:, -1]) if posture is None
                    else self._rest_terminal(xs[:, -1], posture))
            L = self._running(xs, ug, U, p)[0]
            f = self._assemble(p, S, L, xs[:, -1], terminal_weight=0.0)
        self.counters["cost"] += U.shape[0]
        bad = ~(np.isfinite(f) & np.all(np.isfinite(S), axis=1))
        return np.where(bad, 1e12, f), np.where(bad[:, None], 1e6, S)

    def _sweeps(self, Y, terminal_jacobian, posture=None):
        U, p = self.unpack(Y)
        P = U.shape[0]
        xs, ug, um, stages = self._forward(U, p, keep_stages=True)
        n_x = self.n_x
        weight = 0.0 if terminal_jacobian else self.terminal.weight
        with np.errstate(all="ignore"):
            S, dS = (self._terminal(xs[:, -1]) if posture is None
                     else self._rest_terminal(xs[:, -1], posture))
            Lg, Lx, Lu, Ld = self._running(xs, ug, U, p, with_gradient=True)
            J = self._assemble(p, S, Lg, xs[:, -1], terminal_weight=weight)
            _, E_T, E_x = self.goals.endpoint(p, xs[:, -1], gradient=True)
        self.counters["cost"] += P
        self.counters["gradient"] += P
        J = np.where(np.isfinite(J), J, 1e12)
        scale = p[:, None, None] * self.trapezoid[None, :, None]
        Lx, Lu, Ld = Lx * scale, Lu * scale, Ld * scale
        dp = E_T + Lg @ self.trapezoid
        dU_rates = 0.0
        if self.goals.uses_rates:
            # du_k = (U^T D)_k / p: dJ/dU_j = sum_k Ld_k D_jk / p, and -sum_k Ld_k du_k / p
            # for p (Ld already carries p and the quadrature weights)
            du = self._control_rates(U, p)
            dU_rates = np.einsum("pkm,nk->pnm", Ld, self._slopes) / p[:, None, None]
            dp = dp - np.einsum("pkm,pkm->p", Ld, du) / p
        lam = 2 * weight * np.einsum("pk,pkx->px", S, dS) + E_x   # eq. 4.19
        with np.errstate(all="ignore"):   # a diverged trajectory's gradient is dropped below
            jac = self._stage_jacobians(stages, ug, um)
            dU, dp_sweep = self._backward(stages, jac, p, lam, Lx, Lu)
            dU = dU + dU_rates
        grad = np.concatenate([dU.reshape(P, -1), (dp + dp_sweep)[:, None]], axis=1)
        grad = np.where(np.isfinite(grad), grad, 0.0)
        if not terminal_jacobian:
            return J, grad, None, None
        k = S.shape[1]
        with np.errstate(all="ignore"):
            dUs, dps = self._backward(stages, jac, p, dS.reshape(P * k, n_x))
        A = np.concatenate([dUs.reshape(P * k, -1), dps[:, None]], axis=1).reshape(P, k, -1)
        bad = ~(np.all(np.isfinite(S), axis=1) & np.all(np.isfinite(A), axis=(1, 2)))
        S = np.where(bad[:, None], 1e6, S)
        A = np.where(bad[:, None, None], 0.0, A)
        return J, grad, S, A

    def _stage_jacobians(self, stages, ug, um):
        """df/dx and df/du at the four RK4 stages of every step, one vectorised call each."""
        P = ug.shape[0]
        n_x, n_u, K = self.n_x, self.n_u, self.K
        st = list(zip(*stages))                # st[i][k]: stage quantity i of step k
        jac = []
        for Xs, us in ((st[0], ug[:, :-1]), (st[1], um), (st[2], um), (st[3], ug[:, 1:])):
            Xa = np.stack(Xs, axis=1).reshape(-1, n_x)
            _, A, Bm = self.model.jacobians(Xa, us.reshape(-1, n_u), self.params)
            jac.append((A.reshape(P, K - 1, n_x, n_x), Bm.reshape(P, K - 1, n_x, n_u)))
        return jac

    def _backward(self, stages, jac, p, lam, Lx=None, Lu=None):
        """Backward (costate) sweep through the RK4 steps, the discrete form of eq. 3.27-3.32.

        ``lam`` (R, 2n) is the costate at the final state (eq. 4.19); R may be a multiple of
        the number of designs P (several terminal functions of one design). ``Lx``, ``Lu``
        (P, K, .) are the running-cost derivatives at the grid points (already weighted).
        Returns dJ/dU at the nodes (R, N, m) and the sweep's part of dJ/dp (R,).
        """
        R = lam.shape[0]
        P = jac[0][0].shape[0]
        rep = R // P
        n_u, h, K = self.n_u, self.h, self.K

        def pick(a, k):
            return np.repeat(a[:, k], rep, axis=0) if rep > 1 else a[:, k]

        def st(a):
            return np.repeat(a, rep, axis=0) if rep > 1 else a

        p = st(p)
        sp = (h * p)[:, None]
        dU_grid = np.zeros((R, K, n_u)) if Lu is None else st(Lu).copy()
        dU_mid = np.zeros((R, K - 1, n_u))
        dp = np.zeros(R)
        if Lx is not None:
            lam = lam + st(Lx[:, -1])
        for k in range(K - 2, -1, -1):
            _, _, _, _, k1, k2, k3, k4 = (st(a) for a in stages[k])
            a = lam
            xb = a.copy()
            kb4 = a * sp / 6.0
            kb3 = a * sp / 3.0
            kb2 = a * sp / 3.0
            kb1 = a * sp / 6.0
            dp += h / 6.0 * np.einsum("px,px->p", a, k1 + 2 * k2 + 2 * k3 + k4)
            X4b = np.einsum("pij,pi->pj", pick(jac[3][0], k), kb4)
            dU_grid[:, k + 1] += np.einsum("pij,pi->pj", pick(jac[3][1], k), kb4)
            xb += X4b
            kb3 += sp * X4b
            dp += h * np.einsum("px,px->p", X4b, k3)
            X3b = np.einsum("pij,pi->pj", pick(jac[2][0], k), kb3)
            dU_mid[:, k] += np.einsum("pij,pi->pj", pick(jac[2][1], k), kb3)
            xb += X3b
            kb2 += 0.5 * sp * X3b
            dp += 0.5 * h * np.einsum("px,px->p", X3b, k2)
            X2b = np.einsum("pij,pi->pj", pick(jac[1][0], k), kb2)
            dU_mid[:, k] += np.einsum("pij,pi->pj", pick(jac[1][1], k), kb2)
            xb += X2b
            kb1 += 0.5 * sp * X2b
            dp += 0.5 * h * np.einsum("px,px->p", X2b, k1)
            xb += np.einsum("pij,pi->pj", pick(jac[0][0], k), kb1)
            dU_grid[:, k] += np.einsum("pij,pi->pj", pick(jac[0][1], k), kb1)
            lam = xb + (st(Lx[:, k]) if Lx is not None else 0.0)
        dU = _apply_transpose(self._interp_grid, dU_grid, self.nodes) + \
            _apply_transpose(self._interp_mid, dU_mid, self.nodes)
        return dU, dp

    def terminal_and_jacobian(self, y):
        """Terminal violation S (k,) and its exact Jacobian dS/dy (k, n_vars): one backward
        sweep per component, all in one batch (for the final SQP with S = 0 explicit)."""
        U, p = self.unpack(np.asarray(y, dtype=float)[None])
        xs, ug, um, stages = self._forward(U, p, keep_stages=True)
        S, dS = self._terminal(xs[:, -1])
        jac = self._stage_jacobians(stages, ug, um)
        lam = dS[0]                                    # (k, 2n): one costate per component
        dU, dp = self._backward(stages, jac, p, lam)
        self.counters["gradient"] += 1
        return S[0], np.concatenate([dU.reshape(lam.shape[0], -1), dp[:, None]], axis=1)

    def final_postures(self, Y, iterations=200):
        """For an end-effector target: the posture q* nearest to the final posture each design
        of Y reaches that puts the end effector on the target (P, n) (batched
        Levenberg-Marquardt from that posture), or None for a 'state' terminal.

        The constrained SQP states the terminal conditions on that branch in joint space,
        q(1) = q*, q'(1) = 0: the same target, but regular where the target is a singular
        posture (the stretched arm of eq. 4.7, where the position rows of phi lose rank and a
        zero end-effector velocity leaves one joint-rate combination free)."""
        t = self.terminal
        if t.kind != "end_effector":
            return None
        U, p = self.unpack(Y)
        xs, _, _, _ = self._forward(U, p)
        n, d = self.n_q, t.target.size
        q = np.where(np.isfinite(xs[:, -1, :n]), xs[:, -1, :n], 0.0)
        for c in self.path_constraints:   # start inside the joint limits (eq. 4.22): the
            if c.index < n:               # branch found is then the one that respects them
                q[:, c.index] = np.clip(q[:, c.index], c.lower, c.upper)
        zeros = np.zeros_like(q)
        for _ in range(int(iterations)):
            pos, _, dpos, _ = self.model.end_effector_state(np.hstack([q, zeros]), self.params)
            r = pos[:, :d] - t.target
            norm = np.sqrt(np.sum(r * r, axis=1))
            if norm.max() < 1e-14:
                break
            J = dpos[:, :d, :n]
            damping = np.maximum(norm, 1e-12)[:, None, None] * np.eye(n)
            JtJ = np.einsum("pdi,pdj->pij", J, J) + damping
            q = q - np.linalg.solve(JtJ, np.einsum("pdi,pd->pi", J, r)[..., None])[..., 0]
        return q

    def _rest_terminal(self, xK, posture):
        """S = (q - q*, q') and dS/dx = [I 0]: the joint-space terminal conditions at rest
        (activation states, where the model has them, are free)."""
        n = self.n_q
        S = np.concatenate([xK[:, :n] - posture, xK[:, n:2 * n]], axis=1)
        return S, np.broadcast_to(np.eye(self.n_x)[:2 * n], (xK.shape[0], 2 * n, self.n_x))

    def path_excess(self, x):
        """Largest excess of the states ``x`` (..., 2n) over the path constraints' bounds
        lower <= x_i <= upper (0 when all hold; eq. 4.22 as a bound, not its penalty)."""
        x = np.asarray(x, dtype=float)
        excess = 0.0
        for c in self.path_constraints:
            xi = x[..., c.index]
            excess = max(excess, float(np.max(np.maximum(c.lower - xi, xi - c.upper))))
        return excess

    def inequality(self, y):
        """No explicit inequality constraints: the path constraints are penalised in J and the
        final time is bounded (eq. 4.12) by the variable bounds."""
        return np.zeros(0)

    def inequality_jacobian(self, y):
        return np.zeros((0, self.n_vars))

    # ---- reporting ------------------------------------------------------------------------
    def evaluate(self, y):
        """Cost, its parts and the trajectory of one design."""
        U, p = self.unpack(np.asarray(y, dtype=float)[None])
        xs, ug, _, _ = self._forward(U, p)
        J, S, L = self._cost_parts(U, p, xs, ug)
        path = 0.0
        for c in self.path_constraints:
            xi = xs[0, :, c.index]
            path = max(path, float(np.max(np.maximum((xi - c.lower) * (xi - c.upper), 0.0))))
        du = self._control_rates(U, p)[0]
        with np.errstate(all="ignore"):
            terms = self.goals.terms(p[0], xs[0], ug[0], du, self.tau, self.trapezoid)
        return Evaluation(cost=float(J[0]), final_time=float(p[0]),
                          terminal_violation=float(np.sqrt(np.sum(S[0] ** 2))),
                          path_violation=path, tau=self.tau.copy(), x=xs[0], u=ug[0],
                          terms=terms)


def _interpolation(nodes, tau):
    """Indices and weights of the linear interpolation (eq. 3.25) at normalised times tau."""
    s = np.clip(tau, 0.0, 1.0) * (nodes - 1)
    k = np.minimum(np.floor(s).astype(int), nodes - 2)
    return k, s - k


def _apply(interp, U):
    k, w = interp
    return U[:, k, :] * (1 - w)[None, :, None] + U[:, k + 1, :] * w[None, :, None]


def _apply_transpose(interp, G, nodes):
    """Adjoint of :func:`_apply`: gradient at interpolation points -> gradient at nodes."""
    k, w = interp
    P, _, m = G.shape
    out = np.zeros((P, nodes, m))
    np.add.at(out, (slice(None), k), G * (1 - w)[None, :, None])
    np.add.at(out, (slice(None), k + 1), G * w[None, :, None])
    return out
