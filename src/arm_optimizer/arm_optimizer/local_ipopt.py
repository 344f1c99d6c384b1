"""IPOPT (interior point, exact Hessian from CasADi) as the local solver of a transcription.

A :class:`LocalSolver` wraps one ``casadi.nlpsol`` per iteration limit for one
:class:`~arm_optimizer.transcription.MultipleShooting` NLP; ``solve(w0)`` returns a
:class:`LocalResult`. Used for the lives of the hybrid's chromosomes (a few iterations,
section 3.6.4), for the finish (to convergence) and for multistart.
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class IpoptSettings:
    """How a :class:`LocalSolver` runs IPOPT, from a problem file's ``sqp`` section.

    ``compiled``: the NLP's functions from compiled C (:func:`compiled_nlp`).
    ``barrier``: IPOPT's ``mu_strategy`` for cold starts: 'monotone' (IPOPT's default,
    Fiacco-McCormick) or 'adaptive' (the barrier parameter chosen anew every iteration by
    the quality-function rule). Measured on planar_min_time's lives (3 x 64 random
    chromosomes, 60 iterations each): adaptive takes 18 % fewer iterations (6750 against
    8268) and brings 21 of the 192 into the best basin against 18. Warm starts
    (``solve(warm=True)``) stay monotone from ``WARM_MU_INIT``.
    ``hessian``: 'exact' (CasADi's Hessian of the Lagrangian) or 'limited-memory' (IPOPT's
    L-BFGS, OpenSim Moco's default): cheaper iterations where the Hessian dominates (arm26,
    Hermite-Simpson, 50 intervals, compiled: 3.1 s against 7.9 s per solve, and from the
    linear start the better of two optima, 0.671738 s against 0.673827)."""

    compiled: bool = False
    barrier: str = "monotone"
    hessian: str = "exact"

    BARRIERS = ("monotone", "adaptive")
    HESSIANS = ("exact", "limited-memory")

    def __post_init__(self):
        if self.barrier not in self.BARRIERS:
            raise ValueError(f"barrier must be one of {', '.join(self.BARRIERS)}, "
                             f"got {self.barrier!r}")
        if self.hessian not in self.HESSIANS:
            raise ValueError(f"hessian must be one of {', '.join(self.HESSIANS)}, "
                             f"got {self.hessian!r}")

    @classmethod
    def from_sqp(cls, sqp):
        """From a definition's ``sqp`` mapping (``compiled``, ``barrier``; their defaults are
        settings.SolverSettings')."""
        from .settings import SolverSettings

        return cls.from_settings(SolverSettings.from_sqp(sqp))

    @classmethod
    def from_settings(cls, settings):
        """From typed solver settings (settings.SolverSettings)."""
        return cls(compiled=settings.compiled, barrier=settings.barrier,
                   hessian=settings.hessian)


@dataclass
class LocalResult:
    w: np.ndarray
    objective: float
    success: bool
    status: str
    iterations: int
    wall_time: float
    violation: float          # largest constraint violation (g outside its bounds)


def compiled_nlp(nlp, options=None):
    """The NLP's functions (objective, constraints, their Jacobians and the Hessian of the
    Lagrangian) generated as C by CasADi and compiled once into a shared library, cached on
    disk (``ARM_OPTIMIZER_CACHE``, default ~/.cache/arm_optimizer). Returns its path.
    Compiled code evaluates the exact Hessian 3-5 times faster than CasADi's virtual
    machine; compiling takes seconds (planar arm) to minutes (five-muscle arm), once per
    machine and problem.

    The cache key is a hash of the NLP's serialised expression graph, the CasADi version,
    the solver options and the compiler command: what the generated C is a function of.
    Generating the C only to hash it took 5 s per process for bio_reach (16 RK4 steps per
    interval), in every worker of every solve."""
    root = Path(os.environ.get("ARM_OPTIMIZER_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "arm_optimizer"))
    root.mkdir(parents=True, exist_ok=True)
    inputs = [nlp["x"]] + ([nlp["p"]] if "p" in nlp else [])
    graph = ca.Function("nlp_key", inputs, [nlp["f"], nlp["g"]]).serialize()
    h = hashlib.sha256()
    for part in (graph, ca.__version__, repr(sorted(dict(options or {}).items())),
                 " ".join(_CC)):
        h.update(str(part).encode())
    so = root / f"nlp_{h.hexdigest()[:24]}.so"
    if so.exists():
        return str(so)
    probe = ca.nlpsol("probe", "ipopt", nlp, dict(options or {}))
    with tempfile.TemporaryDirectory(dir=root) as tmp:
        c_file = Path(tmp) / "nlp.c"
        cwd = os.getcwd()
        try:
            os.chdir(tmp)
            probe.generate_dependencies("nlp.c")
        finally:
            os.chdir(cwd)
        part = Path(tmp) / "nlp.so"
        try:
            subprocess.run([*_CC, str(c_file), "-o", str(part), "-lm"], check=True,
                           capture_output=True)
        except (OSError, subprocess.CalledProcessError) as exc:
            raise RuntimeError(f"cannot compile the NLP: {exc}") from None
        os.replace(part, so)      # atomic: a concurrent compile of the same NLP is harmless
    return str(so)


_CC = ("gcc", "-O1", "-fPIC", "-shared")


WARM_MU_INIT = 1e-6     # IPOPT's initial barrier parameter for warm starts (solve(warm=True))


class LocalSolver:
    """IPOPT on ``transcription.nlp``; options: tolerance ``tol`` (IPOPT's), the
    constraint-violation tolerance ``constr_viol_tol``; ``compiled``: evaluate the NLP's
    functions from compiled C (:func:`compiled_nlp`) instead of CasADi's virtual machine
    (the same functions, the same iterates up to rounding); ``barrier``: see
    :class:`IpoptSettings`."""

    def __init__(self, transcription, tol=1e-8, constr_viol_tol=1e-9, hessian="exact",
                 compiled=False, barrier="monotone"):
        self.t = transcription
        self.tol, self.constr_viol_tol, self.hessian = tol, constr_viol_tol, hessian
        self.compiled = bool(compiled)
        self.barrier = IpoptSettings(self.compiled, barrier).barrier
        self._solvers = {}
        self._library = None

    def _solver(self, max_iter, warm=False):
        key = (int(max_iter), bool(warm))
        if key not in self._solvers:
            opts = {"print_time": 0, "ipopt.print_level": 0, "ipopt.sb": "yes",
                    "ipopt.max_iter": int(max_iter), "ipopt.tol": self.tol,
                    "ipopt.constr_viol_tol": self.constr_viol_tol,
                    "ipopt.acceptable_iter": 0}
            if warm:
                opts["ipopt.mu_init"] = WARM_MU_INIT
            else:
                opts["ipopt.mu_strategy"] = self.barrier
            if self.hessian != "exact":
                opts["ipopt.hessian_approximation"] = "limited-memory"
            if self.compiled:
                if self._library is None:
                    self._library = compiled_nlp(self.t.nlp)
                self._solvers[key] = ca.nlpsol("ipopt", "ipopt", self._library, opts)
            else:
                self._solvers[key] = ca.nlpsol("ipopt", "ipopt", self.t.nlp, opts)
        return self._solvers[key]

    def prepare(self, max_iter=500, warm=False):
        """Build (and with ``compiled``, compile or find in the cache) the solver that
        ``solve(..., max_iter, warm)`` uses, without solving."""
        self._solver(int(max_iter), warm)

    def solve(self, w0, max_iter=500, warm=False, p=None, bounds=None):
        """IPOPT from ``w0``. ``warm``: ``w0`` is a converged solution of a neighbouring NLP
        (the same problem on a coarser grid): the barrier starts at ``WARM_MU_INIT``
        instead of IPOPT's 0.1, so the solve stays near it instead of first moving back
        into the interior (measured on strict bio_reach, 4 -> 16 RK4 steps per interval: 14
        iterations instead of 57, and the optimum next to the coarse one, 0.80433, not
        0.80671 further away). ``p``: the NLP's parameters (a transcription with
        ``weights_as_parameters``: the goals' weights and the terminal target); ``bounds``
        (transcription.NLPBounds): instead of the transcription's (another x0, say)."""
        b = bounds or self.t.bounds
        extra = {} if p is None else {"p": np.asarray(p, dtype=float)}
        solver = self._solver(int(max_iter), warm)
        w0 = np.clip(np.asarray(w0, dtype=float), b.lbw, b.ubw)
        t0 = time.perf_counter()
        try:
            sol = solver(x0=w0, lbx=b.lbw, ubx=b.ubw, lbg=b.lbg, ubg=b.ubg, **extra)
        except RuntimeError as exc:          # a NaN in the model's derivatives, say
            return LocalResult(w=w0, objective=float("inf"), success=False,
                               status=f"error: {exc}", iterations=0,
                               wall_time=time.perf_counter() - t0, violation=float("inf"))
        stats = solver.stats()
        w = np.asarray(sol["x"], dtype=float).ravel()
        g = np.asarray(sol["g"], dtype=float).ravel()
        viol = float(np.max(np.maximum(b.lbg - g, g - b.ubg), initial=0.0))
        f = float(sol["f"])
        if not (np.isfinite(f) and np.all(np.isfinite(w))):
            f, viol = float("inf"), float("inf")
        return LocalResult(w=w, objective=f, success=bool(stats["success"]),
                           status=str(stats["return_status"]),
                           iterations=int(stats["iter_count"]),
                           wall_time=time.perf_counter() - t0, violation=viol)
