#!/usr/bin/env python3
"""Table 3.1 of the thesis: the hybrid GA-SQP (section 3.6.4) on Schaffer's F6 (eq. 3.47).

    python bench/schaffer_table31.py [--seeds 30] [--workers N] [--rows 2x20,4x80] [--bits 22]
                                     [--first-seed 0] [--json out.json]

For each row (N_D, N_p) = (2, 20), (2, 40), (4, 80), (10, 120), the hybrid runs once per seed
(seeds first-seed .. first-seed + seeds - 1) with the thesis's GA settings (mutation rate 0.02,
2 crossover points, five SQP steps per life: "five Newton iterations") and the package's
defaults for the rest (GAOptions / HybridOptions). A run is reliable when it ends on the
central peak to within 1e-5 (1 - f <= 1e-5, "the precise optimum (to within 1e-5)").

Objective evaluations count every cost evaluation: the SQP's, line-search points included,
plus the final SQP's (lookup-table hits are not evaluations). Gradient evaluations (analytic,
eq. 3.47 differentiated) are reported apart, and so is their finite-difference equivalent
(evaluations + N_D x gradient evaluations: the thesis's quasi-Newton differenced its
gradients, but the table does not say how its evaluations were counted).

A row PASSES when reliability >= the thesis's and mean evaluations <= the thesis's. The seeds
of a row run in parallel, one process per worker (--workers, default all cores), each run on
a serial executor. Exit status 0 when every row passes, 1 otherwise.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
try:  # the package may not be built/installed yet: use the source tree
    import arm_optimizer  # noqa: F401
except ImportError:
    sys.path.insert(0, str(ROOT / "src" / "arm_optimizer"))
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT / "src" / "arm_optimizer")] + [p for p in
                                                 os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])

import numpy as np  # noqa: E402

from arm_optimizer.ga import GAOptions  # noqa: E402
from arm_optimizer.ga.encoding import bits_for_resolution  # noqa: E402
from arm_optimizer.hybrid import HybridOptions, optimize  # noqa: E402
from arm_optimizer.problems.schaffer import SOLVED_TOL, SchafferF6  # noqa: E402

# Table 3.1: (N_D, N_p) -> (reliability %, mean n fevals)
THESIS = {(2, 20): (93, 1377), (2, 40): (100, 2370), (4, 80): (100, 10903),
          (10, 120): (100, 51913)}

# thesis settings (section 3.7) on top of the package defaults
GA_SETTINGS = dict(mutation_rate=0.02, mean_crossovers=2.0)
HYBRID_SETTINGS = dict(n_sqp=5)


def run_one(args):
    n_dim, population, seed, bits = args
    problem = SchafferF6(n_dim, bits=bits)
    t0 = time.perf_counter()
    r = optimize(problem, GAOptions(population=population, seed=seed, **GA_SETTINGS),
                 HybridOptions(**HYBRID_SETTINGS), executor="serial")
    return {"n_dim": n_dim, "population": population, "seed": seed,
            "solved": bool(problem.solved(r.cost)), "cost": float(r.cost),
            "evaluations": int(r.evaluations),
            "gradient_evaluations": int(r.gradient_evaluations),
            "sqp_steps": int(r.sqp_steps), "generations": int(r.generations),
            "reason": r.reason, "lookups": int(r.lookups),
            "wall_time": time.perf_counter() - t0}


def parse_rows(text):
    rows = []
    for part in text.split(","):
        d, _, p = part.strip().partition("x")
        rows.append((int(d), int(p)))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=0, help="processes (0: all cores)")
    ap.add_argument("--rows", default="2x20,2x40,4x80,10x120",
                    help="comma-separated N_DxN_p rows")
    ap.add_argument("--bits", type=int, default=None,
                    help="bits per variable (default: from the 0.01 precision, 15; "
                         "the thesis's chromosome had 22)")
    ap.add_argument("--json", default=None, help="write the per-run results here")
    a = ap.parse_args(argv)

    rows = parse_rows(a.rows)
    workers = a.workers or len(os.sched_getaffinity(0))
    seeds = list(range(a.first_seed, a.first_seed + a.seeds))
    defaults = GAOptions(**GA_SETTINGS)
    print(f"Schaffer F6 (eq. 3.47), hybrid GA-SQP: {a.seeds} seeds per row "
          f"({seeds[0]}..{seeds[-1]}), {workers} worker processes")
    print(f"GA: mutation_rate {defaults.mutation_rate}, mean_crossovers "
          f"{defaults.mean_crossovers} (sd {defaults.crossover_sd}), I_max {defaults.i_max}, "
          f"D_max {defaults.d_max}, n_g {defaults.n_g}, selection_pressure "
          f"{defaults.selection_pressure}, gray_code {defaults.gray_code}; SQP life "
          f"{HybridOptions(**HYBRID_SETTINGS).n_sqp} steps; bits per variable "
          f"{int(bits_for_resolution(-100, 100, SchafferF6(1, bits=a.bits).resolution)[0])}")
    t_all = time.perf_counter()
    results, table = [], []
    ctx = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
        for n_dim, population in rows:
            t0 = time.perf_counter()
            runs = list(pool.map(run_one, [(n_dim, population, s, a.bits) for s in seeds]))
            wall = time.perf_counter() - t0
            results.extend(runs)
            rel = 100.0 * np.mean([r["solved"] for r in runs])
            ev = float(np.mean([r["evaluations"] for r in runs]))
            gr = float(np.mean([r["gradient_evaluations"] for r in runs]))
            gen = float(np.mean([r["generations"] for r in runs]))
            th = THESIS.get((n_dim, population))
            verdict = "-" if th is None else ("PASS" if rel >= th[0] and ev <= th[1] else "FAIL")
            table.append({"n_dim": n_dim, "population": population, "reliability": rel,
                          "mean_evaluations": ev, "mean_gradient_evaluations": gr,
                          "fd_equivalent": ev + n_dim * gr, "mean_generations": gen,
                          "max_generations": max(r["generations"] for r in runs),
                          "thesis": th, "verdict": verdict, "wall_time": wall,
                          "failed_seeds": [r["seed"] for r in runs if not r["solved"]]})
            print(f"  row ({n_dim}, {population}) done in {wall:.1f} s", flush=True)

    print()
    print("| N_D | N_p | reliability % (thesis) | mean fevals (thesis) | mean gradients "
          "| fevals + N_D grads | mean (max) generations | wall s | verdict |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|:---|")
    for t in table:
        th = t["thesis"] or ("-", "-")
        print(f"| {t['n_dim']} | {t['population']} | {t['reliability']:.0f} ({th[0]}) "
              f"| {t['mean_evaluations']:.0f} ({th[1]}) | {t['mean_gradient_evaluations']:.0f} "
              f"| {t['fd_equivalent']:.0f} | {t['mean_generations']:.1f} "
              f"({t['max_generations']}) | {t['wall_time']:.1f} | {t['verdict']} |")
    for t in table:
        if t["failed_seeds"]:
            print(f"  ({t['n_dim']}, {t['population']}): not on the central peak for seeds "
                  f"{t['failed_seeds']}")
    total = time.perf_counter() - t_all
    print(f"\nwall time {total:.1f} s ({workers} processes); success: 1 - f <= {SOLVED_TOL:g}")
    if a.json:
        Path(a.json).write_text(json.dumps({"table": table, "runs": results}, indent=1))
    return 0 if all(t["verdict"] != "FAIL" for t in table) else 1


if __name__ == "__main__":
    sys.exit(main())
