"""Time to synthesise and convert a full motion-capture session.

    python bench/mocap_convert.py [--seed 1] [--repeats 1] [--target 30] [--keep DIR]

Runs what the suite's main job runs, as two fresh processes:
``arm-mocap synth --seed N -o DIR/session`` (calibration, background EMG, 45 task trials,
end calibration: 95 NDI files) then ``arm-mocap convert DIR/session -o DIR/bags`` (47 MCAP
bags, session.yaml, task_stats.npz). Prints the wall time of each and of both, the number
of bags and frames, and PASS/FAIL of synth + convert against the target (default 30 s);
exits 1 on FAIL. With --repeats, the median is judged.
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(cmd):
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{r.stderr}")
    return dt


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--target", type=float, default=30.0)
    ap.add_argument("--keep", help="keep the session and bags in this directory")
    args = ap.parse_args()
    cli = [sys.executable, "-m", "arm_mocap.cli"]
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} "
          f"{os.getloadavg()[2]:.2f} on {os.cpu_count()} CPUs")
    totals = []
    for i in range(args.repeats):
        base = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="mocap_bench_"))
        for sub in ("session", "bags"):
            shutil.rmtree(base / sub, ignore_errors=True)
        try:
            t_synth = run(cli + ["synth", "--seed", str(args.seed), "-o", str(base / "session")])
            t_conv = run(cli + ["convert", str(base / "session"), "-o", str(base / "bags"),
                                "-q"])
            bags = [p for p in (base / "bags").iterdir() if p.is_dir()]
            import yaml
            summary = yaml.safe_load((base / "bags" / "session.yaml").read_text())
            frames = sum(t["frames"] for t in summary["trials"])
            ok_bags = len(bags) == 47 and len(summary["trials"]) == 47
        finally:
            if not args.keep:
                shutil.rmtree(base, ignore_errors=True)
        totals.append(t_synth + t_conv)
        print(f"run {i + 1}: synth {t_synth:6.2f} s   convert {t_conv:6.2f} s   total "
              f"{t_synth + t_conv:6.2f} s   ({len(bags)} bags, {frames} marker frames)")
        if not ok_bags:
            print("FAIL: expected 47 bags and 47 trials in session.yaml")
            return 1
    med = statistics.median(totals)
    verdict = "PASS" if med < args.target else "FAIL"
    print(f"{verdict}: synth + convert of a full session {med:.2f} s (median of "
          f"{len(totals)}), target < {args.target:.0f} s")
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
