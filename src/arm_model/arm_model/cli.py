"""`arm-model`: derive, evaluate and simulate models from the command line.

    arm-model list
    arm-model derive GRAPH_FILE [--json]          equations of motion M q'' = F
    arm-model eval MODEL < {"x": [[..]], "u": [[..]], "params": {..}}   -> {"xdot": [[..]]}
    arm-model simulate MODEL --final-time T --controls FILE.json [--x0 ...] [--samples S]
    arm-model convert GRAPH_FILE|MODEL.osim [--wrap import|ignore|refuse] [--end-effector BODY X Y Z]
                                                   the graph in the YAML form
    arm-model moment-arms MODEL [MODEL ...] [--range COORD LO HI] [-o FILE.png]
                                                   every muscle's moment arm over each range
    arm-model demo [-o DIR]                        derive and simulate the built-in models

MODEL is a built-in model name (planar_manipulator, bio_arm, bio_arm_spatial, bio_arm_3pt,
arm26) or a graph file (DynaFlex, YAML, or OpenSim .osim).
Errors (bad graph, unknown model, wrong array sizes) print one line naming the problem on
stderr and exit with status 2.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from arm_records.values import ValueProblem, arg, count, number, positive

from .errors import GraphError, ModelError


def _derive_command(args):
    from .model import (BUILTIN, MODELS_DIR, ModelSpec, build_equations,
                        detect_format, osim_yaml_text, parse_graph, read_graph_text,
                        read_model_file)

    options = None
    if args.graph in BUILTIN:
        spec_d = read_model_file(args.graph)
        spec_d["name"] = args.graph
        options = spec_d.pop("osim_options", None)
        path = MODELS_DIR / (spec_d.pop("osim", None) or spec_d["graph"])
    else:
        spec_d, path = {}, Path(args.graph)
    text = read_graph_text(path)
    if path.suffix.lower() == ".osim" or detect_format(text) == "osim":
        _, text = osim_yaml_text(text, path.name, options)
    t0 = time.perf_counter()
    graph, controls, section = parse_graph(text, name=path.stem, source=path.name)
    spec_d = {**section, **spec_d}
    spec = ModelSpec.from_dict(spec_d, name=path.stem, source=path.name)
    eom = build_equations(graph, controls, spec)
    elapsed = time.perf_counter() - t0
    n = len(eom.coordinates)
    out = {
        "graph": str(path),
        "coordinates": [c.name for c in eom.coordinates],
        "velocities": [str(s) for s in eom.qd],
        "controls": [str(s) for s in eom.controls],
        "mass_matrix": [[str(eom.mass_matrix[i, j]) for j in range(n)] for i in range(n)],
        "forcing": [str(eom.forcing[i]) for i in range(n)],
        "symbols": {
            "states": [c.name for c in eom.coordinates] + [str(s) for s in eom.qd],
            "controls": [str(s) for s in eom.controls],
            "parameters": [str(s) for s in eom.parameters()],
        },
        "muscles": [m.name for m in eom.muscles],
        "joints": [r.name for r in eom.reactions],
        "derivation_time_s": round(elapsed, 3),
    }
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"{path}: {n} coordinates {out['coordinates']}, controls {out['controls']}")
        print("M(q) q'' = F(q, q', u)   (eq. 2.6)")
        for i, row in enumerate(out["mass_matrix"]):
            for j, e in enumerate(row):
                print(f"M[{i + 1},{j + 1}] = {e}")
        for i, e in enumerate(out["forcing"]):
            print(f"F[{i + 1}] = {e}")
        print(f"parameters: {', '.join(out['symbols']['parameters'])}")
        print(f"derived in {elapsed:.2f} s")
    return 0


def _eval_command(args):
    from .model import load
    from .requests import evaluate_request

    model = load(args.model)
    json.dump(evaluate_request(model, sys.stdin.read()), sys.stdout, allow_nan=False)
    sys.stdout.write("\n")
    return 0


def _simulate_command(args):
    from .model import load
    from .requests import finite_array, simulation_controls
    from .simulate import simulate

    model = load(args.model)
    try:
        text = Path(args.controls).read_bytes()
    except OSError as exc:
        raise ModelError(f"cannot read controls file {args.controls}: {exc.strerror}") from None
    controls = simulation_controls(text, what=f"controls file {args.controls}")
    x0 = finite_array("--x0", args.x0 if args.x0 else np.zeros(model.n_x), model.n_x,
                      "states")
    traj = simulate(model, x0, args.final_time, controls, samples=args.samples)
    out = {"t": traj.t.tolist(), "x": traj.x.tolist(), "u": traj.u.tolist(),
           "muscle_forces": traj.muscle_forces.tolist(),
           "joint_reactions": traj.joint_reactions.tolist(),
           "coordinates": model.coordinates, "controls": model.controls,
           "muscles": model.muscles, "joints": model.joints}
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")
    return 0


def _convert_command(args):
    from .graph.yaml_format import graph_to_yaml
    from .model import detect_format, parse_graph

    path = Path(args.graph)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise GraphError(f"cannot read {path}: {exc}", source=path.name) from None
    if path.suffix.lower() == ".osim" or detect_format(text) == "osim":
        from .graph.opensim_import import document_to_yaml, osim_to_document

        end = None
        if args.end_effector:
            body, *xyz = args.end_effector
            try:
                end = (body, [number(v, f"--end-effector {axis}")
                              for v, axis in zip(xyz, "XYZ")])
            except ValueProblem as exc:
                raise GraphError(f"--end-effector takes BODY X Y Z: {exc}") from None
        doc = osim_to_document(text, source=path.name, wrap=args.wrap, end_effector=end)
        sys.stdout.write(f"# {path.name} converted by arm-model convert (arm_model.graph."
                         "opensim_import)\n" + document_to_yaml(doc))
        return 0
    graph, controls, _ = parse_graph(text, name=path.stem, source=path.name)
    sys.stdout.write(graph_to_yaml(graph, controls))
    return 0


def _scale_command(args):
    from .model import load_builtin
    from .scaling import Body, body_parameters, scaled_model_text

    body = Body(mass=args.mass, height=args.height, sex=args.sex,
                lengths={"upper_arm": args.humerus, "forearm": args.forearm})
    out = Path(args.output)
    if out.exists():
        raise ModelError(f"{out} exists")
    model = load_builtin(args.model)
    overrides = body_parameters(model, body, strength=args.strength)
    out.write_text(scaled_model_text(args.model, overrides, out.stem, body))
    print(f"wrote {out}: {args.model} scaled to {args.mass} kg, upper arm {args.humerus} m, "
          f"forearm {args.forearm} m ({len(overrides)} parameters)")
    return 0


def _list_command(args):
    from .model import builtin_names

    for name in builtin_names():
        print(name)
    return 0


def _moment_arms_command(args):
    from . import moment_arms
    from .model import load

    fallback = {}
    for name, lo, hi in args.range or []:
        try:
            fallback[name] = (float(lo), float(hi))
        except ValueError:
            raise ModelError(f"--range {name} takes two numbers, got {lo!r} {hi!r}") from None
        if not fallback[name][0] < fallback[name][1]:
            raise ModelError(f"--range {name}: lower {lo} is not below upper {hi}")
    curve_sets = [moment_arms.sweep(load(m), fallback_ranges=fallback) for m in args.models]
    for curves in curve_sets:
        for line in moment_arms.summary_lines(curves):
            print(line)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    moment_arms.plot(curve_sets, out)
    print(f"wrote {out}")
    return 0


def _demo_command(args):
    from .demo import run_demo

    return run_demo(Path(args.output))


def build_parser():
    """The command line's parser (its options' values checked by arm_records.values)."""
    parser = argparse.ArgumentParser(prog="arm-model", description=__doc__.split("\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("derive", help="equations of motion of a graph file or built-in model")
    p.add_argument("graph")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.set_defaults(func=_derive_command)
    p = sub.add_parser("eval", help="state derivative at JSON states read from stdin")
    p.add_argument("model")
    p.set_defaults(func=_eval_command)
    p = sub.add_parser("simulate", help="simulate with controls at nodes (JSON nodes x m)")
    p.add_argument("model")
    p.add_argument("--final-time", type=arg(positive), required=True)
    p.add_argument("--controls", required=True, help="JSON file: list of nodes x m controls")
    p.add_argument("--x0", type=arg(number), nargs="*")
    p.add_argument("--samples", type=arg(count, limit="batch"), default=0)
    p.set_defaults(func=_simulate_command)
    p = sub.add_parser("convert", help="print a graph file (DynaFlex or OpenSim .osim) in "
                                       "the YAML form")
    p.add_argument("graph")
    p.add_argument("--wrap", choices=("import", "ignore", "refuse"), default="import",
                   help=".osim: a muscle path's wrapping surfaces are imported (default), "
                        "left out (recorded in the description) or refused")
    p.add_argument("--end-effector", nargs=4, metavar=("BODY", "X", "Y", "Z"),
                   help=".osim: a point on BODY that becomes the end-effector node (carries "
                        "the load eff_load)")
    p.set_defaults(func=_convert_command)
    p = sub.add_parser("scale", help="a built-in planar arm scaled to a subject (de Leva "
                       "1996 masses and inertias, segment lengths, muscle points)")
    p.add_argument("model", choices=["bio_arm", "bio_arm_3pt"])
    p.add_argument("--mass", type=arg(positive), required=True, help="body mass (kg)")
    p.add_argument("--height", type=arg(positive), default=None, help="stature (m), recorded")
    p.add_argument("--sex", choices=["male", "female"], default="male")
    p.add_argument("--humerus", type=arg(positive), required=True,
                   help="shoulder to elbow joint centre (m)")
    p.add_argument("--forearm", type=arg(positive), required=True,
                   help="elbow to wrist joint centre (m)")
    p.add_argument("--strength", choices=["none", "mass"], default="none",
                   help="mass: maximum muscle forces scaled by body mass / the table's")
    p.add_argument("-o", "--output", required=True, help="the model file to write (.yaml)")
    p.set_defaults(func=_scale_command)
    p = sub.add_parser("list", help="list the built-in models")
    p.set_defaults(func=_list_command)
    p = sub.add_parser("moment-arms", help="plot every muscle's moment arm over each "
                                           "coordinate's range (PNG) and print its extremes")
    p.add_argument("models", nargs="+", metavar="MODEL")
    p.add_argument("--range", nargs=3, action="append", metavar=("COORD", "LO", "HI"),
                   help="range (rad) of a coordinate for models whose file gives none "
                        "(default [-pi, pi])")
    p.add_argument("-o", "--output", default="output/moment_arms.png")
    p.set_defaults(func=_moment_arms_command)
    p = sub.add_parser("demo", help="derive and simulate the built-in models, with plots")
    p.add_argument("-o", "--output", default="output/demo")
    p.set_defaults(func=_demo_command)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (GraphError, ModelError) as exc:
        print(f"arm-model: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
