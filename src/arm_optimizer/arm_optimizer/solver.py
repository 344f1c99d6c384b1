"""Solve a problem definition: one entry (:func:`solve`), one result (solution.Solution).

Methods: 'hybrid' (the GA with IPOPT lives on the multiple-shooting transcription,
direct_hybrid.py), 'multistart' (IPOPT from random chromosomes) and 'ga-sqp' (the thesis's
single-shooting hybrid GA-SQP, section 3.6.4, then the dominant individual's SQP to
completion with the terminal conditions as explicit equality constraints, constrained_sqp or
SLSQP). Every optimal-control solution is re-simulated adaptively (resimulate.py) and judged
on both its grid and the re-simulation; the direct methods refine their grid while the two
disagree."""
from __future__ import annotations

import copy
import time

import numpy as np
from scipy.optimize import minimize

from .batch_sqp import BatchSQPResult
from .problem import OptimalControlProblem
from .definitions import METHODS
from .solution import Solution, Trajectory


SolveResult = Solution   # the name of the result type before there was one for all


def ga_options(definition):
    from .problem_schema import ga_options as from_mapping

    return from_mapping(definition.ga, f"problem {definition.name}", seed=definition.seed)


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
        if not self.track_families or not hasattr(self.problem, "final_postures"):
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
            r = self.problem.local_search_batch(Y0, self.n_sqp, life=self.life)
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
        return problem.local_search_batch(Y0, n_sqp, life=life)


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
        r = problem.local_search_batch(np.asarray(res.x, dtype=float)[None],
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
    from .constrained_sqp import constrained_sqp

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


class _Cancellable:
    """The progress callback handed to the GA: forwards every info dict to the user's
    ``callback`` and remembers when it returned False (cancel: stop with the best so far)."""

    def __init__(self, callback):
        self.callback, self.cancelled = callback, False
        self.last = {}          # the last info dict passed on (later phases extend it)

    def __call__(self, info):
        self.last = dict(info)
        if self.callback is not None and self.callback(info) is False:
            self.cancelled = True
            return False
        return None


def _solve_ga_sqp(definition, executor=None, callback=None):
    """Hybrid GA-SQP on the single-shooting problem (the thesis's method: penalised lives,
    section 3.6.4) then the final constrained SQP."""
    from .hybrid import optimize

    problem = definition.problem
    t0 = time.perf_counter()
    cb = _Cancellable(callback)

    hybrid = hybrid_options(definition)
    if hasattr(problem, "local_search_batch") and hybrid.enabled:
        res = _optimize_batched(problem, ga_options(definition), hybrid, cb,
                                life=str(definition.sqp.get("life", "constrained")),
                                executor=executor,
                                families=definition.sqp.get("finish",
                                                            "constrained") == "constrained")
    else:
        res = optimize(problem, ga_options(definition), hybrid, executor=executor,
                       callback=cb)
    y = np.asarray(res.x, dtype=float)
    sqp_steps = int(res.sqp_steps)
    evals, grads = int(res.evaluations), int(res.gradient_evaluations)
    if isinstance(problem, OptimalControlProblem) and not cb.cancelled:
        before = dict(problem.counters)
        iterations = int(definition.sqp.get("final_iterations", 300))
        finish = str(definition.sqp.get("finish", "constrained"))
        if finish == "constrained":
            candidates = finish_candidates(res, int(definition.sqp.get("final_candidates", 8)))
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
                        method="ga-sqp", y=y,
                        cost=cost, final_time=tf, terminal_violation=viol, wall_time=wall,
                        seed=definition.seed, success=True, reason=str(res.reason),
                        generations=int(res.generations), objective_evaluations=evals,
                        gradient_evaluations=grads, sqp_steps=sqp_steps,
                        converged=bool(res.converged), cancelled=cb.cancelled,
                        history=list(res.history))
    U, p = problem.unpack(y)
    traj = Trajectory(tau=ev.tau, x=ev.x, u=ev.u, final_time=float(p[0]), U=U[0])
    grid = {"defect": 0.0, "terminal": viol, "path": problem.path_excess(ev.x)}
    terms = {"final_time": float(problem.objective.final_time_weight
                                 * p[0] ** problem.objective.final_time_power),
             "joint_reaction": ev.reaction_cost}
    return _checked_solution(definition, "ga-sqp", problem, y, ev.cost, traj, grid, terms,
                             problem.steps_per_interval, wall, res, evals, grads, sqp_steps,
                             0, cb.cancelled)


def _grid_ok(grid):
    return grid["defect"] <= TOL_GRID and grid["terminal"] <= TOL_GRID and \
        grid["path"] <= TOL_GRID


def _checked_solution(definition, method, problem, y, cost, traj, grid, terms, spi, wall,
                      res, evals, grads, sqp_steps, local_solves, cancelled,
                      resimulation=None, extra_reason=""):
    """A :class:`Solution`, re-simulated adaptively (resimulate.py) and judged: success
    only when the grid violations (defect, terminal) are within ``TOL_GRID``, the
    re-simulated terminal violation within ``TOL_RESIM`` and the path constraints hold on
    both."""
    from .resimulate import resimulate

    rs = resimulation or resimulate(problem, traj.U, traj.final_time, x_grid=traj.x)
    resim = {"terminal": rs.terminal_violation, "path": rs.path_violation,
             "max_state_difference": rs.max_state_difference, "seconds": rs.seconds}
    ok_grid = _grid_ok(grid)
    ok_resim = rs.success and rs.terminal_violation <= TOL_RESIM and \
        rs.path_violation <= TOL_RESIM
    if cancelled:
        reason = "cancelled"
    elif not ok_grid:
        reason = (f"constraints not met on the grid (defect {grid['defect']:.1e}, terminal "
                  f"{grid['terminal']:.1e}, path {grid['path']:.1e})")
    elif not ok_resim:
        reason = (f"re-simulated motion misses the constraints (terminal "
                  f"{rs.terminal_violation:.1e}, path {rs.path_violation:.1e}): the "
                  "discretisation is too coarse")
    else:
        reason = "constraints met on the grid and re-simulated"
    if extra_reason:
        reason += f"; {extra_reason}"
    return Solution(name=definition.name, task=definition.task, model=definition.model,
                    method=method,
                    y=np.asarray(y, dtype=float),
                    cost=float(cost), final_time=float(traj.final_time),
                    terminal_violation=float(grid["terminal"]), wall_time=float(wall),
                    seed=definition.seed, success=bool(ok_grid and ok_resim and not cancelled),
                    reason=reason, objective_terms=terms, grid_violations=grid,
                    resimulated_violations=resim, steps_per_interval=int(spi),
                    generations=int(getattr(res, "generations", 0)),
                    objective_evaluations=int(evals), gradient_evaluations=int(grads),
                    sqp_steps=int(sqp_steps), local_solves=int(local_solves),
                    converged=bool(getattr(res, "converged", False)), cancelled=cancelled,
                    history=list(getattr(res, "history", [])), evaluation=traj)


TOL_GRID = 1e-6      # terminal conditions, defects and path constraints on the grid
TOL_RESIM = 1e-4     # terminal conditions and path constraints re-simulated adaptively
MAX_STEPS_PER_INTERVAL = 16
REFINE_ITERATIONS = 100   # IPOPT iterations of a warm start on a refined grid


def solve(definition, executor=None, callback=None, method=None):
    """Solve ``definition`` by ``method`` (default: the problem's ``sqp.method``, else
    'hybrid' for optimal control problems); one :class:`Solution` whatever the method.

    - 'hybrid': the GA (section 3.6.3) with IPOPT lives on the multiple-shooting
      transcription (direct_hybrid.py), then IPOPT to convergence from the best lives;
    - 'multistart': IPOPT to convergence from ``sqp.starts`` random chromosomes;
    - 'ga-sqp': the thesis's single-shooting hybrid GA-SQP with penalised lives (solver.py's
      original path), finished by the constrained SQP.

    With 'hybrid' and 'multistart' the solution is re-simulated adaptively; while the
    re-simulated terminal violation exceeds ``TOL_RESIM`` the RK4 steps per interval are
    doubled (up to ``MAX_STEPS_PER_INTERVAL``) and the NLP is solved again from the last
    solution (the grid's accuracy is the transcription's business, not the user's)."""
    problem = definition.problem
    method = method or str(definition.sqp.get("method", "hybrid"))
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r} (known: {', '.join(METHODS)})")
    if not isinstance(problem, OptimalControlProblem) or method == "ga-sqp":
        return _solve_ga_sqp(definition, executor, callback)
    return _solve_direct(definition, method, executor, callback)


def _solve_direct(definition, method, executor, callback):
    from dataclasses import replace

    from .direct_hybrid import run_hybrid, run_multistart, transcription_for
    from .local_ipopt import IpoptSettings
    from .resimulate import resimulate
    from .transcription import InitialStates

    problem = definition.problem
    s = definition.sqp
    t0 = time.perf_counter()
    cb = _Cancellable(callback)

    spi = int(problem.steps_per_interval)
    final_iterations = int(s.get("final_iterations", 500))
    ipopt = IpoptSettings.from_sqp(s)
    states = InitialStates.from_sqp(s)
    res = None
    if method == "hybrid":
        res, best, lives = run_hybrid(problem, ga_options(definition),
                                      int(s.get("n_sqp", 10)), final_iterations,
                                      int(s.get("final_candidates", 4)), executor=executor,
                                      callback=cb, ipopt=ipopt, initial_states=states,
                                      life_steps_per_interval=s.get("life_steps_per_interval"),
                                      fine_restart=str(s.get("fine_restart", "warm")))
        sqp_steps = int(res.sqp_steps) + best.iterations
        local_solves = lives.local_solves
    else:
        best, runs = run_multistart(problem, definition.seed, starts=int(s.get("starts", 8)),
                                    iterations=final_iterations, ipopt=ipopt,
                                    initial_states=states, callback=cb)
        if best is None:
            best = min(runs, key=lambda r: r.violation)
        sqp_steps = sum(r.iterations for r in runs)
        local_solves = len(runs)
    ms, _ = transcription_for(problem, spi, ipopt)
    w, refinements, tried = best.w, [], []
    while True:
        _, U, p = ms.split(w)
        tau, X, u = ms.trajectory(w)
        rs = resimulate(problem, U, p, x_grid=X)
        grid = ms.violations(w)
        tried.append((ms, w, best, rs, spi, grid))
        # a finer grid mends drift, not a solution that misses its constraints on its own
        # grid (arm26_lift: 15 min and more per warm start on the virtual machine, for nothing)
        if cb.cancelled or (rs.success and rs.terminal_violation <= TOL_RESIM) or \
                not _grid_ok(grid) or \
                2 * spi > int(s.get("max_steps_per_interval", MAX_STEPS_PER_INTERVAL)):
            break
        spi *= 2
        refinements.append(spi)
        cb({**cb.last, "phase": "refine", "steps_per_interval": spi,
            "resimulated_terminal_violation": rs.terminal_violation,
            "generation": getattr(res, "generations", 0), "best_cost": best.objective,
            "best_y": ms.to_design(w), "elapsed": time.perf_counter() - t0,
            "evaluations": cb.last.get("evaluations", 0) + local_solves})
        # refined grids are solved on CasADi's virtual machine: a warm start needs few
        # iterations, compiling a finer NLP would take longer than solving it
        fine, fine_ls = transcription_for(problem, spi, replace(ipopt, compiled=False))
        r = fine_ls.solve(fine.from_coarser(ms, w), max_iter=min(final_iterations,
                                                                 REFINE_ITERATIONS),
                          warm=True)
        sqp_steps += r.iterations
        local_solves += 1
        ms, w, best = fine, r.w, r
    # report the finest grid whose NLP solution meets its own constraints (a warm start on a
    # refined grid that did not converge says less than the coarser solution it came from)
    on_grid = [t for t in tried if _grid_ok(t[5])]
    ms, w, best, rs, spi, grid = on_grid[-1] if on_grid else tried[-1]
    _, U, p = ms.split(w)
    tau, X, u = ms.trajectory(w)
    traj = Trajectory(tau=tau, x=X, u=u, final_time=p, U=U)
    extra = ""
    if refinements:
        extra = f"steps per interval refined to {', '.join(map(str, refinements))}"
        if spi != refinements[-1]:
            extra += f"; reported: {spi} (the finest grid solved to its constraints)"
    return _checked_solution(definition, method, problem, ms.to_design(w), best.objective,
                             traj, grid, ms.objective_terms(w), spi,
                             time.perf_counter() - t0, res,
                             int(getattr(res, "evaluations", 0)) + local_solves,
                             int(getattr(res, "gradient_evaluations", 0)), sqp_steps,
                             local_solves, cb.cancelled, resimulation=rs,
                             extra_reason=extra)

