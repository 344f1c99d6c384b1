"""A bound-constrained SQP stepping a whole population at once.

For min J(y) subject to l <= y <= u, each SQP iteration solves the quadratic subproblem
min g^T d + 1/2 d^T B d on the bounds by an active-set step (variables at a bound whose
gradient points outward are held, the rest take the quasi-Newton step), followed by a
projected backtracking (Armijo) line search and a damped BFGS update of B (section 3.6.1,
the Lagrange-Newton (SQP) method with the bounds as the only constraints; path and terminal
constraints of the optimal control problems are in J as penalties).

Every individual has its own B and line search, but the cost and gradient evaluations of all
individuals at one iteration are a single batched call (``problem.penalised_cost(Y)``,
``problem.cost_and_gradient_batch(Y)``), which is what makes the hybrid GA-SQP affordable:
integrating 80 trajectories as one array costs little more than integrating one.
Variables are scaled to the unit box for conditioning.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class BatchSQPResult:
    Y: np.ndarray          # (P, n) final points
    cost: np.ndarray       # (P,)
    iterations: np.ndarray  # (P,) SQP iterations taken by each individual
    cost_evaluations: int
    gradient_evaluations: int


def batch_sqp(problem, Y, max_iterations=10, gtol=1e-7, max_halvings=40):
    """Up to ``max_iterations`` SQP iterations for every row of ``Y`` (P, n)."""
    lo, hi = problem.lower, problem.upper
    span = hi - lo
    Z = np.clip((np.atleast_2d(np.asarray(Y, dtype=float)) - lo) / span, 0.0, 1.0)
    P, n = Z.shape

    def cost_grad(Zs):
        J, g = problem.cost_and_gradient_batch(lo + Zs * span)
        return J, g * span

    n_cost = n_grad = 0
    J, G = cost_grad(Z)
    n_cost += P
    n_grad += P
    B = np.broadcast_to(np.eye(n), (P, n, n)).copy()
    scale = np.maximum(np.abs(G).max(axis=1), 1e-12)
    B *= scale[:, None, None]     # first step of about unit size in the scaled box
    iterations = np.zeros(P, dtype=int)
    active_rows = np.ones(P, dtype=bool)
    last_alpha = np.ones(P)   # the next line search starts near the last accepted step
    for _ in range(int(max_iterations)):
        rows = np.nonzero(active_rows)[0]
        if rows.size == 0:
            break
        z, g, b, j = Z[rows], G[rows], B[rows], J[rows]
        held = ((z <= 0.0) & (g > 0)) | ((z >= 1.0) & (g < 0))
        free = ~held
        pg = np.where(free, g, 0.0)
        done = np.abs(pg).max(axis=1) < gtol
        # active-set QP step: identity rows/cols for held variables
        bm = b * (free[:, :, None] & free[:, None, :])
        bm[:, np.arange(n), np.arange(n)] += held
        try:
            d = -np.linalg.solve(bm, pg[..., None])[..., 0]
        except np.linalg.LinAlgError:
            d = -pg / np.maximum(np.abs(np.diagonal(b, axis1=1, axis2=2)), 1e-12)
        slope = np.einsum("pi,pi->p", pg, d)
        bad = ~(slope < 0) | ~np.all(np.isfinite(d), axis=1)
        if bad.any():   # not a descent direction: restart from steepest descent
            d[bad] = -pg[bad] / scale[rows[bad], None]
            b[bad] = np.eye(n) * scale[rows[bad], None, None]
        alpha = np.minimum(1.0, 4.0 * last_alpha[rows])
        accepted = np.zeros(rows.size, dtype=bool)
        z_new, j_new = z.copy(), j.copy()
        searching = ~done
        for _ in range(max_halvings):
            idx = np.nonzero(searching & ~accepted)[0]
            if idx.size == 0:
                break
            trial = np.clip(z[idx] + alpha[idx, None] * d[idx], 0.0, 1.0)
            jt = problem.penalised_cost(lo + trial * span)
            n_cost += idx.size
            ok = jt <= j[idx] + 1e-4 * np.einsum("pi,pi->p", g[idx], trial - z[idx])
            ok &= np.isfinite(jt)
            acc = idx[ok]
            z_new[acc], j_new[acc] = trial[ok], jt[ok]
            accepted[acc] = True
            alpha[idx[~ok]] *= 0.5
        moved = np.nonzero(accepted)[0]
        iterations[rows[moved]] += 1
        last_alpha[rows[moved]] = alpha[moved]
        stop = np.zeros(rows.size, dtype=bool)
        stop[done] = True
        stop[searching & ~accepted] = True   # no decrease found: a (local) optimum
        if moved.size:
            j_g, g_new = cost_grad(z_new[moved])
            n_cost += moved.size
            n_grad += moved.size
            s = z_new[moved] - z[moved]
            yk = g_new - g[moved]
            b[moved] = damped_bfgs(b[moved], s, yk)
            z[moved], g[moved], j[moved] = z_new[moved], g_new, j_g
            tiny = np.abs(s).max(axis=1) < 1e-12
            stop[moved[tiny]] = True
        Z[rows], G[rows], B[rows], J[rows] = z, g, b, j
        active_rows[rows[stop]] = False
    return BatchSQPResult(Y=lo + Z * span, cost=J, iterations=iterations,
                          cost_evaluations=n_cost, gradient_evaluations=n_grad)


def damped_bfgs(B, s, y):
    """BFGS updates of a batch of matrices B (P, n, n) with steps s and gradient changes y
    (P, n), Powell-damped so that every B stays positive definite; returns the new B."""
    bs = np.einsum("pij,pj->pi", B, s)
    sbs = np.einsum("pi,pi->p", s, bs)
    sy = np.einsum("pi,pi->p", s, y)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        theta = np.where(sy >= 0.2 * sbs, 1.0, 0.8 * sbs / np.maximum(sbs - sy, 1e-300))
    r = theta[:, None] * y + (1 - theta)[:, None] * bs
    sr = np.einsum("pi,pi->p", s, r)
    upd = (sbs > 1e-300) & (sr > 1e-300)
    B = B.copy()
    B[upd] += (np.einsum("pi,pj->pij", r[upd], r[upd]) / sr[upd, None, None]
               - np.einsum("pi,pj->pij", bs[upd], bs[upd]) / sbs[upd, None, None])
    return B
