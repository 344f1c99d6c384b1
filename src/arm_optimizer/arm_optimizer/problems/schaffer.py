"""Schaffer's F6 benchmark (section 3.7, eq. 3.47) in any dimension N_D.

    max f(y) = 0.5 - (sin^2(sqrt(y^T y)) - 0.5) / (1 + 0.001 y^T y)^2,   -100 <= y_i <= 100

posed as a minimisation of ``cost = 1 - f`` (optimum 0 at y = 0), written without
cancellation as

    cost = (sin^2 r + 0.001 s + 5e-7 s^2) / (1 + 0.001 s)^2,    s = y^T y,  r = sqrt(s)

(so the cost near the optimum, about 1.001 s, keeps its relative precision). Infinitely many
concentric rings of local optima; the first ring (r ~ pi) has f ~ 0.990, close to the global
1. The thesis asks for the solution "to a precision of two decimal points", so the default
resolution is 0.01 (15 bits per variable by the rule of ga/encoding.py; the thesis's GA used
22 bits per variable, a grid of 200 / (2**22 - 1) = 4.8e-5: pass ``bits=22`` for that).
There are no constraints, and the penalised cost is the cost (``penalty_free``).

Success ("the precise optimum (to within 1e-5)", section 3.7): ``cost <= 1e-5``, i.e.
f >= 0.99999, which only the central peak reaches (|y| < 3.2e-3).
"""
from __future__ import annotations

import numpy as np

from ..ga.encoding import resolution_for_bits

SOLVED_TOL = 1e-5


class SchafferF6:
    penalty_free = True   # penalised_cost(Y) == [cost(y) for y in Y] (no constraints)

    def __init__(self, n_vars: int = 2, bound: float = 100.0, resolution: float = 0.01,
                 bits: int | None = None):
        self.n_vars = int(n_vars)
        if self.n_vars < 1:
            raise ValueError("SchafferF6: n_vars must be >= 1")
        self.lower = np.full(self.n_vars, -float(bound))
        self.upper = np.full(self.n_vars, float(bound))
        if bits is not None:
            resolution = float(resolution_for_bits(-bound, bound, int(bits)))
        self.resolution = np.full(self.n_vars, float(resolution))
        self.name = f"schaffer_f6_{self.n_vars}d"

    # -- eq. 3.47 ------------------------------------------------------------------------
    @staticmethod
    def f(Y) -> np.ndarray:
        """The thesis's objective f (to maximise), over rows of Y."""
        return 1.0 - SchafferF6._cost_rows(np.atleast_2d(np.asarray(Y, dtype=float)))

    @staticmethod
    def _cost_rows(Y: np.ndarray) -> np.ndarray:
        s = np.einsum("ij,ij->i", Y, Y)
        d = 1.0 + 1e-3 * s
        return (np.sin(np.sqrt(s)) ** 2 + 1e-3 * s + 5e-7 * s * s) / (d * d)

    def penalised_cost(self, Y) -> np.ndarray:
        """(P, n) -> (P,): 1 - f (no constraints, so no penalties; eq. 3.46 with F_max = 1)."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        return self._cost_rows(Y)

    def cost(self, y) -> float:
        return float(self._cost_rows(np.asarray(y, dtype=float).reshape(1, -1))[0])

    def cost_and_gradient(self, y):
        """1 - f and its analytic gradient d(1 - f)/dy = 2 y dcost/ds."""
        y = np.asarray(y, dtype=float).reshape(-1)
        s = float(y @ y)
        r = np.sqrt(s)
        d = 1.0 + 1e-3 * s
        num = np.sin(r) ** 2 + 1e-3 * s + 5e-7 * s * s
        # d(sin^2 r)/ds = sin(2r) / (2r)  (-> 1 as r -> 0): np.sinc(x) = sin(pi x) / (pi x)
        dnum = np.sinc(2.0 * r / np.pi) + 1e-3 + 1e-6 * s
        dcost_ds = dnum / d ** 2 - 2e-3 * num / d ** 3
        return float(num / d ** 2), 2.0 * y * dcost_ds

    def inequality(self, y) -> np.ndarray:
        return np.zeros(0)

    def inequality_jacobian(self, y) -> np.ndarray:
        return np.zeros((0, self.n_vars))

    @staticmethod
    def solved(cost: float, tol: float = SOLVED_TOL) -> bool:
        """On the central peak to within ``tol`` (thesis: "precise optimum (to within 1e-5)")."""
        return bool(np.isfinite(cost) and cost <= tol)
