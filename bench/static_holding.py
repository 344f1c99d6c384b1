"""Where can a model's muscles hold the arm still against gravity? (static equilibrium with
activations in [0, 1])

    python bench/static_holding.py [--models arm26 bio_arm_3pt] [--step 0.05]
        [--load 0] [-o output/static_holding.png]

At rest (q' = 0) the equations of motion (eq. 2.6) give M q'' = F(q, 0, u), and F is affine in
the activations of a rigid-tendon muscle at rest: F(q, 0, u) = F(q, 0, 0) + A(q) u, column i
the generalised forces of muscle i fully active. A posture q can be held if some u in [0, 1]^m
solves A(q) u = -F(q, 0, 0): a linear feasibility problem (scipy's HiGHS ``linprog``, minimum
sum of activations). The map is computed over a grid of each model's coordinate ranges and
printed (# holdable, . not) and plotted.

Why it matters: a terminal condition "at rest at the target posture" outside the holdable set
can only be met at the top of a swing, and a task whose path crosses a band where nothing can
hold the arm needs momentum through it. arm26 has no deltoid: only the biceps (and, below the
horizontal, nothing else) flex its shoulder, so its holdable shoulder range is small; the
problems arm26_reach and arm26_lift were posed before this was measured (issue 9 note).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from scipy.optimize import linprog


def holding_map(model, step, load=0.0):
    """(grid of coordinate 1, grid of coordinate 2, boolean map [i2, i1], activations sum)."""
    params = model.parameter_values({"eff_load": load} if "eff_load" in
                                    model.parameter_names else None)
    missing = [c for c in model.coordinates[:2] if c not in model.coordinate_ranges]
    if model.n_q != 2 or missing:
        raise SystemExit(f"{model.name}: static_holding maps 2-coordinate models with "
                         f"coordinate ranges (missing: {', '.join(missing) or 'none'}, "
                         f"{model.n_q} coordinates)")
    (lo1, hi1), (lo2, hi2) = (model.coordinate_ranges[c] for c in model.coordinates[:2])
    g1 = np.arange(lo1, hi1 + 1e-9, step)
    g2 = np.arange(lo2, hi2 + 1e-9, step)
    Q1, Q2 = np.meshgrid(g1, g2)
    q = np.column_stack([Q1.ravel(), Q2.ravel()])
    z = np.zeros_like(q)
    m = model.n_u
    F0 = model.forcing(q, z, np.zeros((len(q), m)), params)
    A = np.stack([model.forcing(q, z, np.tile(np.eye(m)[i], (len(q), 1)), params) - F0
                  for i in range(m)], axis=-1)           # (B, n, m)
    ok = np.zeros(len(q), bool)
    effort = np.full(len(q), np.nan)
    for k in range(len(q)):
        r = linprog(np.ones(m), A_eq=A[k], b_eq=-F0[k], bounds=[(0.0, 1.0)] * m,
                    method="highs")
        ok[k] = r.status == 0
        if ok[k]:
            effort[k] = r.fun
    return g1, g2, ok.reshape(Q1.shape), effort.reshape(Q1.shape)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--models", nargs="+", default=["arm26", "bio_arm_3pt"])
    ap.add_argument("--step", type=float, default=0.05)
    ap.add_argument("--load", type=float, default=0.0, help="end-effector load (kg)")
    ap.add_argument("-o", "--output", default="output/static_holding.png")
    args = ap.parse_args(argv)
    from arm_model.model import load_builtin

    results = []
    for name in args.models:
        t0 = time.perf_counter()
        model = load_builtin(name)
        g1, g2, ok, effort = holding_map(model, args.step, args.load)
        results.append((name, model, g1, g2, ok, effort))
        c1, c2 = model.coordinates[:2]
        print(f"\n{name} (load {args.load} kg): {ok.mean():.1%} of the grid holdable "
              f"({time.perf_counter() - t0:.1f} s)")
        print(f"  rows: {c2} from {g2[0]:.2f} to {g2[-1]:.2f} rad (step {args.step}); "
              f"columns: {c1} from {g1[0]:.2f} to {g1[-1]:.2f} rad")
        for i in range(0, len(g2), max(1, len(g2) // 12)):
            print(f"  {g2[i]:5.2f} " + "".join("#" if v else "." for v in ok[i]))
        cols = ok.any(axis=0)
        if cols.any():
            runs, start = [], None
            for j, v in enumerate(list(cols) + [False]):
                if v and start is None:
                    start = j
                if not v and start is not None:
                    runs.append((g1[start], g1[j - 1]))
                    start = None
            print(f"  {c1} holdable at some {c2}: " + ", ".join(f"[{a:.2f}, {b:.2f}]"
                                                          for a, b in runs) + " rad")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(5.5 * len(results), 4.5), squeeze=False)
    for ax, (name, model, g1, g2, ok, effort) in zip(axes[0], results):
        im = ax.pcolormesh(np.degrees(g1), np.degrees(g2), np.where(ok, effort, np.nan),
                           shading="nearest", cmap="viridis")
        ax.contour(np.degrees(g1), np.degrees(g2), ok.astype(float), levels=[0.5],
                   colors="k", linewidths=0.8)
        ax.set_xlabel(f"{model.coordinates[0]} (deg)")
        ax.set_ylabel(f"{model.coordinates[1]} (deg)")
        ax.set_title(f"{name}: holdable postures ({ok.mean():.0%})")
        fig.colorbar(im, ax=ax, label="least sum of activations")
    fig.suptitle(f"static holding against gravity, activations in [0, 1], load {args.load} kg"
                 " (blank: no activation holds the arm)")
    fig.tight_layout()
    os.makedirs(os.path.dirname(args.output) or ".", exist_ok=True)
    fig.savefig(args.output, dpi=110)
    print(f"\nwrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
