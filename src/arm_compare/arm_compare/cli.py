"""arm-compare: compare a predicted motion with observed trials (thesis section 5.8).

    arm-compare PREDICTED OBSERVED... -o DIR [--json] [--mapping u1=deltoid_anterior,...]
                [--task N] [--grid N] [--onset-fraction F] [--no-figures] [--no-bag]

PREDICTED is an arm_optimizer result bag; each OBSERVED an arm_mocap trial bag or a folder of
them. Writes DIR/report.md, DIR/metrics.json, DIR/figures/*.png|svg and DIR/comparison_bag/
(for Foxglove Studio). --json prints the metrics on stdout. Bad input (a bag without the
needed topic, trials of another task, other joint names) prints the bag and the problem on
stderr and exits with status 2.
"""
from __future__ import annotations

import argparse
import sys

from arm_records.values import LIMITS, arg, count, fraction

from .errors import CompareError


def build_parser():
    ap = argparse.ArgumentParser(
        prog="arm-compare", description="Compare a predicted arm motion (optimizer result "
        "bag) with observed trials of the same task (mocap trial bags): kinematics in "
        "normalised time, performance time, counter-movement, controls against EMG "
        "(Seth 1999, section 5.8).")
    ap.add_argument("predicted", help="optimizer result bag (rosbag2 MCAP folder)")
    ap.add_argument("observed", nargs="+", help="trial bags, or folders holding them")
    ap.add_argument("-o", "--output", required=True, metavar="DIR",
                    help="output folder (report.md, metrics.json, figures/, comparison_bag/)")
    ap.add_argument("--json", action="store_true", help="print the metrics as JSON")
    ap.add_argument("--mapping", default="", metavar="A=CH,...",
                    help="actuator (or model muscle) to EMG channel, overriding the name "
                    "matching, e.g. u1=deltoid_middle,teres_major=none")
    ap.add_argument("--task", default=None, help="task number when the prediction's "
                    "problem does not tell it")
    ap.add_argument("--grid", type=arg(count, 2, limit="grid_points"), default=101,
                    help="points of the normalised-time grid (default 101, at most "
                    f"{LIMITS['grid_points']})")
    ap.add_argument("--onset-fraction", type=arg(fraction), default=0.25,
                    help="onset threshold as a fraction of a curve's range (default 0.25)")
    ap.add_argument("--no-figures", action="store_true", help="numbers and report only")
    ap.add_argument("--no-bag", action="store_true", help="write no comparison bag")
    return ap


def main(argv=None):
    args = build_parser().parse_args(argv)
    from .compare import compare_bags, to_json
    try:
        res = compare_bags(args.predicted, args.observed, args.output, mapping=args.mapping,
                           grid_points=args.grid, task=args.task,
                           onset_fraction=args.onset_fraction, figures=not args.no_figures,
                           write_bag=not args.no_bag)
    except CompareError as exc:
        print(f"arm-compare: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(to_json(res.metrics, indent=2))
    else:
        m = res.metrics
        pt = m["performance_time"]
        print(f"task {m['task'] or '?'} ({m['task_name'] or 'unknown'}): "
              f"{len(m['observed']['trials'])} trial(s); time ratio {pt['ratio']:.3f} "
              f"({pt['predicted']:.3f} s / {pt['observed_mean']:.3f} s)")
        for name in m["joint_names"]:
            j = m["joints"][name]
            print(f"  {name}: RMS {j['rms_error']:.4f} rad, max {j['max_error']:.4f} rad, "
                  f"r {j['correlation']:.3f}, in band {100 * j['fraction_in_band']:.0f}%")
        for w in m["warnings"]:
            print(f"  warning: {w}")
        print(f"report: {res.report_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
