"""`arm-mocap`: motion-capture recordings to bags, bag summaries, synthetic sessions.

    arm-mocap convert INPUT... -o OUT [--sequences thesis|isb] [--strict] [--protocol NAME|FILE]
    arm-mocap convert --markers MARKER_FILE --analog ANALOG_FILE -o OUT
    arm-mocap info BAG [--json]
    arm-mocap synth --seed N -o DIR [--order random|thesis] [--naming numbered|thesis]
                    [--format ndi|c3d]
    arm-mocap read FILE [--json]

convert: INPUT is a session directory (Table B.3's names: c#*.tsk, o#*.tsk, c#*.cal, c#*.end,
o#*.0mg, optional trial_list.yaml), files of a session, or NDI / C3D recordings (an ODAU
analog file alone too: EMG only); ``--markers M --analog A`` pairs a marker and an analog file
of any naming as one recording. OUT gets one MCAP bag per trial, session.yaml and
task_stats.npz. info: topics, counts, timing,
layouts and the trial's summary of a bag (or of every bag in a directory). synth: a whole
synthetic session (NDI files, trial_list.yaml, truth.json, truth.yaml). read: what a
recording holds (header, frames, rate, missing values).

Errors print one line on stderr naming the problem and exit with status 2; warnings about
files that disagree with their header are printed on stderr as they occur.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from arm_records.values import arg, count, fraction, number, positive

from .errors import MocapError, MocapFormatWarning

PROG = "arm-mocap"


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not np.isfinite(x) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    return x


def _convert(args):
    from .convert import convert

    t0 = time.perf_counter()

    def progress(tr, path):
        if not args.quiet:
            print(f"wrote {path}", file=sys.stderr)

    if len(args.markers) != len(args.analog):
        raise MocapError(f"--markers and --analog pair files one to one; got "
                         f"{len(args.markers)} and {len(args.analog)}")
    summary, bags = convert(args.inputs, args.output, sequences=args.sequences,
                            strict=args.strict, fraction=args.threshold_fraction,
                            progress=progress, pairs=list(zip(args.markers, args.analog)),
                            protocol=args.protocol, static=args.static,
                            subject={"mass": args.subject_mass,
                                     "height": args.subject_height,
                                     "sex": args.subject_sex})
    out = Path(args.output)
    print(f"{len(bags)} bag(s) in {out} ({time.perf_counter() - t0:.1f} s); summary "
          f"{out / 'session.yaml'}")
    return 0


def _info(args):
    from .bags import bag_info, find_bags

    bags = find_bags(args.bag)
    if not bags:
        raise MocapError("no rosbag2 bag here (a directory with metadata.yaml, or a directory "
                         "of them)", source=args.bag)
    infos = [bag_info(b) for b in bags]
    if args.json:
        print(json.dumps(_jsonable(infos[0] if len(infos) == 1 and Path(args.bag) == bags[0]
                                   else infos), indent=1))
        return 0
    for info in infos:
        print(f"{info['path']}: {info['messages']} messages, {info['duration']:.3f} s "
              f"({info['storage']}, rosbag2 v{info['version']})")
        for topic, d in info["topics"].items():
            print(f"  {topic:24s} {d['type']:34s} {d['count']:6d}")
        trial = info.get("trial")
        if trial:
            mv = trial.get("movement") or {}
            task = (f"task {trial['task']} ({trial.get('task_name')})" if trial.get("task")
                    else "no task")
            print(f"  trial {trial['name']} kind {trial['kind']} {task}, {trial['frames']} "
                  f"frames at {trial['rate']} Hz"
                  + (f", movement {mv['start_time']:.3f}-{mv['end_time']:.3f} s"
                     if mv else ""))
    return 0


CRITERION_KEYS = {"criteria", "weights", "scales", "problems", "steps_per_interval"}


def criterion_profiles(path):
    """``({task: profile}, criterion)`` of a criterion file (YAML: ``criteria``, ``weights``
    on the simplex, optional ``scales``, ``problems`` {task: built-in problem, e.g. 1:
    bio_reach, 7: bio_lift}, optional ``steps_per_interval``): each planar task's trials
    timed by that criterion's optimal motion between their start and end postures
    (arm_optimizer.identification.CriterionMotion), all tasks on one normalisation (the
    file's scales, else those of its first task's problem). ``criterion`` is the file with
    the scales used, for the session's truth. MocapError names what is wrong."""
    import yaml

    from .protocol import TASKS

    try:
        spec = yaml.safe_load(open(path).read())
    except (OSError, yaml.YAMLError) as exc:
        raise MocapError(f"--criterion {path}: {exc}") from None
    if not isinstance(spec, dict) or not {"criteria", "weights", "problems"} <= set(spec):
        raise MocapError(f"--criterion {path}: a mapping with criteria, weights, problems "
                         "(and optionally scales, steps_per_interval)")
    unknown = set(spec) - CRITERION_KEYS
    if unknown:
        raise MocapError(f"--criterion {path}: unknown keys {sorted(unknown)}")
    problems = spec["problems"]
    if not isinstance(problems, dict) or not problems:
        raise MocapError(f"--criterion {path}: problems must map tasks to problems")
    try:
        from arm_optimizer.definitions import builtin_spec
        from arm_optimizer.errors import ProblemError
        from arm_optimizer.identification import CriterionMotion
    except ImportError as exc:
        raise MocapError(f"--criterion needs arm_optimizer ({exc})") from None
    profiles, scales = {}, spec.get("scales")
    spi = int(spec.get("steps_per_interval", 4))
    try:
        for task, problem in problems.items():
            if not (isinstance(task, int) and task in TASKS and TASKS[task].planar):
                raise MocapError(f"--criterion {path}: task {task!r} is not a planar task")
            motion = CriterionMotion(builtin_spec(str(problem)), spec["criteria"],
                                     spec["weights"], scales, steps_per_interval=spi)
            scales = [float(v) for v in motion.scales]

            def profile(start, end, motion=motion):
                r = motion(start, end)
                return r.tau, r.q, r.final_time
            profiles[task] = profile
    except ProblemError as exc:
        raise MocapError(f"--criterion {path}: {exc}") from None
    return profiles, {"criteria": list(spec["criteria"]),
                      "weights": [float(w) for w in spec["weights"]], "scales": scales,
                      "problems": {int(k): str(v) for k, v in problems.items()},
                      "steps_per_interval": spi}


def _synth(args):
    from .synth import generate_session, write_session

    t0 = time.perf_counter()
    profiles, criterion = (criterion_profiles(args.criterion) if args.criterion
                           else (None, None))
    session = generate_session(args.seed, order=args.order, noise_mm=args.noise,
                               occlusion=not args.no_occlusion, sta_scale=args.sta_scale,
                               naming=args.naming, profiles=profiles, criterion=criterion)
    if args.format == "c3d":
        from .synth.c3d import write_c3d_session
        files = write_c3d_session(session, args.output)
        print(f"synthetic session seed {args.seed}: {len(session.trials)} trials as "
              f"{len(files)} C3D files (technical markers M1..M18, ISB landmarks EL EM RS US), "
              f"truth.json/truth.yaml in {args.output}; convert with --protocol thesis18_isb "
              f"--static {files[0]}")
        return 0
    files = write_session(session, args.output)
    print(f"synthetic session seed {args.seed}: {len(session.trials)} trials, {len(files)} "
          f"NDI files, truth.json/truth.yaml in {args.output} "
          f"({time.perf_counter() - t0:.1f} s)")
    return 0


def _read(args):
    from .io import C3DRecording, read_recording

    rec = read_recording(args.file, strict=args.strict)
    if isinstance(rec, C3DRecording):
        d = {"path": rec.path, "format": "c3d", "markers": rec.markers.shape[1],
             "frames": rec.n_frames, "rate": rec.rate, "labels": rec.labels,
             "missing_marker_frames": rec.missing_marker_frames,
             "header_frames": rec.header_frames, "parameter_frames": rec.parameter_frames,
             "analog_channels": int(rec.analog.shape[1]), "analog_rate": rec.analog_rate,
             "analog_labels": rec.analog_labels, "emg_channels": len(rec.emg_channels()),
             "point_units": rec.point_units, "warnings": rec.warnings}
    else:
        h = rec.header
        d = {"path": rec.path, "format": "ndi", "kind": rec.kind, "items": rec.n_items,
             "subitems": rec.n_subitems, "frames": rec.n_frames, "rate": rec.rate,
             "missing_values": rec.missing_count,
             "missing_marker_frames": rec.missing_marker_frames if rec.kind == "3d" else None,
             "header": {"frames": h.frames, "user_comment": h.user_comment,
                        "system_comment": h.system_comment, "description": h.description,
                        "time": h.time, "date": h.date, "item_size": h.item_size},
             "warnings": rec.warnings}
    if args.json:
        print(json.dumps(_jsonable(d), indent=1))
    else:
        for k, v in d.items():
            if k not in ("labels", "analog_labels") or not v:
                print(f"{k}: {v}")
            else:
                print(f"{k}: {', '.join(v[:8])}{' ...' if len(v) > 8 else ''} ({len(v)})")
    return 0


def build_parser():
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("convert", help="recordings -> one MCAP bag per trial + session.yaml")
    c.add_argument("inputs", nargs="*", metavar="INPUT")
    c.add_argument("--protocol", default=None, metavar="NAME|FILE",
                   help="the marker protocol (built-in: thesis18, the thesis's 18 markers, the "
                        "default for NDI sessions; vicon_upper for Vicon.c3d's set; or a "
                        "protocol YAML file); named with C3D files, they are reconstructed")
    c.add_argument("--static", metavar="C3D_FILE",
                   help="the static trial of C3D recordings reconstructed with a C3D protocol "
                        "(default: the first recording's frames)")
    c.add_argument("--markers", action="append", default=[], metavar="MARKER_FILE",
                   help="a marker file (NDI 3D or C3D) to pair with the --analog file given "
                        "in the same position: one recording (any naming; repeatable)")
    c.add_argument("--analog", action="append", default=[], metavar="ANALOG_FILE",
                   help="the ODAU analog (EMG) file of the --markers file in the same "
                        "position; any rate (resampled to the marker frames when not an "
                        "integer multiple)")
    c.add_argument("-o", "--output", required=True, metavar="OUT")
    c.add_argument("--subject-mass", type=arg(positive), default=None, metavar="KG",
                   help="the subject's body mass, recorded in session.yaml (for scaling)")
    c.add_argument("--subject-height", type=arg(positive), default=None, metavar="M")
    c.add_argument("--subject-sex", choices=["male", "female"], default=None)
    c.add_argument("--sequences", default="thesis", choices=["thesis", "isb"],
                   help="Euler sequences of /mocap/joint_angles (default: the thesis's)")
    c.add_argument("--threshold-fraction", type=arg(fraction), default=0.05,
                   help="movement threshold as a fraction of peak hand speed (default 0.05)")
    c.add_argument("--strict", action="store_true",
                   help="reject files that disagree with their header instead of warning")
    c.add_argument("-q", "--quiet", action="store_true")
    c.set_defaults(func=_convert)
    i = sub.add_parser("info", help="summary of a bag (or of the bags in a directory)")
    i.add_argument("bag", metavar="BAG")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=_info)
    s = sub.add_parser("synth", help="write a synthetic session with its ground truth")
    s.add_argument("--seed", type=arg(count, limit="seed"), required=True)
    s.add_argument("-o", "--output", required=True, metavar="DIR")
    s.add_argument("--order", default="random", choices=["random", "thesis"],
                   help="trial order: drawn from the seed, or Table 5.1's")
    s.add_argument("--noise", type=arg(number, lo=0.0), default=0.4,
                   help="marker noise SD (mm)")
    s.add_argument("--sta-scale", type=arg(number, lo=0.0), default=1.0,
                   help="soft-tissue artefact scale")
    s.add_argument("--no-occlusion", action="store_true")
    s.add_argument("--format", choices=["ndi", "c3d"], default="ndi",
                   help="NDI files (default) or one C3D file per trial with ISB landmarks")
    s.add_argument("--criterion", metavar="FILE", default=None,
                   help="time the planar tasks' trials by a criterion's optimal motion "
                   "(YAML: criteria, weights, problems {task: problem}, optional scales; "
                   "arm_mocap.cli.criterion_profiles) instead of minimum jerk")
    s.add_argument("--naming", choices=["numbered", "thesis"], default="numbered",
                   help="file names: c#001.cal ... (numbered) or Table B.3 in full: c#.cal, "
                        "a range-of-motion trial c#rom.tsk, c#001.tsk ..., o#.0mg (thesis)")
    s.set_defaults(func=_synth)
    r = sub.add_parser("read", help="what an NDI or C3D recording holds")
    r.add_argument("file", metavar="FILE")
    r.add_argument("--json", action="store_true")
    r.add_argument("--strict", action="store_true")
    r.set_defaults(func=_read)
    return p


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, MocapFormatWarning):
            print(f"{PROG}: warning: {message}", file=sys.stderr)
        else:
            print(warnings.formatwarning(message, category, filename, lineno, line),
                  file=sys.stderr, end="")

    old = warnings.showwarning
    warnings.showwarning = show
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", MocapFormatWarning)
            warnings.showwarning = show
            return args.func(args)
    except (MocapError, ValueError, OSError, KeyError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else exc.__class__.__name__
        print(f"{PROG}: error: {msg}", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = old


if __name__ == "__main__":
    sys.exit(main())
