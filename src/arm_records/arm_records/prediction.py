"""The optimizer's result summary: the ``/optimizer/result`` message (latched topic and bag),
the action result's YAML and ``arm-optimizer solve --json``. arm_optimizer's Solution
(the one result type of a solve) writes it; arm_compare reads it.

It states the thesis task the prediction is of (``task``: section 4.2.4's reach is task 1,
the 5 kg lift task 7, section 5.8) from the problem file, so no reader has to recover it from
the problem's name. A value that was not finite is recorded as None (YAML/JSON have no NaN).
"""
from __future__ import annotations

from dataclasses import dataclass

from .checked import YamlRecord, opt, req

RESULT_FORMAT = "arm_optimizer.result/1"


@dataclass
class PredictionSummary(YamlRecord):
    """What a solve found (Solution, arm_optimizer/solution.py) and how it was checked: the
    objective and its terms, the constraint violations on the grid and re-simulated with an
    adaptive integrator, counts and wall time; ``coordinates`` and ``controls`` name the
    columns of the recorded trajectory and controls."""
    WHAT = "result summary"
    FORMAT = RESULT_FORMAT

    problem: str = req("str")
    task: int = opt("int", keep_none=True)
    model: str = opt("str")                  # the arm_model model it was predicted with
    method: str = opt("str")
    final_time: float = opt("float", keep_none=True)
    cost: float = opt("float", keep_none=True)
    terminal_violation: float = opt("float", keep_none=True)
    success: bool = opt("bool")
    reason: str = opt("str")
    objective_terms: dict = opt("mapping")
    grid_violations: dict = opt("mapping")
    resimulated_violations: dict = opt("mapping")
    steps_per_interval: int = opt("int")
    generations: int = opt("int")
    objective_evaluations: int = opt("int")
    gradient_evaluations: int = opt("int")
    sqp_steps: int = opt("int")
    local_solves: int = opt("int")
    wall_time_s: float = opt("float")
    seed: int = opt("int", keep_none=True)
    converged: bool = opt("bool")
    cancelled: bool = opt("bool")
    coordinates: list = opt("list[str]")
    controls: list = opt("list[str]")
    bag: str = opt("str")
    # what reproduces the solution: the resolved problem file (every override written in;
    # arm_optimizer.definitions.Definition.resolved) and the model variant (muscle-law
    # override, activation dynamics, every parameter's value)
    definition: dict = opt("mapping")
    model_variant: dict = opt("mapping")

    def validate(self, source=None):
        if self.task is not None and self.task < 1:
            self.fail("task", f"a task number is 1 or more, got {self.task}", source)
        if self.final_time is not None and not self.final_time > 0:
            self.fail("final_time", f"must be positive, got {self.final_time}", source)

