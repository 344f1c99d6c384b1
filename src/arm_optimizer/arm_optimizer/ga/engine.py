"""The genetic algorithm's driver loop (section 3.6.3), with a pluggable fitness evaluation.

1. Design variable encoding and initial population generation
2. Fitness evaluation of each individual in the population
3. Select a surviving portion of the population based on the fitnesses
4. Mate selected individuals using a cross-over technique
5. Apply random mutations to the offspring and replace the old population
6. Repeat 2-5, until the population is dominated by a single chromosome

Fitness (eq. 3.46 with F_max = 0): ``Fit = -problem.penalised_cost(y)``. The problem's
penalised cost is J plus the constraint penalties (eq. 3.46's sums, or eq. 4.35's form);
F_max only makes fitnesses positive, which the selection's shift does anyway ("F_max ... is
not essential in our algorithm").

The driver owns the one ``np.random.Generator(seed)`` of the run; the evaluation (the only
part that runs in parallel) is deterministic, so the result depends on the seed only.
Step 2 looks each chromosome up in the lookup table first and evaluates only distinct new
ones, through an *evaluator*: ``evaluator(Y0) -> EvaluationBatch`` for the decoded new
chromosomes. The GA alone uses ``CostEvaluator``; the hybrid (hybrid.py) an evaluator whose
result is the matured individual of each chromosome's SQP life, which the driver re-encodes
into the population (``lamarckian=True``).

Chunking: the new chromosomes are split into contiguous chunks, one task each, as many as the
executor runs at once times ``GAOptions.chunks_per_worker`` (one chunk on a serial
executor), or ``GAOptions.chunk_size`` rows. Results are then independent of the executor
provided ``problem.penalised_cost(Y)`` gives every row the value it would get alone (no
cross-row reductions or batch-size dependent code paths); pin ``chunk_size`` otherwise.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from . import operators as ops
from .encoding import Encoding
from .lookup import LookupTable
from .options import GAOptions, GAResult


@dataclass
class EvaluationBatch:
    y: np.ndarray             # (m, n) the individuals evaluated (matured for the hybrid)
    cost: np.ndarray          # (m,) penalised cost of ``y``
    cost_evaluations: int = 0
    gradient_evaluations: int = 0
    sqp_steps: int = 0


def chunk_slices(n_items: int, executor, options: GAOptions) -> list[slice]:
    """Contiguous chunks of the items for parallel tasks (one chunk on a serial executor)."""
    if n_items <= 0:
        return []
    if options.chunk_size is not None:
        size = int(options.chunk_size)
    else:
        workers = max(1, int(getattr(executor, "parallelism", 1)))
        n_chunks = 1 if workers == 1 else min(n_items, workers * max(1, options.chunks_per_worker))
        size = -(-n_items // n_chunks)
    return [slice(i, min(i + size, n_items)) for i in range(0, n_items, size)]


def _penalised_cost_task(problem, Y):
    """Worker task: the penalised cost of a chunk of the population (eq. 3.46), with one BLAS
    thread (see sqp.single_threaded_blas: results must not depend on the worker's threads)."""
    from ..sqp import single_threaded_blas
    with single_threaded_blas():
        return np.asarray(problem.penalised_cost(np.asarray(Y, dtype=float)),
                          dtype=float).reshape(-1)


class CostEvaluator:
    """Fitness of the plain GA: ``problem.penalised_cost`` of population chunks, in parallel."""

    def __init__(self, problem, executor, options: GAOptions):
        self.problem, self.executor, self.options = problem, executor, options

    def __call__(self, Y0: np.ndarray) -> EvaluationBatch:
        slices = chunk_slices(len(Y0), self.executor, self.options)
        parts = self.executor.map(_penalised_cost_task, [Y0[s] for s in slices],
                                  context=self.problem)
        cost = np.concatenate(parts) if parts else np.zeros(0)
        return EvaluationBatch(y=np.array(Y0, dtype=float), cost=cost,
                               cost_evaluations=len(Y0))


class GeneticAlgorithm:
    """One run of the GA of section 3.6.3 (``run``). ``lamarckian``: the evaluator returns
    matured individuals, which replace the chromosomes (re-encoded) in the population."""

    def __init__(self, problem, options: GAOptions, evaluator, lamarckian: bool = False,
                 callback=None):
        self.problem = problem
        self.options = options.validate()
        self.evaluator = evaluator
        self.lamarckian = bool(lamarckian)
        self.callback = callback
        self.encoding = Encoding.for_problem(problem, gray=options.gray_code)
        if self.encoding.n_vars != int(problem.n_vars):
            raise ValueError("problem.n_vars does not match its bounds")
        self.rng = np.random.default_rng(options.seed)
        self.table = LookupTable(options.n_g, options.population)
        self.evaluations = 0
        self.gradient_evaluations = 0
        self.sqp_steps = 0
        self.lookups = 0
        self.history: list[dict] = []

    # -- step 2: fitness of a generation, through the lookup table ---------------------------
    def evaluate(self, bits: np.ndarray, generation: int):
        """Costs and design variables of a population; new chromosomes are evaluated once
        each, the rest come from the lookup table. With ``lamarckian`` the matured
        individuals replace the chromosomes (``bits`` is updated in place)."""
        P = bits.shape[0]
        enc = self.encoding
        keys = enc.keys(bits)
        y = np.empty((P, enc.n_vars))
        cost = np.empty(P)
        pending: dict[bytes, list[int]] = {}
        hits = []
        for i, k in enumerate(keys):
            if k in pending:
                pending[k].append(i)
                self.lookups += 1
                continue
            e = self.table.get(k, generation)
            if e is None:
                pending[k] = [i]
            else:
                y[i], cost[i] = e.y, e.cost
                self.lookups += 1
                hits.append(i)
        if self.lamarckian and hits:
            bits[hits] = enc.encode(y[hits])      # a remembered infant becomes its mature self
        new = list(pending.items())
        if new:
            first = np.array([idx[0] for _, idx in new])
            batch = self.evaluator(enc.decode(bits[first]))
            self.evaluations += int(batch.cost_evaluations)
            self.gradient_evaluations += int(batch.gradient_evaluations)
            self.sqp_steps += int(batch.sqp_steps)
            c = np.asarray(batch.cost, dtype=float)
            c = np.where(np.isfinite(c), c, np.inf)
            ym = np.asarray(batch.y, dtype=float)
            mature_bits = enc.encode(ym) if self.lamarckian else None
            mature_keys = enc.keys(mature_bits) if self.lamarckian else None
            for j, (k, idx) in enumerate(new):
                y[idx], cost[idx] = ym[j], c[j]
                self.table.put(k, c[j], ym[j], generation)
                if self.lamarckian:
                    bits[idx] = mature_bits[j]
                    mk = mature_keys[j]
                    old = self.table._d.get(mk)
                    if old is None or old.cost > c[j]:
                        self.table.put(mk, c[j], ym[j], generation)
            self.table.maybe_prune(generation)
        return y, cost, len(new)

    def _improved(self, new: float, old: float) -> bool:
        o = self.options
        if not np.isfinite(new):
            return False
        if not np.isfinite(old):
            return True
        return new < old - (o.improvement_atol + o.improvement_rtol * abs(old))

    # -- the loop ---------------------------------------------------------------------------
    def run(self) -> GAResult:
        o = self.options
        enc = self.encoding
        t0 = time.perf_counter()
        P = int(o.population)
        rng = self.rng

        # 1. encoding and initial population
        bits = enc.random_population(rng, P)
        if o.initial_population is not None:
            init = np.atleast_2d(np.asarray(o.initial_population, dtype=float))[:P]
            if init.shape[1] != enc.n_vars:
                raise ValueError("initial_population must have n_vars columns")
            bits[: len(init)] = enc.encode(init)

        generation = 0
        y, cost, n_new = self.evaluate(bits, generation)
        best = int(np.argmin(cost))
        best_bits, best_y, best_cost = bits[best].copy(), y[best].copy(), float(cost[best])
        i_same = 0
        reason, converged, cancelled = "", False, False

        while True:
            D = ops.dominance(bits, best)
            rate = ops.adaptive_mutation_rate(o.mutation_rate, D, i_same, o.i_max, o.d_max)
            sigma = ops.selection_exponent(o.selection_pressure, D, i_same, o.i_max, o.d_max)
            info = {
                "phase": "ga", "generation": generation, "best_cost": best_cost,
                "best_y": best_y.copy(), "dominance": D, "mutation_rate": rate,
                "selection_exponent": sigma, "evaluations": self.evaluations,
                "gradient_evaluations": self.gradient_evaluations,
                "sqp_steps": self.sqp_steps, "elapsed": time.perf_counter() - t0,
                "i_same": i_same, "new_chromosomes": n_new, "lookups": self.lookups,
                "table_size": len(self.table),
                "mean_cost": float(np.mean(cost[np.isfinite(cost)])) if np.isfinite(cost).any()
                else float("inf"),
            }
            h = dict(info)
            if not o.history_best_y:
                h.pop("best_y")
            self.history.append(h)
            if self.callback is not None and self.callback(info) is False:
                reason, cancelled = "cancelled", True
                break
            # convergence criteria (section 3.6.3)
            if i_same > o.i_max:
                reason, converged = "I_same > I_max", True
                break
            if D > o.d_max:
                reason, converged = "D > D_max", True
                break
            if generation >= o.max_generations:
                reason = "max_generations"
                break
            if o.max_evaluations is not None and self.evaluations >= o.max_evaluations:
                reason = "max_evaluations"
                break

            # 3. selection (median truncation, shift, exponential scaling, roulette, elitism)
            chosen = ops.select(rng, -cost, sigma, P)
            # 4. recombination (multiple crossover); 5. mutation
            children, _ = ops.recombine(rng, bits[chosen], o.mean_crossovers, o.crossover_sd)
            children, _ = ops.mutate(rng, children, rate)
            generation += 1
            bits = children
            y, cost, n_new = self.evaluate(bits, generation)

            # elitism, second form: "on the condition that the maximum fitness of the new
            # generation does not equal or exceed the past best it is reinserted in place of
            # the new worst performer"
            ops.reinsert_past_best(bits, y, cost, best_bits, best_y, best_cost)
            best = int(np.argmin(cost))
            if self._improved(float(cost[best]), best_cost):
                i_same = 0
            else:
                i_same += 1
            if cost[best] <= best_cost:
                best_bits, best_y, best_cost = bits[best].copy(), y[best].copy(), float(cost[best])

        return GAResult(
            x=best_y.copy(), cost=best_cost, generations=generation,
            evaluations=self.evaluations, gradient_evaluations=self.gradient_evaluations,
            sqp_steps=self.sqp_steps, converged=converged, reason=reason,
            history=self.history, wall_time=time.perf_counter() - t0, seed=o.seed,
            lookups=self.lookups, ga_cost=best_cost, ga_x=best_y.copy(),
            n_bits=enc.n_bits, cancelled=cancelled, population=np.array(y),
            population_cost=np.array(cost))
