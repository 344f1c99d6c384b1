"""Independent check of a predicted motion: its controls integrated by an adaptive integrator.

A direct transcription meets its terminal and path constraints on its own fixed grid (RK4
steps, section 3.3); an optimiser can exploit that grid's integration error and report a
motion the model cannot make. Here the solution's node controls, linearly interpolated in
normalised time (eq. 3.25), drive the model's state equations (eq. 2.10) through scipy's
``solve_ivp`` (DOP853, tight tolerances), restarted at every control node where the control
has a kink. The terminal conditions and path constraints are then evaluated on that
trajectory (the path constraints also between the grid points, on the dense output).
Nothing here shares code with the transcriptions' integrators.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp


@dataclass
class Resimulation:
    tau: np.ndarray                 # normalised times of ``x`` (the problem's grid)
    x: np.ndarray                   # (K, 2n) adaptive trajectory at those times
    terminal_violation: float       # ||S(x(tf))||
    path_violation: float           # largest excess over a path constraint (dense samples)
    max_state_difference: float     # largest |x_adaptive - x_grid| over the grid, if given
    success: bool
    message: str
    seconds: float = 0.0


def resimulate(problem, U, final_time, x_grid=None, rtol=1e-10, atol=1e-10, samples=8):
    """Re-simulate node controls ``U`` (N, m) over ``final_time`` (see module docstring).

    ``x_grid`` (K, 2n): the transcription's own trajectory on the problem's grid, compared
    point by point. ``samples``: dense-output points per control interval for the path
    constraints."""
    t_start = time.perf_counter()
    U = np.asarray(U, dtype=float)
    N = U.shape[0]
    p = float(final_time)
    model, params = problem.model, problem.params
    nodes_t = np.linspace(0.0, p, N)

    def rhs(t, x, k):
        w = (t - nodes_t[k]) / (nodes_t[k + 1] - nodes_t[k])
        u = (1 - w) * U[k] + w * U[k + 1]
        return model.state_derivative(x[None], u[None], params)[0]

    tau_grid = np.asarray(problem.tau) if x_grid is None or len(x_grid) == len(problem.tau) \
        else np.linspace(0.0, 1.0, len(x_grid))
    t_grid = tau_grid * p
    xs = np.full((len(t_grid), problem.n_x), np.nan)
    dense = []
    x = np.asarray(problem.x0, dtype=float).copy()
    ok, message = True, "ok"
    # the control interval each grid point is read from (by its normalised time: rounding
    # in t could leave an interval with none of its points)
    owner = np.clip(np.floor(tau_grid * (N - 1) + 1e-9).astype(int), 0, N - 2)
    with np.errstate(all="ignore"):
        for k in range(N - 1):
            t0, t1 = nodes_t[k], nodes_t[k + 1]
            inside = owner == k
            sol = solve_ivp(rhs, (t0, t1), x, method="DOP853", rtol=rtol, atol=atol,
                            args=(k,), dense_output=True)
            if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
                ok, message = False, f"integration failed in interval {k}: {sol.message}"
                break
            if inside.any():
                xs[inside] = sol.sol(np.clip(t_grid[inside], t0, t1)).T
            dense.append(sol.sol(np.linspace(t0, t1, samples + 1)).T)
            x = sol.y[:, -1]
    if ok:
        S, _ = problem._terminal(x[None])
        terminal = float(np.linalg.norm(S[0]))
        path = problem.path_excess(np.concatenate(dense))
        diff = (float(np.max(np.abs(xs - x_grid))) if x_grid is not None else float("nan"))
    else:
        terminal = path = diff = float("inf")
    return Resimulation(tau=tau_grid, x=xs, terminal_violation=terminal,
                        path_violation=max(path, 0.0), max_state_difference=diff,
                        success=ok, message=message, seconds=time.perf_counter() - t_start)
