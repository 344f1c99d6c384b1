"""arm26 (imported from OpenSim's .osim) against OpenSim 4.6 itself, at random states, with
plots of muscle length and moment arm over each coordinate's range for every muscle.

    python bench/arm26_crosscheck.py [--states 1000] [--seed 0] [--no-wrapped]
        [-o output/arm26_crosscheck]

Compared (bench/opensim_reference.py; OpenSim muscles replaced by DeGrooteFregly2016Muscle,
rigid tendon): mass matrix, inverse-dynamics force at q'' = 0 (= -F), muscle lengths,
lengthening speeds, moment arms about each coordinate, tensions. Twice: OpenSim with its
wrapping surfaces switched off (like for like: arm_model's arm26 ignores them, as its
description says) and with them on (how far ignoring the wraps takes the model from the
published one). Then the built-in arm26_wrapped (its four surfaces imported) against OpenSim
with wrapping on, per muscle (median, 95th percentile and largest length and moment-arm
difference: the cylinders are OpenSim's geodesics, the ellipsoids differ by construction,
see arm26_wrapped.yaml); ``--no-wrapped`` skips it (its first derivation takes ~15 min).
Prints the largest differences; writes ``moment_arms.png`` and ``lengths.png`` (arm_model
straight and wrapped, OpenSim without and with wrapping).
Exit status 1 when the like-for-like differences exceed the tolerances of
src/arm_model/test/test_opensim_crosscheck.py.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import opensim_reference as orf  # noqa: E402

from arm_model.model import MODELS_DIR, load_builtin  # noqa: E402


def _states(model, count, rng):
    lo = np.array([model.coordinate_ranges[c][0] for c in model.coordinates])
    hi = np.array([model.coordinate_ranges[c][1] for c in model.coordinates])
    q = rng.uniform(lo, hi, (count, model.n_q))
    qd = rng.uniform(-3.0, 3.0, (count, model.n_q))
    a = rng.uniform(0.0, 1.0, (count, model.n_u))
    return q, qd, a


def compare(model, ref, q, qd, a):
    out = ref.evaluate(q, qd, a)
    ms = model.muscle_state(np.hstack([q, qd]), a)
    fmax = ref.max_forces
    pairs = {
        "mass matrix (kg m^2)": (model.mass_matrix(q), out["M"]),
        "-F vs inverse dynamics (N m)": (-model.forcing(q, qd, a), out["tau_id"]),
        "lengths (m)": (ms["lengths"], out["lengths"]),
        "lengthening speeds (m/s)": (ms["velocities"], out["velocities"]),
        "moment arms (m)": (ms["moment_arms"], out["moment_arms"]),
        "tensions / F_max": (ms["forces"] / fmax, out["tensions"] / fmax),
    }
    diffs, nans = {}, {}
    for name, (ours, theirs) in pairs.items():
        d = np.abs(ours - theirs)
        # OpenSim's wrapping returns NaN at some states: counted, not hidden
        nans[name] = int(np.isnan(theirs).sum())
        diffs[name] = float(np.nanmax(d)) if np.isfinite(d).any() else np.nan
    return diffs, nans, out


def per_muscle(model, ref, q, qd, a):
    """Per muscle: (median, p95, max) of |length difference| and of |moment-arm difference|
    (over both coordinates), m; and how many OpenSim values were NaN."""
    out = ref.evaluate(q, qd, a)
    ms = model.muscle_state(np.hstack([q, qd]), a)
    rows = {}
    for j, name in enumerate(model.muscles):
        dl = np.abs(ms["lengths"][:, j] - out["lengths"][:, j])
        dr = np.abs(ms["moment_arms"][:, j, :] - out["moment_arms"][:, j, :]).max(axis=1)
        nan = int(np.isnan(dl).sum() + np.isnan(dr).sum())
        rows[name] = tuple(float(np.nanpercentile(d, p)) for d in (dl, dr)
                           for p in (50, 95, 100)) + (nan,)
    return rows


def plots(model, refs, outdir, wrapped=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k, n = model.n_u, model.n_q
    mid = np.array([np.mean(model.coordinate_ranges[c]) for c in model.coordinates])
    for quantity, key, unit, scale in (("moment arm", "moment_arms", "mm", 1e3),
                                       ("length", "lengths", "mm", 1e3)):
        fig, axes = plt.subplots(k, n, figsize=(4.2 * n, 2.1 * k), squeeze=False,
                                 sharex="col")
        for i, c in enumerate(model.coordinates):
            lo, hi = model.coordinate_ranges[c]
            sweep = np.linspace(lo, hi, 61)
            q = np.tile(mid, (sweep.size, 1))
            q[:, i] = sweep
            zeros = np.zeros_like(q)
            a = np.zeros((sweep.size, k))
            ms = model.muscle_state(np.hstack([q, zeros]), a)
            ours = ms[key][:, :, i] if key == "moment_arms" else ms[key]
            if wrapped is not None:
                mw = wrapped.muscle_state(np.hstack([q, zeros]), a)
                ours_w = mw[key][:, :, i] if key == "moment_arms" else mw[key]
            theirs = {}
            for label, ref in refs.items():
                o = ref.evaluate(q, zeros, a)[key]
                theirs[label] = o[:, :, i] if key == "moment_arms" else o
            for j, mname in enumerate(model.muscles):
                ax = axes[j, i]
                ax.plot(np.degrees(sweep), scale * ours[:, j], "k-", lw=2.2,
                        label="arm_model arm26")
                if wrapped is not None:
                    ax.plot(np.degrees(sweep), scale * ours_w[:, j], "-", color="C2", lw=2.2,
                            alpha=0.7, label="arm_model arm26_wrapped")
                for (label, vals), style in zip(theirs.items(), ("C1--", "C0:")):
                    ax.plot(np.degrees(sweep), scale * vals[:, j], style, lw=1.6,
                            label=f"OpenSim {label}")
                lo_y, hi_y = ax.get_ylim()
                if hi_y - lo_y < 2.0:      # a muscle that does not cross this joint:
                    mid_y = 0.0 if key == "moment_arms" else round((lo_y + hi_y) / 2)
                    ax.set_ylim(mid_y - 1.0, mid_y + 1.0)   # 0 +- 1e-13, or constant
                ax.set_ylabel(f"{mname}\n{quantity} ({unit})", fontsize=8)
                ax.tick_params(labelsize=7)
                if j == 0:
                    other = [x for x in model.coordinates if x != c]
                    ax.set_title(f"about {c}" if key == "moment_arms" else f"vs {c}",
                                 fontsize=9)
                    ax.text(0.02, 0.95, ", ".join(f"{o} = {np.degrees(mid[model.coordinates.index(o)]):.0f} deg"
                                                  for o in other), transform=ax.transAxes,
                            fontsize=6, va="top")
                if j == k - 1:
                    ax.set_xlabel(f"{c} (deg)", fontsize=8)
        axes[0, 0].legend(fontsize=6, loc="lower right")
        # two lines: one was wider than the figure and lost its ends
        fig.suptitle(f"arm26 muscle {quantity}s, arm_model vs OpenSim 4.6\n"
                     "arm26: wrapping ignored"
                     + ("; arm26_wrapped: its surfaces imported" if wrapped is not None else ""),
                     fontsize=10)
        fig.tight_layout(rect=(0, 0, 1, 1 - 0.5 / (2.1 * k)))    # room for the title
        path = outdir / f"{key}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        print(f"wrote {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--states", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-wrapped", action="store_true",
                    help="skip arm26_wrapped (its first derivation takes ~15 min)")
    ap.add_argument("-o", "--output", default="output/arm26_crosscheck")
    args = ap.parse_args(argv)
    outdir = Path(args.output)
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    model = load_builtin("arm26")
    print(f"arm26 loaded in {time.perf_counter() - t0:.1f} s (derivation "
          f"{model.derivation_time:.1f} s when not cached)")
    rng = np.random.default_rng(args.seed)
    q, qd, a = _states(model, args.states, rng)
    refs = {"no wrapping": orf.OpenSimReference(MODELS_DIR / "arm26.osim", wraps=False),
            "with wrapping": orf.OpenSimReference(MODELS_DIR / "arm26.osim", wraps=True)}
    tol = {"mass matrix (kg m^2)": 1e-9, "lengths (m)": 1e-9, "moment arms (m)": 1e-9,
           "lengthening speeds (m/s)": 1e-9, "tensions / F_max": 2e-4}
    ok = True
    for label, ref in refs.items():
        t1 = time.perf_counter()
        diffs, nans, _ = compare(model, ref, q, qd, a)
        print(f"\nOpenSim {label}: {args.states} states, {time.perf_counter() - t1:.1f} s")
        for name, value in diffs.items():
            if nans[name]:
                print(f"  OpenSim gave NaN in {nans[name]} values of {name}")
            flag = ""
            if label == "no wrapping" and name in tol:
                good = value <= tol[name]
                ok &= good
                flag = f"  (tolerance {tol[name]:.0e}: {'ok' if good else 'EXCEEDED'})"
            print(f"  max |difference| {name:32s} {value:10.3e}{flag}")
    wrapped = None
    if not args.no_wrapped:
        t1 = time.perf_counter()
        wrapped = load_builtin("arm26_wrapped")
        print(f"\narm26_wrapped loaded in {time.perf_counter() - t1:.1f} s (derivation "
              f"{wrapped.derivation_time:.1f} s when not cached); against OpenSim with "
              f"wrapping, {args.states} states, mm:")
        print(f"  {'muscle':10s} {'length p50':>10s} {'p95':>8s} {'max':>8s}   "
              f"{'moment arm p50':>14s} {'p95':>8s} {'max':>8s}  OpenSim NaN")
        for name, r in per_muscle(wrapped, refs["with wrapping"], q, qd, a).items():
            print(f"  {name:10s} {1e3 * r[0]:10.4f} {1e3 * r[1]:8.4f} {1e3 * r[2]:8.3f}   "
                  f"{1e3 * r[3]:14.4f} {1e3 * r[4]:8.4f} {1e3 * r[5]:8.3f}  {r[6]}")
    plots(model, refs, outdir, wrapped)
    print("\nPASS" if ok else "\nFAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
