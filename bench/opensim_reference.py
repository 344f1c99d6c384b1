"""Independent reference for models imported from OpenSim: OpenSim itself (the `opensim` 4.6
wheel), evaluated at batches of states.

OpenSim computes its own multibody dynamics (Simbody), muscle path geometry (GeometryPath,
with or without its wrapping surfaces) and muscle forces. For a like-for-like check of
arm_model's import (arm_model.graph.opensim_import), the muscles are replaced by OpenSim's
DeGrooteFregly2016Muscle (``DeGrooteFregly2016Muscle.replaceMuscles``, which keeps each
muscle's max isometric force, optimal fibre length, tendon slack length, pennation and max
contraction velocity) with a rigid tendon and no fibre damping, and the activation is set
directly (no activation dynamics).

    ref = OpenSimReference(path, wraps=False)
    out = ref.evaluate(q, qd, a)     # dict of arrays over the batch

Returned per state: mass matrix ``M`` (n, n); ``tau_id`` = inverse dynamics at q'' = 0,
i.e. the generalised force needed to hold the state, M*0 - F(q, q', a) in arm_model's terms
(gravity, velocity and muscle terms all in); muscle ``lengths``, ``moment_arms`` (k, n;
OpenSim's computeMomentArm, r = -dl/dq), ``tensions`` (tendon force), ``velocities``.
"""
from __future__ import annotations

import contextlib
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def available():
    """Whether the opensim package is installed (without importing it here)."""
    import importlib.util

    return importlib.util.find_spec("opensim") is not None


class OpenSimReference:
    """An OpenSim model prepared for the comparison (module docstring), evaluated in a child
    process: the opensim wheel bundles its own CasADi libraries, which cannot share a process
    with the casadi package the optimizer uses (each one's symbols break the other's import).
    """

    def __init__(self, path, wraps=False):
        """``wraps``: True (the model's), False (none) or a list of wrap object names."""
        self.path = str(path)
        self.wraps = wraps if isinstance(wraps, (list, tuple)) else bool(wraps)
        info = _run({"kind": "info", "path": self.path, "wraps": self.wraps})
        self.coordinate_names = info["coordinates"]
        self.muscle_names = info["muscles"]
        self.max_forces = np.asarray(info["max_forces"])

    def evaluate(self, q, qd, a):
        q, qd, a = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, qd, a))
        return _run({"kind": "evaluate", "path": self.path, "wraps": self.wraps,
                     "q": q, "qd": qd, "a": a})


def degroote_curves(lengths, velocities):
    """OpenSim's DeGrooteFregly2016Muscle curves: f_L, f_PE at ``lengths``, f_V at
    ``velocities`` (normalised), from a child process (see :class:`OpenSimReference`)."""
    return _run({"kind": "curves", "lengths": np.asarray(lengths, dtype=float),
                 "velocities": np.asarray(velocities, dtype=float)})


def _run(request):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.pickle"
        request = dict(request, output=str(out))
        proc = subprocess.run([sys.executable, __file__, "--worker"],
                              input=pickle.dumps(request), capture_output=True, timeout=600)
        if proc.returncode != 0 or not out.exists():
            raise RuntimeError(f"OpenSim worker failed ({proc.returncode}): "
                               f"{proc.stderr.decode(errors='replace')[-2000:]}")
        return pickle.loads(out.read_bytes())


# ---- the child process ---------------------------------------------------------------------


@contextlib.contextmanager
def _quiet():
    """OpenSim prints a warning per missing mesh file on stdout/stderr; hide them."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    saved = os.dup(1), os.dup(2)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(devnull)
        os.close(saved[0])
        os.close(saved[1])


class _Model:
    """In the child: the OpenSim model prepared for the comparison."""

    def __init__(self, path, wraps=False):
        import opensim as osim

        with _quiet():
            osim.Logger.setLevelString("error")
            model = osim.Model(str(path))
            if wraps is not True:
                # False: none; a list: only the wrap objects it names
                keep = set(wraps or ())
                for body in list(model.getBodySet()) + [model.getGround()]:
                    ws = body.getWrapObjectSet()
                    for i in range(ws.getSize()):
                        w = ws.get(i)
                        w.set_active(w.getName() in keep)
            osim.DeGrooteFregly2016Muscle.replaceMuscles(model)
            muscles = model.getMuscles()
            for i in range(muscles.getSize()):
                m = osim.DeGrooteFregly2016Muscle.safeDownCast(muscles.get(i))
                m.set_ignore_tendon_compliance(True)
                m.set_ignore_activation_dynamics(True)
                m.set_fiber_damping(0.0)
            self.state = model.initSystem()
        self.model = model
        cs = model.getCoordinateSet()
        self.coordinates = [cs.get(i) for i in range(cs.getSize())]
        self.coordinate_names = [c.getName() for c in self.coordinates]
        self.muscles = [osim.DeGrooteFregly2016Muscle.safeDownCast(muscles.get(i))
                        for i in range(muscles.getSize())]
        self.muscle_names = [m.getName() for m in self.muscles]
        self.solver = osim.InverseDynamicsSolver(model)

    def evaluate(self, q, qd, a):
        import opensim as osim

        B, n, k = q.shape[0], len(self.coordinates), len(self.muscles)
        out = {"M": np.empty((B, n, n)), "tau_id": np.empty((B, n)),
               "lengths": np.empty((B, k)), "velocities": np.empty((B, k)),
               "moment_arms": np.empty((B, k, n)), "tensions": np.empty((B, k))}
        s, model = self.state, self.model
        M = osim.Matrix()
        zero = osim.Vector(n, 0.0)
        for b in range(B):
            for i, c in enumerate(self.coordinates):
                c.setValue(s, float(q[b, i]), False)
                c.setSpeedValue(s, float(qd[b, i]))
            model.realizeVelocity(s)
            for j, m in enumerate(self.muscles):
                # without activation dynamics the activation is a cache entry that needs
                # the velocity stage (Simbody)
                m.setActivation(s, float(a[b, j]))
            model.getMatterSubsystem().calcM(s, M)
            out["M"][b] = [[M.get(i, j) for j in range(n)] for i in range(n)]
            for j, m in enumerate(self.muscles):
                out["lengths"][b, j] = m.getLength(s)
                out["velocities"][b, j] = m.getLengtheningSpeed(s)
                for i, c in enumerate(self.coordinates):
                    out["moment_arms"][b, j, i] = m.computeMomentArm(s, c)
            model.realizeDynamics(s)
            for j, m in enumerate(self.muscles):
                out["tensions"][b, j] = m.getTendonForce(s)
            tau = self.solver.solve(s, zero)
            out["tau_id"][b] = [tau.get(i) for i in range(n)]
        return out


def _worker():
    request = pickle.loads(sys.stdin.buffer.read())
    kind = request["kind"]
    if kind == "curves":
        import opensim as osim

        with _quiet():
            m = osim.DeGrooteFregly2016Muscle()
        out = {"f_L": [m.calcActiveForceLengthMultiplier(x) for x in request["lengths"]],
               "f_PE": [m.calcPassiveForceMultiplier(x) for x in request["lengths"]],
               "f_V": [m.calcForceVelocityMultiplier(x) for x in request["velocities"]]}
        out = {k: np.asarray(v) for k, v in out.items()}
    else:
        model = _Model(request["path"], request["wraps"])
        if kind == "info":
            out = {"coordinates": model.coordinate_names, "muscles": model.muscle_names,
                   "max_forces": [m.get_max_isometric_force() for m in model.muscles]}
        else:
            out = model.evaluate(request["q"], request["qd"], request["a"])
    Path(request["output"]).write_bytes(pickle.dumps(out))


if __name__ == "__main__" and sys.argv[1:] == ["--worker"]:
    _worker()
