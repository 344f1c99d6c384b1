"""SQP with the terminal conditions as explicit equality constraints, for a batch of designs.

    min f(y)   subject to   S(y) = 0,   l <= y <= u

(the optimal control problem of section 3.2 before the terminal conditions are freed into a
penalty, eq. 3.26). Each iteration is the Lagrange-Newton (SQP) step of section 3.6.1: the
quadratic subproblem

    min g^T d + 1/2 d^T B d   subject to   A d = -S,   l <= y + d <= u

is solved by a primal-dual interior-point method (box_equality_qp), which also gives the
multipliers lambda of the terminal conditions (the discrete counterpart of the costate's
terminal value nu, eq. 4.19). The step is taken with a backtracking line search on the l1 merit
function f + nu |S|_1 (nu by Powell's rule from the multipliers), and B is a Powell-damped BFGS
approximation of the Lagrangian's Hessian, restarted once when a line search fails.

Unlike the penalised problem, whose optimum misses the terminal conditions by an amount set by
the penalty weight (about 1e-3 for the planar manoeuvre at rho = 1000, worth 0.04 s of final
time), this meets them to the tolerance. All designs of the batch step together: one batched
simulation and costate sweep (``problem.objective_terminal_gradients``) per iteration and one
batched simulation per line-search trial (``problem.objective_and_terminal``). Variables are
scaled to the unit box.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch_sqp import damped_bfgs

TRIALS = 4      # step lengths tried together per line-search round: alpha, alpha/2, ...


@dataclass
class ConstrainedSQPResult:
    Y: np.ndarray            # (P, n) final points
    objective: np.ndarray    # (P,) f at the final points
    violation: np.ndarray    # (P,) |S| at the final points
    multipliers: np.ndarray  # (P, k) lambda of the terminal conditions
    iterations: np.ndarray   # (P,) iterations taken
    converged: np.ndarray    # (P,) bool: KKT conditions met to the tolerances
    cost_evaluations: int
    gradient_evaluations: int


def constrained_sqp(problem, Y, max_iterations=200, constraint_tol=1e-7, kkt_tol=1e-7,
                    max_rounds=6, posture=None, trace=None):
    """SQP iterations for every row of ``Y`` (P, n) until the KKT conditions hold (|S|_inf <=
    ``constraint_tol`` and the projected Lagrangian gradient <= ``kkt_tol`` in the unit box)
    or ``max_iterations``."""
    lo, hi = problem.lower, problem.upper
    span = hi - lo
    Z = np.clip((np.atleast_2d(np.asarray(Y, dtype=float)) - lo) / span, 0.0, 1.0)
    P, n = Z.shape

    if posture is None and hasattr(problem, "final_postures"):
        posture = problem.final_postures(lo + Z * span)

    def first_order(Zs, rows):
        f, g, S, A = problem.objective_terminal_gradients(
            lo + Zs * span, posture=None if posture is None else posture[rows])
        return f, g * span, S, A * span[None, None, :]

    def values(Zs, rows):
        return problem.objective_and_terminal(
            lo + Zs * span, posture=None if posture is None else posture[rows])

    F, G, S, A = first_order(Z, np.arange(P))
    k = S.shape[1]
    n_cost = n_grad = P
    B = np.broadcast_to(np.eye(n), (P, n, n)).copy()
    B *= np.maximum(np.abs(G).max(axis=1), 1e-8)[:, None, None]
    lam = np.zeros((P, k))
    nu = np.full(P, 1.0)
    last_alpha = np.full(P, 1.0)
    fresh = np.zeros(P, dtype=bool)   # B was just restarted after a failed line search
    iterations = np.zeros(P, dtype=int)
    converged = np.zeros(P, dtype=bool)
    running = np.ones(P, dtype=bool)
    for _ in range(int(max_iterations)):
        rows = np.nonzero(running)[0]
        if rows.size == 0:
            break
        z, g, s, a, b, lm = Z[rows], G[rows], S[rows], A[rows], B[rows], lam[rows]
        # the quadratic subproblem on the box: d in [-z, 1 - z], A d = -S
        d, lm_new, qp_ok = box_equality_qp(b, g, a, -s, -z)
        finite = np.all(np.isfinite(d), axis=1) & np.all(np.isfinite(lm_new), axis=1)
        d[~finite], lm_new[~finite] = 0.0, lm[~finite]
        R = rows.size
        # KKT: feasible and the subproblem's step vanishes
        ok = (np.abs(s).max(axis=1) <= constraint_tol) & (np.abs(d).max(axis=1) <= kkt_tol)
        converged[rows[ok]] = True
        # l1 merit f + nu |S|_1 and its directional derivative along the SQP step
        # nu: Powell's rule (above the multipliers, relaxing towards them so that one wild
        # estimate does not freeze the steps; an unsolved subproblem's multipliers do not
        # count), and large enough for a descent direction (Nocedal & Wright eq. 18.36)
        c1 = np.abs(s).sum(axis=1)
        lam_max = np.where(qp_ok, 1.1 * np.abs(lm_new).max(axis=1), 0.0)
        curv = np.maximum(np.einsum("pi,pij,pj->p", d, b, d), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            nu_req = np.where(c1 > 0, (np.einsum("pn,pn->p", g, d) + 0.5 * curv)
                              / (0.9 * c1), 0.0)
        nu_r = np.maximum.reduce([lam_max, 0.5 * (nu[rows] + lam_max), nu_req,
                                  np.full(R, 1e-6)])
        phi = F[rows] + nu_r * c1
        slope = np.einsum("pn,pn->p", g, d) - nu_r * c1
        search = ~ok & finite & (np.abs(d).max(axis=1) > 1e-14)
        # backtracking, TRIALS step lengths per row in one batched simulation per round
        alpha = np.minimum(1.0, 4.0 * last_alpha[rows])
        accepted = np.zeros(R, dtype=bool)
        z_new = z.copy()
        ladder = 0.5 ** np.arange(TRIALS)
        for _ in range(max_rounds):
            idx = np.nonzero(search & ~accepted)[0]
            if idx.size == 0:
                break
            al = alpha[idx, None] * ladder[None, :]                     # (r, TRIALS)
            trial = np.clip(z[idx, None, :] + al[..., None] * d[idx, None, :], 0.0, 1.0)
            ft, st = values(trial.reshape(-1, n), np.repeat(rows[idx], TRIALS))
            n_cost += trial.shape[0] * TRIALS
            phit = (ft + np.repeat(nu_r[idx], TRIALS) * np.abs(st).sum(axis=1)).reshape(
                idx.size, TRIALS)
            good = phit <= phi[idx, None] + 1e-4 * al * np.minimum(slope[idx], 0.0)[:, None]
            good &= np.isfinite(phit)
            hit = good.any(axis=1)
            first = np.argmax(good, axis=1)                             # the longest good step
            rows_hit = idx[hit]
            z_new[rows_hit] = trial[hit, first[hit]]
            alpha[rows_hit] = al[hit, first[hit]]
            accepted[rows_hit] = True
            alpha[idx[~hit]] *= 0.5 ** TRIALS
        last_alpha[rows[accepted]] = alpha[accepted]
        if trace is not None:   # per iteration: rows, step lengths (0: rejected), |S|, f
            trace.append((rows.copy(), np.where(accepted, alpha, 0.0),
                          np.abs(s).max(axis=1), F[rows].copy(), nu_r.copy()))
        # a failed line search restarts the quasi-Newton matrix once; twice in a row: stop
        failed = search & ~accepted
        retry = failed & ~fresh[rows]
        if retry.any():
            b[retry] = np.eye(n) * np.maximum(np.abs(g[retry]).max(axis=1), 1e-8)[:, None, None]
            last_alpha[rows[retry]] = 1.0
        fresh[rows] = retry
        stop = ok | ~finite | (failed & ~retry) | ~search
        moved = np.nonzero(accepted)[0]
        nu[rows] = nu_r
        if moved.size:
            f1, g1, s1, a1 = first_order(z_new[moved], rows[moved])
            n_cost += moved.size
            n_grad += moved.size
            lmm = lm_new[moved]
            step = z_new[moved] - z[moved]
            yk = (g1 + np.einsum("pk,pkn->pn", lmm, a1)
                  - g[moved] - np.einsum("pk,pkn->pn", lmm, a[moved]))
            b[moved] = damped_bfgs(b[moved], step, yk)
            z[moved], g[moved], s[moved], a[moved] = z_new[moved], g1, s1, a1
            F[rows[moved]] = f1
            lm[moved] = lmm
            iterations[rows[moved]] += 1
            stop[moved] = False
            tiny = np.abs(step).max(axis=1) < 1e-13
            stop[moved[tiny]] = True
        Z[rows], G[rows], S[rows], A[rows], B[rows], lam[rows] = z, g, s, a, b, lm
        running[rows[stop]] = False
    return ConstrainedSQPResult(Y=lo + Z * span, objective=F,
                                violation=np.sqrt(np.sum(S * S, axis=1)), multipliers=lam,
                                iterations=iterations, converged=converged,
                                cost_evaluations=n_cost, gradient_evaluations=n_grad)


def box_equality_qp(B, g, A, b, lower, iterations=60, tol=1e-10):
    """min 1/2 d^T B d + g^T d  subject to  A d = b,  lower <= d <= lower + 1, for a batch
    (B (R, n, n) positive definite, g (R, n), A (R, k, n), b (R, k), lower (R, n)), by a
    primal-dual interior-point method (Mehrotra predictor-corrector) on w = d - lower in
    [0, 1]^n. Returns d (R, n), the multipliers lambda (R, k) with B d + g + A^T lambda = the
    bound multipliers, and whether each subproblem converged (an infeasible linearisation
    returns its least-infeasible interior iterate)."""
    R, n = g.shape
    k = b.shape[1]
    c = g + np.einsum("rij,rj->ri", B, lower)
    bp = b - np.einsum("rkn,rn->rk", A, lower)
    w = np.full((R, n), 0.5)
    y = np.zeros((R, k))
    s0 = np.ones((R, n))
    s1 = np.ones((R, n))
    done = np.zeros(R, dtype=bool)
    failed = ~(np.all(np.isfinite(B), axis=(1, 2)) & np.all(np.isfinite(g), axis=1)
               & np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(b), axis=1))
    done |= failed
    if failed.any():
        B, g, A, b = (np.where(failed[(slice(None),) + (None,) * (a.ndim - 1)], 0.0, a)
                      for a in (B, g, A, b))
        B = B + failed[:, None, None] * np.eye(n)
    At = np.swapaxes(A, 1, 2)
    scale = 1.0 + np.abs(c).max(axis=1)
    for _ in range(iterations):
        act = np.nonzero(~done)[0]
        if act.size == 0:
            break
        Ba, Aa, Ata = B[act], A[act], At[act]
        wa, ya, s0a, s1a = w[act], y[act], s0[act], s1[act]
        v = 1.0 - wa
        rd = (np.einsum("rij,rj->ri", Ba, wa) + c[act] - np.einsum("rnk,rk->rn", Ata, ya)
              - s0a + s1a)
        rp = bp[act] - np.einsum("rkn,rn->rk", Aa, wa)
        mu = (np.einsum("rn,rn->r", wa, s0a) + np.einsum("rn,rn->r", v, s1a)) / (2 * n)
        fin = ((np.abs(rd).max(axis=1) <= tol * scale[act]) & (np.abs(rp).max(axis=1) <= tol)
               & (mu <= tol))
        done[act[fin]] = True
        K = np.zeros((act.size, n + k, n + k))
        K[:, :n, :n] = Ba
        K[:, np.arange(n), np.arange(n)] += s0a / wa + s1a / v
        K[:, :n, n:] = -Ata
        K[:, n:, :n] = Aa
        K[:, n + np.arange(k), n + np.arange(k)] = -1e-14

        def newton(sig_mu, dw_aff=None, ds0_aff=None, ds1_aff=None):
            # complementarity targets w s0 = sig_mu, (1 - w) s1 = sig_mu (+ Mehrotra terms)
            t0 = sig_mu[:, None] - wa * s0a
            t1 = sig_mu[:, None] - v * s1a
            if dw_aff is not None:
                t0 = t0 - dw_aff * ds0_aff
                t1 = t1 + dw_aff * ds1_aff
            rhs = np.concatenate([-rd + t0 / wa - t1 / v, rp], axis=1)
            sol = _solve_rows(K, rhs)
            dw, dy = sol[:, :n], sol[:, n:]
            ds0 = (t0 - s0a * dw) / wa
            ds1 = (t1 + s1a * dw) / v
            return dw, dy, ds0, ds1

        def step_to_boundary(dw, ds0, ds1, frac=1.0):
            with np.errstate(divide="ignore", invalid="ignore"):
                ratios = np.concatenate([np.where(dw < 0, -wa / dw, np.inf),
                                         np.where(dw > 0, v / dw, np.inf),
                                         np.where(ds0 < 0, -s0a / ds0, np.inf),
                                         np.where(ds1 < 0, -s1a / ds1, np.inf)], axis=1)
            return np.minimum(1.0, frac * ratios.min(axis=1))

        with np.errstate(all="ignore"):
            dw, dy, ds0, ds1 = newton(np.zeros(act.size))
            a_aff = step_to_boundary(dw, ds0, ds1)
            mu_aff = (np.einsum("rn,rn->r", wa + a_aff[:, None] * dw, s0a + a_aff[:, None] * ds0)
                      + np.einsum("rn,rn->r", v - a_aff[:, None] * dw,
                                  s1a + a_aff[:, None] * ds1)) / (2 * n)
            sigma = (mu_aff / np.maximum(mu, 1e-300)) ** 3
            dw, dy, ds0, ds1 = newton(np.clip(sigma, 0.0, 1.0) * mu, dw, ds0, ds1)
        broken = ~(np.all(np.isfinite(dw), axis=1) & np.all(np.isfinite(dy), axis=1)
                   & np.all(np.isfinite(ds0), axis=1) & np.all(np.isfinite(ds1), axis=1))
        if broken.any():          # a singular subproblem: it keeps its last interior iterate
            failed[act[broken]] = True
            done[act[broken]] = True
            dw[broken] = dy[broken] = ds0[broken] = ds1[broken] = 0.0
        alpha = step_to_boundary(dw, ds0, ds1, 0.995)[:, None]
        w[act] = np.clip(wa + alpha * dw, 1e-300, 1 - 1e-16)
        y[act] = ya + alpha * dy
        s0[act] = np.maximum(s0a + alpha * ds0, 1e-300)
        s1[act] = np.maximum(s1a + alpha * ds1, 1e-300)
    return lower + w, -y, done & ~failed


def _solve_rows(K, rhs):
    """Batched solve; a singular row gets NaN (the caller drops it), the others their answer."""
    try:
        return np.linalg.solve(K, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full(rhs.shape, np.nan)
        for i in range(K.shape[0]):
            try:
                out[i] = np.linalg.solve(K[i], rhs[i])
            except np.linalg.LinAlgError:
                pass
        return out
