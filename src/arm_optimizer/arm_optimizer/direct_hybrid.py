"""The hybrid GA + local solver on the multiple-shooting transcription, and multistart.

Global layer (section 3.6.4): the GA of section 3.6.3 breeds chromosomes y = (U, p) (node
controls and final time, the thesis's encoding). Every new chromosome lives: the states of
the multiple-shooting NLP (transcription.py) are initialised from it (its controls
simulated, or, with ``initial_states='interpolate'``, the states interpolated to the target
the problem states, with its controls and final time), and IPOPT (local_ipopt.py) runs
``life_iterations`` iterations from there with the terminal and path constraints explicit.
The mature individual's controls and final time replace the chromosome (Lamarckian) and its
fitness is the penalised form of eq. 4.35 over the NLP,

    J'(w) = J(w) + rho * ||max(0, violation of g(w))||^2,

with rho the problem's terminal weight: the objective wherever the life ended feasible. The
mature NLP points are remembered; the finish runs IPOPT to convergence from the best
``final_candidates`` distinct ones (warm: states and controls as the lives left them) and
keeps the best that meets every constraint. With lives on a coarser grid the finish
converges there first and carries the best points onto the fine grid: warm, or, with
``fine_restart='cold'``, the best warm and the runner-up cold (run_hybrid). Nothing here
knows the problem beyond its NLP.

Multistart: IPOPT to convergence from random chromosomes, the reference method of the
benchmarks (the same transcription, the same local solver).
"""
from __future__ import annotations

import time

import numpy as np

from .ga.engine import EvaluationBatch, GeneticAlgorithm
from .local_ipopt import IpoptSettings, LocalSolver
from .solution import TOL_RESIM, Cancellable, Trajectory, checked_solution, grid_ok
from .transcription import InitialStates, transcribe

REFINE_ITERATIONS = 100   # IPOPT iterations of a warm start on a refined grid


def transcription_for(problem, steps_per_interval=None, ipopt=IpoptSettings()):
    """The transcription and local solver (run as ``ipopt`` says) of ``problem``, cached on
    the problem itself (in each process; never pickled, see
    OptimalControlProblem.__getstate__): they live as long as the problem, so a
    long-running server does not accumulate NLPs."""
    spi = int(steps_per_interval or problem.steps_per_interval)
    per_problem = problem.__dict__.setdefault("_transcriptions", {})
    key = (spi, ipopt)
    if key not in per_problem:
        same_grid = [ms for (k, _), (ms, _) in per_problem.items() if k == spi]
        ms = same_grid[0] if same_grid else transcribe(problem, spi)
        per_problem[key] = (ms, LocalSolver(ms, compiled=ipopt.compiled,
                                            barrier=ipopt.barrier, hessian=ipopt.hessian))
    return per_problem[key]


def penalised_fitness(ms, problem, w, objective):
    """J'(w) of the module docstring (inf for a diverged point)."""
    if not np.isfinite(objective):
        return float("inf")
    g = np.asarray(ms.constraint_function(w), dtype=float).ravel()
    b = ms.bounds
    excess = np.maximum(b.lbg - g, 0.0) + np.maximum(g - b.ubg, 0.0)
    value = objective + problem.terminal.weight * float(excess @ excess)
    return value if np.isfinite(value) else float("inf")


def _lives_task(problem, payload):
    """Worker task: the lives of one chunk of chromosomes."""
    Y0, iterations, spi, ipopt, states = payload
    ms, ls = transcription_for(problem, spi, ipopt)
    W0 = ms.from_designs(Y0, states)
    out = []
    for w0 in W0:
        r = ls.solve(w0, max_iter=iterations)
        out.append((r.w, penalised_fitness(ms, problem, r.w, r.objective), r.iterations))
    return out


class IpoptLives:
    """The hybrid's evaluator (``evaluator(Y0) -> EvaluationBatch``) for the GA engine."""

    def __init__(self, problem, iterations, executor=None, steps_per_interval=None,
                 ipopt=IpoptSettings(), initial_states="simulate"):
        self.problem, self.iterations = problem, int(iterations)
        self.ipopt = ipopt
        self.initial_states = InitialStates.of(initial_states)
        self.executor = executor
        self.spi = int(steps_per_interval or problem.steps_per_interval)
        self.memory = []          # (fitness, y, w) of every mature individual
        self.local_solves = 0
        # the transcription here before the workers start: the pickled problem then carries
        # the model's CasADi functions (casadi_backend.CasadiModel.__getstate__), and a
        # compiled NLP is compiled once, here, instead of by every worker at once
        _, solver = transcription_for(problem, self.spi, self.ipopt)
        solver.prepare(self.iterations)

    def __call__(self, Y0):
        Y0 = np.asarray(Y0, dtype=float)
        if len(Y0) == 0:
            return EvaluationBatch(np.zeros((0, self.problem.n_vars)), np.zeros(0))
        rows = _map_chunks(self.executor, _lives_task, self.problem, Y0,
                           (self.iterations, self.spi, self.ipopt, self.initial_states))
        ms, _ = transcription_for(self.problem, self.spi, self.ipopt)
        lo, hi = self.problem.lower, self.problem.upper
        Y = np.array([np.clip(ms.to_design(w), lo, hi) for w, _, _ in rows])
        cost = np.array([c for _, c, _ in rows])
        for (w, c, _), y in zip(rows, Y):
            self.memory.append((c, y, w))
        self.local_solves += len(rows)
        return EvaluationBatch(y=Y, cost=cost, cost_evaluations=len(rows),
                               gradient_evaluations=len(rows),
                               sqp_steps=int(sum(it for _, _, it in rows)))

    def best(self, count):
        """The ``count`` best distinct mature NLP points met in any life."""
        out, seen = [], set()
        for c, y, w in sorted(self.memory, key=lambda r: r[0]):
            key = np.round(y, 6).tobytes()
            if key in seen or not np.isfinite(c):
                continue
            seen.add(key)
            out.append(w)
            if len(out) >= count:
                break
        if not out and self.memory:      # every life diverged: still something to report
            out.append(self.memory[0][2])
        return out


CHUNKS_PER_WORKER = 4    # tasks per worker and batch: a worker that finishes early takes more


def _map_chunks(executor, task, problem, rows, settings):
    """``task(problem, (chunk, *settings))`` over contiguous chunks of ``rows``, up to
    ``CHUNKS_PER_WORKER`` per worker of ``executor`` (in process when it runs one task at a
    time); the results in row order. Lives differ in length (20-60 IPOPT iterations), so
    one chunk per worker left one worker idle for up to a second of a 3 s batch; the pool
    hands the next chunk to whichever worker is free. Every row's local solve is
    independent of the others', so the result is the serial one."""
    workers = max(int(getattr(executor, "parallelism", 1) or 1), 1)
    count = min(workers * CHUNKS_PER_WORKER if workers > 1 else 1, len(rows))
    chunks = [c for c in np.array_split(rows, max(count, 1)) if len(c)]
    payloads = [(c, *settings) for c in chunks]
    if workers > 1 and len(payloads) > 1:
        parts = executor.map(task, payloads, context=problem)
    else:
        parts = [task(problem, pl) for pl in payloads]
    return [r for part in parts for r in part]


def _finish_task(problem, payload):
    rows, iterations, spi, ipopt, from_spi = payload
    ms, ls = transcription_for(problem, spi, ipopt)
    # starts on the lives' grid are interpolated onto this one
    coarse = transcription_for(problem, from_spi, ipopt)[0] if from_spi != spi else None
    out = []
    for row in rows:          # (start, warm) pairs
        w0, warm = row[:-1], bool(row[-1])
        if coarse is not None:
            w0 = ms.from_coarser(coarse, w0)
        out.append(ls.solve(w0, max_iter=iterations, warm=warm))
    return out


def finish(problem, starts, iterations, executor=None, steps_per_interval=None,
           tolerance=1e-6, ipopt=IpoptSettings(), starts_steps_per_interval=None,
           warm=False):
    """IPOPT to convergence from every start; the best feasible (violation <= tolerance),
    else the least infeasible. Returns (best LocalResult, all results). Starts that are
    points of another grid (``starts_steps_per_interval``, the lives') are interpolated
    onto this one first (MultipleShooting.from_coarser); ``warm`` (one flag, or one per
    start): they are converged solutions there (LocalSolver.solve)."""
    spi = int(steps_per_interval or problem.steps_per_interval)
    from_spi = int(starts_steps_per_interval or spi)
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    flags = np.broadcast_to(np.asarray(warm, dtype=float), (len(starts),))
    rows = np.column_stack([starts, flags])     # the flag travels with its start
    results = _map_chunks(executor, _finish_task, problem, rows,
                          (int(iterations), spi, ipopt, from_spi))
    best = best_feasible(results, tolerance)
    return (best or min(results, key=lambda r: r.violation)), results


def best_feasible(results, tolerance=1e-6):
    """The LocalResult of lowest objective among those within ``tolerance`` of every
    constraint, or None."""
    feasible = [r for r in results if r.violation <= tolerance and np.isfinite(r.objective)]
    return min(feasible, key=lambda r: r.objective) if feasible else None


def run_hybrid(problem, ga_options, life_iterations, final_iterations, final_candidates,
               executor=None, callback=None, steps_per_interval=None, ipopt=IpoptSettings(),
               initial_states="simulate", life_steps_per_interval=None,
               fine_restart="warm"):
    """GA with IPOPT lives, then the finish. Returns (GAResult, best LocalResult, lives).

    ``life_steps_per_interval``: the lives' RK4 grid, if coarser than the finish's
    (``steps_per_interval``, default the problem's). A life only has to bring a chromosome
    into its basin and rank it; a grid of 4 steps per interval does that at a quarter of
    the cost of 16, and the finish converges on the fine grid from the best lives'
    points, interpolated onto it.

    ``fine_restart``: how the second of the ``FINE_FINISHES`` fine solves starts. 'warm':
    from the runner-up coarse finish, warm (both stay in their basins). 'cold': from the
    runner-up (or the best again, when every coarse finish converged to one point) with
    IPOPT's barrier restarted at its default: the iterate first moves back into the
    interior of the bounds and settles in whichever basin of the fine NLP it reaches, a
    restart that explores; the warm solve of the best point keeps what was found."""
    spi = int(steps_per_interval or problem.steps_per_interval)
    life_spi = int(life_steps_per_interval or spi)
    lives = IpoptLives(problem, life_iterations, executor, life_spi, ipopt,
                       initial_states)
    ga = GeneticAlgorithm(problem, ga_options, lives, lamarckian=True, callback=callback)
    res = ga.run()
    if res.cancelled:     # stop within a generation: the best life as it is, no finish
        starts = lives.best(1)
        best, _ = finish(problem, starts, 0, None, spi, ipopt=ipopt,
                         starts_steps_per_interval=life_spi)
    else:
        starts = lives.best(int(final_candidates))
        if life_spi != spi:
            # converge on the lives' grid first (cheap), then carry the best few onto the
            # fine grid, where they need few iterations
            _, coarse = finish(problem, starts, final_iterations, executor, life_spi,
                               ipopt=ipopt)
            lives.local_solves += len(starts)
            ranked = [r.w for r in _ranked(coarse)]
            if fine_restart == "cold":
                distinct = _distinct(ranked)[:2]
                starts = [distinct[0], distinct[-1]]   # the runner-up, or the best again
                warm = [True, False]
            else:
                starts = _distinct(ranked[:FINE_FINISHES])
                warm = [True] * len(starts)
        else:
            warm = False
        best, _ = finish(problem, starts, final_iterations, executor, spi,
                         ipopt=ipopt, starts_steps_per_interval=life_spi, warm=warm)
    lives.local_solves += len(starts)
    return res, best, lives


FINE_FINISHES = 2    # coarse finishes carried onto the fine grid (one per worker of two)


def _distinct(points, atol=1e-6):
    """``points`` without repeats: coarse finishes that converged to the same point (every
    entry within ``atol``) would give the same fine finish twice."""
    out = []
    for w in points:
        if not any(np.allclose(w, v, rtol=0.0, atol=atol) for v in out):
            out.append(w)
    return out


def _ranked(results, tolerance=1e-6):
    """LocalResults feasible first, then by objective (infeasible ones by violation)."""
    return sorted(results, key=lambda r: (not (r.violation <= tolerance
                                               and np.isfinite(r.objective)),
                                          r.objective if r.violation <= tolerance
                                          else r.violation))


def run_multistart(problem, seed, budget_s=None, starts=None, iterations=500,
                   steps_per_interval=None, tolerance=1e-6, ipopt=IpoptSettings(),
                   initial_states="simulate", callback=None, executor=None, designs=None):
    """IPOPT from random chromosomes (uniform in the bounds, seeded) until ``starts`` runs
    or ``budget_s`` seconds; returns (best feasible LocalResult or None, all results).
    ``callback(info)`` after every start (returning False stops).

    With an ``executor`` running W tasks at once, worker k runs starts k, k + W, k + 2W, ...
    of the one seeded sequence of chromosomes, for the same ``budget_s``: multistart on as
    many cores as the hybrid's lives get, and with ``starts`` the same starts whichever the
    executor. The callback is then called once, when every worker has ended.

    ``designs`` (S, n_vars): the chromosomes to start from, in order, instead of random ones
    (``starts`` is then S)."""
    if designs is not None:
        designs = np.clip(np.atleast_2d(np.asarray(designs, dtype=float)), problem.lower,
                          problem.upper)
        starts = len(designs)
    workers = max(int(getattr(executor, "parallelism", 1) or 1), 1)
    if starts is not None:
        workers = min(workers, max(int(starts), 1))
    if workers > 1:
        payloads = [(seed, budget_s, starts, iterations, steps_per_interval, tolerance,
                     ipopt, initial_states, None, (k, workers), designs)
                    for k in range(workers)]
        parts = executor.map(_multistart_task, payloads, context=problem)
        results = [r for part in parts for r in part]
        if callback is not None:
            ok = [r.objective for r in results if r.violation <= tolerance]
            callback({"phase": "multistart", "generation": len(results),
                      "best_cost": min(ok, default=float("inf")),
                      "evaluations": len(results)})
        return best_feasible(results, tolerance), results
    return _multistart_stream(problem, seed, budget_s, starts, iterations,
                              steps_per_interval, tolerance, ipopt, initial_states,
                              callback, designs=designs)


def _multistart_task(problem, payload):
    """Worker task: one seeded stream of multistart runs."""
    return _multistart_stream(problem, *payload)[1]


def _multistart_stream(problem, seed, budget_s, starts, iterations, steps_per_interval,
                       tolerance, ipopt, initial_states, callback=None, share=(0, 1),
                       designs=None):
    """Starts ``share[0]``, ``share[0] + share[1]``, ... of the seeded sequence (of
    ``starts`` in all, if given), or of ``designs``."""
    ms, ls = transcription_for(problem, steps_per_interval, ipopt)
    rng = np.random.default_rng(seed)
    offset, stride = share
    t0 = time.perf_counter()
    results = []
    index = -1
    while True:
        index += 1
        if starts is not None and index >= starts:
            break
        if budget_s is not None and time.perf_counter() - t0 >= budget_s:
            break
        y = designs[index] if designs is not None else rng.uniform(problem.lower,
                                                                   problem.upper)
        if index % stride != offset:
            continue
        results.append(ls.solve(ms.from_designs(y[None], initial_states)[0],
                                max_iter=iterations))
        if callback is not None:
            ok = [r.objective for r in results if r.violation <= tolerance]
            best_y = ms.to_design(min(results, key=lambda r: (r.violation > tolerance,
                                                              r.objective)).w)
            if callback({"phase": "multistart", "generation": len(results),
                         "best_cost": min(ok, default=float("inf")), "best_y": best_y,
                         "evaluations": len(results),
                         "elapsed": time.perf_counter() - t0}) is False:
                break
    return best_feasible(results, tolerance), results


def solve_direct(definition, settings, method, executor=None, callback=None, designs=None):
    """The direct methods ('hybrid', 'multistart') of solver.solve, with the refinement
    of the grid while the re-simulated motion drifts (see solver.solve)."""
    from dataclasses import replace

    from .resimulate import resimulate

    problem = definition.problem
    s = settings
    t0 = time.perf_counter()
    cb = Cancellable(callback)

    spi = int(problem.steps_per_interval)
    final_iterations = s.final_iterations
    ipopt = IpoptSettings.from_settings(s)
    states = InitialStates.from_sqp(definition.sqp)
    res = None
    if method == "hybrid":
        res, best, lives = run_hybrid(problem, definition.ga_options(), s.n_sqp,
                                      final_iterations, s.final_candidates, executor=executor,
                                      callback=cb, ipopt=ipopt, initial_states=states,
                                      life_steps_per_interval=s.life_steps_per_interval,
                                      fine_restart=s.fine_restart)
        sqp_steps = int(res.sqp_steps) + best.iterations
        local_solves = lives.local_solves
    else:
        best, runs = run_multistart(problem, definition.seed, starts=s.starts,
                                    iterations=final_iterations, ipopt=ipopt,
                                    initial_states=states, callback=cb, designs=designs)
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
                not grid_ok(grid) or \
                2 * spi > s.max_steps_per_interval:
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
    on_grid = [t for t in tried if grid_ok(t[5])]
    ms, w, best, rs, spi, grid = on_grid[-1] if on_grid else tried[-1]
    _, U, p = ms.split(w)
    tau, X, u = ms.trajectory(w)
    traj = Trajectory(tau=tau, x=X, u=u, final_time=p, U=U)
    extra = ""
    if refinements:
        extra = f"steps per interval refined to {', '.join(map(str, refinements))}"
        if spi != refinements[-1]:
            extra += f"; reported: {spi} (the finest grid solved to its constraints)"
    return checked_solution(definition, method, problem, ms.to_design(w), best.objective,
                             traj, grid, ms.objective_terms(w), spi,
                             time.perf_counter() - t0, res,
                             int(getattr(res, "evaluations", 0)) + local_solves,
                             int(getattr(res, "gradient_evaluations", 0)), sqp_steps,
                             local_solves, cb.cancelled, resimulation=rs,
                             extra_reason=extra)
