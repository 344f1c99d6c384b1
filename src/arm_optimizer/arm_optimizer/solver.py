"""Solve a problem definition: one entry (:func:`solve`), one result (solution.Solution).

The dispatcher (as scipy.optimize.minimize): the method plug-ins are direct_hybrid.py
('hybrid': the GA with IPOPT lives on the problem's direct transcription; 'multistart') and
ga_sqp.py ('ga-sqp': the thesis's single-shooting hybrid GA-SQP, section 3.6.4). Every
optimal-control solution is re-simulated adaptively (resimulate.py) and judged on both its
grid and the re-simulation (solution.checked_solution); the direct methods refine their
grid while the two disagree."""
from __future__ import annotations

from .definitions import METHODS
from .problem import OptimalControlProblem
from .settings import SolverSettings
from .solution import TOL_GRID, TOL_RESIM, Solution  # noqa: F401  (the names callers use)


def solve(definition, executor=None, callback=None, method=None, designs=None):
    """Solve ``definition`` by ``method`` (default: the problem's ``sqp.method``, else
    'hybrid' for optimal control problems); one :class:`Solution` whatever the method.

    - 'hybrid': the GA (section 3.6.3) with IPOPT lives on the problem's direct
      transcription (direct_hybrid.py, transcription.py), then IPOPT to convergence from the
      best lives;
    - 'multistart': IPOPT to convergence from ``sqp.starts`` random chromosomes;
    - 'ga-sqp': the thesis's single-shooting hybrid GA-SQP (ga_sqp.py), finished by the
      constrained SQP or SLSQP.

    Settings come from the problem file's ``sqp`` section (settings.SolverSettings, one set
    of defaults). Every solution is re-simulated adaptively and judged (solution.
    checked_solution); with 'hybrid' and 'multistart', while the re-simulated terminal
    violation exceeds ``TOL_RESIM`` the steps per interval are doubled (up to
    ``sqp.max_steps_per_interval``) and the NLP is solved again from the last solution (the
    grid's accuracy is the transcription's business, not the user's).

    ``designs`` (S, n_vars): multistart's starting chromosomes (controls at the nodes and the
    final time) instead of ``sqp.starts`` random ones."""
    problem = definition.problem
    settings = SolverSettings.from_sqp(definition.sqp, f"problem {definition.name}")
    method = method or settings.method
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r} (known: {', '.join(METHODS)})")
    if not isinstance(problem, OptimalControlProblem) or method == "ga-sqp":
        from .ga_sqp import solve_ga_sqp

        return solve_ga_sqp(definition, settings, executor, callback)
    if designs is not None and method != "multistart":
        raise ValueError("designs are the starts of method 'multistart'")
    from .direct_hybrid import solve_direct

    return solve_direct(definition, settings, method, executor, callback, designs)


