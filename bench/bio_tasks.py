"""bio_reach and bio_lift (relaxed control bounds [-1, 2]) with the hybrid GA-SQP.

    python bench/bio_tasks.py [--seed 0] [--quick] [--tasks bio_reach,bio_lift]

Reports final time, generations, SQP steps, evaluations and wall time per task beside the
thesis's figures (section 4.2.4: 0.328 s after 285 generations and ~203,000 SQP steps in about
30 h; 0.715 s after 437 generations and 315,055 SQP steps in about 62 h). Target: each task
under 15 minutes here. Default settings are the problem files' (51 nodes, population 40, at
most 15 generations; the thesis had population 120); --quick uses the main job's settings (11 nodes, population 16, 15
generations at most).
"""
from __future__ import annotations

import argparse
import sys

from arm_optimizer.definitions import load_definition
from arm_optimizer.solver import solve

THESIS = {"bio_reach": (0.328, 285, 203000, 30 * 3600), "bio_lift": (0.715, 437, 315055,
                                                                     62 * 3600)}
QUICK = dict(nodes=11, population=16, settings={"max_generations": 15, "n_sqp": 5,
                                                "final_iterations": 100, "i_max": 6})


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--tasks", default="bio_reach,bio_lift")
    args = ap.parse_args(argv)
    print(f"{'problem':10s} {'final time':>10s} {'thesis':>7s} {'violation':>10s} {'gens':>5s} "
          f"{'thesis':>6s} {'SQP steps':>9s} {'thesis':>7s} {'evals':>8s} {'wall s':>8s} "
          f"{'target':>8s}", flush=True)
    ok = True
    for name in args.tasks.split(","):
        kw = QUICK if args.quick else {}
        d = load_definition(name, seed=args.seed, **kw)
        r = solve(d)
        t = THESIS[name]
        passed = r.wall_time <= 15 * 60
        ok &= passed
        print(f"{name:10s} {r.final_time:10.3f} {t[0]:7.3f} {r.terminal_violation:10.2e} "
              f"{r.generations:5d} {t[1]:6d} {r.sqp_steps:9d} {t[2]:7d} "
              f"{r.objective_evaluations:8d} {r.wall_time:8.1f} "
              f"{'PASS' if passed else 'FAIL':>8s}", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
