"""The synthetic subject's criterion identified from its trials (issue 25, thesis 6.4.4).

    python bench/ioc_subject.py [-o DIR] [--seed 1] [--skip-speedup] [--executor SPEC]

1. A synthetic session whose planar trials (tasks 1 and 7) are the optimal motions of a
   known criterion (``arm-mocap synth --criterion``: final time, joint reactions, effort,
   angle jerk at WEIGHTS, normalised as arm_optimizer.identification does), with marker noise
   and soft-tissue artefact, converted to bags (``arm-mocap convert``), reconstructed like any
   session.
2. Task 1, leave-one-trial-out (``arm-identify weights --leave-one-out``): the weights from
   four trials, the fifth predicted from its own start and end. Targets: held-out RMS
   <= 8 deg for q1 and q2, duration within 10 %.
3. Task 7 (the lift) predicted with task 1's weights and scales, each trial from its own
   start and end.
4. The identification on one worker and on two (processes), and on a Dask local cluster of
   two: the speed-up is the figure.
Prints every number and a PASS/FAIL line per target; exits 1 if one is missed.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

CRITERIA = ["final_time", "joint_reaction", "effort", "angle_jerk"]
WEIGHTS = [0.3, 0.3, 0.3, 0.1]
RMS_TARGET, DURATION_TARGET = 8.0, 0.10


def run(cmd):
    print("$ " + " ".join(cmd), flush=True)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"failed ({out.returncode}): {out.stderr[-2000:]}")
    return out, time.perf_counter() - t0


def main(argv=None):
    import yaml

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-o", "--output", default="output/ioc_subject")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--skip-speedup", action="store_true")
    ap.add_argument("--executor", default="processes:2",
                    help="where the task-1 identification's inner solves run")
    args = ap.parse_args(argv)
    out = Path(args.output).resolve()
    out.mkdir(parents=True, exist_ok=True)
    crit_file = out / "criterion.yaml"
    crit_file.write_text(yaml.safe_dump({"criteria": CRITERIA, "weights": WEIGHTS,
                                         "problems": {1: "bio_reach", 7: "bio_lift"},
                                         "steps_per_interval": 4}))
    session, bags = out / "session", out / "bags"
    if not (bags / "session.yaml").is_file():
        _, dt = run(["arm-mocap", "synth", "--seed", str(args.seed), "-o", str(session),
                     "--criterion", str(crit_file)])
        print(f"synthetic session with criterion trials: {dt:.0f} s")
        run(["arm-mocap", "convert", str(session), "-o", str(bags)])
    truth = json.loads((session / "truth.json").read_text())["options"]["criterion"]
    failures = 0

    # 2. task 1, leave-one-trial-out, on two workers
    ident = out / "task1"
    if not (ident / "identification.yaml").is_file():
        _, dt = run(["arm-identify", "weights", str(bags), "--task", "1", "--problem",
                     "bio_reach", "-o", str(ident), "--executor", args.executor,
                     "--leave-one-out"])
        print(f"task 1 identification with leave-one-out: {dt:.0f} s")
    s = yaml.safe_load((ident / "identification.yaml").read_text())
    w = np.array(s["weights"])
    # a criterion is its goal weights theta_i / s_i up to a factor: the generator's weights
    # on the identification's scales (its s_i are of the subject's mean task, the
    # generator's of the listing's) are what the identified ones are compared with
    same = np.array(truth["weights"]) / np.array(truth["scales"]) * np.array(s["scales"])
    same /= same.sum()
    print(f"task 1 weights {np.round(w, 3).tolist()} (generated with {truth['weights']} on "
          f"its scales, {np.round(same, 3).tolist()} on the identification's; L1 "
          f"{np.abs(w - same).sum():.3f}); fit "
          f"{ {k: round(v, 2) for k, v in s['rms_deg'].items()} } deg, duration "
          f"{s['duration']:.3f} s / {s['observed_duration']:.3f} s")
    if not s.get("held_out"):
        # an identification made without --leave-one-out: the held-out target is not met
        print("  held out: none in this identification (run without --leave-one-out)  FAIL")
        failures += 1
    for h in s.get("held_out") or []:
        if "rms_deg" not in h:
            print(f"  held out {h['trial']}: not solved  FAIL")
            failures += 1
            continue
        de = (h["duration"] - h["observed_duration"]) / h["observed_duration"]
        ok = max(h["rms_deg"].values()) <= RMS_TARGET and abs(de) <= DURATION_TARGET
        failures += not ok
        print(f"  held out {h['trial']}: RMS "
              f"{ {k: round(v, 2) for k, v in h['rms_deg'].items()} } deg, duration "
              f"{100 * de:+.1f} %  {'PASS' if ok else 'FAIL'}")

    # 3. task 7 from task 1's weights: each trial from its own start and end (the best
    # optimum of the starts below), against itself
    from arm_compare.bags import read_observed
    from arm_compare.subject import cut_on_model, observations, subject_task, trial_bags
    from arm_optimizer.identification import forward, inner_fit

    # cut as arm-identify cuts them
    trials7 = cut_on_model([read_observed(b) for b in trial_bags([bags], 7)], "bio_lift")
    # the starts: the cold and posture guesses, and task 1's trials (what the weights were
    # identified from) moved onto each lift's start and end; nothing of task 7's motions
    o1 = observations(cut_on_model([read_observed(b) for b in trial_bags([bags], 1)],
                                   "bio_reach"))
    trained = [(o1.tau, q, T) for q, T in zip(o1.q, o1.durations)]
    rows = []
    for tr in trials7:
        r, _ = forward(subject_task([tr]).problem("bio_lift"), s["criteria"], s["weights"],
                       s["scales"], steps_per_interval=4, motions=trained)
        f = inner_fit(r, observations([tr])) if r.success and r.violation <= 1e-6 else None
        rows.append(f)
        print(f"  task 7 {tr.name}: " + (
            f"RMS {np.round(f.rms_deg, 2).tolist()} deg, duration {f.duration:.3f} s / "
            f"{f.observed_duration:.3f} s" if f else "not solved"))
    ok = [f for f in rows if f is not None]
    if ok:
        rms = np.sqrt(np.mean([np.square(f.rms_deg) for f in ok], axis=0))
        print(f"task 7 predicted with task 1's weights ({len(ok)} of {len(rows)} trials "
              f"solved): RMS q1 {rms[0]:.2f}, q2 {rms[1]:.2f} deg")

    # 4. speed-up: one worker, two, a Dask local cluster of two
    if not args.skip_speedup:
        times = {}
        for ex in ("serial", "processes:2", "dask-local:2"):
            d = out / f"speed_{ex.replace(':', '_')}"
            _, dt = run(["arm-identify", "weights", str(bags), "--task", "1", "--problem",
                         "bio_reach", "-o", str(d), "--executor", ex, "--no-figures"])
            times[ex] = dt
            sx = yaml.safe_load((d / "identification.yaml").read_text())
            print(f"  {ex}: {dt:.0f} s, {sx['evaluations']} inner solves, weights "
                  f"{np.round(sx['weights'], 3).tolist()}")
        print(f"speed-up one -> two workers: {times['serial'] / times['processes:2']:.2f} "
              f"(processes), {times['serial'] / times['dask-local:2']:.2f} (Dask local)")
    print("summary: " + ("all targets met" if not failures else f"{failures} target(s) "
                         "missed"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
