"""arm26_reach by OpenSim Moco 4.6 and by the project, one after the other, on this machine.

    python bench/moco_arm26.py [--guesses bounds random linear] [--hessian exact|limited-memory]
                               [--uncompiled] [--no-ga] [--no-moco]

The same problem (bench/moco_reference.py has Moco's side): OpenSim's arm26 with straight
paths, DeGrooteFregly2016 muscles with a rigid tendon, activations in [0, 1] as the
controls, from rest at arm26_reach's start to the hand at rest at its target, minimum final
time, the coordinate ranges as bounds, 50 mesh intervals, Hermite-Simpson collocation, IPOPT,
one thread each (Moco ``set_parallel(0)``; the project in one process, BLAS on one thread),
IPOPT's L-BFGS Hessian for both (Moco's default; ``--hessian exact``: the project's exact one).

1. Moco from each initial guess (``--guesses``): wall and CPU time, iterations, final time.
2. The project with the same settings: ``arm26_reach`` with ``transcription:
   hermite_simpson``, 51 nodes, one mesh interval per node, one IPOPT solve per guess from
   the project's counterpart of Moco's guess (STATES below), each through ``solver.solve``
   as a user runs it: the NLP built, solved, checked on its grid and re-simulated adaptively
   (mesh refined while the re-simulation drifts). Wall time per solve, NLP build included;
   the NLP compiled to C once before (timed apart; ``--uncompiled``: CasADi's VM).
3. The problem file's own settings, GA included (``arm-optimize arm26_reach``), seed 1
   (``--no-ga`` skips it).

Targets (issue 24): the project's wall time per solve at most Moco's (medians), its final
time within 1e-3 s of Moco's best, constraints met on the grid (1e-6) and re-simulated
(1e-4); the problem file's own settings in at most 5 minutes, at a final time within 1e-3 s
of Moco's too. Exit status 1 if one is missed.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"

sys.path.insert(0, str(Path(__file__).parent))
import moco_reference  # noqa: E402

from arm_model.model import MODELS_DIR  # noqa: E402
from arm_optimizer.definitions import load_definition  # noqa: E402
from arm_optimizer.solver import solve  # noqa: E402

SAME_AS_MOCO = """extends: arm26_reach
name: arm26_reach_moco
transcription: hermite_simpson
steps_per_interval: 1
nodes: 51
sqp: {{method: multistart, initial_states: {states}, final_iterations: 1000,
      compiled: {compiled}, max_steps_per_interval: 8, hessian: {hessian}}}
"""

#: the project's start for each of Moco's guesses: the states (transcription.InitialStates)
#: and the chromosome (controls at the nodes, final time): 'bounds' the middle of every
#: bound (Moco's default guess), 'linear' states linear from start to target with the
#: controls and time at the middle of their bounds, 'random' a random chromosome (seeded)
#: with the states linear (Moco's random guess draws the states at random too)
STATES = {"bounds": "bounds", "linear": "interpolate", "random": "interpolate"}


def start_design(problem, guess, seed):
    if guess == "random":
        return np.random.default_rng(seed).uniform(problem.lower, problem.upper)
    return 0.5 * (problem.lower + problem.upper)


def project_run(guess, seed=0, compiled=True, text=SAME_AS_MOCO, hessian="exact"):
    t0 = time.perf_counter()
    if text:
        d = load_definition(problem_yaml=text.format(states=STATES[guess],
                                                     compiled=str(compiled).lower(),
                                                     hessian=hessian), seed=seed)
        s = solve(d, method="multistart", designs=start_design(d.problem, guess, seed)[None])
    else:
        d = load_definition("arm26_reach", seed=seed)
        s = solve(d)
    wall = time.perf_counter() - t0
    return {"guess": guess, "wall": wall, "success": s.success, "final_time": s.final_time,
            "grid_terminal": s.grid_violations.get("terminal"),
            "grid_defect": s.grid_violations.get("defect"),
            "resim_terminal": s.resimulated_violations.get("terminal"),
            "resim_path": s.resimulated_violations.get("path"),
            "iterations": s.sqp_steps, "mesh": s.steps_per_interval, "reason": s.reason}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--guesses", nargs="+", default=list(moco_reference.GUESSES),
                    choices=moco_reference.GUESSES)
    ap.add_argument("--hessian", default="limited-memory", choices=("exact", "limited-memory"),
                    help="the project's IPOPT Hessian: limited-memory (L-BFGS, Moco's "
                         "default, so the default here) or exact (CasADi's)")
    ap.add_argument("--uncompiled", action="store_true",
                    help="the project's NLP on CasADi's virtual machine, not compiled to C")
    ap.add_argument("--no-ga", action="store_true",
                    help="skip the problem file's own settings (GA included)")
    ap.add_argument("--no-moco", action="store_true", help="the project's side only")
    args = ap.parse_args(argv)
    print(f"load average at start: {os.getloadavg()}")
    definition = load_definition("arm26_reach")     # derives arm26 once, outside the timings
    prob = definition.problem
    posture = definition.source["terminal"]["target_posture"]
    osim = MODELS_DIR / "arm26.osim"
    ok = True

    moco = []
    if not args.no_moco:
        print("\nOpenSim Moco 4.6 (one thread):")
        print(f"{'guess':8s} {'status':18s} {'iter':>5s} {'final time':>11s} {'wall s':>8s} "
              f"{'cpu s':>8s}")
        for i, guess in enumerate(args.guesses):
            r = moco_reference.solve(osim, prob.x0[:2], posture, prob.time_bounds, guess,
                                     seed=i)
            moco.append(r)
            print(f"{guess:8s} {r['status']:18s} {r['iterations']:5d} {r['final_time']:11.6f} "
                  f"{r['wall']:8.1f} {r['cpu']:8.1f}")

    compiled = not args.uncompiled
    if compiled:
        # the NLP compiled to C once per machine (local_ipopt.compiled_nlp, cached): timed
        # apart from the solves, which find it in the cache
        from arm_optimizer.direct_hybrid import transcription_for
        from arm_optimizer.local_ipopt import IpoptSettings

        text = SAME_AS_MOCO.format(states="bounds", compiled="true", hessian="exact")
        t0 = time.perf_counter()
        _, ls = transcription_for(load_definition(problem_yaml=text).problem,
                                  ipopt=IpoptSettings(compiled=True))
        ls.prepare(1000)
        print(f"\nthe project's NLP compiled to C (once per machine; cached): "
              f"{time.perf_counter() - t0:.1f} s")
    print("\nThe project, same settings (Hermite-Simpson, 50 mesh intervals, one IPOPT solve "
          f"per guess, one process, NLP {'compiled' if compiled else 'on the CasADi VM'}, "
          f"{args.hessian} Hessian):")
    print(f"{'guess':8s} {'ok':3s} {'iter':>5s} {'final time':>11s} {'grid S':>9s} "
          f"{'defect':>9s} {'resim S':>9s} {'mesh':>4s} {'wall s':>8s}")
    runs = []
    for i, guess in enumerate(args.guesses):
        r = project_run(guess, seed=i, compiled=compiled, hessian=args.hessian)
        runs.append(r)
        print(f"{guess:8s} {'yes' if r['success'] else 'NO':3s} {r['iterations']:5d} "
              f"{r['final_time']:11.6f} {r['grid_terminal']:9.1e} {r['grid_defect']:9.1e} "
              f"{r['resim_terminal']:9.1e} {r['mesh']:4d} {r['wall']:8.1f}")
        if not r["success"]:
            print(f"     {r['reason']}")

    good = [r for r in runs if r["success"]]
    if not good:
        print("FAIL: no project solve met its constraints")
        ok = False
    if moco and good:
        moco_ok = [r for r in moco if r["success"]]
        best_moco = min(r["final_time"] for r in (moco_ok or moco))
        best_ours = min(r["final_time"] for r in good)
        med_moco = statistics.median(r["wall"] for r in moco)
        med_ours = statistics.median(r["wall"] for r in runs)
        print(f"\nfinal time: project {best_ours:.6f} s, Moco {best_moco:.6f} s, difference "
              f"{best_ours - best_moco:+.2e} s (target |d| <= 1e-3)")
        print(f"wall per solve (median): project {med_ours:.1f} s, Moco {med_moco:.1f} s, "
              f"ratio {med_ours / med_moco:.3f} (target <= 1)")
        if abs(best_ours - best_moco) > 1e-3:
            print("FAIL: final time further than 1e-3 s from Moco's")
            ok = False
        if med_ours > med_moco:
            print("FAIL: slower than Moco")
            ok = False

    if not args.no_ga:
        print("\nThe problem file's own settings (arm-optimize arm26_reach --seed 1, GA "
              "included):")
        r = project_run(None, seed=1, text=None)
        print(f"  {'success' if r['success'] else 'FAILED'}: final time {r['final_time']:.6f} "
              f"s, grid S {r['grid_terminal']:.1e}, re-simulated S {r['resim_terminal']:.1e}, "
              f"mesh x{r['mesh']}, {r['iterations']} IPOPT iterations, wall {r['wall']:.1f} s "
              "(target <= 300 s)")
        if not r["success"] or r["wall"] > 300:
            print(f"FAIL: {r['reason']}")
            ok = False
        if moco:
            best_moco = min(m["final_time"] for m in moco)
            d = r["final_time"] - best_moco
            print(f"  final time {d:+.2e} s from Moco's best (target |d| <= 1e-3)")
            if abs(d) > 1e-3:
                print("FAIL: the problem file's own settings end in another optimum than Moco's")
                ok = False
    print("\nPASS" if ok else "\nFAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
