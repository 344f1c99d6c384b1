"""The one result type of every solve (``solver.solve``), whatever the method.

A :class:`Solution` holds the design (node controls and final time), the trajectory on the
transcription's grid, the objective and its terms, the constraint violations on the grid and
after re-simulation with an adaptive integrator (resimulate.py), counts and wall time. It is
what the CLI prints, the action server returns and the recorder writes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from arm_records.prediction import PredictionSummary


@dataclass
class Trajectory:
    """The motion on the grid: normalised times tau (K,), states x (K, 2n), controls u (K, m)
    and, for reporting, the node controls U (N, m)."""

    tau: np.ndarray
    x: np.ndarray
    u: np.ndarray
    final_time: float
    U: np.ndarray | None = None


@dataclass
class Solution:
    name: str
    method: str
    y: np.ndarray                       # design: node controls (row-major) and final time
    cost: float                         # the objective (for ga-sqp: the penalised J)
    final_time: float
    terminal_violation: float           # ||S|| on the grid
    wall_time: float
    seed: int
    success: bool                       # constraints met on the grid and re-simulated
    reason: str
    objective_terms: dict = field(default_factory=dict)
    grid_violations: dict = field(default_factory=dict)        # defect, terminal, path
    resimulated_violations: dict = field(default_factory=dict)  # terminal, path, state diff
    steps_per_interval: int = 0
    generations: int = 0
    objective_evaluations: int = 0
    gradient_evaluations: int = 0
    sqp_steps: int = 0                  # local-solver iterations, all lives and the finish
    local_solves: int = 0
    converged: bool = False             # the global layer's stopping rule was met
    cancelled: bool = False
    history: list = field(default_factory=list)
    evaluation: Trajectory | None = None
    task: int | None = None             # the thesis task predicted (the problem's ``task``)
    model: str | None = None            # the arm_model model the problem is posed on

    def record(self, coordinates=None, controls=None):
        """The result summary (arm_records.prediction.PredictionSummary; non-finite values as
        None); ``coordinates``/``controls`` name the recorded columns."""
        def clean(v):
            if isinstance(v, (float, np.floating)):
                v = float(v)
                return v if math.isfinite(v) else None
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (np.integer,)):
                return int(v)
            return v

        fields = clean({
            "problem": self.name, "task": self.task, "model": self.model,
            "method": self.method,
            "final_time": self.final_time,
            "cost": self.cost, "terminal_violation": self.terminal_violation,
            "success": self.success, "reason": self.reason,
            "objective_terms": self.objective_terms,
            "grid_violations": self.grid_violations,
            "resimulated_violations": self.resimulated_violations,
            "steps_per_interval": self.steps_per_interval,
            "generations": self.generations,
            "objective_evaluations": self.objective_evaluations,
            "gradient_evaluations": self.gradient_evaluations,
            "sqp_steps": self.sqp_steps, "local_solves": self.local_solves,
            "wall_time_s": self.wall_time, "seed": self.seed, "converged": self.converged,
            "cancelled": self.cancelled})
        return PredictionSummary(**fields, coordinates=None if coordinates is None else
                                 list(coordinates), controls=None if controls is None else
                                 list(controls))

    def summary(self):
        """:meth:`record` as plain data (the ``/optimizer/result`` YAML and ``--json``)."""
        return self.record().to_dict()
