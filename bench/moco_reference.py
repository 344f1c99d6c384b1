"""OpenSim Moco 4.6 (the `opensim` wheel) solving arm26_reach as the project poses it: the
reference of bench/moco_arm26.py.

The problem, written here from arm26_reach.yaml (not from the project's code): OpenSim's
arm26 with its wrap objects off (straight paths, as the built-in arm26), the muscles
replaced by DeGrooteFregly2016Muscle with a rigid tendon, no activation dynamics (the
control is the activation, in [0, 1]) and no fibre damping; from rest at the start posture to
rest at the target posture (the hand target of arm26_reach is that posture's hand position,
a regular posture, so hand at the target and at rest is q = posture, q' = 0 on that branch);
the coordinate ranges as state bounds; minimum final time (MocoFinalTimeGoal); 50 mesh
intervals, Hermite-Simpson (controls at the midpoints interpolated, Moco's default), IPOPT,
one thread (``set_parallel(0)``).

It runs in a child process: the opensim wheel bundles its own CasADi, which cannot share a
process with the casadi package the project uses (bench/opensim_reference.py).

    out = solve(path, x0, posture, time_bounds, guess="bounds")   # dict
"""
from __future__ import annotations

import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

GUESSES = ("bounds", "random", "linear")


def solve(path, x0, posture, time_bounds, guess="bounds", intervals=50, seed=0,
          tolerance=None, timeout=3600):
    """Moco's solution from one initial guess: ``bounds`` (Moco's default, the middle of the
    bounds), ``random`` (uniform in the bounds, Moco's ``createGuess('random')``, seeded
    here by ``seed`` through numpy since Moco's own is not), ``linear`` (states linear in
    time from start to target, controls 0.5, final time in the middle of its bounds).
    Returns wall and CPU seconds of the child's solve, Moco's status, iterations, final time,
    and the solution's time, states and controls."""
    request = {"path": str(path), "x0": list(map(float, x0)),
               "posture": list(map(float, posture)), "time_bounds": list(time_bounds),
               "guess": guess, "intervals": int(intervals), "seed": int(seed),
               "tolerance": tolerance}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.pickle"
        request["output"] = str(out)
        request["workdir"] = tmp
        env = {**__import__("os").environ, "OMP_NUM_THREADS": "1",
               "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        proc = subprocess.run([sys.executable, __file__, "--worker"],
                              input=pickle.dumps(request), capture_output=True,
                              timeout=timeout, env=env)
        if proc.returncode != 0 or not out.exists():
            raise RuntimeError(f"Moco worker failed ({proc.returncode}): "
                               f"{proc.stderr.decode(errors='replace')[-3000:]}")
        return pickle.loads(out.read_bytes())


def _worker():
    import os

    import opensim as osim

    req = pickle.loads(sys.stdin.buffer.read())
    os.chdir(req["workdir"])          # Moco writes its sparsity and solution files here
    osim.Logger.setLevelString("error")
    model = osim.Model(req["path"])
    for body in list(model.getBodySet()) + [model.getGround()]:
        ws = body.getWrapObjectSet()
        for i in range(ws.getSize()):
            ws.get(i).set_active(False)
    model.finalizeConnections()
    osim.DeGrooteFregly2016Muscle.replaceMuscles(model)
    muscles = model.getMuscles()
    names = []
    for i in range(muscles.getSize()):
        m = osim.DeGrooteFregly2016Muscle.safeDownCast(muscles.get(i))
        m.set_ignore_tendon_compliance(True)
        m.set_ignore_activation_dynamics(True)
        m.set_fiber_damping(0.0)
        names.append(m.getName())
    model.finalizeConnections()
    cs = model.getCoordinateSet()
    coords = [cs.get(i) for i in range(cs.getSize())]

    study = osim.MocoStudy()
    problem = study.updProblem()
    problem.setModelAsCopy(model)
    t_lo, t_hi = req["time_bounds"]
    problem.setTimeBounds(osim.MocoInitialBounds(0.0), osim.MocoFinalBounds(t_lo, t_hi))
    for c, q0, qT in zip(coords, req["x0"], req["posture"]):
        path = c.getAbsolutePathString()
        problem.setStateInfo(f"{path}/value", [c.getRangeMin(), c.getRangeMax()], q0, qT)
        problem.setStateInfo(f"{path}/speed", [-50.0, 50.0], 0.0, 0.0)
    for name in names:
        problem.setControlInfo(f"/forceset/{name}", [0.0, 1.0])
    problem.addGoal(osim.MocoFinalTimeGoal("time"))

    solver = study.initCasADiSolver()
    solver.set_num_mesh_intervals(int(req["intervals"]))
    solver.set_transcription_scheme("hermite-simpson")
    solver.set_optim_solver("ipopt")
    solver.set_parallel(0)
    if req.get("tolerance"):
        solver.set_optim_convergence_tolerance(float(req["tolerance"]))
        solver.set_optim_constraint_tolerance(float(req["tolerance"]))
    kind = req["guess"]
    if kind == "bounds":
        guess = solver.createGuess("bounds")
    else:
        guess = solver.createGuess("bounds")
        T = guess.getNumTimes()
        tf = 0.5 * (t_lo + t_hi)
        tau = np.linspace(0.0, 1.0, T)
        guess.setTime(osim.Vector([float(v) for v in tau * tf]))
        rng = np.random.default_rng(req["seed"])
        state_names = list(guess.getStateNames())
        control_names = list(guess.getControlNames())
        for name in state_names:
            if kind == "random":
                info = problem.getPhase(0).getStateInfo(name)
                b = info.getBounds()
                lo, hi = max(b.getLower(), -10.0), min(b.getUpper(), 10.0)
                col = rng.uniform(lo, hi, T)
                col[0] = info.getInitialBounds().getLower()
            else:
                idx = [c.getAbsolutePathString() for c in coords]
                base = name.rsplit("/", 1)[0]
                i = idx.index(base)
                if name.endswith("/value"):
                    col = (1 - tau) * req["x0"][i] + tau * req["posture"][i]
                else:
                    col = np.full(T, (req["posture"][i] - req["x0"][i]) / tf)
                    col[0] = col[-1] = 0.0
            guess.setState(name, osim.Vector([float(v) for v in col]))
        for name in control_names:
            col = rng.uniform(0.0, 1.0, T) if kind == "random" else np.full(T, 0.5)
            guess.setControl(name, osim.Vector([float(v) for v in col]))
    solver.setGuess(guess)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    sol = study.solve()
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    sol.unseal()
    t = np.array(sol.getTimeMat()).ravel()
    out = {"guess": kind, "wall": wall, "cpu": cpu, "success": bool(sol.success()),
           "status": sol.getStatus(), "iterations": int(sol.getNumIterations()),
           "final_time": float(t[-1]), "objective": float(sol.getObjective()),
           "time": t, "states": np.array(sol.getStatesTrajectoryMat()),
           "state_names": list(sol.getStateNames()),
           "controls": np.array(sol.getControlsTrajectoryMat()),
           "control_names": list(sol.getControlNames())}
    Path(req["output"]).write_bytes(pickle.dumps(out))


if __name__ == "__main__" and sys.argv[1:] == ["--worker"]:
    _worker()
