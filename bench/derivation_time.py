"""Derivation time of the built-in models from their graphs (target: bio_arm under 30 s),
each without and with first-order activation dynamics.

    python bench/derivation_time.py [--repeats 3] [--arm26-repeats 1] [--target 30]
        [--models planar_manipulator bio_arm bio_arm_spatial bio_arm_3pt arm26 arm26_wrapped]

Each model is derived ``--repeats`` times, each time in a fresh Python process with the
model cache off (ARM_MODEL_CACHE=off and ``load_builtin(name, cache=False)``), so neither
the disk cache nor sympy's in-process caches help. Per run it measures

  derive+codegen   ``model.derivation_time``: spanning tree, symbolic derivation and
                   generation of the numpy sources (timed inside arm_model)
  load_builtin     wall time of the whole ``load_builtin`` call (adds parsing the graph
                   and the model file)
  total            load_builtin plus compiling every generated function (the first call
                   of each numeric method), i.e. graph -> usable model
  process          the whole subprocess, with Python start-up and imports

and prints min/median over the runs. PASS/FAIL compares the median ``total`` with the
target (bio_arm only; the others are reported). Exits 1 if the target fails.

With activation dynamics (models with muscles; arm_model.mechanics.activation) the model is
the same derived mechanics plus the activation layer, generated when the model is built
(``load_builtin(name, activation_dynamics=True)`` shares the mechanics' cache entry). The
child builds that layer over the mechanics it has just derived and reports

  +activation      generating and compiling the activation layer, and compiling the
                   model's functions again for the longer state (the extra cost of "on")

so "on" = total + "+activation". arm26 (and more so arm26_wrapped, with its four wrapping
surfaces) takes minutes per derivation: ``--arm26-repeats``
(default 1) runs it fewer times than the others.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

TARGETS = {"bio_arm": 30.0}
MODELS = ("planar_manipulator", "bio_arm", "bio_arm_spatial", "bio_arm_3pt", "arm26",
          "arm26_wrapped")


def compile_all(model):
    """Call every numeric method once (compiles each generated function); seconds."""
    import numpy as np

    t0 = time.perf_counter()
    x = np.zeros((1, model.n_x))
    x[0, 0], x[0, 1] = 0.3, 0.9
    u = np.full((1, model.n_u), 0.5)
    model.state_derivative(x, u)       # compiles mass_forcing
    model.jacobians(x, u)              # jacobian_terms
    model.muscle_state(x, u)           # muscles
    model.joint_reactions(x, u)        # reactions
    model.node_positions(x[:, :model.n_q])
    for key in model._sources:         # any further generated function (none is skipped)
        model._fn(key)
    return time.perf_counter() - t0


def child(name):
    """Runs in the fresh subprocess: derive ``name`` once and print the timings as JSON."""
    t_import = time.perf_counter()
    import dataclasses

    from arm_model.model import ArmModel, load_builtin
    t0 = time.perf_counter()
    model = load_builtin(name, cache=False)
    t1 = time.perf_counter()
    compile_all(model)
    t2 = time.perf_counter()
    out = {"derivation_time": model.derivation_time, "load": t1 - t0, "total": t2 - t0,
           "imports": t0 - t_import, "activation": None, "n_x": model.n_x}
    if model.spec.muscle_activations():
        t3 = time.perf_counter()
        dyn = ArmModel(dataclasses.replace(model.spec, activation_dynamics=True), model._art)
        compile_all(dyn)
        out["activation"] = time.perf_counter() - t3
        out["n_x_activation"] = dyn.n_x
    print(json.dumps(out))


def run(name):
    env = dict(os.environ, ARM_MODEL_CACHE="off")
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", name],
                         env=env, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["process"] = wall
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--target", type=float, default=TARGETS["bio_arm"],
                    help="bio_arm target in seconds (median total)")
    ap.add_argument("--arm26-repeats", type=int, default=1)
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child)
        return 0
    targets = dict(TARGETS, bio_arm=args.target)

    print(f"derivation time, cache off, {args.repeats} fresh processes per model "
          f"(python {sys.version.split()[0]}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f} at start)")
    results = {}
    for name in args.models:
        results[name] = []
        repeats = args.arm26_repeats if name.startswith("arm26") else args.repeats
        for i in range(repeats):
            r = run(name)
            results[name].append(r)
            extra = (f", +activation {r['activation']:.2f} s" if r["activation"] is not None
                     else "")
            print(f"  {name} run {i + 1}: derive+codegen {r['derivation_time']:.2f} s, "
                  f"total {r['total']:.2f} s{extra}, process {r['process']:.2f} s",
                  flush=True)

    cols = ("derivation_time", "load", "total", "process", "activation")
    heads = ("derive+codegen", "load_builtin", "total", "process", "+activation")
    print()
    print(f"{'model':<20}{'runs':>5}" + "".join(f"{h + ' min/med (s)':>28}" for h in heads)
          + "   target")
    ok = True
    for name, runs in results.items():
        cells = ""
        for c in cols:
            v = [r[c] for r in runs if r[c] is not None]
            cells += (f"{min(v):>17.2f} / {statistics.median(v):>6.2f}   " if v
                      else f"{'-':>17}   {'':>6}   ")
        target = targets.get(name)
        if target is None:
            verdict = "(reported)"
        else:
            med = statistics.median(r["total"] for r in runs)
            passed = med < target
            ok &= passed
            verdict = f"{'PASS' if passed else 'FAIL'} (median total {med:.2f} < {target:g} s)"
        print(f"{name:<20}{len(runs):>5}{cells}{verdict}")
    print(f"\n{'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
