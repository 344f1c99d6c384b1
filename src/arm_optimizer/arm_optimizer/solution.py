"""The one result type of every solve (``solver.solve``), whatever the method.

A :class:`Solution` holds the design (node controls and final time), the trajectory on the
transcription's grid, the objective and its terms, the constraint violations on the grid and
after re-simulation with an adaptive integrator (resimulate.py), counts and wall time. It is
what the CLI prints, the action server returns and the recorder writes. How a solution is
judged (:func:`checked_solution`: on its grid and re-simulated, TOL_GRID and TOL_RESIM) is
here too, the same for every method.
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
    definition: dict = field(default_factory=dict)     # Definition.resolved(): the problem file
    model_variant: dict = field(default_factory=dict)  # Definition.model_variant

    def record(self, coordinates=None, controls=None):
        """The result summary (arm_records.prediction.PredictionSummary; non-finite values as
        None); ``coordinates``/``controls`` name the recorded columns."""
        def clean(v):
            if isinstance(v, (float, np.floating)):
                v = float(v)
                return v if math.isfinite(v) else None
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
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
            "cancelled": self.cancelled, "definition": self.definition,
            "model_variant": self.model_variant})
        return PredictionSummary(**fields, coordinates=None if coordinates is None else
                                 list(coordinates), controls=None if controls is None else
                                 list(controls))

    def summary(self):
        """:meth:`record` as plain data (the ``/optimizer/result`` YAML and ``--json``)."""
        return self.record().to_dict()


class Cancellable:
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


def grid_ok(grid):
    return grid["defect"] <= TOL_GRID and grid["terminal"] <= TOL_GRID and \
        grid["path"] <= TOL_GRID


def checked_solution(definition, method, problem, y, cost, traj, grid, terms, spi, wall,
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
    ok_grid = grid_ok(grid)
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
                    definition=definition.resolved(), model_variant=definition.model_variant,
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
REFINE_ITERATIONS = 100   # IPOPT iterations of a warm start on a refined grid
