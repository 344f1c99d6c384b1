"""The hybrid GA-SQP method (section 3.6.4) and the optimiser's entry point ``optimize``.

Renders and Flasse's coupling, as the thesis adopts it: "the application of the
Quasi-Newton method for each chromosome at each generation represents the "life" of the
individual ... At the end of its life, the chromosome will have "grown" to be a fitter
individual and therefore it is the mature chromosome that now replaces the infant in the
population with its improved fitness value. The method then performs another iteration in the
GA using the mature chromosomes and their fitness values, resulting in no fundamental change
to the GA."

Here every distinct chromosome of a generation that is not in the lookup table lives up to
``n_sqp`` (N_SQP) SQP steps from its decoded design variables (sqp.py: the constraints are
explicit in the SQP, so the mature individual respects them); the mature individual replaces
the infant (Lamarckian: it is re-encoded into the chromosome) with the *penalised* cost of
the mature design variables as its fitness (eq. 3.46 / 4.35). The lookup table maps both the
infant's and the mature chromosome to the mature individual, so neither lives again while it
is remembered ("as the method approaches convergence, fewer and fewer new individuals arise
requiring fewer computations thanks to the GA's look-up table"). At convergence the dominant
(fittest) individual's SQP runs to completion.

Evaluations are counted as the objective evaluations of the SQP (its line-search points
included) plus one penalised-cost evaluation per mature individual (none for problems whose
penalised cost is their cost, ``problem.penalty_free``: the SQP has evaluated it already).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .executors import Executor, make_executor
from .ga.engine import CostEvaluator, EvaluationBatch, GeneticAlgorithm, chunk_slices
from .ga.options import GAOptions, GAResult
from .sqp import single_threaded_blas, sqp_minimize


@dataclass
class HybridOptions:
    """n_sqp                 N_SQP, the SQP steps of a chromosome's life (thesis: five)
    final_sqp_iterations  the dominant individual's SQP "to completion"
    enabled               False: the GA alone (no SQP at all)
    sqp_ftol              SLSQP's ftol during a life (a life that has converged ends early)
    final_ftol            SLSQP's ftol of the final SQP
    feasibility_tol       constraint tolerance of the SQP's best-point bookkeeping
    """

    n_sqp: int = 5
    final_sqp_iterations: int = 200
    enabled: bool = True
    sqp_ftol: float = 1e-8
    final_ftol: float = 1e-12
    feasibility_tol: float = 1e-8


def _lives_task(problem, payload):
    """Worker task: SQP lives of a chunk of chromosomes, then the penalised cost of the mature
    individuals (one batch call) unless the problem is penalty-free."""
    with single_threaded_blas():
        return _lives(problem, *payload)


def _lives(problem, Y0, n_sqp, ftol, feas_tol):
    n = Y0.shape[0]
    Ym = np.empty_like(Y0)
    smooth = np.empty(n)
    n_cost = n_grad = n_steps = 0
    for i in range(n):
        r = sqp_minimize(problem, Y0[i], max_iterations=n_sqp, ftol=ftol,
                         feasibility_tol=feas_tol)
        Ym[i], smooth[i] = r.x, r.cost
        n_cost += r.n_cost_evals
        n_grad += r.n_grad_evals
        n_steps += r.iterations
    if getattr(problem, "penalty_free", False):
        cost = smooth
    else:
        cost = np.asarray(problem.penalised_cost(Ym), dtype=float).reshape(-1)
        n_cost += n
    return Ym, cost, n_cost, n_grad, n_steps


class LifeEvaluator:
    """Fitness of the hybrid: the SQP life of every new chromosome, in parallel chunks."""

    def __init__(self, problem, executor, options: GAOptions, hybrid: HybridOptions):
        self.problem, self.executor, self.options, self.hybrid = problem, executor, options, hybrid

    def __call__(self, Y0: np.ndarray) -> EvaluationBatch:
        h = self.hybrid
        slices = chunk_slices(len(Y0), self.executor, self.options)
        payloads = [(np.ascontiguousarray(Y0[s]), int(h.n_sqp), float(h.sqp_ftol),
                     float(h.feasibility_tol)) for s in slices]
        parts = self.executor.map(_lives_task, payloads, context=self.problem)
        if not parts:
            return EvaluationBatch(np.zeros((0, Y0.shape[1])), np.zeros(0))
        return EvaluationBatch(
            y=np.concatenate([p[0] for p in parts]), cost=np.concatenate([p[1] for p in parts]),
            cost_evaluations=sum(p[2] for p in parts),
            gradient_evaluations=sum(p[3] for p in parts),
            sqp_steps=sum(p[4] for p in parts))


def _penalised(problem, y) -> float:
    return float(np.asarray(problem.penalised_cost(np.asarray(y, dtype=float)[None]))[0])


def optimize(problem, options: GAOptions | None = None, hybrid: HybridOptions | None = None,
             executor=None, callback=None) -> GAResult:
    """Minimise ``problem.penalised_cost`` by the GA (section 3.6.3) or, with ``hybrid``
    enabled (the default), the hybrid GA-SQP (section 3.6.4).

    ``executor``: an Executor, a spec string for ``make_executor`` ("serial",
    "processes[:N]", "dask://host:port", "dask-local[:N]", "auto") or None ("auto": a process
    pool for populations of 64 and more on a multi-core machine). An executor made here is
    closed here; one passed in is left open.

    ``callback(info) -> bool | None`` is called once per generation with the dict
    ``{phase: 'ga', generation, best_cost, best_y, dominance, mutation_rate (to be applied to
    the next generation), selection_exponent, evaluations, gradient_evaluations, sqp_steps,
    elapsed, i_same, new_chromosomes, lookups, table_size, mean_cost}`` and, during the final
    SQP, after each of its iterations with ``phase: 'final_sqp'`` (and ``sqp_iteration``).
    Returning False stops the run at once (reason 'cancelled', the best so far returned, no
    final SQP).
    """
    options = (options or GAOptions()).validate()
    hybrid = hybrid or HybridOptions()
    t0 = time.perf_counter()
    own = not isinstance(executor, Executor)
    ex = make_executor(executor if executor is not None else "auto",
                       population=int(options.population))
    try:
        if hybrid.enabled:
            evaluator = LifeEvaluator(problem, ex, options, hybrid)
        else:
            evaluator = CostEvaluator(problem, ex, options)
        ga = GeneticAlgorithm(problem, options, evaluator, lamarckian=hybrid.enabled,
                              callback=callback)
        result = ga.run()
    finally:
        if own:
            ex.close()

    if hybrid.enabled and not result.cancelled and int(hybrid.final_sqp_iterations) > 0:
        _final_sqp(problem, result, hybrid, callback, t0)
    result.wall_time = time.perf_counter() - t0
    return result


def _final_sqp(problem, result: GAResult, hybrid: HybridOptions, callback, t0) -> None:
    """The dominant individual's SQP to completion (section 3.6.4); the result keeps the
    better of the GA's best and the SQP's point by penalised cost."""
    last = dict(result.history[-1]) if result.history else {}

    def cb(x, f, it):
        if callback is None:
            return None
        info = dict(last, phase="final_sqp", sqp_iteration=it, best_cost=min(f, result.cost),
                    best_y=x, elapsed=time.perf_counter() - t0)
        return callback(info)

    r = sqp_minimize(problem, result.x, max_iterations=int(hybrid.final_sqp_iterations),
                     ftol=hybrid.final_ftol, feasibility_tol=hybrid.feasibility_tol,
                     callback=cb)
    result.evaluations += r.n_cost_evals
    result.gradient_evaluations += r.n_grad_evals
    result.sqp_steps += r.iterations
    if getattr(problem, "penalty_free", False):
        pen = r.cost
    else:
        pen = _penalised(problem, r.x)
        result.evaluations += 1
    accepted = bool(np.isfinite(pen) and pen <= result.cost)
    if accepted:
        result.x, result.cost = np.array(r.x, dtype=float), float(pen)
    if r.stopped:
        result.cancelled, result.converged, result.reason = True, False, "cancelled"
    result.final_sqp = dict(r.summary(), penalised_cost=float(pen), accepted=accepted,
                            stopped=bool(r.stopped))
