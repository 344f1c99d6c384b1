"""The optimal control problem in direct form (thesis sections 3.2, 3.5, 4.1.1, 4.2.1).

Design variables y = {u(tau_0), ..., u(tau_{N-1}), p}: the controls at N nodes evenly spaced
in normalised time tau = t / p, linearly interpolated between nodes (eq. 3.25), and the final
time p (eq. 4.12). The state equations are integrated in tau, dx/dtau = p f(x, u), by the
classical fourth-order Runge-Kutta method on a fixed grid of K points (a fixed number of steps
per control interval), for a whole population at once.

The terminal conditions are freed into a penalty (eq. 3.26, 4.9-4.11),

    J = w_t p^k  +  p int_0^1 w_r zeta(x, u) dtau  +  rho S^T S  +  p int_0^1 rho_c sum max(0, g)^2 dtau

with S the terminal violation (end-effector position and velocity phi (eq. 4.6) minus the
target, or the state minus a target state), zeta the joint-reaction stress (eq. 4.26 or the
squared form of the Appendix A.2.2 listing) and g the path inequality constraints such as the
elbow limit (x2 - pi) x2 <= 0 (eq. 4.22), integrated by the trapezoidal rule on the grid.

Gradients dJ/du at the nodes and dJ/dp come from the costate method (eq. 3.27-3.32, 4.14-4.19,
4.30-4.33) in its discrete form: one forward and one backward pass through the very RK4 steps
used to evaluate J, with the model's exact symbolic Jacobians, so the gradient is exact for the
discretised problem.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from arm_model.errors import ModelError


class ProblemError(ValueError):
    """An optimal control problem that cannot be set up (bad bounds, sizes, names)."""


@dataclass
class Terminal:
    """Terminal conditions: ``kind`` 'end_effector' (target position ``target`` (2 or 3) and
    zero end-effector velocity, eq. 4.6-4.7) or 'state' (target state, 2n values; NaN entries
    are free)."""

    kind: str
    target: np.ndarray
    weight: float = 1000.0   # rho of eq. 4.9
    rest: str = "end_effector"   # 'end_effector': phi's velocity rows (eq. 4.6); 'joints': q' = 0
    posture: np.ndarray | None = None   # a posture that meets the target (end_effector), if known


@dataclass
class ReactionCost:
    """Joint-reaction stress zeta (eq. 4.26) on the named joints, in their distal frames.

    ``form='listing'``: mu1 (|A1| - A1)^2 + mu2 A2^2 + ... as in the Appendix A.2.2 listing
    (weights 1e-5, 4e-5, 1.5e-5, 1e-4); ``form='linear'``: eq. 4.26,
    mu1 (|A1| - A1)/2 + mu2 |A2| + ... (the shear taken in magnitude: eq. 4.26 as printed has
    it signed, which is unbounded below as a cost)."""

    joints: list
    weights: list           # per joint (tension weight, shear weight)
    form: str = "listing"


@dataclass
class Objective:
    final_time_weight: float = 1.0
    final_time_power: int = 1      # 1: int_0^tf dt (eq. 4.20); 2: p^2 (eq. 4.11)
    reaction_weight: float = 0.0
    reaction: ReactionCost | None = None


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
    reaction_cost: float
    path_violation: float
    tau: np.ndarray
    x: np.ndarray
    u: np.ndarray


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
                 control_resolution=0.1, time_resolution=0.01, name="problem"):
        self.model = model
        self.name = name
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
        self.terminal = terminal
        self._check_terminal()
        self.objective = objective or Objective()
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
        if self.objective.reaction is not None:
            names = model.joints
            missing = [j for j in self.objective.reaction.joints if j not in names]
            if missing:
                raise ProblemError(f"unknown joints {missing} for the reaction cost; model "
                                   f"joints: {names}")
            self._reaction_index = [names.index(j) for j in self.objective.reaction.joints]
        self.counters = {"cost": 0, "gradient": 0}

    def __getstate__(self):
        """Pickled without the per-process caches (transcriptions and their compiled NLPs,
        direct_hybrid.transcription_for): a worker builds its own."""
        state = dict(self.__dict__)
        state.pop("_transcriptions", None)
        return state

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
            k1 = self._f(x, ug[:, k])
            X2 = x + 0.5 * sp * k1
            k2 = self._f(X2, um[:, k])
            X3 = x + 0.5 * sp * k2
            k3 = self._f(X3, um[:, k])
            X4 = x + sp * k3
            k4 = self._f(X4, ug[:, k + 1])
            if keep_stages:
                stages.append((x.copy(), X2, X3, X4, k1, k2, k3, k4))
            x = x + (sp / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        xs[:, -1] = x
        return xs, ug, um, stages

    def _terminal(self, xK):
        """Violation S (P, k) and dS/dx (P, k, 2n) at the final state."""
        t = self.terminal
        if t.kind == "end_effector":
            d = t.target.size
            pos, vel, dpos, dvel = self.model.end_effector_state(xK, self.params)
            if t.rest == "joints":
                # at rest in every joint: at a singular target (the arm stretched, eq. 4.7)
                # a zero end-effector velocity leaves one joint-rate combination free
                n = self.n_q
                vel = xK[:, n:2 * n]
                dvel = np.broadcast_to(np.eye(self.n_x)[n:2 * n], (xK.shape[0], n, self.n_x))
                S = np.concatenate([pos[:, :d] - t.target, vel], axis=1)
                dS = np.concatenate([dpos[:, :d], dvel], axis=1)
            else:
                S = np.concatenate([pos[:, :d] - t.target, vel[:, :d]], axis=1)
                dS = np.concatenate([dpos[:, :d], dvel[:, :d]], axis=1)
        else:
            mask = ~np.isnan(t.target)
            S = (xK - np.nan_to_num(t.target))[:, mask]
            dS = np.broadcast_to(np.eye(self.n_x)[mask], (xK.shape[0],) + (mask.sum(),
                                                                          self.n_x))
        return S, dS

    def _running(self, x, u, with_gradient=False, include_path=True):
        """Running cost L(x, u) per point (B,), optionally with dL/dx (B, 2n), dL/du (B, m)."""
        B = x.shape[0]
        L = np.zeros(B)
        Lx = np.zeros((B, self.n_x)) if with_gradient else None
        Lu = np.zeros((B, self.n_u)) if with_gradient else None
        obj = self.objective
        if obj.reaction is not None and obj.reaction_weight:
            rc = obj.reaction
            if with_gradient:
                R, dRdx, dRdu = self.model.joint_reaction_jacobians(x, u, self.params)
            else:
                R = self.model.joint_reactions(x, u, self.params)
            for (j, (w_tension, w_shear)) in zip(self._reaction_index, rc.weights):
                axial, shear = R[:, j, 0], R[:, j, 1]
                if rc.form == "listing":
                    t = np.abs(axial) - axial
                    L += obj.reaction_weight * (w_tension * t * t + w_shear * shear * shear)
                    if with_gradient:
                        da = obj.reaction_weight * w_tension * 2 * t * (np.sign(axial) - 1)
                        ds = obj.reaction_weight * w_shear * 2 * shear
                else:
                    L += obj.reaction_weight * (w_tension * 0.5 * (np.abs(axial) - axial)
                                                + w_shear * np.abs(shear))
                    if with_gradient:
                        da = obj.reaction_weight * w_tension * 0.5 * (np.sign(axial) - 1)
                        ds = obj.reaction_weight * w_shear * np.sign(shear)
                if with_gradient:
                    Lx += da[:, None] * dRdx[:, j, 0] + ds[:, None] * dRdx[:, j, 1]
                    Lu += da[:, None] * dRdu[:, j, 0] + ds[:, None] * dRdu[:, j, 1]
        for c in (self.path_constraints if include_path else ()):
            xi = x[:, c.index]
            g = (xi - c.lower) * (xi - c.upper)
            viol = np.maximum(g, 0.0)
            L += self.path_weight * viol * viol
            if with_gradient:
                Lx[:, c.index] += self.path_weight * 2 * viol * (2 * xi - c.lower - c.upper)
        return L, Lx, Lu

    def _cost_parts(self, U, p, xs, ug):
        S, _ = self._terminal(xs[:, -1])
        L, _, _ = self._running(xs.reshape(-1, self.n_x), ug.reshape(-1, self.n_u))
        L = L.reshape(U.shape[0], self.K)
        return self._assemble(p, S, L), S, L

    def _assemble(self, p, S, L, terminal_weight=None):
        """J from the final times p, terminal violations S and running costs L on the grid."""
        obj = self.objective
        if terminal_weight is None:
            terminal_weight = self.terminal.weight
        time_term = obj.final_time_weight * p ** obj.final_time_power
        return (time_term + p * (L @ self.trapezoid)
                + terminal_weight * np.sum(S * S, axis=1))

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
            L, _, _ = self._running(xs.reshape(-1, self.n_x), ug.reshape(-1, self.n_u))
            f = self._assemble(p, S, L.reshape(U.shape[0], self.K), terminal_weight=0.0)
        self.counters["cost"] += U.shape[0]
        bad = ~(np.isfinite(f) & np.all(np.isfinite(S), axis=1))
        return np.where(bad, 1e12, f), np.where(bad[:, None], 1e6, S)

    def _sweeps(self, Y, terminal_jacobian, posture=None):
        U, p = self.unpack(Y)
        P = U.shape[0]
        xs, ug, um, stages = self._forward(U, p, keep_stages=True)
        obj = self.objective
        n_x, n_u, K = self.n_x, self.n_u, self.K
        weight = 0.0 if terminal_jacobian else self.terminal.weight
        with np.errstate(all="ignore"):
            S, dS = (self._terminal(xs[:, -1]) if posture is None
                     else self._rest_terminal(xs[:, -1], posture))
            Lg, Lx, Lu = self._running(xs.reshape(-1, n_x), ug.reshape(-1, n_u), True)
            Lg = Lg.reshape(P, K)
            J = self._assemble(p, S, Lg, terminal_weight=weight)
        self.counters["cost"] += P
        self.counters["gradient"] += P
        J = np.where(np.isfinite(J), J, 1e12)
        Lx = Lx.reshape(P, K, n_x) * (p[:, None, None] * self.trapezoid[None, :, None])
        Lu = Lu.reshape(P, K, n_u) * (p[:, None, None] * self.trapezoid[None, :, None])
        dp = obj.final_time_weight * obj.final_time_power * p ** (obj.final_time_power - 1)
        dp = dp + Lg @ self.trapezoid
        lam = 2 * weight * np.einsum("pk,pkx->px", S, dS)   # eq. 4.19
        with np.errstate(all="ignore"):   # a diverged trajectory's gradient is dropped below
            jac = self._stage_jacobians(stages, ug, um)
            dU, dp_sweep = self._backward(stages, jac, p, lam, Lx, Lu)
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

    def local_search_batch(self, Y, iterations, life="constrained"):
        """``iterations`` SQP iterations for every row of Y at once: the "life" of the
        chromosomes in the hybrid GA-SQP (section 3.6.4). ``life='constrained'``: with the
        terminal conditions explicit (arm_optimizer.constrained_sqp), the fitness of the
        mature individual still the penalised J (eq. 4.35); ``'penalised'``: on J itself
        (arm_optimizer.batch_sqp)."""
        from .batch_sqp import BatchSQPResult, batch_sqp
        from .constrained_sqp import constrained_sqp

        if life == "penalised":
            return batch_sqp(self, Y, max_iterations=iterations)
        if life != "constrained":
            raise ProblemError(f"unknown SQP life {life!r} (constrained or penalised)")
        r = constrained_sqp(self, Y, max_iterations=iterations)
        cost = self.penalised_cost(r.Y)
        return BatchSQPResult(Y=r.Y, cost=cost, iterations=r.iterations,
                              cost_evaluations=r.cost_evaluations + len(cost),
                              gradient_evaluations=r.gradient_evaluations)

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
        reaction = 0.0
        if self.objective.reaction is not None and self.objective.reaction_weight:
            Lr, _, _ = self._running(xs[0], ug[0], include_path=False)
            reaction = float(p[0] * (Lr @ self.trapezoid))
        return Evaluation(cost=float(J[0]), final_time=float(p[0]),
                          terminal_violation=float(np.sqrt(np.sum(S[0] ** 2))),
                          reaction_cost=reaction, path_violation=path,
                          tau=self.tau.copy(), x=xs[0], u=ug[0])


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
