"""Vectorised state-derivative throughput on one core (targets: >= 1e6 states/s for the
planar manipulator and >= 2e5 states/s for bio_arm, batch of 1e4); bio_arm_spatial (4 DOF),
bio_arm_3pt, arm26 and arm26_wrapped reported, every muscle model also with activation dynamics
(``+act``: x = [q, q', a], arm_model.mechanics.activation).

    python bench/throughput.py [--batch 10000] [--repeats 200] [--seconds 2]

Pins the process to one CPU (os.sched_setaffinity) and sets the BLAS/OpenMP thread counts
to 1 before numpy is imported. For each model, draws ``--batch`` random states and controls
and times ``state_derivative`` and ``jacobians`` on the whole batch: after two warm-up
calls, at least ``--repeats`` calls and at least ``--seconds`` s; the median call time gives
states/s = batch / median. PASS/FAIL is for state_derivative against the targets; the
Jacobians are reported. Exits 1 if a target fails. Uses the model cache (derivation time is
bench/derivation_time.py's business).
"""
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
             "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from arm_model.model import load_builtin  # noqa: E402

TARGETS = {"planar_manipulator": 1e6, "bio_arm": 2e5}   # state_derivative, states/s
#: (name, activation dynamics) in the order reported
MODELS = [("planar_manipulator", False)] + [
    (name, dyn) for name in ("bio_arm", "bio_arm_spatial", "bio_arm_3pt", "arm26",
                             "arm26_wrapped")
    for dyn in (False, True)]


def pin_to_one_core():
    if not hasattr(os, "sched_setaffinity"):
        return "not pinned (no sched_setaffinity)"
    cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    return f"pinned to CPU {cpu}"


def random_batch(model, batch, rng):
    q = rng.uniform(-np.pi, np.pi, (batch, model.n_q))
    qd = rng.uniform(-5.0, 5.0, (batch, model.n_q))
    bounds = model.spec.control_bounds
    lo = np.array([bounds.get(c, (-1.0, 1.0))[0] for c in model.controls], dtype=float)
    hi = np.array([bounds.get(c, (-1.0, 1.0))[1] for c in model.controls], dtype=float)
    a = rng.uniform(size=(batch, model.n_a))      # activation states, if any
    return np.hstack([q, qd, a]), lo + (hi - lo) * rng.uniform(size=(batch, model.n_u))


def time_call(fn, repeats, seconds):
    fn()
    fn()
    times = []
    start = time.perf_counter()
    while len(times) < repeats or time.perf_counter() - start < seconds:
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), len(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    pinned = pin_to_one_core()
    print(f"throughput, batch {args.batch}, numpy {np.__version__}, {pinned}, "
          f"OMP/OPENBLAS threads 1, load average {os.getloadavg()[0]:.2f} at start")
    rows, ok = [], True
    for name, dyn in MODELS:
        model = load_builtin(name, activation_dynamics=dyn)
        label = f"{name}+act" if dyn else name
        x, u = random_batch(model, args.batch, np.random.default_rng(args.seed))
        for what, fn in (("state_derivative", lambda: model.state_derivative(x, u)),
                         ("jacobians", lambda: model.jacobians(x, u))):
            med, best, n = time_call(fn, args.repeats, args.seconds)
            rate = args.batch / med
            target = TARGETS.get(name) if what == "state_derivative" and not dyn else None
            if target is None:
                verdict = "(reported)"
            else:
                passed = rate >= target
                ok &= passed
                verdict = f"{'PASS' if passed else 'FAIL'} (>= {target:.0e})"
            rows.append((label, what, med * 1e3, best * 1e3, n, rate, args.batch / best,
                         verdict))

    print()
    print(f"{'model':<20}{'function':<18}{'median ms':>10}{'min ms':>9}{'calls':>7}"
          f"{'states/s (median)':>19}{'states/s (best)':>17}   target")
    for name, what, med, best, n, rate, brate, verdict in rows:
        print(f"{name:<20}{what:<18}{med:>10.3f}{best:>9.3f}{n:>7d}{rate:>19.3e}"
              f"{brate:>17.3e}   {verdict}")
    print(f"\n{'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
