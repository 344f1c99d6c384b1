"""arm-identify: the subject's task and criterion from observed trials (thesis 6.4.4).

    arm-identify task BAGS... [--task N] --problem P -o FILE.yaml [--duration-tolerance F]
    arm-identify weights BAGS... [--task N] --problem P -o DIR [--criteria A,B,...]
                 [--executor serial|processes[:N]|dask-local[:N]|dask://HOST:PORT]
                 [--steps-per-interval N] [--bootstrap B] [--seed S] [--leave-one-out]
                 [--movement hand_speed|whole] [--fit trials|mean] [--scale-body]
                 [--no-confirm] [--no-figures]

BAGS are arm_mocap trial bags of one task, or a converted session folder (with
session.yaml) and --task. ``task`` writes the problem file of the subject's task (the
trials' mean start posture and rates, mean end posture; arm_compare.subject). ``weights``
identifies the weights of the criteria (default final_time, joint_reaction, effort,
angle_jerk) whose predictions best match the trials (arm_optimizer.identification; by
default every trial predicted from its own start and end),
re-solves the identified criterion at the problem's grid and writes DIR (see
arm_compare.identify). Progress goes to stderr, one line per outer iteration. Bad input
exits with status 2 and one line naming the problem.
"""
from __future__ import annotations

import argparse
import sys

from arm_records.values import arg, count, fraction

from .errors import CompareError


def _criteria(text):
    from arm_optimizer.identification import CRITERIA

    names = [c.strip() for c in text.split(",") if c.strip()]
    bad = [c for c in names if c not in CRITERIA]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown criteria {bad} (known: "
                                         f"{', '.join(CRITERIA)})")
    if len(set(names)) != len(names) or len(names) < 2:
        raise argparse.ArgumentTypeError("two or more distinct criteria")
    return names


def build_parser():
    from .identify import DEFAULT_CRITERIA, FITS

    ap = argparse.ArgumentParser(prog="arm-identify", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    for name in ("task", "weights"):
        p = sub.add_parser(name)
        p.add_argument("bags", nargs="+", metavar="BAG")
        p.add_argument("--task", type=arg(count, 1, 9), help="the task, with a session folder")
        p.add_argument("--problem", required=True, help="the built-in problem to extend "
                       "(bio_reach for task 1, bio_lift for task 7)")
        p.add_argument("-o", "--output", required=True)
    t = sub.choices["task"]
    t.add_argument("--duration-tolerance", type=arg(fraction), default=None,
                   help="hold the final time within this fraction of the trials' mean")
    w = sub.choices["weights"]
    w.add_argument("--criteria", type=_criteria, default=list(DEFAULT_CRITERIA))
    w.add_argument("--executor", default="serial")
    w.add_argument("--steps-per-interval", type=arg(count, 1, 64), default=4,
                   help="collocation intervals per control interval of the inner solves")
    w.add_argument("--bootstrap", type=arg(count, 0, 1000), default=0)
    w.add_argument("--seed", type=arg(count, limit="seed"), default=0)
    w.add_argument("--leave-one-out", action="store_true")
    w.add_argument("--movement", choices=["hand_speed", "whole"], default="hand_speed",
                   help="how the trials and predictions are cut into movements: the "
                   "hand-speed rule on the model's hand (moved by the trials' angles, and "
                   "by the prediction), or whole (the trials' own cut, rest to rest)")
    w.add_argument("--fit", choices=list(FITS), default="trials",
                   help="each trial predicted from its own start and end and compared with "
                   "itself (trials), or one prediction of the mean task against the "
                   "trials' mean (mean)")
    w.add_argument("--scale-body", action="store_true",
                   help="the model scaled to the session's subject (session.yaml's subject "
                   "mass and segment lengths)")
    w.add_argument("--no-confirm", action="store_true")
    w.add_argument("--no-figures", action="store_true")
    return ap


def _progress(info):
    if "held_out" in info:
        rms = info.get("rms_deg")
        print(f"held out {info['held_out']}: "
              + (", ".join(f"{k} {v:.1f} deg" for k, v in rms.items()) if rms
                 else "not solved"), file=sys.stderr, flush=True)
        return
    w = ", ".join(f"{v:.3f}" for v in info["weights"])
    print(f"iteration {info['iteration']:3d} {info.get('phase', ''):>12}  step "
          f"{info['step']:.3f}  weights [{w}]  "
          f"F {info['loss']:.3f}  RMS {', '.join(f'{v:.1f}' for v in info['rms_deg'])} deg  "
          f"T {info['duration']:.3f} s  solves {info['evaluations']}  "
          f"{info['elapsed']:.0f} s", file=sys.stderr, flush=True)


def main(argv=None):
    args = build_parser().parse_args(argv)
    from pathlib import Path

    import yaml

    from .bags import read_observed
    from .subject import session_body, subject_task, trial_bags

    try:
        bags = trial_bags(args.bags, args.task)
        trials = [read_observed(b) for b in bags]
        if args.command == "task":
            out = Path(args.output)
            if out.exists():
                raise CompareError(f"{out} exists")
            spec = subject_task(trials).problem(args.problem,
                                                duration_tolerance=args.duration_tolerance)
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(yaml.safe_dump(spec, sort_keys=False, width=100))
            print(f"wrote {out}")
            return 0
        from arm_optimizer.executors import make_executor

        from .identify import run_identification

        try:
            executor = make_executor(args.executor)
        except (ValueError, OSError) as exc:
            raise CompareError(f"--executor {args.executor}: {exc}") from None
        with executor:
            run = run_identification(
                trials, args.problem, args.output, criteria=args.criteria, executor=executor,
                steps_per_interval=args.steps_per_interval, bootstrap=args.bootstrap,
                seed=args.seed, leave_one_out=args.leave_one_out,
                confirm=not args.no_confirm, figures=not args.no_figures,
                callback=_progress, executor_name=executor.describe(),
                body=session_body(bags) if args.scale_body else None,
                movement=args.movement, fit=args.fit)
    except CompareError as exc:
        print(f"arm-identify: error: {exc}", file=sys.stderr)
        return 2
    s = run.summary
    print("weights: " + ", ".join(f"{c} {w:.3f}" for c, w in s.shares().items()))
    print("fit: " + ", ".join(f"{j} {v:.1f} deg" for j, v in s.rms_deg.items())
          + f"; duration {s.duration:.3f} s against {s.observed_duration:.3f} s")
    if s.confirmed:
        print(f"re-solved: {'meets' if s.confirmed['success'] else 'MISSES'} its "
              f"constraints ({s.confirmed['reason']})")
    print(f"report: {run.files['report']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
