"""`arm-optimize`: solve an optimal control problem in process.

    arm-optimize PROBLEM [--seed N] [--population P] [--nodes N] [--json] [--bag DIR]
                 [--set NAME=VALUE ...] [--weight NAME=VALUE ...] [--load KG] [--strict]
                 [--muscle-law hill|hill_smooth]
                 [--executor serial|processes[:N]|dask://HOST:PORT|dask-local[:N]]

PROBLEM is a built-in problem (schaffer_f6, planar_min_time, bio_reach, bio_lift,
bio_reach_3pt, arm26_reach, arm26_lift) or a YAML problem file. A progress bar goes to stderr (one line per generation); --json prints the
result as a JSON object on stdout; --bag DIR records the result as an MCAP bag in DIR.
Exit status 0: a solution that meets its constraints on the grid and re-simulated; 3: the
solve finished but its best point misses them (printed, not hidden); 2: bad input.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

from arm_model.errors import GraphError, ModelError
from arm_records.values import ValueProblem, arg, count, number, output_path

from .definitions import BUILTIN_PROBLEMS, load_definition
from .problem import OptimalControlProblem, ProblemError
from .problem_schema import SCHEMA


# the settings whose values are words (the schema's string fields), not numbers
WORD_SETTINGS = {k for k, check in SCHEMA.fields["sqp"].fields.items()
                 if hasattr(check, "choices")}


def _pairs(items, what, lo=None):
    """NAME=VALUE options as a mapping: the values finite numbers (>= ``lo``; weights are
    not negative), or words for the word settings (arm_records.values)."""
    from arm_records.values import ValueProblem, number

    out = {}
    for item in items or []:
        if "=" not in item:
            raise ProblemError(f"{what} must be NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        k = k.strip()
        if k in WORD_SETTINGS:   # method=hybrid|multistart|ga-sqp, life=..., finish=...
            out[k] = v.strip()
            continue
        try:
            out[k] = number(v.strip(), f"{what} {k}", lo=lo)
        except ValueProblem as exc:
            raise ProblemError(str(exc)) from None
    return out


class Progress:
    """One status line per generation on stderr (rewritten in place on a terminal)."""

    def __init__(self, stream=None, max_generations=None):
        self.stream = stream or sys.stderr      # looked up now: sys.stderr may be replaced
        self.tty = self.stream.isatty()
        self.max = max_generations

    def __call__(self, info):
        g = info.get("generation", 0)
        width = 20
        frac = min(1.0, g / self.max) if self.max else 0.0
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        tf = info.get("best_final_time")
        line = (f"[{bar}] gen {g:4d}  best {info.get('best_cost', math.nan):.6g}"
                + (f"  tf {tf:.4f}" if tf is not None and tf == tf else "")
                + f"  D {info.get('dominance', math.nan):.2f}"
                + f"  mut {info.get('mutation_rate', math.nan):.3f}"
                + f"  evals {info.get('evaluations', 0)}  {info.get('elapsed', 0.0):.1f}s")
        if self.tty:
            self.stream.write("\r" + line[:150])
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self):
        if self.tty:
            self.stream.write("\n")


def feedback_info(problem, info):
    """Add final time and terminal violation of the best individual to a GA info dict."""
    info = dict(info)
    y = info.get("best_y")
    if isinstance(problem, OptimalControlProblem) and y is not None:
        info["best_final_time"] = float(y[-1])
        S, _ = problem._terminal(problem._forward(*problem.unpack(y))[0][:, -1])
        info["terminal_violation"] = float((S[0] ** 2).sum() ** 0.5)
    return info


def build_parser():
    """The command line's parser (its options' values checked by arm_records.values)."""
    parser = argparse.ArgumentParser(prog="arm-optimize", description=__doc__.split("\n")[0])
    parser.add_argument("problem", help=f"built-in ({', '.join(BUILTIN_PROBLEMS)}) or a YAML file")
    parser.add_argument("--seed", type=arg(count, limit="seed"), default=0)
    parser.add_argument("--population", type=arg(count, limit="population"), default=0,
                        help="GA population (0: the problem file's)")
    parser.add_argument("--nodes", type=arg(count, limit="nodes"), default=0,
                        help="control nodes (0: the problem file's)")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--bag", help="record the result as an MCAP bag in this folder")
    parser.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help="GA/SQP setting, e.g. max_generations=50, n_sqp=5, dimension=4, "
                             "life=penalised, finish=slsqp")
    parser.add_argument("--weight", action="append", metavar="NAME=VALUE",
                        help="objective weight of a goal of the problem (docs/problem_file.md: "
                             "final_time, joint_reaction, effort, ...) or of the penalties "
                             "terminal, path")
    parser.add_argument("--load", type=arg(number, lo=0.0), default=None,
                        help="end-effector load (kg)")
    parser.add_argument("--strict", action="store_true", help="strict control bounds [0, 1]")
    parser.add_argument("--muscle-law", choices=("hill", "hill_smooth"), default=None,
                        help="muscle law of the model's eq. 2.1 muscles: hill (eq. 2.1, as "
                             "the thesis) or hill_smooth (C-infinity; default: the problem "
                             "file's muscle_law)")
    parser.add_argument("--executor", default="serial")
    parser.add_argument("--method", choices=["hybrid", "multistart", "ga-sqp"], default=None,
                        help="solve method (default: the problem file's sqp.method)")
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        settings = _pairs(args.set, "--set")
        weights = _pairs(args.weight, "--weight", lo=0.0)
        if args.bag:    # refused before the solve, not after it
            try:
                output_path(args.bag, "--bag", exists_ok=True, folder=True)
            except ValueProblem as exc:
                raise ProblemError(str(exc)) from None
        name, text = args.problem, ""
        if name not in BUILTIN_PROBLEMS and (name.endswith((".yaml", ".yml"))
                                             or os.path.exists(name)):
            try:
                text = Path(name).read_text(encoding="utf-8")
            except OSError as exc:
                raise ProblemError(f"cannot read {name}: {exc.strerror}") from None
            except UnicodeDecodeError as exc:
                raise ProblemError(f"{name}: not UTF-8 text (byte {exc.start})") from None
            name = ""
        definition = load_definition(name, text, seed=args.seed, population=args.population,
                                     nodes=args.nodes, settings=settings, weights=weights,
                                     load=args.load, strict_bounds=args.strict,
                                     muscle_law=args.muscle_law)
        from .executors import make_executor
        from .solver import solve

        try:
            executor = make_executor(args.executor)
        except ValueError as exc:
            raise ProblemError(f"--executor: {exc}") from None
        progress = Progress(max_generations=definition.ga.get("max_generations"))
        problem = definition.problem
        try:
            result = solve(definition, executor=executor, method=args.method,
                           callback=lambda info: progress(feedback_info(problem, info)))
        finally:
            progress.close()
            executor.close()
        bag = None
        if args.bag and result.evaluation is not None:
            from .recording import write_result_bag

            out = Path(args.bag)
            out.mkdir(parents=True, exist_ok=True)
            bag = out / f"{definition.name}_seed{args.seed}_{time.strftime('%Y%m%d_%H%M%S')}"
            write_result_bag(bag, result, problem.model.coordinates,
                             problem.model.controls)     # the suite's time base
        summary = result.summary()
        if bag:
            summary["bag"] = str(bag)
        if args.json:
            print(json.dumps({k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                              for k, v in summary.items()}))
        else:
            resim = result.resimulated_violations.get("terminal", float("nan"))
            print(f"{definition.name} ({result.method}): cost {result.cost:.6g}, final time "
                  f"{result.final_time:.4f} s, terminal violation "
                  f"{result.terminal_violation:.2e} (re-simulated {resim:.2e}), "
                  f"{result.generations} generations, {result.local_solves} local solves, "
                  f"{result.wall_time:.1f} s: {result.reason}"
                  + (f"; bag {bag}" if bag else ""))
        if not result.success and not result.cancelled:
            print(f"arm-optimize: the solution misses its constraints: {result.reason}",
                  file=sys.stderr)
            return 3
        return 0
    except (ProblemError, ModelError, GraphError) as exc:
        print(f"arm-optimize: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
