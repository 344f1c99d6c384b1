"""How much each printed error of the Appendix A.2.2 listing changes its results.

    python bench/listing_differences.py

Compares the derived bio_arm model (graph A.2.1 + eq. 2.1) with the transcription of the
listing (arm_model/reference/bioarm_listing.py) at random states and controls: first with
all errata corrected (must agree to rounding), then with each erratum left as printed.
Prints, per erratum, the largest change it makes to the accelerations (rad/s^2) and to the
joint-reaction cost L, and the fraction of states where it matters (> 1e-9).
"""
import sys

import numpy as np

from arm_model.model import load_builtin
from arm_model.reference import bioarm_listing as listing


def main(seed=0, batch=2000):
    model = load_builtin("bio_arm")
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(-2.5, 2.5, batch), rng.uniform(0.05, 3.1, batch),
                         rng.uniform(-4, 4, batch), rng.uniform(-4, 4, batch)])
    u = rng.uniform(0, 1, (batch, 5))
    p = 0.5   # a final-time parameter != 1 shows the normalised-time errors of the cost
    mine = model.state_derivative(x, u)
    fixed = listing.state_derivative(x, u, errata=listing.ALL_ERRATA)
    printed = listing.state_derivative(x, u)
    print(f"bio_arm vs listing, {batch} random states (seed {seed})")
    print(f"  all errata corrected: max |xdot difference| = {np.abs(fixed - mine).max():.2e}")
    print(f"  as printed:           max |xdot difference| = {np.abs(printed - mine).max():.2e}"
          f" (max |xdot| = {np.abs(mine).max():.2e})")
    L_fixed = listing.reaction_cost_L(x, u, p=p, errata=listing.ALL_ERRATA)
    print(f"\n{'erratum (left as printed)':28s} {'max d(qdd)':>12s} {'states':>8s} "
          f"{'max dL/L':>10s}")
    for flag in listing.ALL_ERRATA:
        rest = tuple(f for f in listing.ALL_ERRATA if f != flag)
        d = np.abs(listing.state_derivative(x, u, errata=rest) - fixed)[:, 2:].max(axis=1)
        L = listing.reaction_cost_L(x, u, p=p, errata=rest)
        dL = np.abs(L - L_fixed) / np.maximum(np.abs(L_fixed), 1e-12)
        print(f"{flag:28s} {d.max():12.3e} {np.mean(d > 1e-9):8.1%} {dL.max():10.2e}")
    return 0 if np.abs(fixed - mine).max() < 1e-8 * max(1.0, np.abs(mine).max()) else 1


if __name__ == "__main__":
    sys.exit(main())
