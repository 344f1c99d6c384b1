"""bio_reach and bio_lift, relaxed [-1, 2] and strict [0, 1] controls: the suite's solve
against multistart IPOPT on the same transcription, in the same wall time.

    python bench/bio_tasks.py [--seeds 10] [--tasks bio_reach,bio_lift]
                              [--bounds relaxed,strict] [--method hybrid|multistart|ga-sqp]
                              [--set NAME=VALUE ...] [--executor processes:2]

Per task and bounds: every seed's final time, objective, terminal violation on the grid and
re-simulated adaptively (resimulate.py), path-constraint excess, wall time; then IPOPT from
random starts (direct_hybrid.run_multistart, the same NLP, on the same executor: as many
workers as the hybrid's lives had) for the total wall time the seeds took, and the best
objective of each side by side. Targets (issue 8): every result meets its
terminal conditions to 1e-6 on the grid and 1e-4 re-simulated and its path constraints; the
best objective at least as good as multistart IPOPT's; issue 24: median wall <= 30 s per solve
and the best objective no worse than the best the multiple-shooting transcription reached
before it (PREVIOUS_BEST).
Thesis (section 4.2.4): reach 0.328 s, lift 0.715 s.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from arm_optimizer.cli import _pairs
from arm_optimizer.definitions import load_definition
from arm_optimizer.direct_hybrid import run_multistart
from arm_optimizer.executors import make_executor
from arm_optimizer.local_ipopt import IpoptSettings
from arm_optimizer.solver import TOL_GRID, solve

THESIS_TF = {"bio_reach": 0.328, "bio_lift": 0.715}
MEDIAN_WALL_TARGET = 30.0       # s per solve (issue 24)
#: the best objectives of the multiple-shooting transcription (RK4, 16 steps per interval),
#: issue 24's baseline: (task, bounds) -> objective
PREVIOUS_BEST = {("bio_reach", "relaxed"): 0.50397, ("bio_reach", "strict"): 0.80433,
                 ("bio_lift", "relaxed"): 0.58462, ("bio_lift", "strict"): 0.92317}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--tasks", default="bio_reach,bio_lift")
    ap.add_argument("--bounds", default="relaxed,strict")
    ap.add_argument("--method", default=None)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--executor", default="processes:2")
    ap.add_argument("--no-reference", action="store_true")
    args = ap.parse_args(argv)
    settings = _pairs(args.set, "--set")
    all_ok = True
    for task in args.tasks.split(","):
        for bounds in args.bounds.split(","):
            strict = bounds == "strict"
            print(f"\n{task}, {bounds} controls, 51 nodes, method "
                  f"{args.method or '(problem file)'}", flush=True)
            print(f"{'seed':>4s} {'tf':>7s} {'objective':>10s} {'grid S':>9s} "
                  f"{'resim S':>9s} {'path':>9s} {'spi':>4s} {'wall s':>7s}  ok", flush=True)
            objs, walls, oks = [], [], []
            for seed in range(args.seeds):
                d = load_definition(task, seed=seed, strict_bounds=strict, settings=settings)
                ex = make_executor(args.executor)
                try:
                    r = solve(d, executor=ex, method=args.method)
                finally:
                    ex.close()
                rs = r.resimulated_violations
                path = max(r.grid_violations.get("path", 0.0), rs.get("path", 0.0))
                oks.append(r.success)
                walls.append(r.wall_time)
                objs.append(r.cost if r.success else np.inf)
                print(f"{seed:4d} {r.final_time:7.4f} {r.cost:10.5f} {r.terminal_violation:9.1e}"
                      f" {rs.get('terminal', np.nan):9.1e} {path:9.1e} "
                      f"{r.steps_per_interval:4d} {r.wall_time:7.1f}  "
                      f"{'yes' if r.success else 'NO: ' + r.reason}", flush=True)
            med = float(np.median(walls))
            best = float(np.min(objs))
            before = PREVIOUS_BEST.get((task, bounds), np.inf)
            line = (f"met constraints {sum(oks)}/{len(oks)}, best objective {best:.5f} "
                    f"(before: {before:.5f}), median wall {med:.1f} s (target <= "
                    f"{MEDIAN_WALL_TARGET:.0f} s)")
            ok = all(oks) and med <= MEDIAN_WALL_TARGET and best <= before
            if not args.no_reference:
                budget = float(np.sum(walls))
                ref_d = load_definition(task, strict_bounds=strict, settings=settings)
                t0 = time.perf_counter()
                # the same NLP, the same start rule for the states as the solve's, the same
                # number of worker processes
                ex = make_executor(args.executor)
                try:
                    ref, runs = run_multistart(
                        ref_d.problem, 777, budget_s=budget,
                        ipopt=IpoptSettings.from_sqp(ref_d.sqp),
                        initial_states=str(ref_d.sqp.get("initial_states", "simulate")),
                        executor=ex)
                finally:
                    ex.close()
                ref_obj = ref.objective if ref is not None else np.inf
                n_ok = sum(1 for q in runs if q.violation <= TOL_GRID)
                line += (f"; multistart IPOPT in the same {budget:.0f} s "
                         f"({getattr(ex, 'parallelism', 1)} workers): {len(runs)} starts, "
                         f"{n_ok} feasible, best objective {ref_obj:.5f} "
                         f"({time.perf_counter() - t0:.0f} s)")
                ok = ok and best <= ref_obj + 1e-9
            print(line + ("  PASS" if ok else "  FAIL"), flush=True)
            all_ok &= ok
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
