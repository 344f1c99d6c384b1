"""Options and result of the genetic algorithm (section 3.6.3) and the hybrid (section 3.6.4)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np


@dataclass
class GAOptions:
    """Parameters of the genetic algorithm (section 3.6.3).

    population        N_p, chromosomes per generation
    mean_crossovers   user's mean number of crossover points ("blurred" per couple by a
                      normal distribution of standard deviation ``crossover_sd``)
    mutation_rate     M_0, the set mutation rate (adapted between M_0/2 and 2 M_0)
    i_max             I_max: converged when I_same > I_max (generations without improvement)
    d_max             D_max: converged when the dominance D > D_max (the thesis notes
                      D_max <= 1 - 2 M_r because of the random mutations)
    n_g               lookup table keeps n_g .. 2 n_g of the most recent generations
    max_generations   safety cap on the generations bred after the initial one (reported as
                      reason 'max_generations', converged False)
    max_evaluations   optional cap on objective evaluations (checked between generations)
    seed              seed of the one ``np.random.Generator`` of the run
    selection_pressure  sigma_0 of the exponential fitness scaling (see ga/operators.py)
    improvement_rtol, improvement_atol
                      the best cost "has remained the same" (I_same += 1) unless it drops by
                      more than atol + rtol |best|
    initial_population  optional (m, n_vars) design vectors put (quantised) in place of the
                      first m random chromosomes, e.g. an initial guess
    chunk_size        rows per parallel task; None: ``chunks_per_worker`` tasks per worker
                      of the executor (one task on a serial executor)
    history_best_y    keep ``best_y`` in the per-generation history entries
    gray_code         reflected-binary (Gray) coding of each variable's integer instead of
                      plain binary (ga/encoding.py explains why it is the default)

    The defaults of mean_crossovers (2), mutation_rate (0.02) and n_g (4: "the current as
    well as the past three generations") are the thesis's; crossover_sd, i_max, d_max and
    selection_pressure are not given in the thesis and were tuned on the Schaffer benchmark
    (bench/schaffer_table31.py), the same values for every row of Table 3.1.
    """

    population: int = 50
    mean_crossovers: float = 2.0
    crossover_sd: float = 0.3
    mutation_rate: float = 0.02
    i_max: int = 40
    d_max: float = 0.9
    n_g: int = 4
    max_generations: int = 500
    max_evaluations: Optional[int] = None
    seed: int = 0
    selection_pressure: float = 0.35
    improvement_rtol: float = 1e-9
    improvement_atol: float = 1e-12
    initial_population: Optional[np.ndarray] = None
    chunk_size: Optional[int] = None
    chunks_per_worker: int = 2
    history_best_y: bool = True
    gray_code: bool = True

    def validate(self) -> "GAOptions":
        if int(self.population) < 2:
            raise ValueError("GAOptions.population must be >= 2")
        if not (0.0 <= self.mutation_rate <= 0.5):
            raise ValueError("GAOptions.mutation_rate must be in [0, 0.5]")
        if self.mean_crossovers < 0 or self.crossover_sd < 0:
            raise ValueError("GAOptions.mean_crossovers and crossover_sd must be >= 0")
        if int(self.i_max) < 1:
            raise ValueError("GAOptions.i_max must be >= 1")
        if not (0.5 < self.d_max <= 1.0):
            raise ValueError("GAOptions.d_max must be in (0.5, 1]")
        if int(self.n_g) < 1:
            raise ValueError("GAOptions.n_g must be >= 1")
        if int(self.max_generations) < 0:
            raise ValueError("GAOptions.max_generations must be >= 0")
        if self.chunk_size is not None and int(self.chunk_size) < 1:
            raise ValueError("GAOptions.chunk_size must be >= 1")
        return self


@dataclass
class GAResult:
    """Outcome of ``hybrid.optimize`` (GA alone or GA-SQP).

    x, cost           the best design variables and their penalised cost (eq. 3.46 / 4.35)
    generations       generations bred after the initial population (generation 0)
    evaluations       true objective evaluations (population fitnesses not found in the
                      lookup table, plus every cost evaluation inside the SQP, line searches
                      included); lookups are not counted
    gradient_evaluations, sqp_steps   of all SQP lives and the final SQP
    converged, reason 'I_same > I_max', 'D > D_max' (converged) or 'max_generations',
                      'max_evaluations', 'cancelled' (not converged)
    history           one info dict per generation (see ``hybrid.optimize``)
    population, population_cost   the last generation (design variables, penalised costs)
    """

    x: np.ndarray
    cost: float
    generations: int
    evaluations: int
    gradient_evaluations: int
    sqp_steps: int
    converged: bool
    reason: str
    history: list = field(default_factory=list)
    wall_time: float = 0.0
    seed: int = 0
    population: object = None        # the last generation's design variables (P, n)
    population_cost: object = None   # and their penalised costs (P,)
    lookups: int = 0
    ga_cost: float = float("nan")          # best penalised cost when the GA stopped
    ga_x: Optional[np.ndarray] = None
    final_sqp: Optional[dict] = None       # summary of the dominant individual's final SQP
    n_bits: int = 0
    cancelled: bool = False

    def summary(self) -> dict:
        return {"cost": float(self.cost), "generations": int(self.generations),
                "evaluations": int(self.evaluations),
                "gradient_evaluations": int(self.gradient_evaluations),
                "sqp_steps": int(self.sqp_steps), "converged": bool(self.converged),
                "reason": self.reason, "wall_time": float(self.wall_time),
                "seed": int(self.seed), "lookups": int(self.lookups),
                "n_bits": int(self.n_bits)}
