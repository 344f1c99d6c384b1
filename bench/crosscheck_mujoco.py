"""arm_model against MuJoCo (an independent rigid-body engine) at random states.

    python bench/crosscheck_mujoco.py [--states 1000] [--seed 0] [--tol 1e-9]

For the planar manipulator, the bio_arm and the bio_arm with a 5 kg end-effector load
(eff_load = 5, section 4.2), prints the largest absolute and relative differences of every
compared quantity (see bench/mujoco_reference.py: compare) over ``--states`` random states
(q uniform in [-pi, pi), q' in [-5, 5] rad/s, u within the control bounds). The relative
difference of a state is max|arm_model - MuJoCo| / max|MuJoCo| over that state's entries;
"scale" is max|MuJoCo| over all states. Exits 1 if a relative difference exceeds --tol.
"""
import argparse
import sys
import time

import numpy as np

import mujoco
import mujoco_reference as mr
from arm_model.model import load_builtin

CASES = (("planar_manipulator", None), ("bio_arm", None), ("bio_arm", {"eff_load": 5.0}))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--states", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tol", type=float, default=1e-9)
    args = ap.parse_args(argv)

    print(f"arm_model vs MuJoCo {mujoco.__version__}: {args.states} random states per model "
          f"(seed {args.seed}), tolerance {args.tol:g} (relative)")
    rows, worst = [], 0.0
    for k, (name, params) in enumerate(CASES):
        model = load_builtin(name)
        rng = np.random.default_rng(args.seed + k)
        q, qd, u = mr.random_inputs(model, args.states, rng)
        t0 = time.perf_counter()
        pairs = mr.compare(model, q, qd, u, params)
        label = name + ("" if not params else
                        " (" + ", ".join(f"{a}={b:g}" for a, b in params.items()) + ")")
        for qty, (ours, ref) in pairs.items():
            abs_d, rel_d, scale = mr.differences(ours, ref)
            worst = max(worst, rel_d)
            rows.append((label, qty, abs_d, rel_d, scale,
                         "ok" if rel_d <= args.tol else "FAIL"))
        print(f"  {label}: compared in {time.perf_counter() - t0:.2f} s")

    w = [max(len(r[0]) for r in rows), max(len(r[1]) for r in rows)]
    head = (f"{'model':<{w[0]}}  {'quantity':<{w[1]}}  {'max abs diff':>12}  "
            f"{'max rel diff':>12}  {'scale':>10}  check")
    print()
    print(head)
    print("-" * len(head))
    last = None
    for label, qty, a, r, s, flag in rows:
        shown = label if label != last else ""
        last = label
        print(f"{shown:<{w[0]}}  {qty:<{w[1]}}  {a:12.3e}  {r:12.3e}  {s:10.3e}  {flag}")
    ok = worst <= args.tol
    print(f"\nlargest relative difference {worst:.3e}: "
          f"{'PASS' if ok else 'FAIL'} (tolerance {args.tol:g})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
