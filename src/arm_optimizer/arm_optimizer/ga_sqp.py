"""The thesis's method (section 3.6.4): the hybrid GA-SQP on the single-shooting problem.

Every new chromosome of a generation lives ``n_sqp`` SQP iterations on the single-shooting
problem (problem.py: RK4 on the grid, exact costate gradients), all of them stepped
together: with the terminal conditions explicit (``sqp.life: constrained``,
constrained_sqp.py) or on the penalised J (``penalised``, batch_sqp.py); the mature
individuals replace the infants (Lamarckian). The dominant individual and the best of each
terminal-posture family are then finished to completion: the constrained SQP
(``sqp.finish: constrained``) or SLSQP (``slsqp``). Problems that are not optimal control
problems (Schaffer F6, Table 3.1) run hybrid.optimize, the GA with the thesis's SQP lives.

One plug-in of solver.solve (``sqp.method: ga-sqp``); the direct methods are
direct_hybrid.py's.
"""
from __future__ import annotations

import copy
import time

import numpy as np
from scipy.optimize import minimize

from .batch_sqp import BatchSQPResult, batch_sqp
from .constrained_sqp import constrained_sqp
from .errors import ProblemError
from .problem import OptimalControlProblem
from .solution import Cancellable, Solution, Trajectory, checked_solution


def lives(problem, Y, iterations, life="constrained"):
    """``iterations`` SQP iterations for every row of Y at once: the "life" of the
    chromosomes (section 3.6.4). ``life='constrained'``: with the terminal conditions
    explicit (constrained_sqp), the fitness of the mature individual still the penalised J
    (eq. 4.35); ``'penalised'``: on J itself (batch_sqp)."""
    if life == "penalised":
        return batch_sqp(problem, Y, max_iterations=iterations)
    if life != "constrained":
        raise ProblemError(f"unknown SQP life {life!r} (constrained or penalised)")
    r = constrained_sqp(problem, Y, max_iterations=iterations)
    cost = problem.penalised_cost(r.Y)
    return BatchSQPResult(Y=r.Y, cost=cost, iterations=r.iterations,
                          cost_evaluations=r.cost_evaluations + len(cost),
                          gradient_evaluations=r.gradient_evaluations)


def polish(problem, y, iterations=300, tol=1e-10):
    """SQP (SLSQP) from ``y`` on the objective without the terminal penalty, subject to the
    terminal conditions S(y) = 0 and the bounds. Returns (y, iterations, n_evals)."""
    free = copy.copy(problem)
    free.terminal = copy.copy(problem.terminal)
    free.terminal.weight = 0.0
    counts = {"n": 0}
    memo = {}

    def fun(v):
        counts["n"] += 1
        return free.cost_and_gradient(np.clip(v, problem.lower, problem.upper))

    def terminal(v):   # SLSQP asks for the value and the Jacobian at the same point
        key = np.asarray(v, dtype=float).tobytes()
        if key not in memo:
            memo.clear()
            memo[key] = problem.terminal_and_jacobian(np.clip(v, problem.lower,
                                                              problem.upper))
        return memo[key]

    res = minimize(fun, np.clip(y, problem.lower, problem.upper), jac=True, method="SLSQP",
                   bounds=list(zip(problem.lower, problem.upper)),
                   constraints=[{"type": "eq", "fun": lambda v: terminal(v)[0],
                                 "jac": lambda v: terminal(v)[1]}],
                   options={"maxiter": int(iterations), "ftol": tol})
    y_new = np.clip(res.x, problem.lower, problem.upper)
    # keep the polished point when it meets the terminal conditions better: the penalised
    # cost of a feasible point is higher than the penalised optimum's by construction
    S_old = np.linalg.norm(problem.terminal_and_jacobian(y)[0])
    S_new = np.linalg.norm(problem.terminal_and_jacobian(y_new)[0])
    if np.isfinite(S_new) and np.isfinite(problem.cost(y_new)) and S_new < S_old:
        return y_new, int(res.nit), counts["n"]
    return y, int(res.nit), counts["n"]


class BatchLifeEvaluator:
    """The hybrid's fitness for optimal-control problems: every new chromosome of a generation
    lives ``n_sqp`` SQP iterations, all of them stepped together (batch_sqp: one batched
    simulation and costate sweep per iteration for the whole population); the mature
    individuals replace the infants (Lamarckian, section 3.6.4)."""

    def __init__(self, problem, n_sqp, life="constrained", executor=None, families=True):
        self.problem, self.n_sqp, self.life = problem, int(n_sqp), life
        self.executor = executor
        self.track_families = families   # only the constrained finish starts from them
        self.families = {}    # final posture (rounded) -> (penalised cost, mature design)

    def _remember_families(self, Y, cost):
        """The best mature individual of each terminal posture family (the branch of the
        end-effector target it is heading for, e.g. with or without the elbow's
        counter-revolution): the finish starts from every family, so a family whose
        individuals the selection has dropped before they matured is still tried."""
        if not self.track_families:
            return
        q = self.problem.final_postures(Y)
        if q is None:
            return
        for key, c, y in zip(map(tuple, np.round(q, 2)), cost, Y):
            if np.isfinite(c) and (key not in self.families or c < self.families[key][0]):
                self.families[key] = (float(c), np.array(y))

    def family_bests(self):
        return [y for _, y in sorted(self.families.values(), key=lambda cy: cy[0])]

    def __call__(self, Y0):
        from .ga.engine import EvaluationBatch

        if len(Y0) == 0:
            return EvaluationBatch(np.zeros((0, self.problem.n_vars)), np.zeros(0))
        Y0 = np.asarray(Y0, dtype=float)
        workers = int(getattr(self.executor, "parallelism", 1) or 1)
        if workers > 1 and len(Y0) > 1:
            # one batch per worker; every row's SQP is independent of the others', so the
            # result is the serial one
            chunks = np.array_split(Y0, min(workers, len(Y0)))
            parts = self.executor.map(_batch_life_task,
                                      [(c, self.n_sqp, self.life) for c in chunks],
                                      context=self.problem)
            r = BatchSQPResult(Y=np.concatenate([q.Y for q in parts]),
                               cost=np.concatenate([q.cost for q in parts]),
                               iterations=np.concatenate([q.iterations for q in parts]),
                               cost_evaluations=sum(q.cost_evaluations for q in parts),
                               gradient_evaluations=sum(q.gradient_evaluations for q in parts))
        else:
            r = lives(self.problem, Y0, self.n_sqp, life=self.life)
        with np.errstate(all="ignore"):
            self._remember_families(r.Y, r.cost)
        return EvaluationBatch(y=r.Y, cost=r.cost, cost_evaluations=r.cost_evaluations,
                               gradient_evaluations=r.gradient_evaluations,
                               sqp_steps=int(r.iterations.sum()))


def _batch_life_task(problem, payload):
    """Worker task: the batched lives of one chunk of chromosomes."""
    from .sqp import single_threaded_blas

    Y0, n_sqp, life = payload
    with single_threaded_blas():
        return lives(problem, Y0, n_sqp, life=life)


def _optimize_batched(problem, options, hybrid, callback, life="constrained", executor=None,
                      families=True):
    """GA-SQP with batched lives. With penalised lives the dominant individual's SQP then runs
    to completion on the penalised J (section 3.6.4) before the constrained finish of
    :func:`solve`; with constrained lives the finish is that SQP."""
    from .ga.engine import GeneticAlgorithm

    t0 = time.perf_counter()
    lives = BatchLifeEvaluator(problem, hybrid.n_sqp, life, executor=executor,
                               families=families)
    ga = GeneticAlgorithm(problem, options, lives, lamarckian=True, callback=callback)
    res = ga.run()
    res.families = lives.family_bests()
    if life == "penalised" and not res.cancelled and hybrid.final_sqp_iterations > 0:
        r = lives(problem, np.asarray(res.x, dtype=float)[None],
                  int(hybrid.final_sqp_iterations), life="penalised")
        res.evaluations += r.cost_evaluations
        res.gradient_evaluations += r.gradient_evaluations
        res.sqp_steps += int(r.iterations.sum())
        if r.cost[0] <= res.cost:
            res.x, res.cost = r.Y[0], float(r.cost[0])
    res.wall_time = time.perf_counter() - t0
    return res


def finish_candidates(res, count):
    """The dominant individual, the best of each terminal posture family met in any life (up
    to half of ``count``) and the next best distinct individuals of the last generation."""
    rows = [np.asarray(res.x, dtype=float)]
    for y in getattr(res, "families", [])[: max(count // 2, 1)]:
        if len(rows) < count and not any(np.array_equal(y, r) for r in rows):
            rows.append(np.asarray(y, dtype=float))
    if res.population is not None:
        order = np.argsort(res.population_cost, kind="stable")
        for i in order:
            y = np.asarray(res.population[i], dtype=float)
            if len(rows) >= count:
                break
            if np.isfinite(res.population_cost[i]) and not any(np.array_equal(y, r)
                                                                for r in rows):
                rows.append(y)
    return np.array(rows)


def constrained_finish(problem, candidates, iterations=300, tolerance=1e-6):
    """The SQP to completion with the terminal conditions explicit (constrained_sqp), for all
    candidates at once; the best one that meets them (|S| <= tolerance) by the objective,
    else the one that comes closest. Returns (y, iterations, result)."""
    r = constrained_sqp(problem, candidates, max_iterations=int(iterations))
    f, S = problem.objective_and_terminal(r.Y)
    viol = np.sqrt(np.sum(S * S, axis=1))
    feasible = viol <= tolerance
    best = (int(np.argmin(np.where(feasible, f, np.inf))) if feasible.any()
            else int(np.argmin(viol)))
    return r.Y[best], int(r.iterations.sum()), r


def _violation(problem, y):
    _, S = problem.objective_and_terminal(np.asarray(y, dtype=float)[None])
    v = float(np.sqrt(np.sum(S * S)))
    return v if np.isfinite(v) else np.inf


def solve_ga_sqp(definition, settings, executor=None, callback=None):
    """Hybrid GA-SQP on the single-shooting problem (the thesis's method: penalised lives,
    section 3.6.4) then the final constrained SQP."""
    from .hybrid import HybridOptions, optimize

    problem = definition.problem
    t0 = time.perf_counter()
    cb = Cancellable(callback)

    hybrid = HybridOptions(n_sqp=settings.n_sqp, final_sqp_iterations=settings.final_iterations,
                           enabled=settings.hybrid)
    if isinstance(problem, OptimalControlProblem) and hybrid.enabled:
        res = _optimize_batched(problem, definition.ga_options(), hybrid, cb,
                                life=settings.life, executor=executor,
                                families=settings.finish == "constrained")
    else:
        res = optimize(problem, definition.ga_options(), hybrid, executor=executor,
                       callback=cb)
    y = np.asarray(res.x, dtype=float)
    sqp_steps = int(res.sqp_steps)
    evals, grads = int(res.evaluations), int(res.gradient_evaluations)
    if isinstance(problem, OptimalControlProblem) and not cb.cancelled:
        before = dict(problem.counters)
        iterations = settings.final_iterations
        finish = settings.finish
        if finish == "constrained":
            candidates = finish_candidates(res, settings.final_candidates)
            y_fin, nit, _ = constrained_finish(problem, candidates, iterations)
        elif finish == "slsqp":
            y_fin, nit, _ = polish(problem, y, iterations=iterations)
        else:
            raise ValueError(f"unknown finish {finish!r} (constrained or slsqp)")
        # keep the GA's best when the finish does not meet the terminal conditions better
        v_fin = _violation(problem, y_fin)
        if v_fin < _violation(problem, y) or v_fin <= 1e-6:
            y = y_fin
        sqp_steps += nit
        evals += problem.counters["cost"] - before["cost"]
        grads += problem.counters["gradient"] - before["gradient"]
    wall = time.perf_counter() - t0
    if isinstance(problem, OptimalControlProblem):
        ev = problem.evaluate(y)
        cost, tf, viol = ev.cost, ev.final_time, ev.terminal_violation
    else:
        ev = None
        cost = float(problem.penalised_cost(y[None])[0])
        tf, viol = float("nan"), 0.0
    if ev is None:
        return Solution(name=definition.name, task=definition.task, model=definition.model,
                        definition=definition.resolved(),
                        model_variant=definition.model_variant, method="ga-sqp", y=y,
                        cost=cost, final_time=tf, terminal_violation=viol, wall_time=wall,
                        seed=definition.seed, success=True, reason=str(res.reason),
                        generations=int(res.generations), objective_evaluations=evals,
                        gradient_evaluations=grads, sqp_steps=sqp_steps,
                        converged=bool(res.converged), cancelled=cb.cancelled,
                        history=list(res.history))
    U, p = problem.unpack(y)
    traj = Trajectory(tau=ev.tau, x=ev.x, u=ev.u, final_time=float(p[0]), U=U[0])
    grid = {"defect": 0.0, "terminal": viol, "path": problem.path_excess(ev.x)}
    terms = ev.terms
    return checked_solution(definition, "ga-sqp", problem, y, ev.cost, traj, grid, terms,
                             problem.steps_per_interval, wall, res, evals, grads, sqp_steps,
                             0, cb.cancelled)
