"""Local SQP solver (section 3.6.1, "Constrained: Lagrange-Newton (SQP) Method").

    min  cost(y)   subject to   lower <= y <= upper,   c(y) <= 0

with the problem's analytic gradients (eq. 3.30-3.32 for the optimal-control problems) and
constraint Jacobian. The solver is scipy's SLSQP (Kraft's sequential least-squares QP: a
quasi-Newton (BFGS) Lagrangian Hessian, active-set QP subproblems and an L1 merit-function
line search, the scheme of eq. 3.40-3.45), used in two modes:

* a bounded "life" (section 3.6.4): at most ``max_iterations`` (N_SQP) major iterations, for
  the hybrid GA-SQP, where a chromosome "grows" by a few SQP steps;
* to completion (``max_iterations`` large, tight ``ftol``) for the dominant individual at
  the GA's convergence.

Robustness: the start is clipped into the bounds and every evaluation point is clipped too;
failures of the model (exceptions, non-finite cost or gradient) and of SLSQP end the run,
and the best point seen is returned (the lowest cost among the points within
``feasibility_tol`` of the constraints, else the least infeasible one), never a point worse
than the start.

Problem protocol used: ``lower``, ``upper``, ``cost_and_gradient(y) -> (J, dJ/dy)``,
``inequality(y) -> (l,)`` and ``inequality_jacobian(y) -> (l, n)`` (``c(y) <= 0``; optional,
none when absent), and optionally ``cost(y) -> J`` (cost without its gradient, used for the
line-search points; without it the gradient is computed with every cost).
"""
from __future__ import annotations

import contextlib
import ctypes
import threading
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

# -- reproducibility: one BLAS thread ------------------------------------------------------
# SLSQP's linear algebra goes through scipy's bundled OpenBLAS, whose results differ in the
# last bits with its thread count (measured: 57 of 200 five-step lives on the 4-D Schaffer
# problem differ by ~1e-14 between OPENBLAS_NUM_THREADS=1 and 2). Dask workers run with one
# BLAS thread, a process pool or the driver with as many as cores, so the same seed would not
# give the same result everywhere. Every SQP run and every evaluation task therefore runs
# with one BLAS thread for the calling thread (OpenBLAS >= 0.3.27
# ``openblas_set_num_threads_local``; other threads of the process are not affected). Where
# the symbol is missing nothing is changed.
_BLAS_SETTERS = None
_BLAS_LOCK = threading.Lock()


def _blas_thread_setters():
    global _BLAS_SETTERS
    with _BLAS_LOCK:
        if _BLAS_SETTERS is None:
            setters = []
            try:
                with open("/proc/self/maps") as fh:
                    paths = {ln.split()[-1] for ln in fh
                             if "openblas" in ln.lower() and ln.split()[-1].startswith("/")}
            except OSError:  # pragma: no cover - not Linux
                paths = set()
            for path in sorted(paths):
                try:
                    f = ctypes.CDLL(path).openblas_set_num_threads_local
                except (OSError, AttributeError):
                    continue
                f.restype, f.argtypes = ctypes.c_int, [ctypes.c_int]
                setters.append(f)
            _BLAS_SETTERS = setters
        return _BLAS_SETTERS


@contextlib.contextmanager
def single_threaded_blas():
    """Run the block with one OpenBLAS thread in the calling thread (restored after)."""
    setters = _blas_thread_setters()
    previous = [f(1) for f in setters]
    try:
        yield
    finally:
        for f, n in zip(setters, previous):
            f(max(int(n), 1))


@dataclass
class SQPResult:
    x: np.ndarray
    cost: float
    iterations: int
    n_cost_evals: int
    n_grad_evals: int
    success: bool
    message: str
    max_violation: float = 0.0
    n_constraint_evals: int = 0
    stopped: bool = False          # stopped by the iteration callback

    def summary(self) -> dict:
        return {"cost": float(self.cost), "iterations": int(self.iterations),
                "n_cost_evals": int(self.n_cost_evals),
                "n_grad_evals": int(self.n_grad_evals), "success": bool(self.success),
                "message": self.message, "max_violation": float(self.max_violation)}


class _Abort(Exception):
    pass


class _Tracker:
    """Counts evaluations, caches the last gradient, remembers the best point seen."""

    def __init__(self, problem, feasibility_tol):
        self.p = problem
        self.lo = np.asarray(problem.lower, dtype=float)
        self.hi = np.asarray(problem.upper, dtype=float)
        self.tol = feasibility_tol
        self.has_cost = callable(getattr(problem, "cost", None))
        self.has_ineq = callable(getattr(problem, "inequality", None))
        self.n_cost = self.n_grad = self.n_con = 0
        self.n_ineq = 0
        self._g_key = None
        self._g = None
        self._f = {}          # key -> cost
        self._v = {}          # key -> max violation
        self.error = None

    def clip(self, y):
        return np.clip(np.asarray(y, dtype=float), self.lo, self.hi)

    def _cost_and_gradient(self, y):
        f, g = self.p.cost_and_gradient(y)
        self.n_cost += 1
        self.n_grad += 1
        f = float(f)
        g = np.asarray(g, dtype=float).reshape(-1)
        if not np.isfinite(f) or not np.all(np.isfinite(g)):
            raise _Abort(f"non-finite cost or gradient at an SQP point (cost {f})")
        key = y.tobytes()
        self._f[key] = f
        self._g_key, self._g = key, g
        return f, g

    def fun(self, y):
        y = self.clip(y)
        key = y.tobytes()
        if key in self._f:
            return self._f[key]
        if self.has_cost:
            f = float(self.p.cost(y))
            self.n_cost += 1
            if not np.isfinite(f):
                raise _Abort(f"non-finite cost at an SQP point ({f})")
            self._f[key] = f
            return f
        return self._cost_and_gradient(y)[0]

    def jac(self, y):
        y = self.clip(y)
        key = y.tobytes()
        if self._g_key == key:
            return self._g
        if self.has_cost and key in self._f:
            # the cost is already known here: count only the gradient
            f, g = self.p.cost_and_gradient(y)
            self.n_grad += 1
            g = np.asarray(g, dtype=float).reshape(-1)
            if not np.all(np.isfinite(g)):
                raise _Abort("non-finite gradient at an SQP point")
            self._g_key, self._g = key, g
            return g
        return self._cost_and_gradient(y)[1]

    def con(self, y):
        y = self.clip(y)
        c = np.asarray(self.p.inequality(y), dtype=float).reshape(-1)
        self.n_con += 1
        if not np.all(np.isfinite(c)):
            raise _Abort("non-finite inequality constraint at an SQP point")
        self._v[y.tobytes()] = float(max(c.max(initial=0.0), 0.0))
        return -c                       # scipy: fun(y) >= 0 is feasible

    def con_jac(self, y):
        y = self.clip(y)
        J = np.asarray(self.p.inequality_jacobian(y), dtype=float).reshape(-1, y.size)
        if not np.all(np.isfinite(J)):
            raise _Abort("non-finite inequality Jacobian at an SQP point")
        return -J

    def violation(self, y):
        """Max violation at ``y`` (evaluated and counted if not seen)."""
        if self.n_ineq == 0:
            return 0.0
        key = y.tobytes()
        if key not in self._v:
            try:
                self.con(y)
            except Exception:
                return float("inf")
        return self._v[key]

    def best(self):
        """(x, cost, violation) of the best point seen: lowest cost among the feasible (to
        tol), else the least violation."""
        if not self._f:
            return None
        cands = []
        for key, f in self._f.items():
            v = self._v.get(key, 0.0 if self.n_ineq == 0 else None)
            if v is None:
                continue
            cands.append((key, f, v))
        if not cands:
            return None
        feas = [c for c in cands if c[2] <= self.tol]
        key, f, v = (min(feas, key=lambda c: c[1]) if feas
                     else min(cands, key=lambda c: (c[2], c[1])))
        return np.frombuffer(key, dtype=float).copy(), f, v


def sqp_minimize(problem, y0, max_iterations: int = 200, ftol: float = 1e-10,
                 feasibility_tol: float = 1e-8, callback=None) -> SQPResult:
    """SLSQP from ``y0`` for at most ``max_iterations`` major iterations.

    ``callback(x, cost, iteration) -> bool | None`` is called after every major iteration;
    returning False stops the run (the best point so far is returned, ``stopped`` True).
    Runs with one BLAS thread (``single_threaded_blas``) so that results do not depend on
    the process's BLAS threading.
    """
    with single_threaded_blas():
        return _sqp_minimize(problem, y0, max_iterations, ftol, feasibility_tol, callback)


def _sqp_minimize(problem, y0, max_iterations, ftol, feasibility_tol, callback) -> SQPResult:
    t = _Tracker(problem, feasibility_tol)
    x0 = t.clip(np.asarray(y0, dtype=float).reshape(-1))
    # number of inequality constraints (0 when the problem has none)
    t.n_ineq = 0
    if t.has_ineq:
        try:
            t.n_ineq = int(np.asarray(problem.inequality(x0)).size)
        except Exception as exc:  # noqa: BLE001 - a model failure at the start
            return SQPResult(x0, float("inf"), 0, 0, 0, False,
                             f"inequality failed at the start: {exc}", float("inf"))
    constraints = []
    if t.n_ineq:
        constraints = [{"type": "ineq", "fun": t.con, "jac": t.con_jac}]
    bounds = list(zip(t.lo, t.hi))
    state = {"nit": 0, "stopped": False}

    def cb(intermediate_result):   # (scipy passes an OptimizeResult to this parameter name)
        state["nit"] += 1
        if callback is not None:
            x = t.clip(intermediate_result.x)
            if callback(x, float(intermediate_result.fun), state["nit"]) is False:
                state["stopped"] = True
                raise StopIteration

    message, success, nit = "", False, 0
    res = None
    try:
        # cost at the start first, so that a model failure there is reported as such
        t.fun(x0)
        if t.n_ineq:
            t.con(x0)
        res = minimize(t.fun, x0, jac=t.jac, method="SLSQP", bounds=bounds,
                       constraints=constraints, callback=cb,
                       options={"maxiter": max(int(max_iterations), 1), "ftol": float(ftol)})
        nit = int(getattr(res, "nit", state["nit"]))
        message = str(res.message)
        success = bool(res.success)
    except _Abort as exc:
        message, nit = f"stopped: {exc}", state["nit"]
    except Exception as exc:  # noqa: BLE001 - SLSQP or model failure: keep the best point
        message, nit = f"failed: {type(exc).__name__}: {exc}", state["nit"]
    if state["stopped"]:
        message = "stopped by callback"

    best = t.best()
    if res is not None:
        x = t.clip(res.x)
        try:
            f = t.fun(x)
            v = t.violation(x)
        except Exception:  # noqa: BLE001
            f, v = float("inf"), float("inf")
        if best is not None:
            bx, bf, bv = best
            final_ok = v <= feasibility_tol
            best_ok = bv <= feasibility_tol
            # prefer the best point seen when it is better than SLSQP's last iterate
            if (best_ok and (not final_ok or bf < f)) or (not best_ok and not final_ok and bv < v):
                x, f, v = bx, bf, bv
    elif best is not None:
        x, f, v = best
    else:
        x, f, v = x0, float("inf"), float("inf")
    return SQPResult(x=x, cost=float(f), iterations=nit, n_cost_evals=t.n_cost,
                     n_grad_evals=t.n_grad, success=success, message=message,
                     max_violation=float(v), n_constraint_evals=t.n_con,
                     stopped=state["stopped"])
