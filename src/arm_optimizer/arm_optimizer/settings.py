"""The solver settings of a problem file's ``sqp`` section, typed, with one set of defaults.

Every method reads its settings from :class:`SolverSettings` (solver.solve), so a key means
the same, and defaults to the same, whichever path runs it. What each key does and which
methods read it: docs/problem_file.md.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from .errors import ProblemError


@dataclass(frozen=True)
class SolverSettings:
    """``sqp`` of a problem file (defaults are the values when the key is absent)."""

    method: str = "hybrid"            # hybrid | multistart | ga-sqp
    n_sqp: int = 10                   # local-solver iterations of a chromosome's life
    final_iterations: int = 500       # local-solver iterations of the finish
    final_candidates: int = 4         # starts of the finish (best distinct lives)
    starts: int = 8                   # multistart: random starts
    initial_states: str = "simulate"  # direct methods: simulate | interpolate | bounds
    fine_restart: str = "warm"        # hybrid with coarser lives: warm | cold
    life_steps_per_interval: int | None = None   # hybrid: the lives' grid (None: problem's)
    max_steps_per_interval: int = 16  # refinement limit of the direct methods
    barrier: str = "monotone"         # IPOPT mu_strategy of cold starts
    hessian: str = "exact"            # IPOPT: exact | limited-memory (L-BFGS)
    compiled: bool = False            # the NLP compiled to C (local_ipopt.compiled_nlp)
    life: str = "constrained"         # ga-sqp: constrained | penalised lives
    finish: str = "constrained"       # ga-sqp: constrained | slsqp finish
    hybrid: bool = True               # ga-sqp: False runs the GA alone

    @classmethod
    def from_sqp(cls, sqp, where="problem"):
        """From a (schema-checked) ``sqp`` mapping; ``through`` belongs to the starts
        (transcription.InitialStates) and is skipped here."""
        known = {f.name: f for f in fields(cls)}
        kw = {}
        for key, value in dict(sqp or {}).items():
            if key == "through":
                continue
            if key not in known:
                raise ProblemError(f"{where}: sqp.{key}: unknown setting")
            default = known[key].default
            if isinstance(default, bool):
                kw[key] = bool(value)
            elif isinstance(default, int) or key == "life_steps_per_interval":
                kw[key] = None if value is None else int(value)
            else:
                kw[key] = str(value)
        return cls(**kw)
