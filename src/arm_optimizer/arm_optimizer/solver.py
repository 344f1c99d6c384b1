"""Solve a problem definition: hybrid GA-SQP (section 3.6.4), then the dominant individual's
SQP to completion with the terminal conditions as explicit equality constraints (S = 0), so
the reported optimum meets them to the SQP tolerance rather than to the penalty's."""
from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from .problem import OptimalControlProblem


@dataclass
class SolveResult:
    name: str
    y: np.ndarray
    cost: float
    final_time: float
    terminal_violation: float
    generations: int
    objective_evaluations: int
    gradient_evaluations: int
    sqp_steps: int
    wall_time: float
    seed: int
    converged: bool
    reason: str
    cancelled: bool = False
    history: list = field(default_factory=list)
    evaluation: object = None      # problem.evaluate(y) for optimal-control problems

    def summary(self):
        return {"problem": self.name, "final_time": self.final_time, "cost": self.cost,
                "terminal_violation": self.terminal_violation,
                "generations": self.generations,
                "objective_evaluations": self.objective_evaluations,
                "gradient_evaluations": self.gradient_evaluations,
                "sqp_steps": self.sqp_steps, "wall_time_s": self.wall_time,
                "seed": self.seed, "converged": self.converged, "reason": self.reason,
                "cancelled": self.cancelled}


def ga_options(definition):
    from .ga import GAOptions

    ga = definition.ga
    kw = {k: ga[k] for k in ("population", "mutation_rate", "mean_crossovers", "i_max",
                             "d_max", "n_g", "max_generations") if k in ga}
    for k in ("population", "i_max", "n_g", "max_generations"):
        if k in kw:
            kw[k] = int(kw[k])
    return GAOptions(seed=definition.seed, **kw)


def hybrid_options(definition):
    from .hybrid import HybridOptions

    s = definition.sqp
    kw = {}
    if "n_sqp" in s:
        kw["n_sqp"] = int(s["n_sqp"])
    if "final_iterations" in s:
        kw["final_sqp_iterations"] = int(s["final_iterations"])
    if "hybrid" in s:
        kw["enabled"] = bool(s["hybrid"])
    return HybridOptions(**kw)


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

    def __init__(self, problem, n_sqp):
        self.problem, self.n_sqp = problem, int(n_sqp)

    def __call__(self, Y0):
        from .ga.engine import EvaluationBatch

        if len(Y0) == 0:
            return EvaluationBatch(np.zeros((0, self.problem.n_vars)), np.zeros(0))
        r = self.problem.local_search_batch(np.asarray(Y0, dtype=float), self.n_sqp)
        return EvaluationBatch(y=r.Y, cost=r.cost, cost_evaluations=r.cost_evaluations,
                               gradient_evaluations=r.gradient_evaluations,
                               sqp_steps=int(r.iterations.sum()))


def _optimize_batched(problem, options, hybrid, callback):
    """GA-SQP with batched lives, then the dominant individual's SQP to completion."""
    from .ga.engine import GeneticAlgorithm

    t0 = time.perf_counter()
    ga = GeneticAlgorithm(problem, options, BatchLifeEvaluator(problem, hybrid.n_sqp),
                          lamarckian=True, callback=callback)
    res = ga.run()
    if not res.cancelled and hybrid.final_sqp_iterations > 0:
        r = problem.local_search_batch(np.asarray(res.x, dtype=float)[None],
                                       int(hybrid.final_sqp_iterations))
        res.evaluations += r.cost_evaluations
        res.gradient_evaluations += r.gradient_evaluations
        res.sqp_steps += int(r.iterations.sum())
        if r.cost[0] <= res.cost:
            res.x, res.cost = r.Y[0], float(r.cost[0])
    res.wall_time = time.perf_counter() - t0
    return res


def solve(definition, executor=None, callback=None):
    """Hybrid GA-SQP on ``definition.problem`` then the final constrained SQP."""
    from .hybrid import optimize

    problem = definition.problem
    t0 = time.perf_counter()
    cancelled = {"flag": False}

    def cb(info):
        if callback is not None and callback(info) is False:
            cancelled["flag"] = True
            return False
        return None

    hybrid = hybrid_options(definition)
    if hasattr(problem, "local_search_batch") and hybrid.enabled:
        res = _optimize_batched(problem, ga_options(definition), hybrid, cb)
    else:
        res = optimize(problem, ga_options(definition), hybrid, executor=executor,
                       callback=cb)
    y = np.asarray(res.x, dtype=float)
    sqp_steps = int(res.sqp_steps)
    evals, grads = int(res.evaluations), int(res.gradient_evaluations)
    if isinstance(problem, OptimalControlProblem) and not cancelled["flag"]:
        before = dict(problem.counters)
        y, nit, n = polish(problem, y, iterations=int(definition.sqp.get("final_iterations",
                                                                         300)))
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
    return SolveResult(name=definition.name, y=y, cost=cost, final_time=tf,
                       terminal_violation=viol, generations=int(res.generations),
                       objective_evaluations=evals, gradient_evaluations=grads,
                       sqp_steps=sqp_steps, wall_time=wall, seed=definition.seed,
                       converged=bool(res.converged), reason=str(res.reason),
                       cancelled=cancelled["flag"], history=list(res.history), evaluation=ev)
